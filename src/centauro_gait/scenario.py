"""Scenarios: piecewise-constant velocity references and pushes, from TOML or built in.

A scenario file::

    duration = 40.0                  # s
    [params]                         # optional overrides of any Params field by name
    partition = "left-right"
    alpha = 0.4
    [[segment]]                      # piecewise-constant velocity command, from `start` on
    start = 0.0
    v = [0.1, 0.0]                   # [vx, vy] m/s, or [vx, vy, wz] with the yaw rate (rad/s)
    [[push]]                         # optional external pushes on the CoM
    start = 12.0
    duration = 0.3
    force = [0.0, -60.0]
    known = false                    # optional: the closed loop's controller is told of it

``v`` is the command of :meth:`WalkingMPC.step <centauro_gait.planning.mpc.WalkingMPC.step>`:
the linear velocity in the robot's heading frame (x forward, y left) and, optionally, the yaw
rate wz (counter-clockwise positive; two numbers: wz = 0). Instead of segments a scenario may
give a path, followed by :class:`~centauro_gait.planning.follower.PathFollower`::

    [[waypoint]]                     # CoM positions to reach in order (m, world frame)
    x = 2.0
    y = 0.0
    yaw = 1.5708                     # optional heading to reach there (rad, world frame)
    [follower]                       # optional gains and limits (FollowerParams fields)
    speed = 0.1

Rules (each violation is a :class:`~centauro_gait.exceptions.ScenarioError` of one line naming
the file, the table and key, and what is allowed):

- ``duration`` > 0 and at least the step ``dt`` of the walk's parameters (one knot);
- segments: the first starts at 0, starts strictly increasing (no two at one time), every
  start before ``duration``;
- pushes: ``start`` in [0, duration) (a push at or after the end would never act: refused),
  ``duration`` > 0 (zero or negative: refused); a push running past the end of the walk acts
  only until the end, and overlapping pushes add (both defined, not refused); pushes need
  not be ordered;
- segments and waypoints exclude each other (one of the two is required);
- unknown keys are refused with a "did you mean" for a near miss and the allowed ones (for
  ``[params]`` the list only when some unknown key has no near miss).

:func:`load_scenario` prefixes every message with ``FILE: line N:`` (the key or table it names);
a TOML syntax error keeps :mod:`tomllib`'s line and column.
"""

# Over the ~450-line guide (about 520 lines): the scenario file is one format, and its schema,
# checks with their line-numbered errors, reader, writer (scenario_toml) and the two built-in
# scenarios it describes stay in one module (one module per file format).

from __future__ import annotations

import difflib
import math
import re
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .exceptions import ParameterError, ScenarioError
from .planning.follower import FollowerParams, Waypoint
from .planning.params import Params, unknown_keys

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib


@dataclass(frozen=True)
class Segment:
    """Velocity command from time ``start`` (s) on: ``v`` (m/s, heading frame) and yaw rate
    ``wz`` (rad/s, counter-clockwise positive)."""

    start: float
    v: tuple[float, float]
    wz: float = 0.0


@dataclass(frozen=True)
class Push:
    """External force ``force`` (N, world) on the CoM during [start, start + duration) (s).

    ``known``: in the closed loop (``walk --physics``) the balance controller has the force in
    its model (τ_ext of :mod:`centauro_gait.physics.balance`) while it acts; by default
    (False) a push acts in the simulation only and is unknown to the planner and the
    controllers, which see it through the measured state. The planner never gets a push in
    advance (its cart-table model has no external force).
    """

    start: float
    duration: float
    force: tuple[float, float]
    known: bool = False


@dataclass(frozen=True)
class Scenario:
    """A walk to simulate: duration, parameter overrides, command segments (or a path of
    waypoints with the follower's settings) and pushes."""

    name: str
    duration: float
    segments: tuple[Segment, ...]
    pushes: tuple[Push, ...] = ()
    params: dict[str, Any] = field(default_factory=dict)
    waypoints: tuple[Waypoint, ...] = ()
    follower: FollowerParams | None = None

    @property
    def turns(self) -> bool:
        """The walk needs a heading: a segment with wz ≠ 0, or a path."""
        return bool(self.waypoints) or any(s.wz != 0.0 for s in self.segments)

    def command(self, t: float) -> np.ndarray:
        """[vx, vy, wz] of the segment at time t (the last one started at or before t)."""
        seg = self.segments[0]
        for s in self.segments:
            if s.start <= t + 1e-9:
                seg = s
        return np.array([*seg.v, seg.wz], dtype=float)

    def make_params(self) -> Params:
        """Params with this scenario's overrides."""
        return Params().replace(**self.params)

    def v_ref(self, t: float) -> np.ndarray:
        """Reference at time t (the last segment started at or before t)."""
        v = self.segments[0].v
        for s in self.segments:
            if s.start <= t + 1e-9:
                v = s.v
        return np.array(v, dtype=float)

    def push_force(self, t0: float, t1: float, known_only: bool = False) -> np.ndarray:
        """Mean push force (N) over [t0, t1) (``known_only``: of the pushes with ``known``)."""
        f = np.zeros(2)
        for p in self.pushes:
            if known_only and not p.known:
                continue
            overlap = min(t1, p.start + p.duration) - max(t0, p.start)
            if overlap > 0:
                f += np.asarray(p.force) * overlap / (t1 - t0)
        return f

    def segment_bounds(self) -> list[tuple[float, float, np.ndarray]]:
        """(start, end, v) of every segment."""
        out = []
        for i, s in enumerate(self.segments):
            end = self.segments[i + 1].start if i + 1 < len(self.segments) else self.duration
            out.append((s.start, end, np.array(s.v, dtype=float)))
        return out


def _number(value: Any, name: str, lo: float | None = None, strict: bool = False) -> float:
    unit = " (s)" if name.endswith(("start", "duration")) else ""
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{name} must be a finite number{unit}, got {value!r}")
    if lo is not None and (value <= lo if strict else value < lo):
        raise ScenarioError(f"{name} must be {'>' if strict else '>='} {lo}{unit}, got {value!r}")
    return float(value)


def _vector(value: Any, name: str) -> tuple[float, float]:
    if not isinstance(value, (list, tuple)) or len(value) != 2:
        raise ScenarioError(f"{name} must be a list of two numbers [x, y], got {value!r}")
    return (_number(value[0], f"{name}[0]"), _number(value[1], f"{name}[1]"))


def _check_keys(table: dict, allowed: set[str], where: str) -> None:
    unknown = set(table) - allowed
    if unknown:
        raise ScenarioError(unknown_keys(unknown, sorted(allowed), where))


def _unknown_params(unknown: set[str]) -> str:
    """:func:`unknown_keys` for ``[params]``; the list of all fields only if a key has no guess."""
    allowed, msg = Params.field_names(), unknown_keys(unknown, Params.field_names(), "[params]")
    if all(difflib.get_close_matches(str(k), allowed, n=1, cutoff=0.6) for k in unknown):
        msg = msg.split("; allowed: ")[0] + f"; allowed: the {len(allowed)} fields of Params"
    return msg


def _table_array(data: dict[str, Any], key: str, what: str) -> list[Any]:
    """The array of tables ``[[key]]`` of ``data`` (empty if absent or None), else ScenarioError."""
    value = data.get(key)
    if value is None:
        return []
    if not isinstance(value, list):
        raise ScenarioError(f"'{key}' must be an array of tables [[{key}]] ({what}), got {value!r}")
    return value


def _table(
    value: Any, where: str, keys: tuple[str, ...], what: str, optional: tuple[str, ...] = ()
) -> dict[str, Any]:
    """``value`` as a table with the keys ``keys`` and some of ``optional``, else ScenarioError
    naming ``where``."""
    if not isinstance(value, dict):
        raise ScenarioError(f"{where} must be a table with {what}, got {value!r}")
    _check_keys(value, {*keys, *optional}, where)
    for key in keys:
        if key not in value:
            raise ScenarioError(f"{where} needs '{key}' ({what})")
    return value


def _command(value: Any, name: str) -> tuple[tuple[float, float], float]:
    """``[vx, vy]`` or ``[vx, vy, wz]`` as ((vx, vy), wz)."""
    if not isinstance(value, (list, tuple)) or len(value) not in (2, 3):
        raise ScenarioError(
            f"{name} must be [vx, vy] (m/s) or [vx, vy, wz] (m/s, m/s, rad/s), got {value!r}"
        )
    nums = [_number(x, f"{name}[{i}]") for i, x in enumerate(value)]
    return (nums[0], nums[1]), (nums[2] if len(nums) == 3 else 0.0)


def _segments(data: dict[str, Any], duration: float) -> tuple[Segment, ...]:
    """The ``[[segment]]`` table array: at least one, the first at 0, ordered, before the end."""
    what = "'start' (s) and 'v' ([vx, vy] m/s or [vx, vy, wz] with wz in rad/s)"
    raw = _table_array(data, "segment", what)
    if not raw:
        raise ScenarioError(
            "at least one [[segment]] with 'start' and 'v' (or a path of [[waypoint]]) is required"
        )
    segments = []
    for i, s in enumerate(raw):
        where = f"segment[{i}]"
        s = _table(s, where, ("start", "v"), what)
        v, wz = _command(s["v"], f"{where}.v")
        segments.append(Segment(_number(s["start"], f"{where}.start", 0.0), v, wz))
    if segments[0].start != 0.0:
        raise ScenarioError(
            f"segment[0].start must be 0.0 (the reference from the walk's start), "
            f"got {segments[0].start:g}"
        )
    for i in range(1, len(segments)):
        if segments[i].start <= segments[i - 1].start:
            raise ScenarioError(
                f"segment[{i}].start = {segments[i].start:g} s must be greater than "
                f"segment[{i - 1}].start = {segments[i - 1].start:g} s (segment starts strictly "
                "increasing, no two at one time)"
            )
        if segments[i].start >= duration:
            raise ScenarioError(
                f"segment[{i}].start = {segments[i].start:g} s is not before the end of the walk "
                f"(duration = {duration:g} s): a segment must start in [0, duration)"
            )
    return tuple(segments)


def _waypoints(data: dict[str, Any]) -> tuple[Waypoint, ...]:
    """The ``[[waypoint]]`` table array: ``x``, ``y`` (m) and an optional ``yaw`` (rad)."""
    what = "'x', 'y' (m, world frame) and an optional 'yaw' (rad)"
    out = []
    for i, w in enumerate(_table_array(data, "waypoint", what)):
        where = f"waypoint[{i}]"
        w = _table(w, where, ("x", "y"), what, optional=("yaw",))
        yaw = None if w.get("yaw") is None else _number(w["yaw"], f"{where}.yaw")
        out.append(Waypoint(_number(w["x"], f"{where}.x"), _number(w["y"], f"{where}.y"), yaw))
    return tuple(out)


def _follower(data: dict[str, Any]) -> FollowerParams | None:
    """The optional ``[follower]`` table: fields of :class:`FollowerParams`."""
    table = data.get("follower")
    if table is None:
        return None
    allowed = sorted(FollowerParams.__dataclass_fields__)
    if not isinstance(table, dict):
        raise ScenarioError(f"'follower' must be a table [follower] with keys {allowed}")
    _check_keys(table, set(allowed), "[follower]")
    for key, value in table.items():
        _number(value, f"[follower] {key}")
    return FollowerParams(**{k: float(v) for k, v in table.items()})


def _pushes(data: dict[str, Any], duration: float) -> tuple[Push, ...]:
    """The optional ``[[push]]`` table array: each starts in [0, duration), lasts > 0 s."""
    what = "'start' (s), 'duration' (s), 'force' ([fx, fy] N) and an optional 'known' (bool)"
    pushes = []
    for i, p in enumerate(_table_array(data, "push", what)):
        where = f"push[{i}]"
        p = _table(p, where, ("start", "duration", "force"), what, optional=("known",))
        known = p.get("known", False)
        if not isinstance(known, bool):
            raise ScenarioError(f"{where}.known must be true or false, got {known!r}")
        pushes.append(
            Push(
                _number(p["start"], f"{where}.start", 0.0),
                _number(p["duration"], f"{where}.duration", 0.0, strict=True),
                _vector(p["force"], f"{where}.force"),
                known,
            )
        )
        if pushes[-1].start >= duration:
            raise ScenarioError(
                f"{where}.start = {pushes[-1].start:g} s is not before the end of the walk "
                f"(duration = {duration:g} s): a push must start in [0, duration)"
            )
    return tuple(pushes)


def _overrides(data: dict[str, Any]) -> dict[str, Any]:
    """The optional ``[params]`` table (None: none), checked by building the Params it gives."""
    overrides = data.get("params")
    if overrides is None:
        return {}
    if not isinstance(overrides, dict):
        raise ScenarioError(
            f"'params' must be a table [params] of parameter overrides, got {overrides!r}"
        )
    unknown = set(overrides) - set(Params.field_names())
    if unknown:
        raise ScenarioError(_unknown_params(unknown))
    try:
        Params().replace(**overrides)
    except (ParameterError, TypeError) as exc:
        raise ScenarioError(f"[params]: {exc}") from exc
    return dict(overrides)


def _check_duration(duration: float, overrides: dict[str, Any]) -> None:
    """At least one knot: ``duration`` >= dt (the default's or ``[params]``'s)."""
    dt = Params().replace(**overrides).dt
    if duration < dt:
        where = "[params] dt" if "dt" in overrides else "the default dt"
        raise ScenarioError(
            f"duration = {duration:g} s is shorter than {where} = {dt:g} s: a walk needs at "
            "least one knot (duration >= dt)"
        )


def scenario_from_dict(data: dict[str, Any], name: str = "custom") -> Scenario:
    """Validate a parsed scenario (TOML layout, see the module docstring) and build a Scenario.

    Raises:
        ScenarioError: naming the key or table that is missing, unknown, of the wrong shape
            or out of range (a bad ``[params]`` value: the parameter, from ParameterError).
    """
    if not isinstance(data, dict):
        raise ScenarioError(f"a scenario must be a table (dict), got {type(data).__name__}")
    _check_keys(
        data,
        {"duration", "params", "segment", "push", "name", "waypoint", "follower"},
        "the scenario",
    )
    if "duration" not in data:
        raise ScenarioError("missing key 'duration' (seconds, > 0)")
    duration = _number(data["duration"], "duration", 0.0, strict=True)
    name = name if data.get("name") is None else data["name"]
    if not isinstance(name, str):
        raise ScenarioError(f"'name' must be a string, got {name!r}")
    overrides = _overrides(data)
    _check_duration(duration, overrides)
    waypoints = _waypoints(data)
    if waypoints and data.get("segment") is not None:
        raise ScenarioError(
            "a scenario gives either [[segment]] commands or a path of [[waypoint]], not both"
        )
    if data.get("follower") is not None and not waypoints:
        raise ScenarioError("[follower] needs a path of [[waypoint]] tables")
    return Scenario(
        name=name,
        duration=duration,
        segments=(Segment(0.0, (0.0, 0.0)),) if waypoints else _segments(data, duration),
        pushes=_pushes(data, duration),
        params=overrides,
        waypoints=waypoints,
        follower=_follower(data) if waypoints else None,
    )


def _read_toml(path: Path) -> tuple[dict[str, Any], str]:
    """The parsed TOML file ``path`` and its text; ScenarioError naming it if unreadable or not
    TOML (tomllib's message, with its line and column)."""
    try:
        text = path.read_bytes().decode("utf-8")
    except IsADirectoryError:
        raise ScenarioError(f"{path}: is a directory, not a scenario file") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the scenario file: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"{path}: not a UTF-8 text file (byte {exc.start}); TOML files are UTF-8"
        ) from None
    try:
        return tomllib.loads(text), text
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML: {exc}") from None


def load_scenario(spec: str | Path) -> Scenario:
    """A built-in scenario by name, or a TOML file by path.

    Raises:
        ScenarioError: the file is missing, a directory, unreadable, not UTF-8, not valid TOML
            or not a valid scenario; the message starts with the file's path.
    """
    if isinstance(spec, str) and spec in BUILTIN:
        return BUILTIN[spec]()
    path = Path(spec)
    if not path.exists():
        raise ScenarioError(
            f"scenario must be one of {sorted(BUILTIN)} or a TOML file; {str(spec)!r} not found"
        )
    data, text = _read_toml(path)
    try:
        return scenario_from_dict(data, name=path.stem)
    except ScenarioError as exc:
        line = _line_of(text, str(exc))
        raise ScenarioError(f"{path}: {'' if line is None else f'line {line}: '}{exc}") from exc


_ARRAY_ITEM = re.compile(r"\b(segment|push|waypoint)\[(\d+)\]")
_HEADER = re.compile(r"^\s*\[\[?\s*([\w.-]+)\s*\]\]?")


def _line_of(text: str, message: str) -> int | None:
    """1-based line of ``text`` with what ``message`` names: in the table it names (``segment[2]``
    the third ``[[segment]]``, ``[params]``; else the top level) the first ``key = ...`` of a
    name in the message (quoted ones first), else the table's header; None if not found."""
    lines = text.split("\n")
    headers = [(i, m[1]) for i, ln in enumerate(lines) if (m := _HEADER.match(ln))]
    item, table = _ARRAY_ITEM.search(message), None
    if item:
        found = [i for i, name in headers if name == item[1]]
        table = found[int(item[2])] if int(item[2]) < len(found) else None
    else:
        table = next((i for i, n in headers if f"[{n}]" in message or f"'{n}'" in message), None)
    start = -1 if table is None else table
    end = next((i for i, _ in headers if i > start), len(lines))
    names = re.findall(r"'([A-Za-z_][\w-]*)'", message) + re.findall(r"[A-Za-z_]\w*", message)
    for name in names:
        assign = re.compile(rf"^\s*{re.escape(name)}\s*=")
        for i in range(start + 1, end):
            if assign.match(lines[i]):
                return i + 1
    return None if table is None else table + 1


def report_scenario() -> Scenario:
    """A mixed forward, lateral and backward walk like the report's experiment (Figs 2, 6).

    Walking segments last 6 strides (18 s) so that the second half of each, over which
    tracking is measured, holds a whole number of strides (the crawl sways sideways once
    per stride).
    """
    return Scenario(
        name="report",
        duration=60.0,
        segments=(
            Segment(0.0, (0.0, 0.0)),
            Segment(3.0, (0.1, 0.0)),
            Segment(21.0, (0.0, 0.05)),
            Segment(39.0, (-0.1, 0.0)),
            Segment(57.0, (0.0, 0.0)),
        ),
    )


def report_push_scenario() -> Scenario:
    """``report`` with the report's push: 60 N in -y for 0.3 s (Fig 4)."""
    base = report_scenario()
    return Scenario(
        name="report-push",
        duration=base.duration,
        segments=base.segments,
        pushes=(Push(8.0, 0.3, (0.0, -60.0)),),
    )


BUILTIN = {"report": report_scenario, "report-push": report_push_scenario}


def _toml_value(value: Any) -> str:
    """A TOML literal of a scenario value (number, bool, string, list of them)."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (int, float, np.integer, np.floating)):
        return repr(float(value)) if isinstance(value, (float, np.floating)) else str(int(value))
    if isinstance(value, str):
        return '"' + value.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml_value(v) for v in value) + "]"
    raise ScenarioError(f"cannot write {value!r} ({type(value).__name__}) to a scenario file")


def scenario_toml(scenario: Scenario) -> str:
    """``scenario`` as a scenario file (the layout of the module docstring) that
    :func:`load_scenario` reads back to an equal :class:`Scenario` (the writer of the format)."""
    out = [f"name = {_toml_value(scenario.name)}", f"duration = {_toml_value(scenario.duration)}"]
    if scenario.params:
        out += ["", "[params]"] + [f"{k} = {_toml_value(v)}" for k, v in scenario.params.items()]
    if scenario.waypoints:
        for w in scenario.waypoints:
            out += ["", "[[waypoint]]", f"x = {_toml_value(w.x)}", f"y = {_toml_value(w.y)}"]
            out += [] if w.yaw is None else [f"yaw = {_toml_value(w.yaw)}"]
        if scenario.follower is not None:
            out += ["", "[follower]"]
            f = scenario.follower
            out += [f"{k} = {_toml_value(getattr(f, k))}" for k in f.__dataclass_fields__]
    else:
        for s in scenario.segments:
            v = (*s.v, s.wz) if s.wz else s.v
            out += ["", "[[segment]]", f"start = {_toml_value(s.start)}", f"v = {_toml_value(v)}"]
    for p in scenario.pushes:
        out += ["", "[[push]]", f"start = {_toml_value(p.start)}"]
        out += [f"duration = {_toml_value(p.duration)}", f"force = {_toml_value(p.force)}"]
        if p.known:
            out += ["known = true"]
    return "\n".join(out) + "\n"
