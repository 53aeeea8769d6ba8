"""Receding-horizon loop of the joint MPC: one ``step`` from the measured state to a plan.

At every call the gait decides the slots that have started, the footholds of legs that touched
down since the last call are frozen to the last plan's landing points, the solving strategy
(:mod:`centauro_gait.planning.solve.strategies`: cached structures with DAQP by default, or the
reference rebuild with any backend) turns the QP of :mod:`centauro_gait.planning.qp` into a
:class:`~centauro_gait.planning.plan.Plan`, and the clock advances by Δt (the caller executes the
first interval of the plan).
"""

from __future__ import annotations

import time
from dataclasses import replace

import numpy as np

from ..exceptions import InfeasibleQPError, ParameterError
from .feasibility import check_walkable
from .global_cost import global_cost
from .heading import HeadingPlan, HeadingState, plan_heading
from .params import Params
from .plan import Plan
from .planner import RecedingPlanner, check_vector, clip_velocity  # noqa: F401 (re-export)
from .qp.layout import build_maps
from .solve.backends import DEFAULT_SOLVER, resolve_solver
from .solve.strategies import CachedStrategy, ReferenceStrategy


def adaptive_partition(current: str, v: np.ndarray, ratio: float) -> str:
    """Partition the ``"adaptive"`` mode wants for reference ``v`` (Section 3.4 reasoning).

    Front-back lets the two auxiliary supports overlap along x (smooth forward walking),
    left-right along y (smooth lateral walking). Switch to left-right when |v_y| exceeds
    ``ratio`` |v_x|, back to front-back when |v_x| exceeds ``ratio`` |v_y|; in between (and
    at rest) keep the current one.
    """
    vx, vy = abs(float(v[0])), abs(float(v[1]))
    if vy > ratio * vx and vy > 0:
        return "left-right"
    if vx > ratio * vy and vx > 0:
        return "front-back"
    return current


class WalkingMPC(RecedingPlanner):
    """The walking pattern generator of the report in a receding horizon.

    Args:
        params: Planner parameters.
        solver: QP backend name (``"daqp"`` by default; :func:`.solve.backends.available_solvers`).
        com: Initial planar CoM position (m); the feet start at the nominal stance around it.
        feet: (4, 2) initial footholds (m, report order), instead of the nominal stance.
        fast: ``True``: the cached strategy (structure cache, DAQP on the least-distance form,
            warm start; DAQP only). ``False``: the reference strategy, every matrix rebuilt by
            :func:`~centauro_gait.planning.qp.build.build_qp` and solved cold by ``solver``.
            ``None`` (default): cached when ``solver`` is ``"daqp"``.
        solver_settings: Backend settings of the reference strategy (e.g. ``primal_tol``).
        yaw: Initial heading (rad, world frame); the nominal stance (when ``feet`` is not given)
            is turned with it.
        cache_size: Structures the cached strategy keeps (LRU; None: enough for a stride,
            :func:`~centauro_gait.planning.solve.structure.default_cache_size`).
    """

    name = "joint"

    def __init__(
        self,
        params: Params | None = None,
        solver: str = DEFAULT_SOLVER,
        com: np.ndarray | tuple[float, float] = (0.0, 0.0),
        feet: np.ndarray | None = None,
        fast: bool | None = None,
        solver_settings: dict | None = None,
        yaw: float = 0.0,
        cache_size: int | None = None,
    ):
        resolve_solver(solver)
        super().__init__(params, com, feet)
        if feet is None and yaw != 0.0:
            self.feet = _to_frame(self.params.nominal_offsets, -yaw) + np.asarray(com, float)
        check_walkable(self.params)  # walkable or refused (planning/feasibility.py)
        if self.params.w_aux_jerk <= 0:
            raise ParameterError(
                f"w_aux_jerk must be > 0 for the joint MPC, got {self.params.w_aux_jerk!r}: it "
                "fixes the split of the jerk between the auxiliary systems (Section 3.3); "
                "without it the QP Hessian is singular and the solvers cycle"
            )
        if fast and solver != "daqp":
            raise ParameterError(
                f"fast=True solves with DAQP; got solver={solver!r} (use fast=False for it)"
            )
        self.solver = solver
        #: Partition in use (changes only in ``"adaptive"`` mode).
        self.partition = (
            "front-back" if self.params.partition == "adaptive" else self.params.partition
        )
        reference = ReferenceStrategy(self.params, self.maps, solver, solver_settings)
        #: The solving strategy (reference or cached).
        self.strategy: ReferenceStrategy | CachedStrategy = reference
        #: Planned heading at the next knot (:mod:`.heading`).
        self.heading = HeadingState(psi=float(yaw))
        self._turn: HeadingPlan | None = None  # the heading plan of this step while turning
        self._last_v = np.zeros(2)  # the last step's clipped command (heading frame)
        self._heading_plan: HeadingPlan | None = None  # the last step's (measured calls)
        if fast or (fast is None and solver == "daqp"):
            self.strategy = CachedStrategy(
                self.params,
                self.maps,
                reference,
                required=fast is True,
                partition=self.partition,
                cache_size=cache_size,
            )

    @property
    def fast(self) -> bool:
        """The cached strategy is in use."""
        return isinstance(self.strategy, CachedStrategy) and not self.strategy.disabled

    @property
    def last_qp(self):
        """The QP of the last iteration (assembled on demand by the cached strategy)."""
        return self.strategy.last_qp

    @property
    def qp_size(self) -> tuple[int, int, int]:
        return self.strategy.qp_size

    def _make_maps(self):
        return build_maps(self.params)

    def step(
        self,
        x: np.ndarray,
        v_ref: np.ndarray,
        *,
        t: float | None = None,
        contacts: np.ndarray | None = None,
        footholds: np.ndarray | None = None,
    ) -> Plan:
        """Plan from the measured state ``x`` (6,) and the velocity command ``v_ref``.

        ``v_ref``: ``[vx, vy]`` (m/s) or ``[vx, vy, wz]`` (m/s, m/s, rad/s), the linear velocity
        in the heading frame (x forward, y left) and the yaw rate (counter-clockwise positive);
        a 2-vector means wz = 0. The heading over the horizon is planned first
        (:func:`.heading.plan_heading`); the QP is then solved in the frame of the heading at
        knot 0, where the command is the reference of (23) and the nominal offsets p̄_j of (24),
        the footspan bounds (26) and the foot squares of Section 3.2 are body-frame quantities,
        and the plan is turned back to the world frame. With heading 0 and wz = 0 nothing is
        turned: the plan is the one of the straight-line MPC, bit for bit.

        A robot's loop gives what it measured (:mod:`.realtime`; none of them: the open-loop
        clock, k += 1, and the touchdowns as planned):

        * ``t``: the measured time (s). The plan starts at the knot at or after it
          (t_n = ⌈t/Δt⌉ Δt, ``x`` taken as the state there); the gait clock moves by the knots
          elapsed since the last call (a late call: the gait catches up, the swings that ended
          in between land); t below the last call's: ParameterError.
        * ``contacts``: (4,) bool, measured stance (report order). A late touchdown or missed
          step holds the gait clock until the leg is in contact (the slot is extended by whole
          Δt; the QP's support stays the measured stance), an early touchdown moves it to the
          planned touchdown (the leg stands from now), a lift-off that did not happen holds it
          at the lift-off; :attr:`events` records them.
        * ``footholds``: (4, 2) measured foot positions (m, world): a leg touching down is
          frozen at its measured foothold p_{j,0}, data of (24) and (26) in the next plans.

        The returned plan's times (``Plan.t``, the phase's times and swings) are measured
        times; :attr:`t` and the QP are on the gait clock (:attr:`clock_offset` apart).
        """
        v_ref, wz = self._command(v_ref)
        self.gait.wz = wz  # the slots decided now see the turn (a turn in place steps)
        x, v, t_start = self._prepare(x, v_ref, t, contacts, footholds)
        if self._elapsed != 1 and self._heading_plan is not None:  # the heading of now
            e = min(max(self._elapsed, 0), self.params.M)
            hp = self._heading_plan
            self.heading = HeadingState(psi=float(hp.psi[e]), rate=float(hp.rate[e]))
        self._last_v = v
        walking = None
        if wz != 0.0 or self.heading.rate != 0.0:
            walking = self.strategy.phase(self.gait, self.t, v, self.partition).walking
        p = self.params
        heading = plan_heading(self.heading, wz, p.M, p.dt, p.wz_max, p.wz_acc_max, walking)
        psi = float(heading.psi[0])
        feet = self.feet
        if psi != 0.0:
            x, feet = _to_frame(x, psi), _to_frame(feet, psi)
        self._turn = heading if heading.turning else None
        plan = self._plan(x, v, feet, t_start)
        plan = plan.rotated(psi, heading.psi) if psi != 0.0 else _with_yaw(plan, heading)
        self._heading_plan = heading
        self.heading = heading.next_state()
        return self._finish(plan)

    def prefetch(
        self, solve_ahead: bool = True, v_ref: np.ndarray | None = None, speculate: bool = True
    ) -> int:
        """Idle-time work after a step (before the next one): build the gait structure, phase,
        heading plan, feet data and the rows and bounds the next step meets
        (:meth:`.solve.strategies.CachedStrategy.prefetch`), turning included, and
        (``solve_ahead``) solve that QP at the last plan's state of knot 1 for the next
        step's warm start (False: the shifted working set of the last solve, for
        comparisons); plans are unchanged, only the time moves out of the next ``step``.
        Nothing to do on the reference strategy. Returns what the strategy reports
        (structures built).

        ``v_ref``: the command the next ``step`` will get, when the caller knows it (a
        scripted mission, a command schedule, a command received before the idle time),
        as ``step`` takes it (``[vx, vy]`` or ``[vx, vy, wz]``); ``None``: the last step's
        command (a joystick held). A joystick loop can also read its joystick once per
        period, after the step, tell that command here and step with it in the next period:
        its change steps are then prepared like a told loop's, for one period more of command
        latency (``benchmarks/bench_mpc.py --prefetch-command latched``). A command that
        differs from the last one is the costly step (its speed envelope, gait phase and
        structure are new: issue 20); given here, that work is done now, including the
        clipping to the speed envelope and, under ``adaptive_rule="direction"``, the
        partition the step will choose. A wrong guess
        changes no plan, it only leaves the work to the step. Not told (and ``speculate``),
        the phases, structures and gradient maps of the command classes the next step may
        meet instead, straight and turning (:meth:`.solve.strategies.CachedStrategy.speculate`,
        within its CPU budget), and while the robot turns their turning data too.

        A second call before the same step (the same ``v_ref``; not told: ``speculate=False``)
        changes no plan: its caches filled, it sets up and solves ahead the prepared QP again.
        Late in a paced loop's period it lowers the step's own CPU time, but on the machine of
        docs/performance.md (*What the idle time before a step costs the step*) it too often
        ran past the period's end, which delayed the step more than it saved."""
        if not isinstance(self.strategy, CachedStrategy) or self.last_plan is None:
            return 0
        if self.strategy.disabled:  # on the reference path after a semidefinite Hessian
            return 0
        # the last plan on the gait clock: its swings are timed like self.t (measured-time
        # plans are shifted by the clock offset of a robot's loop)
        p, t, v, wz, plan = self.params, self.t, self._last_v, self.gait.wz, self.gait_plan
        if v_ref is not None:
            v, wz = self._command(v_ref)
            v = clip_velocity(v, p)  # as _prepare clips it (memoises the envelope now)
        partition = self._partition_ahead(t, v, wz)
        walking = None  # as in step: the heading plan of the next step, from its phase
        if wz != 0.0 or self.heading.rate != 0.0:
            walking = self.strategy.ahead(self.gait, t, v, partition, wz).walking
        heading = plan_heading(self.heading, wz, p.M, p.dt, p.wz_max, p.wz_acc_max, walking)
        feet = self.feet.copy()  # as _freeze_touchdowns will leave them
        for s in plan.phase.swings:
            if t - p.dt - 1e-9 < s.touchdown <= t + 1e-9 and (s.leg, s.slot) not in self._landed:
                feet[s.leg] = plan.footholds[s.leg, 1]
        x0 = plan.state[1] if solve_ahead else None  # the next state if the plan is followed
        psi = float(heading.psi[0])
        if psi != 0.0:
            feet = _to_frame(feet, psi)
            x0 = None if x0 is None else _to_frame(x0, psi)
        turn = heading if heading.turning else None
        # a joystick (v_ref not given): the other command classes too, straight or turning
        # (with ``turn``, the held command's heading plan, their turning data as well)
        classes = speculate and v_ref is None
        return self.strategy.prefetch(
            self.gait, t, v, partition, None, feet, turn, x0, wz=wz, classes=classes
        )

    def _partition_ahead(self, t: float, v: np.ndarray, wz: float) -> str:
        """The partition the next step at ``t`` with the clipped command ``v`` will solve
        with first: :meth:`_choose_partition`'s under ``adaptive_rule="direction"``."""
        p = self.params
        if p.partition != "adaptive" or p.adaptive_rule != "direction":
            return self.partition
        wanted = adaptive_partition(self.partition, v, p.adaptive_ratio)
        if wanted == self.partition:
            return wanted
        phase = self.strategy.ahead(self.gait, t, v, self.partition, wz)
        return wanted if phase.stance[:2].all() else self.partition

    def _command(self, v_ref) -> tuple[np.ndarray, float]:
        """(linear command (2,), yaw rate) of a 2- or 3-vector command."""
        arr = np.asarray(v_ref, dtype=float)
        if arr.shape not in ((2,), (3,)):
            raise ParameterError(
                f"v_ref must be [vx, vy] (m/s) or [vx, vy, wz] (m/s, m/s, rad/s), got shape "
                f"{arr.shape}"
            )
        if not np.isfinite(arr).all():
            raise ParameterError(f"v_ref must be finite (no NaN or inf), got {arr.tolist()}")
        return arr[:2], float(arr[2]) if arr.shape == (3,) else 0.0

    def _plan(self, x: np.ndarray, v: np.ndarray, feet: np.ndarray, t_start: float) -> Plan:
        """The plan of this iteration in the frame of ``x``, ``v`` and ``feet``."""
        p = self.params
        adaptive = p.partition == "adaptive"
        if adaptive and p.adaptive_rule == "direction":
            self._choose_partition(v)
        plan = self._solve(self.partition, x, v, feet, t_start)
        if adaptive and p.adaptive_rule == "cost" and plan.phase.stance[:2].all():
            plan = self._compare_partitions(plan, x, v, feet)
        return plan

    def _solve(
        self, partition: str, x: np.ndarray, v: np.ndarray, feet: np.ndarray, t_start: float
    ) -> Plan:
        """The plan of this iteration with ``partition`` (no change of the planner's clock).

        While the heading turns within the horizon the QP's frame-dependent terms change at
        every iteration: both strategies take the heading plan (the cached one updates the
        rotated gradient and footspan rows of its cached structure, :mod:`.solve.structure`).
        """
        args = (self.gait, self.t, partition, x, v, feet, self.k, t_start)
        return self.strategy.plan(*args, heading=self._turn)

    def _compare_partitions(
        self, plan: Plan, x: np.ndarray, v: np.ndarray, feet: np.ndarray
    ) -> Plan:
        """``adaptive_rule="cost"``, four-stance knots 0 and 1: plan with the other partition
        too and keep the one whose plan has the lower :func:`global_cost`; the other one must
        be better by the factor ``adaptive_ratio`` (hysteresis), and a plan from the soft
        recovery QP always loses against a hard one. When the strategy has the other
        partition's cost from the solve ahead (:meth:`.solve.strategies.CachedStrategy.
        cost_ahead`: its working set is the optimum at ``x``) and it loses, the other is not
        solved. The returned plan's times include both solves."""
        other = "left-right" if self.partition == "front-back" else "front-back"
        t1 = time.perf_counter()
        j_alt = self.strategy.cost_ahead(self.gait, self.t, other, x, v, feet, self._turn)
        if j_alt is not None and not plan.recovered:  # the other's hard plan, not solved
            if not j_alt * self.params.adaptive_ratio < global_cost(plan, self.params):
                return replace(plan, setup_time=plan.setup_time + time.perf_counter() - t1)
        saved = self.strategy.save()
        try:
            alt = self._solve(other, x, v, feet, t1)
        except InfeasibleQPError:
            alt = None
        spent = time.perf_counter() - t1
        keep = plan
        if alt is not None:
            j_cur, j_alt = global_cost(plan, self.params), global_cost(alt, self.params)
            if (plan.recovered and not alt.recovered) or (
                plan.recovered == alt.recovered and j_alt * self.params.adaptive_ratio < j_cur
            ):
                keep = alt
                self.partition = other
        if keep is plan:
            self.strategy.restore(saved)
            return replace(plan, setup_time=plan.setup_time + spent)
        return replace(keep, setup_time=keep.setup_time + plan.setup_time + plan.solve_time)

    def _choose_partition(self, v: np.ndarray) -> None:
        """``adaptive_rule="direction"``: switch to the partition :func:`adaptive_partition`
        wants, in a four-stance phase (knots 0 and 1; stance does not depend on the
        partition). The strategy's phase is the one the solve that follows reuses."""
        wanted = adaptive_partition(self.partition, v, self.params.adaptive_ratio)
        if wanted == self.partition:
            return
        phase = self.strategy.phase(self.gait, self.t, v, self.partition)
        if phase.stance[:2].all():
            self.partition = wanted


def _to_frame(a: np.ndarray, psi: float) -> np.ndarray:
    """Planar quantities of ``a`` — a CoM state [c, ċ, c̈] (6,) or points (..., 2) — in the
    frame rotated by ψ: R(ψ)ᵀ applied to every (x, y) pair."""
    R = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
    return (np.reshape(a, (-1, 2)) @ R).reshape(np.shape(a))  # rows r ↦ R(ψ)ᵀ r


def _with_yaw(plan: Plan, heading: HeadingPlan) -> Plan:
    return plan.with_yaw(heading.psi)
