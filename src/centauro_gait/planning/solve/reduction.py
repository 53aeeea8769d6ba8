"""Least-distance form of the MPC QP with the consistency equalities (22) eliminated.

With H = RᵀR (Cholesky), E = A R⁻¹ (6, n) and Eᵀ = [Q₁ Q₂] [R₁; 0] (complete QR):
K = R⁻¹Q₂ spans the null space of A and is H-orthonormal (KᵀHK = Q₂ᵀQ₂ = I);
V_b = R⁻¹Q₁R₁⁻ᵀ gives A V_b = R₁ᵀQ₁ᵀQ₁R₁⁻ᵀ = I and KᵀHV_b = Q₂ᵀQ₁R₁⁻ᵀ = 0. Every v with
A v = b is v = K ζ + V_b b, and ½vᵀHv + gᵀv = ½‖ζ + Kᵀg‖² + (terms in b): a least-distance
problem in z = ζ + Kᵀg with n - 6 variables and no equality rows, which DAQP solves without
factorising its (identity) Hessian.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg import lapack, solve_triangular


def cholesky_inverse(H: np.ndarray) -> np.ndarray:
    """``R⁻¹`` (upper triangular) with ``H = RᵀR``; raises LinAlgError if H is not positive
    definite."""
    R, info = lapack.dpotrf(np.array(H, order="F"), lower=0, clean=1, overwrite_a=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"Hessian not positive definite (dpotrf info {info})")
    Rinv, info = lapack.dtrtri(R, lower=0, overwrite_c=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular Cholesky factor (dtrtri info {info})")
    return np.ascontiguousarray(Rinv)


def nullspace_reduction(H: np.ndarray, A: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(S = [K | V_b] (n, n), V_bᵀ H V_b (6, 6)) for H and the consistency rows A (6, n)."""
    Rinv = cholesky_inverse(H)
    n, m = H.shape[0], A.shape[0]
    # Householder QR of Eᵀ (n, 6) and R⁻¹Q applied from the right without forming Q:
    # O(n² · 6) instead of the O(n³) product with an explicit Q
    qr, tau, _, info = lapack.dgeqrf(np.asarray((A @ Rinv).T, order="F"))
    if info != 0:
        raise np.linalg.LinAlgError(f"QR of the consistency rows failed (dgeqrf info {info})")
    RQ, _, info = lapack.dormqr("R", "N", qr, tau, np.asarray(Rinv, order="F"), 64 * n)
    if info != 0:
        raise np.linalg.LinAlgError(f"applying Q failed (dormqr info {info})")
    S = np.empty((n, n))
    S[:, : n - m] = RQ[:, m:]  # R⁻¹Q₂
    S[:, n - m :] = solve_triangular(np.triu(qr[:m, :m]), RQ[:, :m].T).T  # R⁻¹Q₁R₁⁻ᵀ
    Vb = S[:, n - m :]
    return S, Vb.T @ H @ Vb
