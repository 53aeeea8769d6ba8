"""Jerk-input triple integrator of the planar CoM and its ZMP output (eqs. 4-11).

State x = [c_x, c_y, ċ_x, ċ_y, c̈_x, c̈_y] (eq. 5), input u = CoM jerk (2,).
The discretisation under piecewise-constant jerk (9) is exact.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


def continuous_matrices() -> tuple[np.ndarray, np.ndarray]:
    """A (6×6) and B (6×2) of eq. (6)."""
    I2, Z2 = np.eye(2), np.zeros((2, 2))
    A = np.block([[Z2, I2, Z2], [Z2, Z2, I2], [Z2, Z2, Z2]])
    B = np.vstack([Z2, Z2, I2])
    return A, B


def discretize(dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold discretisation of (5) over one step Δt.

    x_{k+1} = A_d x_k + B_d u_k with A_d = expm(A Δt) and
    B_d = ∫_0^Δt expm(A s) ds B, i.e. per axis
    A_d = [[1, Δt, Δt²/2], [0, 1, Δt], [0, 0, 1]], B_d = [Δt³/6, Δt²/2, Δt].
    """
    a = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    b = np.array([[dt**3 / 6], [dt * dt / 2], [dt]])
    I2 = np.eye(2)
    return np.kron(a, I2), np.kron(b, I2)


def zmp_matrix(omega: float) -> np.ndarray:
    """C_zmp of eq. (8), corrected: z = c - c̈/ω² (eq. 4), i.e. [I 0 -I/ω²].

    The report prints -I/ω, which has units of m/s (DESIGN.md).
    """
    I2, Z2 = np.eye(2), np.zeros((2, 2))
    return np.hstack([I2, Z2, -I2 / omega**2])


def dcm_velocity_matrix(omega: float) -> np.ndarray:
    """Row map of x to ċ + c̈/ω = ω(ξ - z), with ξ = c + ċ/ω the divergent component."""
    I2, Z2 = np.eye(2), np.zeros((2, 2))
    return np.hstack([Z2, I2, I2 / omega])


@dataclass(frozen=True)
class Prediction:
    """Condensed prediction x_k = S[k] x_0 + T[k] U for k = 0..M (eq. 10).

    Attributes:
        S: (M+1, 6, 6) free response; S[0] = I.
        T: (M+1, 6, 2M) forced response; T[0] = 0.
        A_d, B_d: One-step matrices.
    """

    S: np.ndarray
    T: np.ndarray
    A_d: np.ndarray
    B_d: np.ndarray

    @property
    def M(self) -> int:
        return self.S.shape[0] - 1


def build_prediction(M: int, dt: float) -> Prediction:
    """Prediction matrices of (10) over M knots, by exact step recursion."""
    A_d, B_d = discretize(dt)
    S = np.zeros((M + 1, 6, 6))
    T = np.zeros((M + 1, 6, 2 * M))
    S[0] = np.eye(6)
    for k in range(M):
        S[k + 1] = A_d @ S[k]
        T[k + 1] = A_d @ T[k]
        T[k + 1][:, 2 * k : 2 * k + 2] = B_d
    return Prediction(S=S, T=T, A_d=A_d, B_d=B_d)


def simulate(x0: np.ndarray, jerks: np.ndarray, dt: float) -> np.ndarray:
    """States (N+1, 6) under piecewise-constant jerks (N, 2), step by step."""
    A_d, B_d = discretize(dt)
    xs = [np.asarray(x0, dtype=float)]
    for u in np.asarray(jerks, dtype=float):
        xs.append(A_d @ xs[-1] + B_d @ u)
    return np.array(xs)


def push_increment(acc: np.ndarray, dt: float) -> np.ndarray:
    """State increment (6,) of a constant external acceleration ``acc`` (2,) over Δt.

    A push F acts on the CoM besides the contact forces: it moves c by a Δt²/2 and ċ by a Δt,
    while c̈ of the state stays the contact-generated acceleration, so that z = c - c̈/ω² is
    still the contact centre of pressure.
    """
    acc = np.asarray(acc, dtype=float)
    return np.concatenate([acc * dt * dt / 2, acc * dt, np.zeros(2)])
