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
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack

from .prepared import WorkingSet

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
    (``lower``: at the lower bound); None: empty, or rows not independent enough for a
    well-conditioned Cholesky factor."""
    rows = np.flatnonzero(sense & active)
    if not len(rows):
        return None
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
    lam_w, info = lapack.dpotrs(ws.chol, -bw, lower=True)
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
