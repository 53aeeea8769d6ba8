"""Closed-loop scenario runner: the MPC walks a simulated cart-table robot.

The simulated robot integrates the first jerk of every plan exactly over Δt; a push F
adds the acceleration F / mass to the CoM (see
:func:`centauro_gait.planning.cart_table.push_increment`), so it enters the measured state of
the next MPC iterations.

Every knot is checked by the fall detector (:mod:`centauro_gait.walk.safety`): the state
before planning, then the knot's ZMP and DCM and the executed interval's ZMP against the
support of its stance feet. At the first violation the walk stops and the failing knot is
not kept: its row would hold the jerk applied past the fall, and without it the executed
motion ends at t_k ≤ the violation time, so no array holds motion after the fall. A QP
without solution ends the walk the same way (``kind="solver"``) instead of raising.

A command outside the planner's envelope is clipped by the planner (the plan's ``v_ref``);
the walk stores both (``cmd``: the command as given, ``v_ref``: the clipped reference) and
warns once per clipped segment (:class:`UserWarning`, also listed in ``extra["clipped"]``).
A yaw rate beyond the turning envelope (:func:`turn_rate_bound`: the fastest turn one stride
of the shortest allowed stride time can follow under its feet) is clipped by the runner the
same way, with the same warning (the entry's ``wz``).

Commands are ``[vx, vy, wz]`` in the heading frame (:meth:`Scenario.command`), or, for a
scenario with a path, those of :class:`~centauro_gait.planning.follower.PathFollower` from the
executed CoM and the planned heading; the walk stores the planned heading ``yaw`` of every knot.
Only the joint planner plans a heading: a turning scenario with a baseline is refused.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass, field

import numpy as np

from ..exceptions import InfeasibleQPError, ParameterError
from ..planning.cart_table import discretize, push_increment, zmp_matrix
from ..planning.envelope import shortenings, stride_time, turn_bound
from ..planning.follower import PathFollower
from ..planning.params import Params
from ..planning.planner import Planner
from ..planning.registry import make_planner
from ..planning.solve.backends import DEFAULT_SOLVER
from ..runs.trajectory import ROW_KEYS, SCHEMA, ExecutedTrajectory
from ..scenario import Scenario
from .budget import check_budget
from .safety import Violation, check_interval, check_knot, check_state


@dataclass(frozen=True, kw_only=True)
class Trajectory(ExecutedTrajectory):
    """A walk: the executed motion (the content of ``trajectory.npz``, see
    :class:`~centauro_gait.runs.trajectory.ExecutedTrajectory`) and what produced it.

    Attributes:
        params, scenario: The walk's parameters and scenario.
        solver: QP solver used.
        n_variables, n_inequalities, n_equalities: QP size of the first MPC iteration.
        extra: Further summary entries (``planner``, ``partitions``, ``clipped``: one
            ``{"start" (s), "cmd" [vx, vy, wz], "v_ref" [vx, vy]}`` per segment whose command
            the planner clipped, m/s and rad/s, with ``"wz"`` (rad/s) where the runner clipped
            the yaw rate to :func:`turn_rate_bound`).
        fall: ``{"t" (s), "reason", "kind"}`` when the walk stopped early, else None. ``kind``
            ``"fall"``: the detector (:mod:`centauro_gait.walk.safety`) saw the first sign of a
            fall at ``t``; ``"solver"``: the QP of knot ``t`` had no solution. The arrays hold
            the knots before the failing one only (they end at ``t_end`` ≤ ``t``).
    """

    params: Params
    scenario: Scenario
    solver: str
    n_variables: int = 0
    n_inequalities: int = 0
    n_equalities: int = 0
    extra: dict = field(default_factory=dict)
    fall: dict | None = None


def run_scenario(
    scenario: Scenario,
    solver: str = DEFAULT_SOLVER,
    params: Params | None = None,
    progress: bool = False,
    planner: str = "joint",
    planner_options: dict | None = None,
    fast: bool | None = None,
    force: bool = False,
) -> Trajectory:
    """Walk ``scenario`` in closed loop and return the executed trajectory.

    Args:
        scenario: The walk: duration (s), velocity segments, pushes, parameter overrides.
        solver: QP backend of the planner.
        params: Parameters instead of the scenario's.
        progress: Show a progress bar.
        planner: ``"joint"`` (default, the report's QP), ``"fixed"`` or ``"nlp"`` (the
            baselines, :func:`centauro_gait.planning.registry.make_planner`).
        planner_options: Keyword arguments of the planner's constructor.
        fast: The joint MPC's strategy (:class:`~centauro_gait.planning.mpc.WalkingMPC`;
            ``False``: the reference path that rebuilds and cold-solves every QP).
        force: Walk even beyond the memory/time budget of :mod:`.budget` (else
            ParameterError before any work).

    Raises :class:`ParameterError` for ``zmp_model`` other than ``"cart_table"``: the walk
    executes the cart-table model, whose ZMP a plan for the whole-body robot's swinging legs
    deliberately leaves (:mod:`centauro_gait.planning.multibody`; the MuJoCo closed loop
    plans with it).

    The walk runs with single-threaded BLAS: the MPC's matrices are small (108 variables), and
    multi-threaded BLAS only adds thread hand-offs, which on a loaded 2-core machine multiplied
    the time per iteration by 4-5 (measured: 4.1 ms vs 18 ms median on the ``report`` walk).
    """
    from threadpoolctl import threadpool_limits

    p = params if params is not None else scenario.make_params()
    if p.zmp_model != "cart_table":
        raise ParameterError(
            f"zmp_model={p.zmp_model!r} plans for the swinging legs of the whole-body robot, "
            "which this walk does not simulate (it executes and checks the cart-table model, "
            "whose ZMP the plan then leaves): walk it with --physics, or use "
            "zmp_model='cart_table'"
        )
    check_budget(scenario, p, force=force)
    opts = dict(planner_options or {})
    if planner == "joint":
        opts.setdefault("fast", fast)
    if scenario.turns and planner != "joint":
        raise ParameterError(
            f"scenario {scenario.name!r} turns (a yaw rate or a path): only the joint planner "
            f"plans a heading, got planner={planner!r}"
        )
    mpc = make_planner(planner, p, solver, **opts)
    with threadpool_limits(limits=1, user_api="blas"):
        return _run_scenario(scenario, p, mpc, progress)


def _run_scenario(scenario: Scenario, p: Params, mpc: Planner, progress: bool) -> Trajectory:
    """The closed loop of :func:`run_scenario`: ``mpc`` walks ``scenario`` with ``p``."""
    A_d, B_d = discretize(p.dt)
    Cz = zmp_matrix(p.omega)
    K = int(round(scenario.duration / p.dt))
    rows: dict[str, list] = {k: [] for k in ROW_KEYS}
    x = np.zeros(6)
    it = range(K)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc=f"walk {scenario.name}", unit="knot", leave=False)
    qp_size = (0, 0, 0)
    fall = None
    partitions: list[tuple[float, str]] = []  # (t, partition) at every change
    clipped: list[dict] = []  # one entry per segment whose command was clipped
    follower = PathFollower(scenario.waypoints, scenario.follower) if scenario.waypoints else None
    wz_bound = turn_rate_bound(p)
    for k in it:
        t = k * p.dt
        bad = check_state(t, x, p)  # before planning: the MPC refuses a non-finite state
        if bad:
            fall = _fall(bad)
            break
        cmd = _command(scenario, follower, mpc, t, x)
        wz = float(np.clip(cmd[2], -wz_bound, wz_bound))
        try:
            plan = mpc.step(x, np.array([cmd[0], cmd[1], wz]) if scenario.turns else cmd[:2])
        except InfeasibleQPError as exc:
            what = "the QP failed" if p.recovery == "off" else "no plan, even with soft constraints"
            fall = {"t": t, "reason": f"{what}: {exc}", "kind": "solver"}
            break
        feet, stance = mpc.foot_positions(plan, t)
        acc = scenario.push_force(t, t + p.dt) / p.mass
        # the interval's support: the legs standing over all of [t, t + Δt] (a lift-off or
        # touchdown off the knot grid falls inside an interval)
        yaw = 0.0 if plan.yaw is None else float(plan.yaw[0])
        bad = check_knot(t, x, feet, stance, p, yaw if scenario.turns else None) or check_interval(
            t, x, plan.jerk[0], acc, feet, plan.phase.interval_stance[0], p
        )
        if bad:  # knot k is not kept: its row would hold the motion past the fall
            fall = _fall(bad)
            break
        for key, value in knot_row(t, x, Cz @ x, cmd, plan, feet, stance, acc).items():
            rows[key].append(value)
        _note_clip(scenario, t, cmd, _heading_frame(plan.v_ref, yaw), wz, clipped)
        if k == 0:
            qp_size = mpc.qp_size
        if not partitions or partitions[-1][1] != plan.phase.partition:
            partitions.append((t, plan.phase.partition))
        x = A_d @ x + B_d @ plan.jerk[0] + push_increment(acc, p.dt)
        if hasattr(mpc, "prefetch"):  # idle time of the loop: not in mpc_time
            _prefetch(mpc, scenario, follower, t + p.dt, wz_bound)
    arr = {k: stack_rows(k, v) for k, v in rows.items()}
    return Trajectory(
        **arr,
        dt=p.dt,
        params=p,
        scenario=scenario,
        solver=mpc.solver,
        n_variables=qp_size[0],
        n_inequalities=qp_size[1],
        n_equalities=qp_size[2],
        fall=fall,
        extra={
            "planner": mpc.name,
            "partitions": partitions,
            "clipped": clipped,
            **({"waypoints": waypoint_figures(follower, arr)} if follower else {}),
        },
    )


def _prefetch(mpc, scenario: Scenario, follower, t_next: float, wz_bound: float) -> None:
    """The idle-time work for the step at ``t_next``, told the command it will get when the
    scenario says it (segments: as the loop passes it, the yaw rate clipped alike); a path's
    next command depends on the state it reaches: the held command, without building every
    command class the step could meet (that speculation is for a loop that cannot know its
    next command; here it would only cost wall time, the plans being the same)."""
    if follower is not None:
        mpc.prefetch(speculate=False)
        return
    c = scenario.command(t_next)
    wz = float(np.clip(c[2], -wz_bound, wz_bound))
    mpc.prefetch(v_ref=np.array([c[0], c[1], wz]) if scenario.turns else c[:2])


def knot_row(t, x, zmp, cmd, plan, feet, stance, push_acc, zmp_shift=None) -> dict:
    """The ``trajectory.npz`` row (:data:`ROW_KEYS`) of knot ``t`` executed from state ``x``
    with the first interval of ``plan`` (the open-loop runner's and the closed loop's);
    ``zmp_shift`` None: the cart-table model (the key is absent from the file)."""
    return {
        "t": t,
        "com": x[0:2],
        "com_vel": x[2:4],
        "com_acc": x[4:6],
        "zmp": zmp,
        "cmd": np.asarray(cmd, dtype=float),
        "v_ref": plan.v_ref,
        "yaw": 0.0 if plan.yaw is None else float(plan.yaw[0]),
        "feet": feet,
        "stance": stance,
        "mpc_time": plan.setup_time + plan.solve_time,
        "jerk": plan.jerk[0],
        "push_acc": push_acc,
        "footholds": plan.footholds[:, 0],
        "recovered": plan.recovered,
        "slack": plan.slack,
        "zmp_shift": zmp_shift,
    }


def _command(scenario: Scenario, follower, mpc: Planner, t: float, x: np.ndarray) -> np.ndarray:
    """[vx, vy, wz] at knot t: the segment's, or the follower's from the CoM and the heading."""
    if follower is None:
        return scenario.command(t)
    return follower.command(t, x[0:2], mpc.heading.psi)


def _heading_frame(v: np.ndarray, yaw: float) -> np.ndarray:
    """World vector ``v`` in the heading frame R(ψ)ᵀ v (unchanged at ψ = 0)."""
    if yaw == 0.0:
        return np.asarray(v, dtype=float)
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([c * v[0] + s * v[1], -s * v[0] + c * v[1]])


def waypoint_figures(follower: PathFollower, arr: dict) -> list[dict]:
    """``summary.json`` ``waypoints`` of a path walk (``arr``: the ``trajectory.npz`` arrays;
    the open-loop runner's and the closed loop's, whose ``com`` is the measured CoM).
    Per waypoint: where it is, when the follower counted it reached (s, None: never) and the
    closest approach (m) of the executed CoM while it was the follower's target, from the
    previous waypoint's ``reached_at`` on (the follower takes them in order; None if it never
    got to this one: a path crossing a later waypoint early does not count as approaching it)."""
    com, t = arr["com"], arr["t"]
    out, since = [], 0.0
    for w, t_reached in zip(follower.waypoints, follower.reached_at, strict=True):
        sel = t >= since - 1e-9 if since is not None else np.zeros(len(t), dtype=bool)
        d = np.hypot(com[sel, 0] - w.x, com[sel, 1] - w.y)
        out.append(
            {
                "x": w.x,
                "y": w.y,
                "yaw": w.yaw,
                "reached_at": None if np.isnan(t_reached) else float(t_reached),
                "closest": float(d.min()) if d.size else None,
            }
        )
        since = None if np.isnan(t_reached) else float(t_reached)
    return out


def _segment_start(scenario: Scenario, t: float) -> float:
    """Start (s) of the segment active at ``t`` (the rule of :meth:`Scenario.v_ref`)."""
    start = scenario.segments[0].start
    for s in scenario.segments:
        if s.start <= t + 1e-9:
            start = s.start
    return float(start)


def turn_rate_bound(params: Params) -> float:
    """The turning envelope (rad/s): a stride may turn the heading by at most
    :func:`~centauro_gait.planning.envelope.turn_bound` under its feet, so the yaw rate is at
    most that over the shortest allowed stride time (0.249 rad/s with Table 1)."""
    return turn_bound(params) / stride_time(params, shortenings(params)[-1])


def _note_clip(
    scenario: Scenario,
    t: float,
    cmd: np.ndarray,
    v_ref: np.ndarray,
    wz: float,
    clipped: list[dict],
) -> None:
    """Warn and append to ``clipped`` when the plan's ``v_ref`` (heading frame) is not the linear
    part of ``cmd`` (once a segment; 1e-12 m/s for the round trip through the world frame) or
    the yaw rate ``wz`` walked is not the command's."""
    v_ref = np.asarray(v_ref, dtype=float)
    linear = np.allclose(v_ref, np.asarray(cmd[:2], dtype=float), rtol=0.0, atol=1e-12)
    if linear and wz == float(cmd[2]):
        return
    start = _segment_start(scenario, t)
    if any(c["start"] == start for c in clipped):
        return
    entry = {
        "start": start,
        "cmd": [float(c) for c in cmd],
        "v_ref": [float(v_ref[0]), float(v_ref[1])],
    }
    if wz != float(cmd[2]):
        entry["wz"] = wz  # the yaw rate walked (rad/s)
    clipped.append(entry)
    what = []
    if not linear:
        what.append(
            f"command [{cmd[0]:g}, {cmd[1]:g}] m/s is outside the envelope, clipped to "
            f"[{v_ref[0]:g}, {v_ref[1]:g}] m/s"
        )
    if wz != float(cmd[2]):
        what.append(
            f"yaw rate {cmd[2]:g} rad/s is outside the turning envelope, clipped to {wz:g} rad/s"
        )
    warnings.warn(f"segment at {start:g} s: {'; '.join(what)}", UserWarning, stacklevel=2)


def stack_rows(key: str, rows: list) -> np.ndarray | None:
    """Rows of ``key`` as one array; the schema's shape (0, ...) when no knot was walked;
    None for an optional key whose rows are None (the walk does not have it)."""
    if rows and rows[0] is None and not SCHEMA[key].required:
        return None
    if rows:
        return np.array(rows)
    dims = tuple(d if isinstance(d, int) else 0 for d in SCHEMA[key].shape)
    return np.zeros(dims, dtype=bool if SCHEMA[key].kind == "bool" else float)


def _fall(bad: Violation) -> dict:
    """The ``fall`` entry of a detector violation."""
    return {"t": float(bad.t), "reason": bad.reason, "kind": "fall"}
