"""Fixed-footstep linear MPC (eq. 13): footholds from a heuristic, only the CoM jerks optimised.

The baseline the report's conclusion argues against ("enforcing the ZMP to always lie inside
the pre-planned supports could require excessive CoM motions, or be unfeasible").

Footstep heuristic (documented choice, the reference-path rule of the brief): the
predicted foothold i ≥ 1 of leg j lands at

    p_{j,i} = c_0 + v_ref · τ_walk(t_0, t_mid(j, i)) + p̄_j,

where c_0 is the measured CoM at knot 0, t_mid(j, i) the expected mid-stance time of that
foothold (:attr:`GaitPhase.mid_stance`), τ_walk the time spent in walking slots in between
(:meth:`GaitPhase.walk_time`) and p̄_j the nominal offset of (24)
(:attr:`Params.nominal_offsets`). It is the target of the joint QP's (24) with lead, with
the CoM there replaced by the reference CoM path from the current CoM. A foothold whose
mid-stance is unknown (beyond the lookahead) is put one stride v_ref·T ahead of the
previous one (the target of the joint QP's foothold regularisation). The heuristic is
re-evaluated at every iteration until the leg touches down; then it is frozen, as in
:mod:`centauro_gait.planning.mpc`.

QP in U ∈ R^{2M} only:

    min_U  J([U; P_heur])                      (common objective of :mod:`.global_problem`,
                                                 i.e. the joint QP's costs; the P-only terms
                                                 are constants)
    s.t.   n̂_e · (z_k(U) - p_i) ≤ 0            for every edge e = (i, j(i)) of the clockwise
                                                 support polygon of the stance feet at knot k,
                                                 k = 1..M (eq. 12, normalised: n̂_e is the
                                                 outward unit normal of p_j - p_i)

With ``zmp_model="swing_legs"`` the rows keep the ZMP shifted by the swinging legs' d inside,
n̂_e · (z_k(U) + d_k - p_i) ≤ 0 (only the bounds move, the shift of the joint QP's point-polygon
rows: :func:`~centauro_gait.planning.multibody.polygon_shift`, the same predicted swing).

The footholds being data, (12) is linear in U. The polygon is the one of the point contacts
(the physical support of Centauro's wheels, footnote 1 of the report), a triangle in
three-stance. The row structure is fixed: 4 rows per knot, the fourth with an infinite bound
in three-stance. If the footholds in leg order were not convex, the edge rows would describe
a subset of their hull (conservative). The footspan (26) does not enter: the footholds are
not decision variables (:func:`heuristic_footholds` keeps the nominal stance shape).
"""

from __future__ import annotations

import time

import numpy as np

from ..multibody import polygon_shift
from ..params import Params
from ..phase import build_phase
from ..plan import Plan
from ..qp.point_polygon import polygon_halfplanes
from ..qp.problem import QP
from ..solve.backends import DEFAULT_SOLVER, resolve_solver, solve
from .global_problem import (
    BaselinePlanner,
    GlobalProblem,
    build_global_problem,
    heuristic_footholds,
    plan_from_global,
    support_edges,
)


def support_rows_fixed(problem: GlobalProblem, P: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(C (16M, 2M), u (16M,)) with C U ≤ u: eq. (12) with the footholds as data.

    At every knot k = 1..M (4 rows), and, with ``zmp_between_knots``, on every interval through
    the Bézier points of the cubic ZMP (3 × 4 rows), with the legs standing over the whole
    interval (``GaitPhase.interval_stance``), as the joint QP's point-polygon rows do. With
    ``zmp_model="swing_legs"`` every bound is lowered by n̂_e · d at its point (module docstring).
    """
    p, ph = problem.params, problem.phase
    M, n_U = p.M, problem.n_U
    F = problem.footholds(P)
    shift = polygon_shift(p, ph, problem.x0, problem.v_ref, problem.feet)  # (M, 4, 2) or None
    d = np.zeros((M, 4, 2)) if shift is None else shift
    C = np.zeros((M, 4, 4, n_U))  # [knot, point (knot, P1, P2, P3), edge, U]
    u = np.full((M, 4, 4), np.inf)
    for k in range(1, M + 1):
        for e, (i, j) in enumerate(support_edges(ph.stance[k])):
            pi = F[i, ph.foothold[k, i]]
            pj = F[j, ph.foothold[k, j]]
            edge = pj - pi
            nrm = np.array([-edge[1], edge[0]]) / np.linalg.norm(edge)
            C[k - 1, 0, e] = nrm @ problem.Zu[k]
            u[k - 1, 0, e] = nrm @ (pi - problem.Zx[k] - d[k - 1, 0])
        legs = np.flatnonzero(ph.interval_stance[k - 1])
        if p.zmp_between_knots and len(legs) >= 3:
            N, dist = polygon_halfplanes(F[legs, ph.foothold[k - 1, legs]], 0.0)
            ne = len(dist)
            C[k - 1, 1:, :ne] = np.einsum("ea,qan->qen", N, problem.Bu[k - 1])
            u[k - 1, 1:, :ne] = dist[None, :] - (problem.Bx[k - 1] + d[k - 1, 1:]) @ N.T
    return C.reshape(16 * M, n_U), u.reshape(16 * M)


def build_fixed_qp(problem: GlobalProblem, P: np.ndarray) -> QP:
    """The fixed-footstep QP (13) in U for footholds ``P`` (8 M_P,), as a :class:`QP`."""
    n_U = problem.n_U
    H = problem.H[:n_U, :n_U]
    g = problem.g[:n_U] + problem.H[:n_U, n_U:] @ P
    C, u = support_rows_fixed(problem, P)
    return QP(
        H=H,
        g=g,
        C=C,
        l=np.full(u.shape, -np.inf),
        u=u,
        A=np.zeros((0, n_U)),
        b=np.zeros(0),
        layout=None,  # not the joint layout: the vector is U alone
        families={"zmp": slice(0, C.shape[0])},
    )


class FixedFootstepMPC(BaselinePlanner):
    """Fixed-footstep linear MPC with the heuristic footholds (module docstring).

    Args:
        params: Planner parameters (same weights and gait as the joint QP).
        solver: qpsolvers backend name, as for :class:`~centauro_gait.planning.mpc.WalkingMPC`.
        com: Initial planar CoM position (m), as for ``WalkingMPC``.
        feet: (4, 2) initial footholds (m), as for ``WalkingMPC``.
    """

    name = "fixed"

    def __init__(
        self,
        params: Params | None = None,
        solver: str = DEFAULT_SOLVER,
        com: np.ndarray | tuple[float, float] = (0.0, 0.0),
        feet: np.ndarray | None = None,
    ):
        super().__init__(params, com, feet)
        resolve_solver(solver)
        self.solver = solver
        self.last_problem: GlobalProblem | None = None
        self.last_qp: QP | None = None

    def step(
        self,
        x: np.ndarray,
        v_ref: np.ndarray,
        *,
        t: float | None = None,
        contacts: np.ndarray | None = None,
        footholds: np.ndarray | None = None,
    ) -> Plan:
        """Plan from measured state ``x`` (6,) and velocity reference ``v_ref`` (2,); the measured
        time ``t``, ``contacts`` and ``footholds`` as for
        :meth:`~centauro_gait.planning.mpc.WalkingMPC.step` (:mod:`..realtime`)."""
        x, v, t_start = self._prepare(x, v_ref, t, contacts, footholds)
        phase = build_phase(self.gait, self.t, v)
        problem = build_global_problem(self.params, phase, x, v, self.feet, self.maps)
        P = heuristic_footholds(self.params, phase, x[0:2], v, self.feet).reshape(-1)
        qp = build_fixed_qp(problem, P)
        setup = time.perf_counter() - t_start
        self.qp_size = (qp.n_variables, qp.C.shape[0], 0)
        self.last_problem, self.last_qp = problem, qp
        res = solve(qp, self.solver, iteration=self.k)
        w = np.concatenate([res.x, P])
        plan = plan_from_global(
            problem,
            w,
            solver=res.solver,
            status=res.status,
            iterations=res.iterations,
            setup_time=setup,
            solve_time=res.solve_time,
            objective=problem.cost(w),
        )
        return self._finish(plan)
