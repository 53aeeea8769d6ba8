"""Solving strategies of the MPC: one object turns (gait, time, state, feet, reference) into a Plan.

* :class:`ReferenceStrategy`: every matrix rebuilt by
  :func:`~centauro_gait.planning.qp.build.build_qp` and solved cold by any backend of
  :mod:`.backends`; the soft recovery QP (:mod:`centauro_gait.planning.qp.recovery`) when the
  hard one is infeasible and ``recovery="soft"``.
* :class:`CachedStrategy`: the same QP from cached structures (:mod:`.cached`, DAQP,
  warm-started), phases from the phase cache; it hands the rare soft-recovery QP to a reference
  strategy, and all of its work to one when the Hessian is only semidefinite (some zero
  weights) unless it was required explicitly.

Both take a turning heading plan (the QP in the predicted headings) and give the same plan
(≤ 1e-6 m, ``tests/planning/test_cached.py``, ``tests/planning/test_turning_mpc.py``).
"""

# Over the ~450-line guide (~555 lines): the two solving strategies behind one interface, whose
# cached one holds the prefetch, the speculated command classes and the recovery hand-off to the
# reference one; the class helpers already live in speculation.py, the rest shares their state.

from __future__ import annotations

import copy
import time
import warnings

import numpy as np

from ...exceptions import InfeasibleQPError, ParameterError
from ..gait import CrawlGait
from ..params import Params
from ..phase import GaitPhase, build_phase
from ..phase_cache import PhaseCache
from ..plan import Plan, make_plan
from ..qp.build import build_qp
from ..qp.layout import Maps
from ..qp.problem import QP
from ..qp.recovery import SOFT_FAMILIES, soften
from ..swing_order import sample_table
from .backends import solve
from .cached import CachedQPSolver
from .speculation import (
    SPECULATION_BUDGET,
    class_gait,
    sample_orders,
    sample_turns,
    turn_classes,
    turn_starts,
    warm_turn_orders,
)


def _feet_at(plan: Plan, feet: np.ndarray, t: float, dt: float) -> np.ndarray:
    """The footholds at ``t``: ``feet`` with the legs whose swing in ``plan`` (made at t - Δt)
    lands after the plan's knot 0 and by ``t`` on the plan's landing point (as
    ``RecedingPlanner._freeze_touchdowns`` will: a landing at knot 0 itself, on the knot grid,
    was frozen by the step that made ``plan``)."""
    out = np.array(feet, dtype=float)
    eps = 1e-9
    for s in plan.phase.swings:
        if t - dt + eps < s.touchdown <= t + eps:
            out[s.leg] = plan.footholds[s.leg, 1]
    return out


def _gait_ahead(gait: CrawlGait, t: float, v: np.ndarray, wz: float | None = None) -> CrawlGait:
    """A copy of ``gait`` updated to ``t`` with ``v`` and the yaw rate ``wz`` (None: the
    gait's); ``gait`` itself unchanged."""
    g = copy.copy(gait)
    g.slots = dict(gait.slots)
    if wz is not None:
        g.wz = wz
    g.update(t, v)
    return g


def _gait_key(gait: CrawlGait, t: float, v: np.ndarray, partition: str) -> tuple:
    """What a phase of ``gait`` at ``t`` depends on once the gait is updated to ``t`` with
    ``v``: the decided slots (only ever added: their number and the newest), the last swung
    leg, the reference and yaw rate, the partition."""
    n = len(gait.slots)
    newest = gait.slots.get(n - 1)
    return (
        n,
        newest,
        gait.last_leg,
        float(t),
        np.asarray(v, dtype=float).tobytes(),
        gait.wz,
        partition,
    )


class PhaseMemo:
    """The last phase built, for the ``plan`` call of the same iteration.

    A turning step needs the phase's walking flags for the heading plan before the QP
    (``WalkingMPC.step``), and the direction rule its stance: :meth:`get` keeps what it built,
    :meth:`take` reuses it once if the call is the same (gait object, time, command, yaw rate,
    partition) and builds otherwise.
    """

    def __init__(self, build):
        self.build = build
        self._last: tuple | None = None

    @staticmethod
    def _key(gait, t, v, partition) -> tuple:
        return (id(gait), t, np.asarray(v, dtype=float).tobytes(), gait.wz, partition)

    def get(self, gait, t, v, partition):
        key = self._key(gait, t, v, partition)
        if self._last is not None and self._last[0] == key:
            return self._last[1]
        out = self.build(gait, t, v, partition)
        self._last = (key, out)
        return out

    def take(self, gait, t, v, partition):
        out = self.get(gait, t, v, partition)
        self._last = None
        return out


class ReferenceStrategy:
    """Rebuild and cold-solve every QP with ``solver`` (the reference path).

    Args:
        params: Planner parameters.
        maps: Constant prediction maps.
        solver: Backend name (:func:`.backends.available_solvers`).
        settings: Backend settings (e.g. ``primal_tol``).
    """

    def __init__(self, params: Params, maps: Maps, solver: str, settings: dict | None = None):
        self.params, self.maps, self.solver = params, maps, solver
        self.settings = dict(settings or {})
        self.qp_size = (0, 0, 0)
        self.last_qp: QP | None = None
        self._memo = PhaseMemo(build_phase)

    def phase(self, gait: CrawlGait, t: float, v: np.ndarray, partition: str) -> GaitPhase:
        """The phase at ``t`` (kept for the ``plan`` call of the same iteration)."""
        return self._memo.get(gait, t, v, partition)

    def plan(
        self, gait, t, partition, x, v, feet, iteration: int, t_start: float, heading=None
    ) -> Plan:
        """The plan of this iteration (see the module docstring); ``heading``: a turning heading
        plan (:func:`~centauro_gait.planning.qp.build.build_qp`)."""
        phase = self._memo.take(gait, t, v, partition)
        qp = build_qp(self.params, phase, x, v, feet, self.maps, heading)
        setup = time.perf_counter() - t_start
        self._keep(qp)
        recovered, slack = False, 0.0
        try:
            res = solve(qp, self.solver, iteration=iteration, **self.settings)
        except InfeasibleQPError as exc:
            res, slack = self.recover(qp, exc, iteration)
            recovered = True
        return self.plan_of(qp, res, phase, feet, v, setup, recovered, slack)

    def cost_ahead(self, gait, t, partition, x, v, feet, heading=None) -> None:
        """Nothing is solved ahead here: None (:meth:`CachedStrategy.cost_ahead`)."""
        return None

    def _keep(self, qp: QP) -> None:
        self.qp_size = (qp.n_variables, qp.n_inequalities, qp.n_equalities)
        self.last_qp = qp

    def recover(self, qp: QP, exc: InfeasibleQPError, iteration: int):
        """Recovery mode: (solution of the soft QP, its largest slack (m)), or re-raise."""
        if self.params.recovery != "soft":
            raise exc
        soft = soften(qp, self.params.w_slack, self.params.w_slack_l1)
        try:
            res = solve(soft, self.solver, iteration=iteration, **self.settings)
        except InfeasibleQPError:
            raise exc from None
        res.x = res.x[: qp.n_variables]
        viol = qp.violations(res.x)
        return res, max(viol.get(f, 0.0) for f in SOFT_FAMILIES)

    def plan_of(self, qp, res, phase, feet, v, setup: float, recovered: bool, slack: float) -> Plan:
        """The plan of a solved reference QP."""
        return make_plan(
            res.x,
            self.maps,
            phase,
            feet,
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

    def save(self) -> tuple:
        """What :meth:`restore` needs to make the last plan's QP the current one again."""
        return self.last_qp, self.qp_size

    def restore(self, state: tuple) -> None:
        self.last_qp, self.qp_size = state


class CachedStrategy:
    """Cached structures, DAQP on the least-distance form, warm start (one solver per partition).

    Args:
        params: Planner parameters.
        maps: Constant prediction maps.
        reference: The strategy that solves the soft-recovery QP, and everything when the
            cached form is unavailable.
        required: ``fast=True`` was asked explicitly: a semidefinite Hessian is then a
            :class:`ParameterError` instead of a warning and a switch to ``reference``.
        partition: The first partition (its solver is made here, not in the first step).
        cache_size: Gait structures kept per partition's solver, least recently used dropped
            (:func:`.structure.default_cache_size` when ``None``: 96 with Table 1, ~0.26 MB
            each at M = 20); :meth:`cache_info` reports what is held.
    """

    solver = "daqp"

    def __init__(
        self,
        params: Params,
        maps: Maps,
        reference: ReferenceStrategy,
        required: bool,
        partition: str = "front-back",
        cache_size: int | None = None,
    ):
        self.params, self.maps, self.reference, self.required = params, maps, reference, required
        self.cache_size = cache_size
        self.solvers = {partition: CachedQPSolver(params, maps, cache_size)}
        self.phases = PhaseCache()
        self.current: CachedQPSolver = self.solvers[partition]
        self.disabled = False
        self.qp_size = (0, 0, 0)
        self._qp: QP | None = None
        self._memo = PhaseMemo(self._phase_of)
        #: per partition, (gait key, phase-cache answer) of the phase prefetch predicted
        self._ahead: dict[str, tuple] = {}

    def cache_info(self, nbytes: bool = True) -> dict:
        """What the structure caches hold: solvers (one per partition met), entries, limit
        per solver, bytes of their arrays (the speculated store included), hits and misses so
        far, structures built by :meth:`prefetch` and steps whose setup it made
        (``prepared``); structures built by :meth:`speculate` so far, those it holds now and
        their bytes. ``nbytes=False`` leaves out the two byte counts, which walk every cached
        array (tens of ms with a full cache): the counters alone, cheap enough per step."""
        caches = [s.structures for s in self.solvers.values()]
        info = {
            "solvers": len(caches),
            "entries": sum(len(c._cache) for c in caches),
            "limit_per_solver": caches[0].cache_size,
            "hits": sum(c.hits for c in caches),
            "misses": sum(c.misses for c in caches),
            "prefetched": sum(c.prefetched for c in caches),
            "prepared": sum(s.prepared for s in self.solvers.values()),
            "speculated": sum(c.speculated for c in caches),
            "speculated_entries": sum(len(c._spec) for c in caches),
        }
        if nbytes:
            info["bytes"] = sum(c.nbytes() for c in caches)
            info["speculated_bytes"] = sum(c.nbytes() - c.nbytes(speculated=False) for c in caches)
        return info

    def prefetch(
        self,
        gait: CrawlGait,
        t: float,
        v: np.ndarray,
        partition: str,
        plan=None,
        feet=None,
        heading=None,
        x0=None,
        wz: float | None = None,
        classes: bool = False,
    ) -> int:
        """Idle-time work: build what an iteration at ``t`` with reference ``v`` will meet.

        To be called after a plan was sent, before the next step (a 20 Hz loop is idle most
        of its period; ``WalkingMPC.prefetch`` calls it with the right arguments, turning
        included). With the same reference at the next step the phase is predictable: a copy
        of ``gait`` (the planner's, updated to the last step; not changed) is updated to ``t``
        with ``v``, and that phase, its gait structure (Hessian, factor, reduced rows) and
        gradient maps are built into the caches; with ``feet`` (the footholds at ``t`` in the
        QP's frame) also the support geometry and polygons and everything the step would set
        up before the solve (rows, bounds, gradient, warm start; with ``heading``, a turning
        heading plan of ``t``, the turned terms too), which the step uses if its inputs are
        the same; with ``plan`` (the last plan, straight walks) ``feet`` are the current
        footholds and the legs landing by ``t`` are put on the plan's landing points. ``v``
        must be clipped as ``step`` clips it. With ``x0`` (the predicted state at ``t`` in the
        QP's frame, the last plan's knot 1) and ``feet``, each prepared QP is also solved
        ahead for its working set, the step's warm start
        (:meth:`.cached.CachedQPSolver.prefetch`). ``wz``: the yaw rate of that iteration
        (None: the gait's, the last step's). Under ``adaptive_rule="cost"`` both partitions
        are prepared. Plans do not change: every cache is keyed by what it holds, a wrong
        prediction only leaves the work to the step.

        ``classes``: the next command is not known (a joystick): also the phases, structures
        and gradient maps of every command class the step may meet instead of ``v``
        (:meth:`speculate`, straight and turning commands, :func:`.speculation.turn_classes`;
        with ``heading``, the held command turning, every class's turning data too; without,
        the turning data of the held command's structure, which a turn started at a small
        yaw rate meets), so that a command change finds them cached.

        Returns the number of structures built (0: all were cached).
        """
        if self.disabled:
            return 0
        p = self.params
        v = np.asarray(v, dtype=float)
        g = _gait_ahead(gait, t, v, wz)
        if plan is not None and feet is not None:
            feet = _feet_at(plan, feet, t, p.dt)
        parts = [partition]
        if p.partition == "adaptive" and p.adaptive_rule == "cost":
            parts.append("left-right" if partition == "front-back" else "front-back")
        built = 0
        if classes:  # first: the data of the held command's step is then the freshest in cache
            both = [partition, "left-right" if partition == "front-back" else "front-back"]
            built += self.speculate(gait, t, both if p.partition == "adaptive" else parts,
                                    (g, v), heading is not None)  # fmt: skip
        for part in parts:
            solver = self.solvers.get(part)
            if solver is None:
                solver = self.solvers[part] = CachedQPSolver(p, self.maps, self.cache_size)
            phase, key, template = self._ahead_phase(g, t, v, part)
            solver.structures.meet(key, template)
            try:
                built += solver.prefetch(phase, key, template, feet, v, heading, x0)
            except np.linalg.LinAlgError:
                return built  # semidefinite: the step will find out and switch
            if classes and heading is None:  # a turn started next with the held slots
                st = solver.structures.get(phase, key, True)[0]
                solver.held_turn_data(st, phase, template)
        return built

    def speculate(
        self, gait: CrawlGait, t: float, partitions, held: tuple, turning: bool = False
    ) -> int:
        """Idle time, the next command unknown: for each class of
        :func:`.speculation.turn_classes` (rest, the swing orders straight walking reaches,
        :func:`.speculation.reachable_orders`, and those of a turn in place,
        :func:`.speculation.turning_orders`, at the shortenings around the held command's)
        and each of ``partitions``, the phase of an iteration at ``t`` in that class (a copy
        of ``gait``, unchanged), its structure (into the structure cache's speculated store,
        bounded), its gradient maps and, ``turning`` (the next step turns whatever its
        command: the held one does, or the heading still turns), its turning data
        (:meth:`.cached.CachedQPSolver.turn_data`); not turning, the turning data of the
        classes a turn started next meets (:func:`.speculation.turn_starts`) follow them;
        all within
        :data:`.speculation.SPECULATION_BUDGET` of thread CPU time. ``held``: (a copy of
        ``gait`` updated to ``t`` with the held command, its clipped linear part). Every
        cache is keyed by what it holds: a step whose command falls in a class finds them,
        any other step builds as before. The first calls for a parameter set only sample the
        reachable orders (:func:`.speculation.sample_orders`, the order table's first
        directions, then :func:`.speculation.sample_turns`, ~6 ms); then every call records
        one batch of the rest of the swing-order table (:func:`..swing_order.sample_table`)
        before the classes, until it is complete: it spares a new walking direction in a step
        the order's evaluation (~0.5-1 ms; the classes alone left no time for it, issue 20's
        held walks); turning, the turn-in-place orders of the held rate and its opposite are
        evaluated first (:func:`.speculation.warm_turn_orders`, memoised); the time left after
        the classes records more of the table. Returns the structures built."""
        t_end = time.thread_time() + SPECULATION_BUDGET
        for solver in self.solvers.values():  # the last call's classes were for its own step
            solver.structures.drop_speculated()
        if not sample_orders(self.params, t_end) or not sample_turns(self.params, t_end):
            return 0  # the first periods: the orders only
        sample_table(self.params, 0.0)  # one batch of the table's rest, until it is complete
        if turning:
            warm_turn_orders(held[0])
        built, later = 0, []
        starts = set() if turning else turn_starts(*held)  # turning data kept for these only
        for cls in turn_classes(*held, turning):
            got = self._speculate_class(class_gait(gait, t, cls), t, partitions, turning, t_end)
            built += got[0]
            later += got[1] if cls in starts else []
            if time.thread_time() > t_end:
                return built
        for solver, st, phase, template in later:  # not turning now: for a turn started next
            solver.turn_data(st, phase, template)
            if time.thread_time() > t_end:
                return built
        sample_table(self.params, t_end, at_least_one=False)
        return built

    def _speculate_class(
        self, g: CrawlGait, t: float, partitions, turning: bool, t_end: float
    ) -> tuple:
        """(structures built, [(solver, structure, phase, template)] whose turning data are
        left) of the class gait ``g`` at ``t`` in each of ``partitions`` (:meth:`speculate`).
        The budget is checked inside the class too (before a second partition and before the
        turning data, thread CPU time ``t_end``): under ``adaptive_rule="cost"`` a class is two
        structures, their maps and turning data, up to ~7 ms, which a check between classes
        only let run over the budget (issue 20)."""
        cost_rule = self.params.partition == "adaptive" and self.params.adaptive_rule == "cost"
        built, later, four = 0, [], None
        for i, part in enumerate(partitions):
            if i and time.thread_time() > t_end:
                break
            solver = self.solvers.get(part)
            if solver is None:
                solver = self.solvers[part] = CachedQPSolver(
                    self.params, self.maps, self.cache_size
                )
            phase, key, template, _ = self.phases.speculate(g, t, part)
            if i == 0:
                four = bool(phase.stance[:2].all())
            elif cost_rule and not four:
                continue  # the cost rule compares partitions in four-stance knots only
            st, new = solver.structures.speculate(phase, key)
            solver.structures.note_speculated_template(key, st, template)
            solver._template_maps(st, phase, template)
            built += new
            if not turning:
                later.append((solver, st, phase, template))
            elif time.thread_time() <= t_end:
                solver.turn_data(st, phase, template)
        return built, later

    def ahead(
        self, gait: CrawlGait, t: float, v: np.ndarray, partition: str, wz: float | None = None
    ) -> GaitPhase:
        """The phase an iteration at ``t`` with reference ``v`` (and yaw rate ``wz``, None: the
        gait's) will meet (idle time: built from a copy of ``gait`` as :meth:`prefetch` does;
        kept for it and for that step)."""
        v = np.asarray(v, dtype=float)
        return self._ahead_phase(_gait_ahead(gait, t, v, wz), t, v, partition)[0]

    def _ahead_phase(self, g: CrawlGait, t: float, v: np.ndarray, partition: str) -> tuple:
        key = _gait_key(g, t, v, partition)
        got = self._ahead.get(partition)
        if got is None or got[0] != key:
            got = self._ahead[partition] = (key, self.phases.build(g, t, v, partition))
        return got[1]

    def _phase_of(self, gait: CrawlGait, t: float, v: np.ndarray, partition: str) -> tuple:
        """The phase cache's answer for this iteration: the one :meth:`prefetch` built if the
        gait is in the state it predicted (same slots decided, same reference), else built."""
        got = self._ahead.get(partition)
        if got is not None and got[0] == _gait_key(gait, t, v, partition):
            self.phases.hits += 1
            return got[1]
        return self.phases.build(gait, t, v, partition)

    @property
    def last_qp(self) -> QP | None:
        """The QP of the last iteration (assembled on demand from the cached data)."""
        if self.disabled:
            return self.reference.last_qp
        if self._qp is None and self.current is not None and self.current.last is not None:
            self._qp = self.current.assemble_qp()
        return self._qp

    @last_qp.setter
    def last_qp(self, qp: QP | None) -> None:
        self._qp = qp

    def phase(self, gait: CrawlGait, t: float, v: np.ndarray, partition: str) -> GaitPhase:
        if self.disabled:
            return self.reference.phase(gait, t, v, partition)
        return self._memo.get(gait, t, v, partition)[0]

    def cost_ahead(self, gait, t, partition, x, v, feet, heading=None) -> float | None:
        """The global cost of the plan :meth:`plan` would return for these arguments, from the
        solve ahead of :meth:`prefetch` without solving
        (:meth:`.cached.CachedQPSolver.cost_ahead`), or None (not prepared, or its working set
        is not the optimum at ``x``)."""
        solver = None if self.disabled else self.solvers.get(partition)
        if solver is None:
            return None
        phase, key, template = self._memo.get(gait, t, v, partition)
        return solver.cost_ahead(phase, key, template, x, v, feet, heading)

    def save(self) -> tuple:
        """What :meth:`restore` needs to make the last plan's QP the current one again."""
        return self._qp, self.qp_size, self.current, self.reference.save()

    def restore(self, state: tuple) -> None:
        self._qp, self.qp_size, self.current, ref = state
        self.reference.restore(ref)

    def plan(
        self, gait, t, partition, x, v, feet, iteration: int, t_start: float, heading=None
    ) -> Plan:
        """The plan of this iteration (see the module docstring); ``heading``: a turning heading
        plan (the rotated terms of ``build_qp``, :mod:`.structure`)."""
        args = (gait, t, partition, x, v, feet, iteration, t_start, heading)
        if self.disabled:
            return self.reference.plan(*args)
        if partition not in self.solvers:  # one warm start per partition
            self.solvers[partition] = CachedQPSolver(self.params, self.maps, self.cache_size)
        self.current = self.solvers[partition]
        phase, key, template = self._memo.take(gait, t, v, partition)
        self.current.structures.meet(key, template)  # speculation's map of it is kept
        try:
            res = self.current.solve(
                phase, key, x, v, feet, iteration, t_start, template=template, heading=heading
            )
        except np.linalg.LinAlgError as exc:
            self._unavailable(exc)
            return self.reference.plan(*args)
        except InfeasibleQPError as exc:
            return self._recover(phase, x, v, feet, iteration, t_start, exc, heading)
        c = self.current
        self.qp_size = (c.n, 2 * c.m - c.n_pt, 6)
        self._qp = None
        return make_plan(
            res.x,
            self.maps,
            phase,
            feet,
            v,
            solver="daqp-fast",
            status=res.status,
            iterations=res.iterations,
            setup_time=res.setup_time,
            solve_time=res.solve_time,
            objective=res.objective,
        )

    def _recover(self, phase, x, v, feet, iteration, t_start, exc, heading=None) -> Plan:
        """Rare: the soft QP of the reference builder, on the cached phase."""
        if self.params.recovery != "soft":
            raise exc
        qp = build_qp(self.params, phase, x, v, feet, self.maps, heading)
        sres, slack = self.reference.recover(qp, exc, iteration)
        self.qp_size = (qp.n_variables, qp.n_inequalities, qp.n_equalities)
        self._qp = qp
        setup = time.perf_counter() - t_start - sres.solve_time
        return self.reference.plan_of(qp, sres, phase, feet, v, setup, True, slack)

    def _unavailable(self, exc: Exception) -> None:
        """The reduction needs a positive-definite Hessian; some zero weights (``w_zmp_aux``,
        ``w_foot_reg``) leave it only semidefinite. Not required: warn once and continue on the
        reference strategy (which solves the semidefinite QP); required: ParameterError."""
        p = self.params
        zero = [name for name in ("w_zmp_aux", "w_foot_reg") if getattr(p, name) == 0]
        what = f"with {', '.join(f'{n}=0' for n in zero)}" if zero else "with these weights"
        msg = f"the fast path needs a positive-definite QP Hessian; {what} it is singular ({exc})"
        if self.required:
            raise ParameterError(
                f"{msg}: make those weights > 0 or use fast=False (the reference path)"
            ) from None
        warnings.warn(f"{msg}; continuing on the reference path (fast=False)", stacklevel=4)
        self.disabled = True
