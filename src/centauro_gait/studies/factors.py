"""Factors of a study: the inputs a grid or a random draw varies, and how each enters a walk.

A factor is named by its key in the study file's ``[grid]`` or ``[random]`` table:

=================  ==============================================================================
``planner``        planner name (:data:`centauro_gait.planning.registry.PLANNERS`)
``duration``       walk duration (s)
``v``              ``[vx, vy]`` (m/s): the velocity of the base scenario's *last* segment
``vx``, ``vy``     one component (m/s) of that velocity
``push.start``     start (s) of the study's push (walks studies: one push added to the base's)
``push.duration``  its duration (s)
``push.force``     its force ``[fx, fy]`` (N)
``push.magnitude`` its magnitude (N), with ``push.angle``
``push.angle``     its direction (deg, counter-clockwise from +x)
``params.NAME``    any :class:`~centauro_gait.planning.params.Params` field (``support``, ...)
``scenario``       a walk in the scenario-file layout (``duration``, ``segment``, ``push``,
                   ``params``): replaces the base's walk (params: added to the base's);
                   applied before the others; drawn: ``{generator = NAME}`` (:mod:`.generators`)
=================  ==============================================================================

Bundles (``[grid]`` only): a key that is not a factor, whose values are tables, each setting
several factors at once and an optional ``label`` (default: its position), e.g.
``mode = [{label = "front-back", "params.partition" = "front-back"}, {label = "adaptive-cost",
"params.partition" = "adaptive", "params.adaptive_rule" = "cost"}]``: the grid takes each
table as one value, and the table gets the column ``label.mode``.

Random draws: ``{uniform = [lo, hi]}`` (a number; ``[[lo, hi], [lo, hi]]`` for a vector
factor), ``{integers = [lo, hi]}`` (lo ≤ n ≤ hi), ``{normal = [mean, std]}``,
``{choice = [a, b, ...]}``. Every value is checked where the study is read
(:class:`~centauro_gait.exceptions.ScenarioError` naming the factor).
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np

from ..exceptions import ParameterError, ScenarioError
from ..planning.params import Params, unknown_keys
from ..planning.registry import PLANNERS

#: Factors other than ``params.NAME``.
PLAIN = (
    "planner",
    "duration",
    "v",
    "vx",
    "vy",
    "push.start",
    "push.duration",
    "push.force",
    "push.magnitude",
    "push.angle",
    "scenario",
)
#: Factors whose value is a pair [x, y].
VECTORS = ("v", "push.force")
#: The keys of the one push of a walks study (``[push]`` table and ``push.*`` factors).
PUSH_KEYS = ("start", "duration", "force", "magnitude", "angle")

Law = Literal["uniform", "integers", "normal", "choice", "generator"]
LAWS: tuple[str, ...] = get_args(Law)


SCENARIO_KEYS = ("duration", "segment", "push", "params")


def _walk(value: Any, where: str) -> dict:
    """A ``scenario`` factor: a table of the scenario-file layout (built and checked with the
    rest of the case; its ``params`` are added to the base's)."""
    if not isinstance(value, dict) or not {"duration", "segment"} <= set(value):
        raise ScenarioError(
            f"{where} must be a table with duration (s) and segment (list of {{start, v}}), "
            f"got {value!r}"
        )
    if set(value) - set(SCENARIO_KEYS):
        raise ScenarioError(unknown_keys(set(value) - set(SCENARIO_KEYS), SCENARIO_KEYS, where))
    return copy.deepcopy(value)


def is_bundle(name: str, values: Any) -> bool:
    """A ``[grid]`` key that is a bundle (see the module docstring)."""
    return (
        not is_factor(name)
        and isinstance(values, list)
        and bool(values)
        and all(isinstance(v, dict) for v in values)
    )


def parse_bundle(name: str, entry: dict, where: str, index: int) -> dict[str, Any]:
    """One table of bundle ``name``: ``{"label.NAME": label, factor: value, ...}`` checked."""
    out: dict[str, Any] = {f"label.{name}": str(entry.get("label", index))}

    def walk(table: dict, prefix: str) -> None:
        for k, v in table.items():
            key = f"{prefix}{k}"
            if key == "label":
                continue
            if isinstance(v, dict) and not is_factor(key):
                walk(v, f"{key}.")
                continue
            check_name(key, where)
            out[key] = normalize(key, v, f"{where} {key}")

    walk(entry, "")
    if len(out) == 1:
        raise ScenarioError(f"{where}: a bundle's table sets at least one factor, got {entry!r}")
    return out


def unbundle(point: dict[str, Any], drawn: dict[str, Any]) -> dict[str, Any]:
    """The factor values of a grid point (bundles spread out) and of a draw."""
    out: dict[str, Any] = {}
    for k, v in point.items():
        if is_factor(k):
            out[k] = v
        else:
            out.update(v)
    return {**out, **drawn}


def all_factor_names() -> list[str]:
    """Every allowed factor key (for the "did you mean" of an unknown one)."""
    return list(PLAIN) + [f"params.{n}" for n in Params.field_names()]


def is_factor(name: str) -> bool:
    return name in PLAIN or (name.startswith("params.") and name[7:] in Params.field_names())


def check_name(name: str, where: str) -> None:
    """ScenarioError unless ``name`` is a factor."""
    if is_factor(name):
        return
    raise ScenarioError(unknown_keys({name}, all_factor_names(), where))


def _number(value: Any, where: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{where} must be a finite number, got {value!r}")
    return float(value)


def normalize(name: str, value: Any, where: str) -> Any:
    """``value`` of factor ``name`` in its canonical type (floats, [x, y] lists, str); a
    ``params.*`` value is checked by building the Params it gives."""
    if isinstance(value, np.generic):
        value = value.item()
    if name == "planner":
        if value not in PLANNERS:
            raise ScenarioError(f"{where}: planner must be one of {list(PLANNERS)}, got {value!r}")
        return value
    if name == "scenario":
        return _walk(value, where)
    if name in VECTORS:
        if not isinstance(value, (list, tuple)) or len(value) != 2:
            raise ScenarioError(f"{where} must be a list of two numbers [x, y], got {value!r}")
        return [_number(value[0], f"{where}[0]"), _number(value[1], f"{where}[1]")]
    if name.startswith("params."):
        field = name[7:]
        try:
            p = Params().replace(**{field: value})
        except (ParameterError, TypeError) as exc:
            raise ScenarioError(f"{where}: {exc}") from None
        out = getattr(p, field)
        return list(out) if isinstance(out, tuple) else out
    return _number(value, where)


@dataclass(frozen=True)
class Draw:
    """A random law of one factor: ``law`` and its arguments (see the module docstring)."""

    factor: str
    law: Law
    args: tuple

    def sample(self, rng: np.random.Generator, j: int = 0) -> Any:
        """Draw ``j`` (numpy's ``Generator``, so a seed gives the same draws everywhere)."""
        if self.law == "generator":
            from .generators import GENERATORS

            return GENERATORS[self.args[0]](rng, j)
        if self.law == "choice":
            return self.args[int(rng.integers(len(self.args)))]
        if self.factor in VECTORS:
            return [self._scalar(rng, a) for a in self.args]
        return self._scalar(rng, self.args)

    def _scalar(self, rng: np.random.Generator, args: tuple) -> Any:
        lo, hi = args
        if self.law == "uniform":
            return float(rng.uniform(lo, hi))
        if self.law == "normal":
            return float(rng.normal(lo, hi))
        return int(rng.integers(lo, hi + 1))


def parse_draw(factor: str, spec: Any, where: str) -> Draw:
    """The :class:`Draw` of ``{law = args}``; ScenarioError naming ``where`` if malformed."""
    if not isinstance(spec, dict) or len(spec) != 1:
        raise ScenarioError(
            f"{where} must be one law {{uniform = [lo, hi]}}, {{integers = [lo, hi]}}, "
            f"{{normal = [mean, std]}} or {{choice = [...]}}, got {spec!r}"
        )
    ((law, args),) = spec.items()
    if law not in LAWS:
        raise ScenarioError(unknown_keys({law}, list(LAWS), where))
    if law == "generator" or factor == "scenario":
        return _generator(factor, law, args, where)
    if not isinstance(args, list) or not args:
        raise ScenarioError(f"{where}.{law} must be a non-empty list, got {args!r}")
    if law == "choice":
        return Draw(factor, law, tuple(normalize(factor, a, f"{where}.choice") for a in args))
    pairs = args if factor in VECTORS else [args]
    if factor in VECTORS and len(args) != 2:
        raise ScenarioError(f"{where}.{law} of a vector needs [[lo, hi], [lo, hi]], got {args!r}")
    out = []
    for pair in pairs:
        if not isinstance(pair, list) or len(pair) != 2:
            raise ScenarioError(f"{where}.{law} must be [a, b] of two numbers, got {pair!r}")
        a, b = (_number(x, f"{where}.{law}") for x in pair)
        if law in ("uniform", "integers") and a > b:
            raise ScenarioError(f"{where}.{law} = {pair!r}: the low end is above the high end")
        if law == "normal" and b < 0:
            raise ScenarioError(f"{where}.normal std must be >= 0, got {b!r}")
        if law == "integers" and (a != int(a) or b != int(b)):
            raise ScenarioError(f"{where}.integers needs whole numbers, got {pair!r}")
        out.append((int(a), int(b)) if law == "integers" else (a, b))
    if factor == "planner" or (factor.startswith("params.") and law != "choice"):
        _check_numeric_param(factor, where)
    return Draw(factor, law, tuple(out) if factor in VECTORS else out[0])


def _generator(factor: str, law: str, args: Any, where: str) -> Draw:
    from .generators import GENERATORS

    if factor != "scenario" or law != "generator":
        raise ScenarioError(f"{where}: draw a scenario with {{generator = NAME}}, and only it")
    if args not in GENERATORS:
        raise ScenarioError(f"{where}.generator must be one of {sorted(GENERATORS)}, got {args!r}")
    return Draw(factor, "generator", (args,))


def _check_numeric_param(factor: str, where: str) -> None:
    if factor == "planner":
        raise ScenarioError(f"{where}: draw a planner with {{choice = [...]}}")
    default = getattr(Params(), factor[7:])
    if isinstance(default, (bool, str, tuple)) or default is None:
        raise ScenarioError(f"{where}: {factor} is not a number; draw it with {{choice = [...]}}")


def apply(
    base: dict, values: dict[str, Any], push: dict[str, Any]
) -> tuple[dict, str, dict | None]:
    """(scenario dict in the TOML layout, planner, the study's push or None) of the base with
    the factor ``values``.

    ``push`` holds the defaults of the study's one push (``[push]`` of a walks study); a push
    is added when it or a ``push.*`` factor names any of its keys. The push returned holds
    ``start``, ``duration`` (s), ``force`` (N) and, when given so, ``magnitude`` (N) and
    ``angle`` (deg).
    """
    sc = copy.deepcopy(base)
    params = dict(sc.get("params", {}))
    planner = "joint"
    pushed = dict(push)
    if "scenario" in values:
        walk = copy.deepcopy(values["scenario"])
        params.update(walk.pop("params", {}))
        sc.update(walk)
        if "push" not in walk:
            sc.pop("push", None)
    for name, value in values.items():
        if name in ("scenario",) or name.startswith("label."):
            continue
        if name == "planner":
            planner = value
        elif name == "duration":
            sc["duration"] = value
        elif name in ("v", "vx", "vy"):
            v = list(sc["segment"][-1]["v"])
            if name == "v":
                v = list(value)
            else:
                v["xy".index(name[1])] = value
            sc["segment"][-1] = {**sc["segment"][-1], "v": v}
        elif name.startswith("push."):
            pushed[name[5:]] = value
        else:
            params[name[7:]] = value
    if params:
        sc["params"] = params
    study_push = None
    if pushed:
        table = push_table(pushed)
        sc["push"] = list(sc.get("push", [])) + [table]
        study_push = {**table, **{k: pushed[k] for k in ("magnitude", "angle") if k in pushed}}
    return sc, planner, study_push


def push_table(push: dict[str, Any]) -> dict[str, Any]:
    """The ``[[push]]`` table (start, duration, force) of the study's push ``push``."""
    for key in ("start", "duration"):
        if key not in push:
            raise ScenarioError(f"the study's push needs '{key}' (s) ([push] table or push.{key})")
    if "force" in push:
        if "magnitude" in push or "angle" in push:
            raise ScenarioError(
                "the study's push: give 'force' or 'magnitude' and 'angle', not both"
            )
        force = list(push["force"])
    elif "magnitude" in push and "angle" in push:
        force = polar_force(push["magnitude"], push["angle"])
    else:
        raise ScenarioError(
            "the study's push needs 'force' ([fx, fy] N) or 'magnitude' (N) and 'angle' (deg)"
        )
    return {"start": push["start"], "duration": push["duration"], "force": force}


def polar_force(magnitude: float, angle_deg: float) -> list[float]:
    """[fx, fy] (N) of ``magnitude`` (N) in the direction ``angle_deg`` (deg from +x)."""
    a = math.radians(angle_deg)
    return [magnitude * math.cos(a), magnitude * math.sin(a)]
