"""Decision vector of the MPC QP and its condensed prediction maps (eqs. 10, 14-21).

Decision vector (n_V = 12 + 4M + 8M_P = 108 with Table 1)::

    v = [x_A0 (6), x_B0 (6), U_A (2M), U_B (2M), P (8 M_P)]

where x̃_0 = [x_A0; x_B0] is the free initial auxiliary state of Section 3.3, U_A, U_B the
auxiliary jerks (15)-(16) and P the predicted footholds, leg-major then foothold index then
(x, y). Current footholds are data. The global state and input follow from (14)-(15) and
(19)-(20): x_k = α x_A,k + (1-α) x_B,k, u_k = α u_A,k + (1-α) u_B,k. Every map here is
constant for given parameters: the cost and constraint families of this package are
built on them.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..cart_table import Prediction, build_prediction, dcm_velocity_matrix, zmp_matrix
from ..params import Params


@dataclass(frozen=True)
class Layout:
    """Where each block of the decision vector lives."""

    M: int
    M_P: int

    @property
    def n(self) -> int:
        return 12 + 4 * self.M + 8 * self.M_P

    @property
    def xA0(self) -> slice:
        return slice(0, 6)

    @property
    def xB0(self) -> slice:
        return slice(6, 12)

    @property
    def UA(self) -> slice:
        return slice(12, 12 + 2 * self.M)

    @property
    def UB(self) -> slice:
        return slice(12 + 2 * self.M, 12 + 4 * self.M)

    @property
    def P(self) -> slice:
        return slice(12 + 4 * self.M, self.n)

    def foothold(self, leg: int, index: int) -> int:
        """Column of the x coordinate of predicted foothold ``index`` (1..M_P) of ``leg``."""
        return 12 + 4 * self.M + 2 * (leg * self.M_P + index - 1)


@dataclass(frozen=True)
class Maps:
    """Linear maps from the decision vector to the predicted trajectories (constant).

    Attributes:
        X: (M+1, 6, n) global state x_k; the free part uses x̃_0 through (19)-(20).
        XA, XB: (M+1, 6, n) auxiliary states.
        U: (M, 2, n) global jerk u_k.
        ZA, ZB, Z: (M+1, 2, n) auxiliary and global ZMPs (eq. 4 with C_zmp corrected).
        dcm: (2, n) terminal DCM velocity map; Zbez: (M, 3, 2, n) Bézier ZMP control points.
        traj: (12(M+1) + 2M, n) rows of X, Z, ZA, ZB and U stacked, to evaluate a plan with
            one product (:func:`centauro_gait.planning.plan.make_plan`).
        Zaux: (2, M, 2, n) auxiliary ZMPs z_A,k, z_B,k at knots 1..M (Section 3.2 rows).
        Zpoints: (M, 4, 2, n) global ZMP at knot k = 1..M and the Bézier points P1, P2, P3 of
            the interval [t_k-1, t_k] (point-contact rows (12)).
    """

    layout: Layout
    prediction: Prediction
    X: np.ndarray
    XA: np.ndarray
    XB: np.ndarray
    U: np.ndarray
    Z: np.ndarray
    ZA: np.ndarray
    ZB: np.ndarray
    dcm: np.ndarray
    Zbez: np.ndarray
    traj: np.ndarray
    Zaux: np.ndarray
    Zpoints: np.ndarray


def build_maps(params: Params, prediction: Prediction | None = None) -> Maps:
    """Condensed maps of (10) and (14)-(21) for the given parameters."""
    M, a = params.M, params.alpha
    lay = Layout(M, params.M_P)
    pred = prediction if prediction is not None else build_prediction(M, params.dt)
    n = lay.n
    XA = np.zeros((M + 1, 6, n))
    XB = np.zeros((M + 1, 6, n))
    XA[:, :, lay.xA0] = pred.S
    XB[:, :, lay.xB0] = pred.S
    XA[:, :, lay.UA] = pred.T
    XB[:, :, lay.UB] = pred.T
    X = a * XA + (1 - a) * XB
    U = np.zeros((M, 2, n))
    idx = np.arange(M)
    for ax in range(2):
        U[idx, ax, lay.UA.start + 2 * idx + ax] = a
        U[idx, ax, lay.UB.start + 2 * idx + ax] = 1 - a
    Cz = zmp_matrix(params.omega)
    Z = np.einsum("ij,kjn->kin", Cz, X)
    ZA = np.einsum("ij,kjn->kin", Cz, XA)
    ZB = np.einsum("ij,kjn->kin", Cz, XB)
    Zbez = _bezier_zmp(params, X, U)
    return Maps(
        layout=lay,
        prediction=pred,
        X=X,
        XA=XA,
        XB=XB,
        U=U,
        Z=Z,
        ZA=ZA,
        ZB=ZB,
        dcm=dcm_velocity_matrix(params.omega) @ X[M],
        Zbez=Zbez,
        traj=np.concatenate([A.reshape(-1, n) for A in (X, Z, ZA, ZB, U)]),
        Zaux=np.stack([ZA[1:], ZB[1:]]),
        Zpoints=np.stack([Z[1:], Zbez[:, 0], Zbez[:, 1], Zbez[:, 2]], axis=1),
    )


def _bezier_zmp(params: Params, X: np.ndarray, U: np.ndarray) -> np.ndarray:
    """(M, 3, 2, n): Bézier control points P1, P2, P3 of the global ZMP on each interval.

    Under constant jerk u_k the ZMP on [t_k, t_k + Δt] is the cubic
    z(τ) = z_k + (ċ_k - u_k/ω²) τ + c̈_k τ²/2 + u_k τ³/6 (from eq. 4 and (5)), whose Bézier
    control points over s = τ/Δt are linear in (x_k, u_k):
    P0 = z_k, P1 = P0 + a1Δt/3, P2 = P0 + 2a1Δt/3 + a2Δt²/3, P3 = z_{k+1}.
    The curve lies in the convex hull of its control points, so P0..P3 inside a convex
    polygon keep the whole interval inside it.
    """
    dt, w2 = params.dt, params.omega**2
    Z0 = np.einsum("ij,kjn->kin", zmp_matrix(params.omega), X[:-1])
    a1 = X[:-1, 2:4] - U / w2
    a2 = 0.5 * X[:-1, 4:6]
    a3 = U / 6.0
    P1 = Z0 + a1 * dt / 3
    P2 = Z0 + 2 * a1 * dt / 3 + a2 * dt**2 / 3
    P3 = Z0 + a1 * dt + a2 * dt**2 + a3 * dt**3
    return np.stack([P1, P2, P3], axis=1)
