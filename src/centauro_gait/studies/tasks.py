"""The tasks of a study: one walk, and one probe of a push search, as pure functions of their
inputs returning a row (a dict of the table's columns, :mod:`.table`).

A task never raises for a walk that goes wrong: a fall, a QP without solution, a walk that did
not settle after a push, a refused input or any exception is a row with its ``exit_class`` and
``reason`` (:data:`EXIT_CLASSES`), and ``survived`` is True only for ``"ok"``.

Push search (k-ary, k = ``PushSearch.probes``): every probe task of round r receives the rows
of rounds < r of its search (Dask passes the results of the tasks it depends on), computes the
bracket (largest survived force below the smallest failed one, :func:`bracket`) and walks its
own force of the round, or returns None when the search is already closed.
"""

from __future__ import annotations

import hashlib
import json
import os
import socket
import time
import warnings
from dataclasses import dataclass
from typing import Any, Literal, get_args

import numpy as np

from ..exceptions import CentauroGaitError, InfeasibleQPError, ParameterError, ScenarioError
from ..scenario import scenario_from_dict
from .metrics import compute as compute_metrics
from .study import PHYSICS_KINDS, Case, PushSearch, canonical, probe_scenario, reference_scenario

#: Factor values that become columns: ``params.*`` and the labels of bundles (``label.NAME``
#: is the column ``label.NAME``, see :mod:`.factors`).
COLUMN_FACTORS = ("params.", "label.")

ExitClass = Literal["ok", "fall", "solver", "diverged", "violation", "refused", "error"]
#: ok: walked to the end; fall: the fall detector stopped it (walk.safety); solver: a QP without
#: solution; diverged: no fall but the CoM velocity did not settle after the push (push
#: studies); violation: no fall reported but the ZMP is outside the support by more than the
#: detector's tolerance (must not happen); refused: a bad input (ParameterError,
#: ScenarioError); error: any other exception (its type and message in ``reason``).
EXIT_CLASSES: tuple[str, ...] = get_args(ExitClass)


def input_key(data: dict) -> str:
    """Stable key of a row's inputs: the first 20 hex digits of the sha256 of their canonical
    JSON (sorted keys, exact float repr)."""
    return hashlib.sha256(canonical(data).encode()).hexdigest()[:20]


@dataclass(frozen=True)
class WalkSpec:
    """The inputs of one walk (a row's input columns, :mod:`.table`).

    Attributes:
        index: The case's index in the study.
        kind: The study's kind.
        scenario: The walk (scenario-file layout).
        planner: Planner name.
        values: Factor values (the ``params.*`` ones become columns).
        push: The study's push (start, duration (s), force (N), magnitude (N), angle (deg)).
        survival: (speed_tol (m/s), window (s)) of a push study's settle test, else None.
        search: (search index, search key, round, probe) of a push probe, else None.
        metrics: Extra figures of the walk (:mod:`.metrics`), in the ``metrics`` column.
        gait_instant: The name of a probe's push instant (``physics_push`` studies), in the
            ``gait_instant`` column; None: no such column.
    """

    index: int
    kind: str
    scenario: dict
    planner: str
    values: dict
    push: dict | None = None
    survival: tuple[float, float] | None = None
    search: tuple[int, str, int, int] | None = None
    metrics: tuple[str, ...] = ()
    gait_instant: str | None = None

    @property
    def key(self) -> str:
        """Row key: hash of what the walk's outcome depends on (and, for a physics walk, that
        it is simulated: the keys of walks and push studies are those of before that kind)."""
        data = {"scenario": self.scenario, "planner": self.planner, "survival": self.survival}
        if self.kind in PHYSICS_KINDS:
            data["physics"] = "closed loop"
        if self.metrics:
            data["metrics"] = list(self.metrics)
        return input_key(data)

    def columns(self) -> dict[str, Any]:
        """The row's input columns."""
        p = self.push or {}
        force = p.get("force", [None, None])
        v = self.scenario["segment"][-1]["v"]
        row = {
            "key": self.key,
            "index": self.index,
            "kind": self.kind,
            "planner": self.planner,
            "scenario": json.dumps(self.scenario, sort_keys=True),
            "duration": float(self.scenario["duration"]),
            "v_x": float(v[0]),
            "v_y": float(v[1]),
            "push_start": p.get("start"),
            "push_duration": p.get("duration"),
            "push_fx": force[0],
            "push_fy": force[1],
            "push_magnitude": p.get("magnitude", _norm(force)),
            "push_angle": p.get("angle", _angle(force)),
            "search": None,
            "search_key": None,
            "round": None,
            "probe": None,
        }
        if self.search is not None:
            row.update(zip(("search", "search_key", "round", "probe"), self.search, strict=True))
        row.update({k: v for k, v in self.values.items() if k.startswith(COLUMN_FACTORS)})
        if self.metrics:
            row["metrics"] = None
        if self.gait_instant is not None:
            row["gait_instant"] = self.gait_instant
        return row


def _norm(force) -> float | None:
    return None if force[0] is None else float(np.hypot(force[0], force[1]))


def _angle(force) -> float | None:
    return None if force[0] is None else float(np.degrees(np.arctan2(force[1], force[0])))


def case_spec(case: Case, kind: str = "walks", metrics: tuple[str, ...] = ()) -> WalkSpec:
    """The walk of a case of a walks (or physics) study."""
    return WalkSpec(
        case.index, kind, case.scenario, case.planner, case.values, case.push, metrics=metrics
    )


def walk_row(spec: WalkSpec) -> dict[str, Any]:
    """Walk ``spec`` and return its row (inputs, figures, exit class); never raises for the
    walk itself (see the module docstring)."""
    from ..walk.runner import run_scenario

    started, t0 = time.time(), time.perf_counter()
    row = spec.columns()
    try:
        sc = scenario_from_dict(spec.scenario, name=f"case-{spec.index}")
        with warnings.catch_warnings(record=True):  # clipped commands: counted in the row
            warnings.simplefilter("always")
            traj = run_scenario(sc, planner=spec.planner)
        row.update(outcome(traj, spec.survival))
        if spec.metrics:
            row["metrics"] = compute_metrics(spec.metrics, traj)
    except (ParameterError, ScenarioError) as exc:
        row.update(_failed("refused", f"{type(exc).__name__}: {exc}"))
    except InfeasibleQPError as exc:  # raised outside the loop (the runner ends the walk inside)
        row.update(_failed("solver", str(exc)))
    except (CentauroGaitError, Exception) as exc:  # noqa: BLE001 (isolated: a row, not a crash)
        row.update(_failed("error", f"{type(exc).__name__}: {exc}"))
    row["wall_s"] = time.perf_counter() - t0
    row["started"] = started
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row


FIGURES = (
    "exit_class",
    "reason",
    "survived",
    "fall_time",
    "t_end",
    "knots",
    "tracking_error",
    "tracking_rel_error",
    "min_zmp_margin_square_hull",
    "min_zmp_margin_point_polygon",
    "mpc_time_median_ms",
    "mpc_time_max_ms",
    "recovered_knots",
    "clipped_segments",
)


def _failed(cls: str, reason: str) -> dict[str, Any]:
    out = dict.fromkeys(FIGURES)
    out.update(exit_class=cls, reason=reason[:2000], survived=False, knots=0)
    return out


def outcome(traj, survival: tuple[float, float] | None, zmp_check: bool = True) -> dict[str, Any]:
    """The figures and the exit class of an executed walk (:class:`~..walk.runner.Trajectory`);
    ``zmp_check=False`` (closed-loop walks, :mod:`.physics`): no "violation" class from the
    ZMP of the trajectory (there the cart-table ZMP of the *measured* state, not a plan; the
    physical check is the simulation's fall detector and its measured CoP)."""
    from ..walk.metrics import walk_figures
    from ..walk.safety import ZMP_TOLERANCE

    out = dict.fromkeys(FIGURES)
    n = len(traj.t)
    out.update(knots=n, t_end=float(traj.t[-1]) if n else 0.0, reason="")
    out["clipped_segments"] = len(traj.extra.get("clipped", []))
    if n:
        fig = walk_figures(traj)
        errs = [s["abs_error"] for s in fig["tracking"]]
        rel = [s["rel_error"] for s in fig["tracking"] if s["rel_error"] is not None]
        out.update(
            tracking_error=max(errs) if errs else None,
            tracking_rel_error=max(rel) if rel else None,
            min_zmp_margin_square_hull=fig["min_zmp_margin_square_hull"],
            min_zmp_margin_point_polygon=fig["min_zmp_margin_point_polygon"],
            mpc_time_median_ms=fig["mpc_time_median_ms"],
            mpc_time_max_ms=fig["mpc_time_max_ms"],
            recovered_knots=fig["recovered_knots"],
        )
    if traj.fall is not None:
        cls = "solver" if traj.fall.get("kind") == "solver" else "fall"
        out.update(exit_class=cls, reason=str(traj.fall["reason"]), fall_time=traj.fall["t"])
    elif n == 0:
        out.update(exit_class="error", reason="no knot walked")
    else:
        margin = out["min_zmp_margin_point_polygon"]
        if traj.params.support == "report":
            margin = out["min_zmp_margin_square_hull"]
        out["exit_class"] = "ok"
        if zmp_check and margin < -ZMP_TOLERANCE:
            out.update(
                exit_class="violation",
                reason=f"ZMP {-margin * 1e3:.1f} mm outside the support, no fall reported",
            )
        elif survival is not None:
            out.update(_settled(traj, *survival))
    out["survived"] = out["exit_class"] == "ok"
    return out


def _settled(traj, speed_tol: float, window: float) -> dict[str, Any]:
    """exit class "diverged" unless |CoM velocity - reference| < speed_tol over the window."""
    sel = traj.t >= traj.t[-1] - window
    err = float(np.abs(traj.com_vel[sel] - traj.v_ref[sel]).max())
    if np.all(np.isfinite(traj.com)) and err < speed_tol:
        return {}
    return {
        "exit_class": "diverged",
        "reason": f"CoM velocity off the reference by {err:.3f} m/s over the last {window:g} s "
        f"(tolerance {speed_tol:g} m/s)",
    }


# ------------------------------------------------------------------ push search


@dataclass(frozen=True)
class Search:
    """One push search: the largest survivable push of ``case`` at ``instant`` (s) in the
    direction ``angle`` (deg), by the k-ary search of ``config``; its probes are walks of
    the study's ``kind`` (``"push"``: on the cart-table model, :func:`walk_row`;
    ``"physics_push"``: closed-loop MuJoCo walks, :func:`.physics.physics_row`), and
    ``instant_name`` the gait instant ``instant`` was read for (named instants)."""

    index: int
    case: Case
    instant: float
    angle: float
    config: PushSearch
    kind: str = "push"
    instant_name: str | None = None

    @property
    def key(self) -> str:
        c = self.config
        data = {
            "scenario": self.case.scenario,
            "planner": self.case.planner,
            "instant": self.instant,
            "angle": self.angle,
            "search": [c.duration, c.cap, c.resolution, c.probes, c.settle, c.speed_tol],
        }
        if self.kind in PHYSICS_KINDS:  # (the keys of push studies are those of before)
            data["physics"] = "closed loop"
        return input_key(data)

    def spec(self, round_: int, probe: int, force: float) -> WalkSpec:
        """The walk of probe ``probe`` of round ``round_`` at ``force`` (N)."""
        c = self.config
        sc = probe_scenario(self.case, c, self.instant, self.angle, force)
        push = {**sc["push"][-1], "magnitude": force, "angle": self.angle}
        survival = None if c.speed_tol is None else (c.speed_tol, min(2.0, 0.5 * c.settle))
        return WalkSpec(
            self.case.index,
            self.kind,
            sc,
            self.case.planner,
            self.case.values,
            push,
            survival,
            (self.index, self.key, round_, probe),
            gait_instant=self.instant_name,
        )


def reference_spec(case: Case, config: PushSearch, kind: str = "physics_push") -> WalkSpec:
    """The undisturbed walk of ``case`` whose stance flags give the named instants of a search
    (:func:`.study.reference_scenario`; :func:`.physics.instants_row` walks it)."""
    return WalkSpec(case.index, kind, reference_scenario(case, config), case.planner, case.values)


def bracket(rows: list[dict]) -> tuple[float, float | None]:
    """(largest force survived below the smallest failed one (0 if none), smallest failed
    force or None) of a search's rows (N)."""
    failed = [r["push_magnitude"] for r in rows if not r["survived"]]
    hi = min(failed) if failed else None
    lo = max(
        (
            r["push_magnitude"]
            for r in rows
            if r["survived"] and (hi is None or r["push_magnitude"] < hi)
        ),
        default=0.0,
    )
    return lo, hi


def round_forces(config: PushSearch, round_: int, rows: list[dict]) -> list[float]:
    """The forces (N) round ``round_`` tries given the rows of the earlier rounds; [] when the
    search is closed (the cap survived, or the bracket is at most ``resolution`` wide)."""
    k = config.probes
    if round_ == 0:
        return [round(config.cap * (i + 1) / k, 2) for i in range(k)]
    lo, hi = bracket(rows)
    if hi is None or hi - lo <= config.resolution:
        return []
    return [round(lo + (hi - lo) * (i + 1) / (k + 1), 2) for i in range(k)]


@dataclass(frozen=True)
class ProbeResult:
    """A probe's row, and whether it was taken from the table (``--resume``) instead of walked."""

    row: dict
    reused: bool = False


def push_probe(
    search: Search, round_: int, probe: int, existing: dict, *previous: ProbeResult | None
) -> ProbeResult | None:
    """Probe ``probe`` of round ``round_`` of ``search``: its walk's row, or None when the
    search is closed before it; ``existing`` (key -> row) holds the rows already in the table."""
    rows = [p.row for p in previous if p is not None]
    forces = round_forces(search.config, round_, rows)
    if probe >= len(forces):
        return None
    spec = search.spec(round_, probe, forces[probe])
    if spec.key in existing:
        return ProbeResult(existing[spec.key], reused=True)
    if spec.kind in PHYSICS_KINDS:
        from .physics import physics_row  # (physics imports this module)

        return ProbeResult(physics_row(spec))
    return ProbeResult(walk_row(spec))


def largest_push(rows: list[dict], cap: float) -> dict[str, Any]:
    """The result of one search from its rows: ``largest`` (N, the bracket's low end),
    ``failed`` (the smallest failed force or None), ``at_cap`` (the cap survived: at least)."""
    lo, hi = bracket(rows)
    return {"largest": lo, "failed": hi, "at_cap": hi is None and lo >= cap}
