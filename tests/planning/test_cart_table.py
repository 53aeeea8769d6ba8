import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.linalg import expm

from centauro_gait.planning.cart_table import (
    build_prediction,
    continuous_matrices,
    discretize,
    simulate,
    zmp_matrix,
)


@pytest.mark.parametrize("dt", [0.01, 0.05, 0.2])
def test_discretisation_matches_expm(dt):
    A, B = continuous_matrices()
    # augmented-matrix identity: expm([[A, B], [0, 0]] dt) = [[A_d, B_d], [0, I]]
    aug = np.zeros((8, 8))
    aug[:6, :6] = A
    aug[:6, 6:] = B
    E = expm(aug * dt)
    A_d, B_d = discretize(dt)
    np.testing.assert_allclose(A_d, E[:6, :6], atol=1e-12)
    np.testing.assert_allclose(B_d, E[:6, 6:], atol=1e-12)


def test_discretisation_matches_ode_integration():
    A, B = continuous_matrices()
    rng = np.random.default_rng(0)
    x0, u, dt = rng.normal(size=6), rng.normal(size=2), 0.05
    sol = solve_ivp(lambda t, x: A @ x + B @ u, (0, dt), x0, rtol=1e-12, atol=1e-12)
    A_d, B_d = discretize(dt)
    np.testing.assert_allclose(A_d @ x0 + B_d @ u, sol.y[:, -1], atol=1e-9)


def test_prediction_matches_step_by_step():
    M, dt = 20, 0.05
    pred = build_prediction(M, dt)
    rng = np.random.default_rng(1)
    x0, U = rng.normal(size=6), rng.normal(size=(M, 2))
    xs = simulate(x0, U, dt)
    for k in range(M + 1):
        np.testing.assert_allclose(pred.S[k] @ x0 + pred.T[k] @ U.reshape(-1), xs[k], atol=1e-10)


def test_zmp_is_cart_table_eq4():
    omega = np.sqrt(9.81 / 0.73)
    x = np.array([0.3, -0.2, 0.1, 0.05, 1.2, -0.7])
    z = zmp_matrix(omega) @ x
    # eq. (4): z = c - c̈/ω² (the report's eq. (8) prints ω instead of ω²)
    np.testing.assert_allclose(z, x[0:2] - x[4:6] / omega**2)
