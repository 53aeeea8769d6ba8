"""Study files (TOML): what to walk, which inputs to vary, and how.

::

    [study]
    name = "smoke"                 # optional (default: the file's stem)
    kind = "walks"                 # "walks": one row per walk; "push": largest survivable push;
                                   # "physics": one row per closed-loop walk in MuJoCo;
                                   # "physics_push": the push search, each probe a closed-loop
                                   # walk in MuJoCo (survived: the loop's fall detector)
    seed = 1                       # seed of the random draws (numpy default_rng)
    scenario = "report"            # a built-in base scenario, or the [scenario] table below

    [scenario]                     # the base walk, in the scenario-file layout (docs/files.md)
    duration = 4.0
    [[scenario.segment]]
    start = 0.0
    v = [0.1, 0.0]

    [grid]                         # every combination of these lists (factors.py)
    planner = ["joint", "fixed"]
    "params.alpha" = [0.4, 0.6]

    [random]                       # n seeded draws, each walked at every grid point
    n = 5
    vx = {uniform = [0.0, 0.15]}

    [push]                         # walks, physics: one push added to every walk (physics:
                                   # acting in the simulation only, unknown to the planner);
    start = 2.0                    # push: the search (see PushSearch)
    duration = 0.3
    magnitude = 60.0
    angle = -90.0

    [figures]                      # optional heat map written with the table
    heatmap = {x = "params.alpha", y = "v_x", value = "tracking_error"}

Cases: the grid's product (one case if no grid) times the draws (one if no ``[random]``); a
case's draws are the same at every grid point, so grid points are compared on the same walks.
Every case is built into a :class:`~centauro_gait.scenario.Scenario` when the file is read: a
bad value fails before any work, with one line naming the file and the table and key.
"""

# Over the ~450-line guide (about 540 lines): the study file is one format, and its schema,
# checks and reader stay in one module (one module per file format).

from __future__ import annotations

import difflib
import hashlib
import itertools
import json
import math
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, get_args

import numpy as np

from ..exceptions import ScenarioError
from ..planning.params import unknown_keys
from ..scenario import BUILTIN, Scenario, scenario_from_dict
from . import factors as fx
from .metrics import check_names as check_metrics

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

Kind = Literal["walks", "push", "physics", "physics_push"]
KINDS: tuple[str, ...] = get_args(Kind)
#: Kinds that run push searches (:class:`PushSearch`) and kinds whose walks are closed-loop
#: MuJoCo walks (:mod:`.physics`).
PUSH_KINDS: tuple[str, ...] = ("push", "physics_push")
PHYSICS_KINDS: tuple[str, ...] = ("physics", "physics_push")
TOP_KEYS = ("study", "scenario", "grid", "random", "push", "figures")
STUDY_KEYS = ("name", "kind", "seed", "scenario", "metrics")
SEARCH_KEYS = (
    "instants",
    "directions",
    "instants_after",
    "duration",
    "cap",
    "resolution",
    "probes",
    "settle",
    "speed_tol",
)


@dataclass(frozen=True)
class PushSearch:
    """The push-recovery search of a ``push`` or ``physics_push`` study (k-ary search,
    ``tasks.push_probe``).

    Attributes:
        instants: Push start times (s), the gait instants of the map; in a ``physics_push``
            study also names of :data:`~centauro_gait.walk.instants.INSTANTS`
            (``"four-stance"``, ``"lift-off"``, ``"mid-swing"``), read from the stance flags
            of the case's undisturbed closed-loop walk
            (:func:`~centauro_gait.walk.instants.gait_instants`).
        directions: Push directions (deg, counter-clockwise from +x).
        after: Named instants are those of the first lift-off after this time (s).
        duration: Push duration (s).
        cap: Largest force tried (N); surviving it reads "at least cap".
        resolution: The search stops when the bracket is at most this wide (N).
        probes: Walks per round k (≥ 1): round 0 tries cap·i/k, i = 1..k; every later round
            splits the bracket (largest survived, smallest failed) into k + 1 equal parts.
        settle: Time walked after the push ends (s).
        speed_tol: A walk survives when it did not fall and its CoM velocity stays within this
            (m/s, each axis) of the reference over the last half of ``settle`` (at most 2 s).
            None (``physics_push``): no settle test, a probe survives when the closed loop
            walked to its end (no fall by its detector, no controller or MPC failure) with
            the ZMP of the measured state inside the planned support.
    """

    instants: tuple[float | str, ...] = (7.5, 8.0, 8.4)
    directions: tuple[float, ...] = tuple(float(a) for a in range(0, 360, 45))
    after: float | None = None
    duration: float = 0.3
    cap: float = 400.0
    resolution: float = 10.0
    probes: int = 3
    settle: float = 6.0
    speed_tol: float | None = 0.3

    @property
    def rounds(self) -> int:
        """Rounds needed to bring the bracket to ``resolution`` (round 0 included)."""
        width = self.cap / self.probes
        if width <= self.resolution:
            return 1
        return 1 + math.ceil(math.log(width / self.resolution) / math.log(self.probes + 1))


@dataclass(frozen=True)
class Case:
    """One walk of a study before any push search: its scenario and planner.

    Attributes:
        index: Position in the study's expansion (grid-major, then draw).
        scenario: The walk, a dict of the scenario-file layout (params overrides included).
        planner: Planner name.
        values: The factor values of this case (factor name -> value).
        push: The study's push of a walks study (``factors.apply``), else None.
    """

    index: int
    scenario: dict
    planner: str
    values: dict
    push: dict | None = None


@dataclass(frozen=True)
class Study:
    """A parsed study file.

    Attributes:
        name, kind: Study name and kind (:data:`Kind`).
        text: The study file's text (stored in the table's metadata).
        source: Where it was read from (a path, or ``"<text>"``).
        cases: The expanded cases (see the module docstring).
        search: The push search of a ``push`` study, else None.
        figures: The optional ``[figures]`` table.
        seed: Seed of the random draws.
        metrics: Extra figures of every walk (``[study] metrics``, :mod:`.metrics`).
    """

    name: str
    kind: Kind
    text: str
    source: str
    cases: tuple[Case, ...]
    search: PushSearch | None = None
    figures: dict = field(default_factory=dict)
    seed: int = 0
    metrics: tuple[str, ...] = ()

    @property
    def sha256(self) -> str:
        """Hash of the study's content (the parsed file as canonical JSON: comments aside)."""
        data = tomllib.loads(self.text)
        return hashlib.sha256(canonical(data).encode()).hexdigest()

    @property
    def factors(self) -> list[str]:
        """Names of the factors varied (grid and random), in the file's order."""
        names: list[str] = []
        for c in self.cases:
            names += [n for n in c.values if n not in names]
        return names


def canonical(data: Any) -> str:
    """Canonical JSON (sorted keys, no spaces) of ``data``: the input of every hash."""
    return json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=False)


def load_study(path: str | Path) -> Study:
    """Read and check a study file; ScenarioError (one line starting with the path) if bad."""
    path = Path(path)
    try:
        text = path.read_bytes().decode("utf-8")
    except IsADirectoryError:
        raise ScenarioError(f"{path}: is a directory, not a study file") from None
    except FileNotFoundError:
        raise ScenarioError(f"{path}: study file not found") from None
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the study file: {exc.strerror}") from None
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"{path}: not a UTF-8 text file (byte {exc.start})") from None
    try:
        return study_from_text(text, str(path), default_name=path.stem)
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None


def study_from_text(text: str, source: str = "<text>", default_name: str = "study") -> Study:
    """Parse and check a study from its TOML text (messages without the file name)."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"not valid TOML: {exc}") from None
    _keys(data, TOP_KEYS, "the study file")
    head = _table(data, "study")
    _keys(head, STUDY_KEYS, "[study]")
    name = head.get("name", default_name)
    kind = head.get("kind", "walks")
    if not isinstance(name, str) or not name:
        raise ScenarioError(f"[study] name must be a non-empty string, got {name!r}")
    if kind not in KINDS:
        raise ScenarioError(f"[study] kind must be one of {list(KINDS)}, got {kind!r}")
    seed = head.get("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ScenarioError(f"[study] seed must be an integer >= 0, got {seed!r}")
    base = _base(head, data)
    grid = _grid(_table(data, "grid"))
    draws, n = _random(_table(data, "random"))
    push = _table(data, "push")
    search = None
    if kind in PUSH_KINDS:
        search = _search(push, kind)
        bad = [f for f in list(grid) + [d.factor for d in draws] if f.startswith("push.")]
        if bad or "duration" in grid or any(d.factor == "duration" for d in draws):
            raise ScenarioError(
                f"a push study sets the push and the duration itself; factor(s) "
                f"{sorted(set(bad) or {'duration'})} are for walks studies"
            )
        push_defaults: dict = {}
    else:
        push_defaults = _push_defaults(push)
    cases = _expand(base, grid, draws, n, seed, push_defaults, name)
    if search is not None:
        _check_probes(cases, search)
    figures = _table(data, "figures")
    _keys(figures, ("heatmap",), "[figures]")
    _check_figures(figures, cases, kind)
    metrics = check_metrics(head.get("metrics", []))
    if metrics and kind in PUSH_KINDS:
        raise ScenarioError("[study] metrics: for walks and physics studies")
    return Study(name, kind, text, source, cases, search, figures, seed, metrics)


def _check_figures(figures: dict, cases: tuple[Case, ...], kind: str) -> None:
    """The heat maps name columns the table will have (checked before any walk)."""
    from .figures import heatmap_specs
    from .table import PHYSICS_SCHEMA, SCHEMA

    columns = set(SCHEMA.names) | {
        n for c in cases for n in c.values if n.startswith(("params.", "label."))
    }
    if kind in PHYSICS_KINDS:
        columns |= set(PHYSICS_SCHEMA.names)
    for spec in heatmap_specs(figures):
        for axis, name in spec.items():
            if name not in columns:
                close = difflib.get_close_matches(name, sorted(columns), n=1)
                hint = f" (did you mean {close[0]!r}?)" if close else ""
                raise ScenarioError(
                    f"[figures] heatmap {axis} = {name!r}: no such column{hint}; columns: "
                    f"{sorted(columns)}"
                )


def _table(data: dict, key: str) -> dict:
    value = data.get(key, {})
    if not isinstance(value, dict):
        raise ScenarioError(f"'{key}' must be a table [{key}], got {value!r}")
    return value


def _keys(table: dict, allowed: tuple[str, ...], where: str) -> None:
    unknown = set(table) - set(allowed)
    if unknown:
        raise ScenarioError(unknown_keys(unknown, list(allowed), where))


def _base(head: dict, data: dict) -> dict:
    """The base scenario as a dict of the scenario-file layout, checked."""
    spec = head.get("scenario")
    if spec is not None and "scenario" in data:
        raise ScenarioError("give the base scenario once: [study] scenario or a [scenario] table")
    if spec is None:
        if "scenario" not in data:
            raise ScenarioError(
                f"a study needs a base scenario: [study] scenario = one of {sorted(BUILTIN)} "
                "or a [scenario] table (the scenario-file layout)"
            )
        raw = _table(data, "scenario")
        try:
            scenario_from_dict(raw)
        except ScenarioError as exc:
            raise ScenarioError(f"[scenario]: {exc}") from None
        return raw
    if spec not in BUILTIN:
        raise ScenarioError(f"[study] scenario must be one of {sorted(BUILTIN)}, got {spec!r}")
    return scenario_dict(BUILTIN[spec]())


def scenario_dict(sc: Scenario) -> dict:
    """A Scenario as a dict of the scenario-file layout (inverse of ``scenario_from_dict``)."""
    out: dict[str, Any] = {
        "duration": float(sc.duration),
        "segment": [{"start": float(s.start), "v": [float(x) for x in s.v]} for s in sc.segments],
    }
    if sc.pushes:
        out["push"] = [
            {"start": p.start, "duration": p.duration, "force": [float(x) for x in p.force]}
            for p in sc.pushes
        ]
    if sc.params:
        out["params"] = dict(sc.params)
    return out


def _flat(table: dict, prefix: str = "") -> dict[str, Any]:
    """``{"params": {"alpha": x}}`` (TOML dotted keys) as ``{"params.alpha": x}`` (a factor's
    value, e.g. a law ``{uniform = [..]}``, is kept whole)."""
    out: dict[str, Any] = {}
    for k, v in table.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict) and not fx.is_factor(name):
            out.update(_flat(v, f"{name}."))
        else:
            out[name] = v
    return out


def _grid(table: dict) -> dict[str, list]:
    out = {}
    for name, values in _flat(table).items():
        where = f"[grid] {name}"
        if fx.is_bundle(name, values):
            out[name] = [fx.parse_bundle(name, v, f"{where}[{i}]", i) for i, v in enumerate(values)]
            continue
        fx.check_name(name, "[grid]")
        if not isinstance(values, list) or not values:
            raise ScenarioError(f"{where} must be a non-empty list of values, got {values!r}")
        out[name] = [fx.normalize(name, v, f"{where}[{i}]") for i, v in enumerate(values)]
    return out


def _random(table: dict) -> tuple[list[fx.Draw], int]:
    if not table:
        return [], 1
    n = table.get("n")
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ScenarioError(f"[random] n must be an integer >= 1 (the number of draws), got {n!r}")
    laws = _flat({k: v for k, v in table.items() if k != "n"})
    draws = []
    for name, spec in laws.items():
        fx.check_name(name, "[random]")
        draws.append(fx.parse_draw(name, spec, f"[random] {name}"))
    return draws, n


def _push_defaults(table: dict) -> dict:
    _keys(table, fx.PUSH_KEYS, "[push] (of a walks study)")
    out = {}
    for k, v in table.items():
        out[k] = fx.normalize(f"push.{k}", v, f"[push] {k}")
    return out


def _search(table: dict, kind: str) -> PushSearch:
    _keys(table, SEARCH_KEYS, f"[push] (of a {kind} study)")
    d = PushSearch()
    instants = table.get("instants", list(d.instants))
    after, speed_tol = _instants(table, kind, instants)
    dirs = table.get("directions", len(d.directions))
    if isinstance(dirs, int) and not isinstance(dirs, bool):
        if dirs < 1:
            raise ScenarioError(f"[push] directions must be >= 1 (a count) or a list, got {dirs}")
        dirs = [360.0 * i / dirs for i in range(dirs)]
    for key, seq in (("instants", instants), ("directions", dirs)):
        if not isinstance(seq, list) or not seq:
            raise ScenarioError(f"[push] {key} must be a non-empty list of numbers, got {seq!r}")
    skip = ("probes", "instants_after", "speed_tol")
    num = {k: _num(table, k, getattr(d, k)) for k in SEARCH_KEYS[3:] if k not in skip}
    probes = table.get("probes", d.probes)
    if isinstance(probes, bool) or not isinstance(probes, int) or probes < 1:
        raise ScenarioError(f"[push] probes must be an integer >= 1, got {probes!r}")
    return PushSearch(
        instants=tuple(
            t if isinstance(t, str) else _num({"t": t}, "t", 0.0, f"[push] instants[{i}]", 0.0)
            for i, t in enumerate(instants)
        ),
        directions=tuple(
            _num({"a": a}, "a", 0.0, f"[push] directions[{i}]", None) for i, a in enumerate(dirs)
        ),
        after=after,
        probes=probes,
        speed_tol=speed_tol,
        **num,
    )


def _instants(table: dict, kind: str, instants: Any) -> tuple[float | None, float | None]:
    """(instants_after, speed_tol) of a search; named instants only in physics_push studies,
    where the survival is the closed loop's fall detector (no ``speed_tol``)."""
    from ..walk.instants import INSTANTS

    names = [t for t in instants if isinstance(t, str)] if isinstance(instants, list) else []
    if kind == "push":
        if names:
            raise ScenarioError(
                f"[push] instants: named instants {names} are for physics_push studies (the "
                "stance flags of the closed-loop walk); a push study takes times (s)"
            )
        if "instants_after" in table:
            raise ScenarioError("[push] instants_after: for named instants (physics_push studies)")
        return None, _num(table, "speed_tol", PushSearch().speed_tol)
    if "speed_tol" in table:
        raise ScenarioError(
            "[push] speed_tol: a physics_push probe survives when the closed loop does not fall "
            "(its own detector); no settle test"
        )
    bad = [n for n in names if n not in INSTANTS]
    if bad:
        raise ScenarioError(f"[push] instants: {bad[0]!r} is not one of {list(INSTANTS)} (or s)")
    if names and "instants_after" not in table:
        raise ScenarioError(
            "[push] instants_after (s) is needed with named instants: they are those of the "
            "first lift-off after it in the undisturbed walk"
        )
    after = _num(table, "instants_after", 0.0, lo=0.0) if "instants_after" in table else None
    return after, None


def _num(table: dict, key: str, default: float, where: str = "", lo: float | None = -1.0):
    """``table[key]`` (default ``default``) as a finite number; > 0 (``lo`` -1), >= ``lo``."""
    value = table.get(key, default)
    where = where or f"[push] {key}"
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
        raise ScenarioError(f"{where} must be a finite number, got {value!r}")
    if lo == -1.0 and value <= 0:
        raise ScenarioError(f"{where} must be > 0, got {value!r}")
    if lo is not None and lo >= 0 and value < lo:
        raise ScenarioError(f"{where} must be >= {lo}, got {value!r}")
    return float(value)


def _expand(
    base: dict,
    grid: dict[str, list],
    draws: list[fx.Draw],
    n: int,
    seed: int,
    push: dict,
    name: str,
) -> tuple[Case, ...]:
    """The cases: grid product × n draws, each built into a Scenario (checked)."""
    rng = np.random.default_rng(seed)
    drawn = [
        {
            d.factor: fx.normalize(d.factor, d.sample(rng, j), f"[random] {d.factor} (draw {j})")
            for d in draws
        }
        for j in range(n)
    ]
    names = list(grid)
    cases: list[Case] = []
    seen: dict[str, int] = {}
    for point in itertools.product(*(grid[k] for k in names)):
        for j, extra in enumerate(drawn):
            values = fx.unbundle(dict(zip(names, point, strict=True)), extra)
            sc, planner, pushed = fx.apply(base, values, push)
            try:
                scenario_from_dict(sc)
            except ScenarioError as exc:
                what = ", ".join(f"{k} = {v!r}" for k, v in values.items()) or "the base"
                draw = f" (draw {j} of seed {seed})" if draws else ""
                raise ScenarioError(f"case {len(cases)} [{what}]{draw}: {exc}") from None
            same = seen.setdefault(canonical({"scenario": sc, "planner": planner}), len(cases))
            if same != len(cases):
                raise ScenarioError(f"case {same} and case {len(cases)} are the same walk")
            cases.append(Case(len(cases), sc, planner, values, pushed))
    return tuple(cases)


def probe_scenario(case: Case, search: PushSearch, instant: float, angle: float, force: float):
    """The walk of one probe of a push search: the case's scenario cut at instant + push
    duration + settle, with the push ``force`` (N) in the direction ``angle`` (deg) at
    ``instant`` (s) added to the base's pushes (those before the end kept)."""
    sc = dict(case.scenario)
    duration = instant + search.duration + search.settle
    sc["duration"] = duration
    sc["segment"] = [s for s in case.scenario["segment"] if s["start"] < duration]
    pushes = [p for p in case.scenario.get("push", []) if p["start"] < duration]
    push = {"start": instant, "duration": search.duration, "force": fx.polar_force(force, angle)}
    sc["push"] = pushes + [push]
    return sc


def reference_scenario(case: Case, search: PushSearch) -> dict:
    """The undisturbed walk of a case whose stance flags give the named instants: the case's
    scenario cut at ``after`` + one stride T + push duration + settle (the longest probe)."""
    T = scenario_from_dict(case.scenario).make_params().T
    sc = probe_scenario(case, search, search.after + T, 0.0, 0.0)
    sc["push"] = sc["push"][:-1]
    return sc


def _check_probes(cases: tuple[Case, ...], search: PushSearch) -> None:
    """Every probe walk can be built (one per case and instant, at the cap; a named instant
    at ``after`` and at the end of the reference walk)."""
    for case in cases:
        for i, t in enumerate(search.instants):
            try:
                if isinstance(t, str):
                    scenario_from_dict(reference_scenario(case, search))
                    t = search.after
                scenario_from_dict(probe_scenario(case, search, t, 0.0, search.cap))
            except ScenarioError as exc:
                raise ScenarioError(
                    f"[push] instants[{i}] = {t:g} s, case {case.index}: {exc}"
                ) from None
