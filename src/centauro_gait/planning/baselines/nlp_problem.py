"""The exact non-convex problem of the NLP baseline (solved by :mod:`.nlp`): CoM jerks and
footholds with the bilinear polygon constraint (12).

Section 3 of the report: optimising the footholds P inside (12) makes the constraint
bilinear (quadratic, non-convex); the report replaces it by the auxiliary-biped QP. This
module solves the original problem directly with a local NLP solver, as a baseline:

    min_{U, P}  J(U, P)                                   common objective (23)-(25), (24)
                                                          with lead, of :mod:`.global_problem`
    s.t.  c_{k,e}(U, P) = -[(p_j - p_i) × (z_k(U) - p_i)]_z ≥ 0     (12), k = 1..M,
                                   e = (i, j(i)) every edge of the clockwise polygon of
                                   the stance legs at knot k (a triangle in three-stance)
          Δp_min ≤ p_i - p_j(i) ≤ Δp_max                    (26), the joint QP's rows

with z_k(U) = Zx_k + Zu_k U (10) and p_i either a current foothold (data) or a predicted
one (variable), as given by :attr:`GaitPhase.foothold`. Decision variables: the global
jerks U (2M) and the predicted footholds P (8 M_P), 56 with Table 1; no auxiliary systems.

Two supports (``support``):

* ``"point"`` (default): (12) on the point contacts, the problem the report writes down;
* ``"square"``: the hull of the δp-squares of the stance feet, the support the joint QP's
  auxiliary ZMPs live in. Exact through 2M extra variables e_k ∈ [-δp/2, δp/2]: the
  shifted ZMP z_k - e_k must satisfy (12), i.e. z_k ∈ polygon ⊕ square (Minkowski sum).
  The joint QP's feasible set (global U, P) is a subset of this one (DESIGN.md: the global
  ZMP of the decomposition can leave the point polygon by up to δ/√2, never the square hull).

Solved by ``scipy.optimize.minimize`` with ``method="SLSQP"`` (default) or
``"trust-constr"``, with the analytic gradient of J and analytic Jacobians of c (bilinear:
∂c/∂z = (d_y, -d_x), ∂c/∂p_j = (-w_y, w_x), ∂c/∂p_i = (w_y - d_y, d_x - w_x) with
d = p_j - p_i, w = z - p_i). trust-constr uses the exact Hessian H of J and a BFGS
approximation of the constraint curvature.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
from scipy.optimize import BFGS, Bounds, LinearConstraint, NonlinearConstraint, minimize

from ...exceptions import ParameterError
from .global_problem import (
    GlobalProblem,
    heuristic_footholds,
    support_edges,
)

METHODS = ("SLSQP", "trust-constr")
SUPPORTS = ("point", "square")

#: Largest constraint violation (m) of an accepted NLP solution.
NLP_VIOLATION_TOL = 1e-6

#: Default solver options per method.
NLP_OPTIONS: dict[str, dict] = {
    "SLSQP": {"maxiter": 500, "ftol": 1e-10},
    "trust-constr": {"maxiter": 3000, "gtol": 1e-9, "xtol": 1e-12},
}

#: Standard deviation of random initial jerks (m/s³) and half-width of the random box
#: around the heuristic footholds (m) used by :func:`random_guess`.
RANDOM_JERK_STD = 2.0
RANDOM_FOOT_HALF_WIDTH = 0.15


@dataclass
class NLPResult:
    """Outcome of one NLP solve (never raises; see :meth:`NLPPlanner.step` for that)."""

    w: np.ndarray
    success: bool
    status: str
    iterations: int
    solve_time: float
    cost: float
    zmp_violation: float
    footspan_violation: float
    method: str

    @property
    def violation(self) -> float:
        return max(self.zmp_violation, self.footspan_violation)

    @property
    def ok(self) -> bool:
        """Converged and feasible to :data:`NLP_VIOLATION_TOL`."""
        return self.success and self.violation <= NLP_VIOLATION_TOL


class NLPProblem:
    """The non-convex problem of one MPC instance (module docstring).

    Variables ``w = [U (2M), P (8 M_P)]`` (+ ``E (2M)`` for the square support).
    """

    def __init__(self, problem: GlobalProblem, support: str = "point"):
        if support not in SUPPORTS:
            raise ParameterError(f"support must be one of {SUPPORTS}, got {support!r}")
        self.problem = problem
        self.support = support
        p = problem.params
        self.M, self.M_P = p.M, p.M_P
        self.n_U, self.n_P = problem.n_U, problem.n_P
        self.n_E = 2 * p.M if support == "square" else 0
        self.n = self.n_U + self.n_P + self.n_E
        rows, self.Zx_r, self.Zu_r = self._support_rows(problem, support)
        r = np.array(rows, dtype=int).reshape(-1, 5)
        self.knot, self.leg_i, self.idx_i, self.leg_j, self.idx_j = r.T
        self.n_rows = len(rows)
        self.col_i = self.n_U + 2 * (self.leg_i * self.M_P + self.idx_i - 1)
        self.col_j = self.n_U + 2 * (self.leg_j * self.M_P + self.idx_j - 1)
        self.var_i, self.var_j = self.idx_i > 0, self.idx_j > 0
        # footspan (26) as one-sided rows A w ≥ b
        Cf = np.zeros((problem.fs_C.shape[0], self.n))
        Cf[:, self.n_U : self.n_U + self.n_P] = problem.fs_C
        lo, hi = np.isfinite(problem.fs_l), np.isfinite(problem.fs_u)
        self.fs_A = np.vstack([Cf[lo], -Cf[hi]])
        self.fs_b = np.concatenate([problem.fs_l[lo], -problem.fs_u[hi]])
        half = 0.5 * np.asarray(p.delta_p)
        self.e_bound = np.tile(half, p.M)

    @staticmethod
    def _support_rows(problem: GlobalProblem, support: str):
        """Edges (k, i, idx_i, j, idx_j) of (12) and the ZMP maps (Zx (R, 2), Zu (R, 2, 2M)) of
        each row: at every knot, and (``support="point"``, ``zmp_between_knots``) at the Bézier
        points of every interval with the legs standing over it, as the joint QP's rows."""
        ph, p = problem.phase, problem.params
        rows, zx, zu = [], [], []
        for k in range(1, p.M + 1):
            for i, j in support_edges(ph.stance[k]):
                rows.append((k, i, int(ph.foothold[k, i]), j, int(ph.foothold[k, j])))
                zx.append(problem.Zx[k])
                zu.append(problem.Zu[k])
            legs = ph.interval_stance[k - 1]
            if support != "point" or not p.zmp_between_knots or legs.sum() < 3:
                continue
            for q in range(3):
                for i, j in support_edges(legs):
                    rows.append((k, i, int(ph.foothold[k - 1, i]), j, int(ph.foothold[k - 1, j])))
                    zx.append(problem.Bx[k - 1, q])
                    zu.append(problem.Bu[k - 1, q])
        return rows, np.array(zx).reshape(-1, 2), np.array(zu).reshape(-1, 2, problem.n_U)

    # ----------------------------------------------------------------- pieces
    def split(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        a, b = self.n_U, self.n_U + self.n_P
        return w[:a], w[a:b], w[b : self.n]

    def global_w(self, w: np.ndarray) -> np.ndarray:
        """[U; P] of ``w`` (drops the square offsets E)."""
        return np.asarray(w[: self.n_U + self.n_P], dtype=float)

    def _geometry(self, w: np.ndarray):
        U, P, E = self.split(np.asarray(w, dtype=float))
        F = self.problem.footholds(P)
        z = self.Zx_r + self.Zu_r @ U
        if self.n_E:
            z = z - E.reshape(self.M, 2)[self.knot - 1]
        pi = F[self.leg_i, self.idx_i]
        pj = F[self.leg_j, self.idx_j]
        return z, pi, pj - pi, z - pi

    # --------------------------------------------------------------- functions
    def objective(self, w: np.ndarray) -> tuple[float, np.ndarray]:
        """(J, ∇J) at ``w``."""
        grad = np.zeros(self.n)
        grad[: self.n_U + self.n_P] = self.problem.gradient(w)
        return self.problem.cost(w), grad

    def constraints(self, w: np.ndarray) -> np.ndarray:
        """c (R,) of (12), ≥ 0 when satisfied (units m²: edge length × distance)."""
        _, _, d, wv = self._geometry(w)
        return -(d[:, 0] * wv[:, 1] - d[:, 1] * wv[:, 0])

    def jacobian(self, w: np.ndarray) -> np.ndarray:
        """∂c/∂w (R, n), analytic."""
        _, _, d, wv = self._geometry(w)
        J = np.zeros((self.n_rows, self.n))
        dz = np.stack([d[:, 1], -d[:, 0]], axis=1)
        J[:, : self.n_U] = np.einsum("ri,rin->rn", dz, self.Zu_r)
        if self.n_E:
            cols = self.n_U + self.n_P + 2 * (self.knot - 1)
            rr = np.arange(self.n_rows)
            J[rr, cols] = -dz[:, 0]
            J[rr, cols + 1] = -dz[:, 1]
        dpj = np.stack([-wv[:, 1], wv[:, 0]], axis=1)
        dpi = np.stack([wv[:, 1] - d[:, 1], d[:, 0] - wv[:, 0]], axis=1)
        for var, cols, val in ((self.var_i, self.col_i, dpi), (self.var_j, self.col_j, dpj)):
            rr = np.flatnonzero(var)
            np.add.at(J, (rr, cols[var]), val[var, 0])
            np.add.at(J, (rr, cols[var] + 1), val[var, 1])
        return J

    def zmp_violation(self, w: np.ndarray) -> float:
        """Largest distance (m) of a (shifted) ZMP outside its polygon edge (0 if inside)."""
        _, _, d, _ = self._geometry(w)
        dist = -self.constraints(w) / np.linalg.norm(d, axis=1)
        viol = max(0.0, float(dist.max(initial=0.0)))
        if self.n_E:
            _, _, E = self.split(w)
            viol = max(viol, float((np.abs(E) - self.e_bound).max(initial=0.0)))
        return viol

    def footspan_violation(self, w: np.ndarray) -> float:
        return max(0.0, float((self.fs_b - self.fs_A @ w).max(initial=0.0)))

    # ---------------------------------------------------------------- guesses
    def heuristic_guess(self) -> np.ndarray:
        """U = 0, P from :func:`~.global_problem.heuristic_footholds`, E = 0."""
        pb = self.problem
        P = heuristic_footholds(pb.params, pb.phase, pb.x0[0:2], pb.v_ref, pb.feet)
        return np.concatenate([np.zeros(self.n_U), P.reshape(-1), np.zeros(self.n_E)])

    def from_global(self, w_global: np.ndarray) -> np.ndarray:
        """A full vector from a global [U; P] (e.g. the joint QP's), with the best E.

        For the square support, E is the offset of each z_k from its projection on the
        point polygon, clipped to the square: zero where z_k is inside.
        """
        w = np.concatenate([np.asarray(w_global, dtype=float), np.zeros(self.n_E)])
        if self.n_E:
            U, P, _ = self.split(w)
            Z = self.problem.zmp(U)
            E = np.zeros((self.M, 2))
            for k in range(1, self.M + 1):
                pts = self.problem.stance_feet(k, P)
                E[k - 1] = np.clip(
                    Z[k] - _project_polygon(Z[k], pts),
                    -0.5 * np.asarray(self.problem.params.delta_p),
                    0.5 * np.asarray(self.problem.params.delta_p),
                )
            w[self.n_U + self.n_P :] = E.reshape(-1)
        return w

    # ------------------------------------------------------------------ solve
    def scaling(self) -> np.ndarray:
        """T (n, n) of the preconditioned variables y = T⁻¹ w (see :meth:`solve`)."""
        k = self.n_U + self.n_P
        T = np.zeros((self.n, self.n))
        R = np.linalg.cholesky(self.problem.H).T  # H = RᵀR
        T[:k, :k] = np.linalg.inv(R)
        if self.n_E:
            T[k:, k:] = np.diag(self.e_bound)
        return T

    def solve(
        self,
        w0: np.ndarray,
        method: str = "SLSQP",
        options: dict | None = None,
        precondition: bool = True,
    ) -> NLPResult:
        """Local solve from ``w0`` with scipy.optimize.minimize (never raises on failure).

        With ``precondition`` (default) the solver works on y = T⁻¹ w where T = R⁻¹ and
        H = RᵀR is the Cholesky factor of the objective Hessian: a change of variables that
        changes neither the problem nor its minima, only the solver's path and speed.
        """
        if method not in METHODS:
            raise ParameterError(f"method must be one of {METHODS}, got {method!r}")
        opts = {**NLP_OPTIONS[method], **(options or {})}
        w0 = np.asarray(w0, dtype=float)
        if w0.shape != (self.n,):
            raise ParameterError(f"w0 must have shape ({self.n},), got {w0.shape}")
        lb = np.full(self.n, -np.inf)
        ub = np.full(self.n, np.inf)
        if self.n_E:
            lb[self.n_U + self.n_P :] = -self.e_bound
            ub[self.n_U + self.n_P :] = self.e_bound
        t0 = time.perf_counter()
        # w = T y: T = R⁻¹ with H = RᵀR on [U; P] (the objective Hessian becomes the identity,
        # which is SLSQP's initial quasi-Newton matrix), T = diag(δp/2) on E; or T = I.
        T = self.scaling() if precondition else np.eye(self.n)
        Ti = np.linalg.inv(T)
        k = self.n_U + self.n_P
        lb[k:] = lb[k:] / np.diag(T)[k:]  # T is block diagonal, diagonal on E
        ub[k:] = ub[k:] / np.diag(T)[k:]

        def fun(y):
            f, gr = self.objective(T @ y)
            return f, T.T @ gr

        def con(y):
            return self.constraints(T @ y)

        def jac(y):
            return self.jacobian(T @ y) @ T

        A_fs = self.fs_A @ T
        y0 = Ti @ w0
        bounds = Bounds(lb, ub) if self.n_E else None
        if method == "SLSQP":
            cons = [
                {"type": "ineq", "fun": con, "jac": jac},
                {"type": "ineq", "fun": lambda y: A_fs @ y - self.fs_b, "jac": lambda y: A_fs},
            ]
            res = minimize(
                fun, y0, jac=True, method="SLSQP", bounds=bounds, constraints=cons, options=opts
            )
        else:
            H = np.zeros((self.n, self.n))
            H[:k, :k] = self.problem.H
            Hy = T.T @ H @ T
            cons = [
                NonlinearConstraint(con, 0.0, np.inf, jac=jac, hess=BFGS()),
                LinearConstraint(A_fs, self.fs_b, np.inf),
            ]
            res = minimize(
                fun,
                y0,
                jac=True,
                hess=lambda y: Hy,
                method="trust-constr",
                constraints=cons,
                bounds=bounds,
                options=opts,
            )
        iters = int(res.get("nit", 0))
        elapsed = time.perf_counter() - t0
        w = T @ np.asarray(res.x, dtype=float)
        finite = bool(np.all(np.isfinite(w)))
        return NLPResult(
            w=w,
            success=bool(res.success) and finite,
            status=str(res.message),
            iterations=iters,
            solve_time=elapsed,
            cost=self.problem.cost(w) if finite else np.inf,
            zmp_violation=self.zmp_violation(w) if finite else np.inf,
            footspan_violation=self.footspan_violation(w) if finite else np.inf,
            method=method,
        )


def _project_polygon(z: np.ndarray, pts: np.ndarray) -> np.ndarray:
    """Closest point to ``z`` of the convex polygon with clockwise vertices ``pts``."""
    n = len(pts)
    inside = True
    for e in range(n):
        a, b = pts[e], pts[(e + 1) % n]
        d = b - a
        if d[0] * (z[1] - a[1]) - d[1] * (z[0] - a[0]) > 0:
            inside = False
    if inside:
        return z.copy()
    best, best_d = z, np.inf
    for e in range(n):
        a, b = pts[e], pts[(e + 1) % n]
        d = b - a
        s = np.clip((z - a) @ d / (d @ d), 0.0, 1.0)
        q = a + s * d
        if np.linalg.norm(z - q) < best_d:
            best, best_d = q, np.linalg.norm(z - q)
    return best


def random_guess(
    nlp: NLPProblem,
    rng: np.random.Generator,
    jerk_std: float = RANDOM_JERK_STD,
    foot_half_width: float = RANDOM_FOOT_HALF_WIDTH,
) -> np.ndarray:
    """A random initial point for the local-minima study.

    U ~ N(0, jerk_std²) per component (m/s³), P uniform in a ±foot_half_width box (m)
    around the heuristic footholds, E uniform in its square. Not feasible in general.
    """
    w = nlp.heuristic_guess()
    w[: nlp.n_U] = rng.normal(0.0, jerk_std, nlp.n_U)
    sl = slice(nlp.n_U, nlp.n_U + nlp.n_P)
    w[sl] += rng.uniform(-foot_half_width, foot_half_width, nlp.n_P)
    if nlp.n_E:
        w[nlp.n_U + nlp.n_P :] = rng.uniform(-nlp.e_bound, nlp.e_bound)
    return w


def shifted_guess(
    prev: NLPProblem | None, w_prev: np.ndarray | None, nlp: NLPProblem
) -> np.ndarray:
    """Warm start of ``nlp`` from the previous instance's solution, shifted by one knot.

    Jerks and square offsets move one knot earlier (the last one repeated); a predicted
    foothold keeps the previous value of the foothold with the same touchdown time; the
    others (new in the lookahead) and everything at the first iteration come from
    :meth:`NLPProblem.heuristic_guess`.
    """
    w = nlp.heuristic_guess()
    if prev is None or w_prev is None or not np.all(np.isfinite(w_prev)):
        return w
    U0, P0, E0 = prev.split(w_prev)
    w[: nlp.n_U] = np.concatenate([U0[2:], U0[-2:]])
    P = w[nlp.n_U : nlp.n_U + nlp.n_P].reshape(4, nlp.M_P, 2)
    P_old = P0.reshape(4, prev.M_P, 2)
    td_old, td_new = prev.problem.phase.touchdown, nlp.problem.phase.touchdown
    for j in range(4):
        for i in range(nlp.M_P):
            if not np.isfinite(td_new[j, i]):
                continue
            match = np.flatnonzero(np.abs(td_old[j] - td_new[j, i]) < 1e-6)
            if match.size:
                P[j, i] = P_old[j, match[0]]
    w[nlp.n_U : nlp.n_U + nlp.n_P] = P.reshape(-1)
    if nlp.n_E and E0.size == nlp.n_E:
        w[nlp.n_U + nlp.n_P :] = np.concatenate([E0[2:], E0[-2:]])
    return w
