"""The step's QP solved on the working set of a solve ahead (issue 20: the growth in M).

The prefetch path solves the next step's least-distance QP min ½‖z‖² s.t. lo ≤ A z ≤ hi ahead,
in idle time, at the predicted state (:meth:`.cached.CachedQPSolver._predicted_sense`). Its
working set W (the rows at a bound, and which one) does not depend on the state, and neither
does the Gram matrix A_W A_Wᵀ of its rows: :func:`working_set` factors it then. The step, whose
state moves only the bounds, solves with W as equalities — λ = -(A_W A_Wᵀ)⁻¹ b_W,
z = -A_Wᵀ λ, b_W the active bounds — and :func:`solve_on` accepts z only as a KKT point of the
whole QP: every row within :data:`KKT_PRIMAL_TOL` of its bounds, every multiplier of the
right sign within DAQP's ``dual_tol`` (λ ≥ 0 at an upper bound, ≤ 0 at a lower one). The QP
being strictly convex, that point is its unique optimum, where DAQP ends after one iteration
from W. Otherwise (a push, a touchdown the prediction missed, nearly dependent rows) the
caller solves with DAQP as before. The factorisation, O(|W|² n) with |W| growing faster than
M (18 rows at M = 20, 134 at M = 60 on ``report``), leaves the step for O(|W|² + m n).

**Affine in the state.** The rows and bounds of the prepared QP are fixed and the state b moves
the bounds of the least-distance form affinely (C v = M_z (z - w_z) + M_b b with w_z affine in
b), so the solution on W — λ_W, z, and every row's value C v — is affine in b (about the
predicted state, where it is solved as :func:`solve_on` solves it):
:func:`affine_solution` makes those maps in idle time, after the factor, and
:func:`solve_affine` evaluates them in the step with the same KKT tests as :func:`solve_on`,
in O(m) products with b instead of O(m n). The step's own check of the answer
(:meth:`.cached.CachedQPSolver._checked`) still computes C v from the returned z.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from .prepared import AffineSolution, WorkingSet

#: What DAQP reads as an infinite bound (the cached strategy's bounds are clipped to it).
INF = 1e30
#: Bits of DAQP's ``sense`` array: the row is active; at its lower bound.
ACTIVE, LOWER = 1, 2
#: Largest violation of a row (reduced units) :func:`solve_on` accepts: tighter than DAQP's
#: ``primal_tol``, so that a row the solve ahead left just outside the working set is added by
#: DAQP rather than accepted as nearly satisfied.
KKT_PRIMAL_TOL = 1e-12


def sense_of(lam: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """DAQP ``sense`` of the multipliers ``lam`` (> 0: upper bound active, < 0: lower) of rows
    with bounds ``lo``, ``hi`` (an infinite bound is never active)."""
    sense = ((lam > 0) & (hi < INF)).astype(np.int32)
    sense[(lam < 0) & (lo > -INF)] = ACTIVE | LOWER
    return sense


def sense_by_id(ids: np.ndarray, row_id: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    """DAQP ``sense`` of rows with structural ids ``row_id`` and bounds ``lo``, ``hi`` from a
    ``sense`` per structural id ``ids`` (another structure's rows, the same iteration): a warm
    start across gait structures (a row at an infinite bound is left inactive)."""
    sense = ids[row_id]
    lower = (sense & LOWER) != 0
    sense[(~lower & (hi >= INF)) | (lower & (lo <= -INF))] = 0
    return sense


def working_set(Mz: np.ndarray, sense: np.ndarray, active: int, lower: int) -> WorkingSet | None:
    """The :class:`.prepared.WorkingSet` of the rows of DAQP ``sense`` with the bit ``active``
    (``lower``: at the lower bound; no row: the unconstrained optimum z = 0 is the QP's);
    None: rows not independent enough for a well-conditioned Cholesky factor."""
    rows = np.flatnonzero(sense & active)
    if not len(rows):
        return WorkingSet(rows, np.zeros(0, dtype=bool), np.zeros((0, Mz.shape[1])), np.eye(0))
    A = np.ascontiguousarray(Mz[rows])
    L, info = lapack.dpotrf(A @ A.T, lower=True)
    if info != 0 or not np.all(np.isfinite(L)):
        return None
    d = np.abs(np.diag(L))
    if d.min() <= 1e-8 * d.max():  # nearly dependent rows: left to DAQP
        return None
    return WorkingSet(rows, (sense[rows] & lower) != 0, A, L)


def solve_on(ws: WorkingSet, Mz, dl, du, dual_tol: float) -> tuple | None:
    """(z, exit flag 1, info with the multipliers of every row and 0 iterations) of the QP
    min ½‖z‖² s.t. dl ≤ Mz z ≤ du on the working set ``ws`` when that is its optimum (every
    row within :data:`KKT_PRIMAL_TOL`, every multiplier of its bound's sign within
    ``dual_tol``), else None (module docstring)."""
    bw = np.where(ws.lower, dl[ws.rows], du[ws.rows])
    if np.any(np.abs(bw) >= INF):
        return None
    lam_w, info = lapack.dpotrs(ws.chol, -bw, lower=True) if len(bw) else (bw, 0)
    if info != 0:
        return None
    tol_d = dual_tol
    if np.any(np.where(ws.lower, lam_w > tol_d, lam_w < -tol_d)):
        return None
    z = -(ws.A.T @ lam_w)
    Cz = Mz @ z
    tol_p = KKT_PRIMAL_TOL
    if np.any(Cz < dl - tol_p) or np.any(Cz > du + tol_p):
        return None
    lam = np.zeros(len(dl))
    lam[ws.rows] = lam_w
    return z, 1, {"lam": lam, "iterations": 0}


def affine_solution(ws: WorkingSet, Mz, Mb, Wb, wz0, lo, hi, b0) -> AffineSolution | None:
    """The solution on ``ws`` of the least-distance QP of the rows ``Mz``, ``Mb`` and bounds
    ``lo``, ``hi`` (original units) as an affine function of the state b about the state
    ``b0`` (:class:`.prepared.AffineSolution`), with w_z = ``wz0`` + ``Wb`` b.

    The shifted bounds are l + s(b), s(b) = M_z w_z - M_b b = s(b₀) + G δb with
    G = M_z W_b - M_b and δb = b - b₀; on W, λ_W = -(A_W A_Wᵀ)⁻¹ (l_W + s_W(b)) (l_W the active
    bounds), z = -A_Wᵀ λ_W and C v = M_z z - s(b). The constant terms are the solution at b₀,
    solved as :func:`solve_on` solves it; the terms in δb are small where the state is near
    the prediction, so the step's values have the rounding of a solve at its own state, not
    of a sum of large terms that cancel. None: an active bound is infinite, or the factor
    fails."""
    rows = ws.rows
    bnd = np.where(ws.lower, lo[rows], hi[rows])
    if not np.all(np.abs(bnd) < INF):
        return None
    s0 = Mz @ (wz0 + Wb @ b0) - Mb @ b0
    G = Mz @ Wb
    G -= Mb
    rhs = np.empty((len(rows), 7), order="F")
    rhs[:, 0] = bnd + s0[rows]
    rhs[:, 1:] = G[rows]
    lam, info = lapack.dpotrs(ws.chol, rhs, lower=True) if len(rows) else (rhs, 0)  # -λ_W
    if info != 0:
        return None
    Z = ws.A.T @ lam  # z's maps (z = -A_Wᵀ λ_W = A_Wᵀ (-λ_W))
    C = Mz @ Z
    C[:, 0] -= s0
    C[:, 1:] -= G
    sign = np.where(ws.lower, 1.0, -1.0)
    mu = -sign[:, None] * lam
    return AffineSolution(
        rows, sign, np.array(b0, dtype=float), mu[:, 0].copy(), np.ascontiguousarray(mu[:, 1:]),
        Z[:, 0].copy(), np.ascontiguousarray(Z[:, 1:]),
        C[:, 0].copy(), np.ascontiguousarray(C[:, 1:]),
        lo - KKT_PRIMAL_TOL, hi + KKT_PRIMAL_TOL,
    )  # fmt: skip


def solve_affine(aff: AffineSolution, b: np.ndarray, dual_tol: float) -> tuple | None:
    """:func:`solve_on`'s answer at the state ``b`` from the affine maps ``aff``: (z, exit flag
    1, info with the multipliers of every row and 0 iterations) when the working set is the
    QP's optimum there (every row within :data:`KKT_PRIMAL_TOL` of its bounds, every
    multiplier of its bound's sign within ``dual_tol``), else None."""
    db = b - aff.b0
    mu = aff.mu0 + aff.mu_b @ db
    if mu.max(initial=-np.inf) > dual_tol:
        return None
    cv = aff.c0 + aff.c_b @ db
    if (cv < aff.lo_t).any() or (cv > aff.hi_t).any():
        return None
    lam = np.zeros(len(cv))
    lam[aff.rows] = aff.sign * mu
    return aff.z0 + aff.z_b @ db, 1, {"lam": lam, "iterations": 0}
