"""The planning problem in global variables, shared by the joint QP and its two baselines.

The baselines (:mod:`.fixed_footsteps`, :mod:`.nlp`) must optimise *the same* objective as the
joint QP of :mod:`centauro_gait.planning.qp`, without its
auxiliary systems. Their decision vector is the global one::

    w = [U (2M), P (8 M_P)]

with U = [u_0; ...; u_{M-1}] the global CoM jerks (11) and P the predicted footholds in
the QP's order (leg-major, then foothold index 1..M_P, then x, y).

The objective is *derived from* :func:`~centauro_gait.planning.qp.build.build_qp`, not
re-written: build the QP with the auxiliary weights ``w_zmp_aux`` and ``w_aux_jerk`` set to
zero, so that only the global terms (23) J_vel, (24) J_footstep with lead, (25) J_acc and
J_jerk, the foothold regularisation and the terminal cost remain, and pull it back through the
affine map

    v(w) = [x_0; x_0; U; U; P]      (x_A0 = x_B0 = x_0 satisfies (22) for every α)

under which the global state x_k = α x_A,k + (1-α) x_B,k = S_k x_0 + T_k U of (10), so
J(w) = ½ v(w)ᵀ H v(w) + gᵀ v(w) = ½ wᵀ H_w w + g_wᵀ w + const. A joint-QP solution v* maps
to w* = [U(v*); P(v*)] with the global jerk U = α U_A + (1-α) U_B of (15), and the QP and the
baselines are then compared on J. The constant is not known (``build_qp`` drops it); cost
figures use :meth:`GlobalProblem.excess`, the cost above the unconstrained minimum, which
is ≥ 0 and free of the constant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..cart_table import zmp_matrix
from ..params import Params
from ..phase import GaitPhase
from ..plan import Plan
from ..planner import RecedingPlanner
from ..qp.build import build_qp
from ..qp.layout import Maps, build_maps


def objective_params(params: Params) -> Params:
    """``params`` without the auxiliary-system terms (w_zmp_aux = w_aux_jerk = 0)."""
    return params.replace(w_zmp_aux=0.0, w_aux_jerk=0.0)


def heuristic_footholds(
    params: Params, phase: GaitPhase, com: np.ndarray, v_ref: np.ndarray, feet: np.ndarray
) -> np.ndarray:
    """(4, M_P, 2) predicted footholds of the reference-path heuristic (module docstring)."""
    com = np.asarray(com, dtype=float)
    v_ref = np.asarray(v_ref, dtype=float)
    nominal = params.nominal_offsets
    out = np.zeros((4, params.M_P, 2))
    for j in range(4):
        prev = np.asarray(feet[j], dtype=float)
        for i in range(1, params.M_P + 1):
            t_mid = phase.mid_stance[j, i]
            if np.isfinite(t_mid):
                out[j, i - 1] = com + v_ref * phase.walk_time(phase.t0, t_mid) + nominal[j]
            else:
                out[j, i - 1] = prev + v_ref * params.T
            prev = out[j, i - 1]
    return out


def support_edges(stance: np.ndarray) -> list[tuple[int, int]]:
    """Edges (i, j(i)) of the support polygon of one knot, clockwise (report leg order).

    The report labels the legs clockwise from the front left (footnote 2), so the stance
    legs taken in array order and closed cyclically are the clockwise boundary: four edges
    in four-stance, three (a triangle) in three-stance.
    """
    legs = [j for j in range(4) if stance[j]]
    return [(legs[e], legs[(e + 1) % len(legs)]) for e in range(len(legs))]


@dataclass(frozen=True)
class GlobalProblem:
    """One MPC instance in global variables w = [U; P] (see the module docstring).

    Attributes:
        params: Planner parameters (with the auxiliary weights of the caller, unused here).
        phase: Gait phase over the horizon.
        x0: (6,) measured CoM state at knot 0.
        v_ref: (2,) velocity reference (after clipping).
        feet: (4, 2) current footholds (lift-off point of a swinging leg).
        H, g: Objective ½ wᵀ H w + gᵀ w (constant dropped).
        Xx, Xu: Global state prediction x_k = Xx[k] + Xu[k] U, k = 0..M (10).
        Zx, Zu: Global ZMP prediction z_k = Zx[k] + Zu[k] U (eq. 10 with C_zmp corrected).
        Bx, Bu: Bézier points P1, P2, P3 of the global ZMP on each interval [t_k-1, t_k]:
            Bx[k-1, q] + Bu[k-1, q] U (m), the maps of the joint QP's between-knot rows.
        fs_C, fs_l, fs_u: Footspan rows (26) on P with a finite bound: fs_l ≤ fs_C P ≤ fs_u.
        w_unc: Unconstrained minimiser of the objective.
    """

    params: Params
    phase: GaitPhase
    x0: np.ndarray
    v_ref: np.ndarray
    feet: np.ndarray
    H: np.ndarray
    g: np.ndarray
    Xx: np.ndarray
    Xu: np.ndarray
    Zx: np.ndarray
    Zu: np.ndarray
    Bx: np.ndarray
    Bu: np.ndarray
    fs_C: np.ndarray
    fs_l: np.ndarray
    fs_u: np.ndarray
    w_unc: np.ndarray

    @property
    def n_U(self) -> int:
        return 2 * self.params.M

    @property
    def n_P(self) -> int:
        return 8 * self.params.M_P

    @property
    def n(self) -> int:
        return self.n_U + self.n_P

    def split(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(U (2M,), P (8 M_P,)) of ``w``."""
        return w[: self.n_U], w[self.n_U : self.n]

    def cost(self, w: np.ndarray) -> float:
        """J(w) = ½ wᵀ H w + gᵀ w (the common objective, constant dropped)."""
        w = w[: self.n]
        return float(0.5 * w @ self.H @ w + self.g @ w)

    def gradient(self, w: np.ndarray) -> np.ndarray:
        return self.H @ w[: self.n] + self.g

    def excess(self, w: np.ndarray) -> float:
        """J(w) - min_w J: cost above the unconstrained minimum (≥ 0, constant-free)."""
        return self.cost(w) - self.cost(self.w_unc)

    def footholds(self, P: np.ndarray) -> np.ndarray:
        """(4, 1 + M_P, 2) current (index 0) and predicted footholds."""
        out = np.zeros((4, 1 + self.params.M_P, 2))
        out[:, 0] = self.feet
        out[:, 1:] = np.asarray(P, dtype=float).reshape(4, self.params.M_P, 2)
        return out

    def states(self, U: np.ndarray) -> np.ndarray:
        """(M+1, 6) global states under jerks U."""
        return self.Xx + self.Xu @ U

    def zmp(self, U: np.ndarray) -> np.ndarray:
        """(M+1, 2) global ZMPs under jerks U."""
        return self.Zx + self.Zu @ U

    def stance_feet(self, k: int, P: np.ndarray) -> np.ndarray:
        """(n_stance, 2) positions of the stance feet at knot k, report order."""
        F = self.footholds(P)
        legs = np.flatnonzero(self.phase.stance[k])
        return F[legs, self.phase.foothold[k, legs]]

    def zmp_violation(self, w: np.ndarray, inflate: tuple[float, float] = (0.0, 0.0)) -> float:
        """Largest distance (m) of z_k, k = 1..M, outside the support polygon (12).

        ``inflate`` = half side lengths of a square added to every contact (Minkowski sum):
        (0, 0) is the point-contact polygon of (12), δp/2 the report's δp-square hull. The
        polygon is the clockwise one of :func:`support_edges`; its square hull has the edge
        normals of the polygon plus ±e_x, ±e_y.
        """
        U, P = self.split(w)
        Z = self.zmp(U)
        F = self.footholds(P)
        h = np.asarray(inflate, dtype=float)
        worst = 0.0
        for k in range(1, self.params.M + 1):
            legs = np.flatnonzero(self.phase.stance[k])
            pts = F[legs, self.phase.foothold[k, legs]]
            z = Z[k]
            for i, j in support_edges(self.phase.stance[k]):
                pi = F[i, self.phase.foothold[k, i]]
                pj = F[j, self.phase.foothold[k, j]]
                d = pj - pi
                nrm = np.array([-d[1], d[0]]) / np.linalg.norm(d)  # outward for clockwise
                worst = max(worst, float(nrm @ (z - pi) - np.abs(nrm) @ h))
            if h.any():
                worst = max(
                    worst,
                    float(z[0] - pts[:, 0].max() - h[0]),
                    float(pts[:, 0].min() - h[0] - z[0]),
                    float(z[1] - pts[:, 1].max() - h[1]),
                    float(pts[:, 1].min() - h[1] - z[1]),
                )
        return max(worst, 0.0)

    def footspan_violation(self, w: np.ndarray) -> float:
        """Largest violation (m) of the footspan rows (26)."""
        _, P = self.split(w)
        r = self.fs_C @ P
        return float(max(0.0, (self.fs_l - r).max(initial=0.0), (r - self.fs_u).max(initial=0.0)))


def build_global_problem(
    params: Params,
    phase: GaitPhase,
    x0: np.ndarray,
    v_ref: np.ndarray,
    feet: np.ndarray,
    maps: Maps | None = None,
) -> GlobalProblem:
    """The common objective and linear data of one instance (see the module docstring).

    ``maps`` are the prediction maps of ``params`` (they do not depend on the weights).
    """
    p0 = objective_params(params)
    maps = build_maps(p0) if maps is None else maps
    lay = maps.layout
    n_U, n_P = 2 * params.M, 8 * params.M_P
    x0 = np.asarray(x0, dtype=float)
    qp = build_qp(p0, phase, x0, v_ref, feet, maps)
    # v = E w + v0
    E = np.zeros((lay.n, n_U + n_P))
    E[lay.UA, :n_U] = np.eye(n_U)
    E[lay.UB, :n_U] = np.eye(n_U)
    E[lay.P, n_U:] = np.eye(n_P)
    v0 = np.zeros(lay.n)
    v0[lay.xA0] = x0
    v0[lay.xB0] = x0
    H = E.T @ qp.H @ E
    H = 0.5 * (H + H.T)
    g = E.T @ (qp.H @ v0 + qp.g)
    S, T = maps.prediction.S, maps.prediction.T
    Cz = zmp_matrix(params.omega)
    Xx = S @ x0
    Zx = Xx @ Cz.T
    Zu = np.einsum("ij,kjn->kin", Cz, T)
    Bz = maps.Zpoints[:, 1:]  # (M, 3, 2, n) in the joint layout: pulled back through v(w)
    Bx, Bu = Bz @ v0, (Bz @ E)[..., :n_U]
    fs = qp.families["footspan"]
    Cf, lf, uf = qp.C[fs][:, lay.P], qp.l[fs], qp.u[fs]
    if np.abs(qp.C[fs][:, : lay.P.start]).max(initial=0.0) > 0:
        raise RuntimeError("internal: footspan rows depend on more than the footholds")
    fin_l, fin_u = np.isfinite(lf), np.isfinite(uf)
    fs_C = np.vstack([Cf[fin_l | fin_u]])
    fs_l = np.where(fin_l, lf, -np.inf)[fin_l | fin_u]
    fs_u = np.where(fin_u, uf, np.inf)[fin_l | fin_u]
    w_unc = np.linalg.solve(H, -g)
    return GlobalProblem(
        params=params,
        phase=phase,
        x0=x0.copy(),
        v_ref=np.asarray(v_ref, dtype=float).copy(),
        feet=np.asarray(feet, dtype=float).copy(),
        H=H,
        g=g,
        Xx=Xx,
        Xu=T,
        Zx=Zx,
        Zu=Zu,
        Bx=Bx,
        Bu=Bu,
        fs_C=fs_C,
        fs_l=fs_l,
        fs_u=fs_u,
        w_unc=w_unc,
    )


def global_from_qp(v: np.ndarray, maps: Maps) -> np.ndarray:
    """w = [U; P] of a joint-QP decision vector v (global jerk (15), footholds as they are)."""
    return np.concatenate([(maps.U @ v).reshape(-1), v[maps.layout.P]])


def plan_from_global(problem, w: np.ndarray, **info) -> Plan:
    """A :class:`Plan` from a global solution w = [U; P] of ``problem`` (no auxiliary ZMPs).

    ``zmp_A`` and ``zmp_B`` are NaN: the baselines have no auxiliary systems.
    """
    U, P = problem.split(w)
    X = problem.states(U)
    nan = np.full((problem.params.M + 1, 2), np.nan)
    return Plan(
        t=problem.phase.times.copy(),
        com=X[:, 0:2],
        com_vel=X[:, 2:4],
        com_acc=X[:, 4:6],
        zmp=problem.zmp(U),
        zmp_A=nan,
        zmp_B=nan.copy(),
        jerk=U.reshape(-1, 2),
        footholds=problem.footholds(P),
        phase=problem.phase,
        v_ref=problem.v_ref.copy(),
        x=np.asarray(w, dtype=float).copy(),
        **info,
    )


class BaselinePlanner(RecedingPlanner):
    """A baseline planner: receding-horizon bookkeeping on the global objective's maps."""

    #: (variables, one-sided inequalities, equalities) of the last problem (set by ``step``).
    qp_size: tuple[int, int, int] = (0, 0, 0)

    def _make_maps(self):
        return build_maps(objective_params(self.params))
