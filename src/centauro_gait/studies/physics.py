"""The task of a ``physics`` study: one closed-loop walk in MuJoCo (``walk --physics``) as a row.

:func:`physics_row` walks the case with :func:`~centauro_gait.physics.closed_loop.run_closed_loop`
and its default parameters (:func:`~centauro_gait.physics.closed_loop.closed_loop_params`:
the scenario's pushes act in the physics only, unknown to the planner and to the balance
controller) and returns the walk's row (:func:`.tasks.outcome` on the trajectory of the MPC
steps, whose velocity tracking is thus on the *measured* CoM velocity) with the figures of the
simulation (:data:`PHYSICS_FIGURES`). Like every task it never raises for the walk itself: a
fall of the simulated robot (tilt, height, a body on the floor, the controller's QP failing,
a NaN state) is exit class ``"fall"`` with the detector's reason and time, an MPC without plan
``"solver"``, a refused input (a turning walk: the closed loop has no base-yaw task yet)
``"refused"``. The ZMP of a closed-loop trajectory is the cart-table ZMP of the *measured*
state (c − c̈/ω², c̈ from the floor forces), compared with the *planned* support: outside it by
more than 1 mm is no "violation" here (its margins stay in the row,
``min_zmp_margin_point_polygon``); the physical verdict is the loop's fall detector, as for
``walk --physics`` (exit 3 only on a fall), and the measured centre of pressure is in
``cop_margin_min``.

:func:`instants_row` is the undisturbed walk of a case of a ``physics_push`` study: its row
with the gait instants read from its stance flags (``gait_instants``), the push times of the
study's named instants.
"""

from __future__ import annotations

import json
import os
import socket
import time
import warnings
from typing import Any

import numpy as np

from ..exceptions import CentauroGaitError, InfeasibleQPError, ParameterError, ScenarioError
from ..scenario import scenario_from_dict
from .table import PHYSICS_SCHEMA
from .tasks import FIGURES, WalkSpec, compute_metrics, outcome

#: The figures of the simulation in a physics row (all None when no tick was simulated):
#:
#: - ``sim_fell``: the simulated robot fell (the fall detector of the loop, or its controller
#:   failed) — its time is ``fall_time``, its reason ``reason``;
#: - ``sim_time`` (s): simulated time (up to the fall);
#: - ``base_height_drop_max`` (m): the largest drop of the simulated base below the height the
#:   IK planned (offset of the first tick removed), ≥ 0;
#: - ``tilt_max_deg`` (deg): largest angle of the base z axis from the vertical;
#:   ``tilt_error_max_deg``: from the planned base z axis (what the fall detector bounds);
#: - ``slip_max`` (m): largest horizontal displacement of a wheel's ground point within a
#:   planned stance (``physics.evaluation.wheel_slip``); ``sliding_max`` (m): of its sliding
#:   alone (``wheel_sliding``: 0 for a wheel that only rolls);
#: - ``com_err_max``, ``com_err_rms`` (m): simulated CoM against the online plan's CoM;
#: - ``cop_margin_min`` (m): the measured centre of pressure in the wheels' hull (every 10th
#:   tick);
#: - ``tick_median_ms``, ``tick_p99_ms`` (ms): wall time per 1 ms control tick (IK, balance
#:   controller, MuJoCo, references), ``mpc_step_median_ms`` per MPC step;
#:   ``wall_per_simulated``: wall-clock seconds per simulated second.
#:
#: (their types: :data:`.table.PHYSICS_SCHEMA`; the wall-clock ones are in ``RUN_COLUMNS``).
PHYSICS_FIGURES: tuple[str, ...] = tuple(PHYSICS_SCHEMA.names)


def physics_row(spec: WalkSpec) -> dict[str, Any]:
    """Walk ``spec`` in closed loop in MuJoCo and return its row (see the module docstring)."""
    return _physics_walk(spec)[0]


def instants_row(spec: WalkSpec, after: float) -> dict[str, Any]:
    """The undisturbed closed-loop walk ``spec`` and its row with ``gait_instants``: JSON of
    :func:`~centauro_gait.walk.instants.gait_instants` of its 1 kHz stance flags after
    ``after`` (s), each rounded to the 1 ms tick; None (the reason in ``reason``) when the
    walk did not end ``ok`` or steps no more after ``after``."""
    from ..walk.instants import gait_instants

    row, res = _physics_walk(spec)
    row["gait_instants"] = None
    if res is None or row["exit_class"] != "ok":
        return row
    try:
        found = gait_instants(res.joints.t, res.joints.stance, after)
    except ParameterError as exc:
        row["reason"] = str(exc)
        return row
    row["gait_instants"] = json.dumps({k: round(v, 3) for k, v in found.items()})
    return row


def _physics_walk(spec: WalkSpec):
    """(row, ClosedLoopResult or None if the walk did not run) of ``spec``."""
    from ..physics.closed_loop import run_closed_loop

    started, t0 = time.time(), time.perf_counter()
    row = spec.columns()
    row.update(dict.fromkeys(PHYSICS_FIGURES))
    res = None
    try:
        sc = scenario_from_dict(spec.scenario, name=f"case-{spec.index}")
        with warnings.catch_warnings(record=True):
            warnings.simplefilter("always")
            res = run_closed_loop(sc, planner=spec.planner)
        row.update(outcome(res.trajectory, spec.survival, zmp_check=False))
        if spec.metrics:
            row["metrics"] = compute_metrics(spec.metrics, res.trajectory)
        row.update(sim_columns(res))
    except (ParameterError, ScenarioError) as exc:
        row.update(_failed("refused", f"{type(exc).__name__}: {exc}"))
    except InfeasibleQPError as exc:
        row.update(_failed("solver", str(exc)))
    except (CentauroGaitError, Exception) as exc:  # noqa: BLE001 (isolated: a row, not a crash)
        row.update(_failed("error", f"{type(exc).__name__}: {exc}"))
    row["wall_s"] = time.perf_counter() - t0
    row["started"] = started
    row["worker"] = f"{socket.gethostname()}:{os.getpid()}"
    return row, res


def _failed(cls: str, reason: str) -> dict[str, Any]:
    out = dict.fromkeys(FIGURES + PHYSICS_FIGURES)
    out.update(exit_class=cls, reason=reason[:2000], survived=False, knots=0)
    return out


def sim_columns(res) -> dict[str, Any]:
    """The :data:`PHYSICS_FIGURES` of a :class:`~centauro_gait.physics.records.ClosedLoopResult`."""
    from ..physics.evaluation import cop_margins, wheel_sliding, wheel_slip
    from ..physics.loop import tilt_angle, tilt_error

    sim = res.sim
    n = sim.n
    out: dict[str, Any] = dict.fromkeys(PHYSICS_FIGURES)
    out["sim_fell"] = res.fall is not None
    out["sim_time"] = float(res.timing["simulated"])
    if n == 0:
        return out
    plan = sim.plan
    z_plan = plan.q[:n, 2] + (sim.base_pos[0, 2] - plan.q[0, 2])
    com_err = np.linalg.norm(sim.com - plan.com_ref[:n], axis=1)
    _, marg = cop_margins(sim, stride=10)
    tick = np.asarray(res.timing["tick"])
    mpc = np.asarray(res.timing["mpc"])
    out.update(
        base_height_drop_max=max(0.0, float(np.max(z_plan - sim.base_pos[:, 2]))),
        tilt_max_deg=float(np.degrees(tilt_angle(sim.base_quat).max())),
        tilt_error_max_deg=float(np.degrees(tilt_error(sim.base_quat, plan.q[:n, 3:7]).max())),
        slip_max=float(wheel_slip(sim).max()),
        sliding_max=float(wheel_sliding(sim)[0].max()),
        com_err_max=float(com_err.max()),
        com_err_rms=float(np.sqrt(np.mean(com_err**2))),
        cop_margin_min=float(np.nanmin(marg)) if np.isfinite(marg).any() else None,
        tick_median_ms=float(np.median(tick) * 1e3) if tick.size else None,
        tick_p99_ms=float(np.percentile(tick, 99) * 1e3) if tick.size else None,
        mpc_step_median_ms=float(np.median(mpc) * 1e3) if mpc.size else None,
        wall_per_simulated=res.timing_figures()["wall_per_simulated"],
    )
    return out
