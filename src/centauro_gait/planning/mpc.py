"""Receding-horizon loop: one ``step`` from the measured state to a plan.

At every call the gait decides the slots that have started, the footholds of legs
that touched down since the last call are frozen to the last plan's landing points,
the QP of :mod:`centauro_gait.planning.qp.build` is built and solved, and the clock advances by Δt
(the caller executes the first interval of the plan). The fast path
(:mod:`centauro_gait.planning.solve.cached`, :mod:`centauro_gait.planning.phase`, default with daqp) solves the
same QP from cached structure data; ``fast=False`` is the reference rebuild.
"""

from __future__ import annotations

import time
import warnings
from dataclasses import replace

import numpy as np

from ..exceptions import InfeasibleQPError, ParameterError
from .gait import build_phase
from .params import Params
from .phase import PhaseCache
from .plan import Plan, make_plan
from .planner import RecedingPlanner, check_vector, clip_velocity  # noqa: F401 (re-export)
from .qp.build import build_qp
from .qp.layout import build_maps
from .qp.recovery import SOFT_FAMILIES, soften
from .solve.backends import DEFAULT_SOLVER, resolve_solver, solve
from .solve.cached import FastQPSolver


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


def global_cost(plan: Plan, params: Params) -> float:
    """Cost of the planned *global* CoM motion, the same for every partition.

    J = Σ_{k=1..M} [‖W_v (ċ_k - s_k v_ref)‖² + w_acc ‖c̈_k‖²] + w_jerk Σ_k ‖u_k‖²
        + w_terminal ‖ċ_M + c̈_M/ω - s_M v_ref‖²

    (the tracking (23), acceleration and jerk (25) and terminal terms of the objective, with
    s_k the walking flag of knot k), without the auxiliary and footstep terms, whose meaning
    depends on the partition. ``adaptive_rule="cost"`` compares partitions with it.
    """
    p = params
    s = plan.phase.walking.astype(float)[:, None]
    ref = s * plan.v_ref[None, :]
    dv = plan.com_vel[1:] - ref[1:]
    J = float(np.sum(np.asarray(p.w_vel) * dv**2))
    J += p.w_acc * float(np.sum(plan.com_acc[1:] ** 2)) + p.w_jerk * float(np.sum(plan.jerk**2))
    dcm = plan.com_vel[-1] + plan.com_acc[-1] / p.omega - ref[-1]
    return J + p.w_terminal * float(dcm @ dcm)


class WalkingMPC(RecedingPlanner):
    """The walking pattern generator in a receding horizon.

    Args:
        params: Planner parameters.
        solver: qpsolvers backend name (``"proxsuite"`` by default).
        com: Initial planar CoM position; the feet start at the nominal stance around it.
        feet: (4, 2) initial footholds (report order), instead of the nominal stance.
        fast: ``True``: the fast path (:mod:`centauro_gait.planning.solve.cached`: structure cache, DAQP on the
            least-distance form, warm start; DAQP only). ``False``: the reference path, every
            matrix rebuilt by :func:`~centauro_gait.planning.qp.build.build_qp` and solved cold by
            ``solver``. ``None`` (default): fast when ``solver`` is ``"daqp"``.
        solver_settings: Backend settings of the reference path (e.g. ``primal_tol``).
    """

    def __init__(
        self,
        params: Params | None = None,
        solver: str = DEFAULT_SOLVER,
        com: np.ndarray | tuple[float, float] = (0.0, 0.0),
        feet: np.ndarray | None = None,
        fast: bool | None = None,
        solver_settings: dict | None = None,
    ):
        resolve_solver(solver)
        super().__init__(params, com, feet)
        if self.params.w_aux_jerk <= 0:
            raise ParameterError(
                f"w_aux_jerk must be > 0 for the joint MPC, got {self.params.w_aux_jerk!r}: it "
                "fixes the split of the jerk between the auxiliary systems (Section 3.3); "
                "without it the QP Hessian is singular and the solvers cycle"
            )
        self.solver = solver
        #: Partition in use (changes only in ``"adaptive"`` mode).
        self.partition = (
            "front-back" if self.params.partition == "adaptive" else self.params.partition
        )
        #: ``fast=True`` given explicitly (then a singular Hessian is an error, see
        #: :meth:`_fast_unavailable`; with the default the planner falls back).
        self._fast_required = fast is True
        if fast is None:
            fast = solver == "daqp"
        elif fast and solver != "daqp":
            raise ParameterError(
                f"fast=True solves with DAQP; got solver={solver!r} (use fast=False for it)"
            )
        self.fast = bool(fast)
        self.solver_settings = dict(solver_settings or {})
        self._fast = FastQPSolver(self.params, self.maps) if self.fast else None
        self._fast_solvers = {self.partition: self._fast} if self.fast else {}
        self._phases = PhaseCache() if self.fast else None
        self._last_qp = None

    @property
    def last_qp(self):
        """The QP of the last iteration (assembled on demand on the fast path)."""
        if self._last_qp is None and self._fast is not None and self._fast.last is not None:
            self._last_qp = self._fast.assemble_qp()
        return self._last_qp

    @last_qp.setter
    def last_qp(self, qp) -> None:
        self._last_qp = qp

    def _make_maps(self):
        return build_maps(self.params)

    def step(self, x: np.ndarray, v_ref: np.ndarray) -> Plan:
        """Plan from measured state ``x`` (6,) and velocity reference ``v_ref`` (2,)."""
        x, v, t_start = self._prepare(x, v_ref)
        p = self.params
        adaptive = p.partition == "adaptive"
        if adaptive and p.adaptive_rule == "direction":
            self._choose_partition(v)
        plan = self._solve(self.partition, x, v, t_start)
        if adaptive and p.adaptive_rule == "cost" and plan.phase.stance[:2].all():
            plan = self._compare_partitions(plan, x, v)
        self.last_plan = plan
        self.k += 1
        return plan

    def _solve(self, partition: str, x: np.ndarray, v: np.ndarray, t_start: float) -> Plan:
        """The plan of this iteration with ``partition`` (no change of the planner's clock)."""
        if self.fast:
            return self._step_fast(partition, x, v, t_start)
        phase = build_phase(self.gait, self.t, v, partition)
        qp = build_qp(self.params, phase, x, v, self.feet, self.maps)
        setup = time.perf_counter() - t_start
        self.qp_size = (qp.n_variables, qp.n_inequalities, qp.n_equalities)
        self.last_qp = qp
        recovered, slack = False, 0.0
        try:
            res = solve(qp, self.solver, iteration=self.k, **self.solver_settings)
        except InfeasibleQPError as exc:
            res, slack = self._recover(qp, exc)
            recovered = True
        return self._plan_from(qp, res, phase, v, setup, recovered, slack)

    def _plan_from(self, qp, res, phase, v, setup: float, recovered: bool, slack: float) -> Plan:
        """The plan of a solved reference QP (the naive path and the soft-recovery fallback)."""
        return make_plan(
            res.x,
            self.maps,
            phase,
            self.feet,
            v,
            solver=res.solver,
            status=res.status,
            iterations=res.iterations,
            setup_time=setup,
            solve_time=res.solve_time,
            objective=qp.objective(res.x),
            recovered=recovered,
            slack=slack,
        )

    def _compare_partitions(self, plan: Plan, x: np.ndarray, v: np.ndarray) -> Plan:
        """``adaptive_rule="cost"``, four-stance knots 0 and 1: plan with the other partition
        too and keep the one whose plan has the lower :func:`global_cost`; the other one must
        be better by the factor ``adaptive_ratio`` (hysteresis), and a plan from the soft
        recovery QP always loses against a hard one. The returned plan's times include both
        solves."""
        other = "left-right" if self.partition == "front-back" else "front-back"
        last_qp = self._last_qp
        t1 = time.perf_counter()
        try:
            alt = self._solve(other, x, v, t1)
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
            self._last_qp = last_qp
            if self.fast:
                self._fast = self._fast_solvers[self.partition]
            return replace(plan, setup_time=plan.setup_time + spent)
        return replace(keep, setup_time=keep.setup_time + plan.setup_time + plan.solve_time)

    def _choose_partition(self, v: np.ndarray) -> None:
        """``adaptive_rule="direction"``: switch to the partition :func:`adaptive_partition`
        wants, in a four-stance phase (knots 0 and 1; stance does not depend on the
        partition)."""
        wanted = adaptive_partition(self.partition, v, self.params.adaptive_ratio)
        if wanted == self.partition:
            return
        if self.fast:  # the phase cache: the solve that follows reuses this phase
            phase = self._phases.build(self.gait, self.t, v, self.partition)[0]
        else:
            phase = build_phase(self.gait, self.t, v, self.partition)
        if phase.stance[:2].all():
            self.partition = wanted

    def _recover(self, qp, exc: InfeasibleQPError):
        """Recovery mode: solve the soft QP (:mod:`centauro_gait.planning.qp.recovery`) or re-raise."""
        if self.params.recovery != "soft":
            raise exc
        soft = soften(qp, self.params.w_slack, self.params.w_slack_l1)
        try:
            res = solve(soft, self.solver, iteration=self.k, **self.solver_settings)
        except InfeasibleQPError:
            raise exc from None
        res.x = res.x[: qp.n_variables]
        viol = qp.violations(res.x)
        return res, max(viol.get(f, 0.0) for f in SOFT_FAMILIES)

    def _fast_unavailable(
        self, partition: str, x: np.ndarray, v: np.ndarray, t_start: float, exc: Exception
    ) -> Plan:
        """The fast path's reduction needs a positive-definite Hessian; some zero weights
        (``w_zmp_aux``, ``w_foot_reg``) leave it only semidefinite. With
        ``fast=None`` warn once and continue on the reference path (which solves the
        semidefinite QP); with ``fast=True`` raise :class:`ParameterError`."""
        p = self.params
        zero = [name for name in ("w_zmp_aux", "w_foot_reg") if getattr(p, name) == 0]
        what = f"with {', '.join(f'{n}=0' for n in zero)}" if zero else "with these weights"
        msg = f"the fast path needs a positive-definite QP Hessian; {what} it is singular ({exc})"
        if self._fast_required:
            raise ParameterError(
                f"{msg}: make those weights > 0 or use fast=False (the reference path)"
            ) from None
        warnings.warn(f"{msg}; continuing on the reference path (fast=False)", stacklevel=3)
        self.fast = False
        self._fast = None
        self._fast_solvers = {}
        return self._solve(partition, x, v, t_start)

    def _step_fast(self, partition: str, x: np.ndarray, v: np.ndarray, t_start: float) -> Plan:
        if partition not in self._fast_solvers:  # one warm start per partition
            self._fast_solvers[partition] = FastQPSolver(self.params, self.maps)
        self._fast = self._fast_solvers[partition]
        phase, key, template = self._phases.build(self.gait, self.t, v, partition)
        try:
            res = self._fast.solve(
                phase, key, x, v, self.feet, iteration=self.k, t_start=t_start, template=template
            )
        except np.linalg.LinAlgError as exc:
            return self._fast_unavailable(partition, x, v, t_start, exc)
        except InfeasibleQPError as exc:
            if self.params.recovery != "soft":
                raise
            # rare: fall back to the reference builder for the soft QP
            qp = build_qp(self.params, phase, x, v, self.feet, self.maps)
            sres, slack = self._recover(qp, exc)
            self.qp_size = (qp.n_variables, qp.n_inequalities, qp.n_equalities)
            self._last_qp = qp
            setup = time.perf_counter() - t_start - sres.solve_time
            return self._plan_from(qp, sres, phase, v, setup, True, slack)
        self.qp_size = (self._fast.n, 2 * self._fast.m - self._fast.n_pt, 6)
        self._last_qp = None
        plan = make_plan(
            res.x,
            self.maps,
            phase,
            self.feet,
            v,
            solver="daqp-fast",
            status=res.status,
            iterations=res.iterations,
            setup_time=res.setup_time,
            solve_time=res.solve_time,
            objective=res.objective,
        )
        return plan
