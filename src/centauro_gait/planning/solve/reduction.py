"""Least-distance form of the MPC QP with the consistency equalities (22) eliminated.

The equalities (22) α x_A0 + (1 - α) x_B0 = x_0 act on the free initial auxiliary state only,
so their null space has a *constant* orthonormal basis N (n, n - 6) and a constant particular
solution V₀ = Aᵀ(AAᵀ)⁻¹ (n, 6): with β = 1/√(α² + (1-α)²),

    N = [(1-α)β I; -αβ I; 0] on x̃₀ (identity on the jerks and footholds),
    V₀ = [α β² I; (1-α) β² I; 0],   A N = 0, A V₀ = I, Nᵀ V₀ = 0, [N V₀]⁻¹ = [Nᵀ; A].

Every v with A v = b is v = N y + V₀ b. For one gait structure, H_y = Nᵀ H N = RᵀR (Cholesky,
R upper triangular) and

    ½vᵀHv + gᵀv = ½‖z‖² - ½‖w‖² + ½bᵀ(V₀ᵀHV₀)b + (V₀ᵀg)ᵀb,   z = R y + w,
    w = R⁻ᵀ Nᵀ (g + H V₀ b):

a least-distance problem in z (n - 6 variables, no equality rows) that DAQP solves without
factorising its (identity) Hessian. A row c of the QP becomes c v = (c N R⁻¹)(z - w) + (c V₀) b;
``c N`` and ``c V₀`` are column operations on the 12 columns of x̃₀, and ``(c N) R⁻¹`` is one
triangular product (BLAS ``trmm``) for all rows of a structure: no QR per structure.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.linalg import blas, lapack


@dataclass(frozen=True)
class Nullspace:
    """The constant bases N, V₀ of (22) as coefficients on the x̃₀ = [x_A0; x_B0] columns.

    Attributes:
        na, nb: N's x_A0 and x_B0 blocks, ``na`` I and ``nb`` I (unitless).
        pa, pb: V₀'s x_A0 and x_B0 blocks, ``pa`` I and ``pb`` I (unitless).
    """

    na: float
    nb: float
    pa: float
    pb: float

    @classmethod
    def of(cls, alpha: float) -> Nullspace:
        """Bases of (22) for the auxiliary split α ∈ (0, 1)."""
        beta2 = 1.0 / (alpha * alpha + (1.0 - alpha) ** 2)
        beta = float(np.sqrt(beta2))
        return cls((1.0 - alpha) * beta, -alpha * beta, alpha * beta2, (1.0 - alpha) * beta2)

    def rows_n(self, C: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
        """C N (r, n - 6) of rows C (r, n), into ``out`` when given."""
        if out is None:
            out = np.empty((C.shape[0], C.shape[1] - 6))
        np.multiply(C[:, 0:6], self.na, out=out[:, 0:6])
        out[:, 0:6] += self.nb * C[:, 6:12]
        out[:, 6:] = C[:, 12:]
        return out

    def rows_v0(self, C: np.ndarray) -> np.ndarray:
        """C V₀ (r, 6) of rows C (r, n)."""
        return self.pa * C[:, 0:6] + self.pb * C[:, 6:12]

    def hessian_y(self, H: np.ndarray) -> np.ndarray:
        """Nᵀ H N (n - 6, n - 6), Fortran order (what ``dpotrf`` factorises in place)."""
        n = H.shape[0]
        Hy = np.empty((n - 6, n - 6), order="F")
        top = self.na * H[0:6] + self.nb * H[6:12]  # Nᵀ H restricted to the x̃₀ rows
        Hy[0:6, 0:6] = self.na * top[:, 0:6] + self.nb * top[:, 6:12]
        Hy[0:6, 6:] = top[:, 12:]
        Hy[6:, 0:6] = Hy[0:6, 6:].T
        Hy[6:, 6:] = H[12:, 12:]
        return Hy

    def to_v(self, y: np.ndarray, b: np.ndarray) -> np.ndarray:
        """v = N y + V₀ b."""
        v = np.empty(y.shape[0] + 6)
        v[0:6] = self.na * y[0:6] + self.pa * b
        v[6:12] = self.nb * y[0:6] + self.pb * b
        v[12:] = y[6:]
        return v

    def rows_back(self, CN: np.ndarray, CV0: np.ndarray, A: np.ndarray) -> np.ndarray:
        """C (r, n) from C N and C V₀: C = (C N) Nᵀ + (C V₀) A ([N V₀]⁻¹ = [Nᵀ; A])."""
        C = CV0 @ A
        C[:, 0:6] += self.na * CN[:, 0:6]
        C[:, 6:12] += self.nb * CN[:, 0:6]
        C[:, 12:] += CN[:, 6:]
        return C


def cholesky_inverse(Hy: np.ndarray) -> np.ndarray:
    """R⁻¹ (upper, Fortran order) with Hy = RᵀR; Hy (Fortran order) is overwritten. Raises
    LinAlgError if Hy is not positive definite.

    The inverse (``trtri``) and triangular products (``trmm``) cost less here than triangular
    solves (``trsm``) for the ~300 rows of a structure (137 against 239 µs, one core).
    """
    R, info = lapack.dpotrf(Hy, lower=0, clean=1, overwrite_a=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"Hessian not positive definite (dpotrf info {info})")
    Rinv, info = lapack.dtrtri(R, lower=0, overwrite_c=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular Cholesky factor (dtrtri info {info})")
    return Rinv


def right_mul(Rinv: np.ndarray, CN: np.ndarray) -> np.ndarray:
    """(C N) R⁻¹ (r, n - 6) in place of CN (C order), by one ``trmm`` on its transposed
    (Fortran) view; returns CN."""
    if CN.shape[0] == 0:
        return CN
    out = blas.dtrmm(1.0, Rinv, CN.T, side=0, lower=0, trans_a=1, overwrite_b=1)
    if not np.shares_memory(out, CN):  # f2py copied: keep CN the owner of the result
        CN[...] = out.T
    return CN


def left_mul_t(Rinv: np.ndarray, X: np.ndarray) -> np.ndarray:
    """R⁻ᵀ X (n - 6, k), Fortran order."""
    return blas.dtrmm(1.0, Rinv, np.asfortranarray(X), side=0, lower=0, trans_a=1)
