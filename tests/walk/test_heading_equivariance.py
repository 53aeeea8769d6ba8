"""The MPC does not depend on the world frame: a walk started at heading ψ (its nominal stance
turned with it), whose state errors are turned by ψ too, gives the walk started at heading 0
turned by ψ: the same CoM velocities in the heading frame and the same headings offset by ψ.
Checked with Gaussian velocity kicks after every step (a closed loop's state errors), for a
straight diagonal walk and for the circle."""

from __future__ import annotations

import numpy as np
import pytest

from centauro_gait.planning.cart_table import discretize
from centauro_gait.planning.mpc import WalkingMPC
from centauro_gait.planning.params import Params
from centauro_gait.scenario import Scenario, Segment


def _walk(psi0: float, cmd: tuple[float, float, float], fast: bool) -> tuple[np.ndarray, ...]:
    p = Params()
    A, B = discretize(p.dt)
    sc = Scenario("s", 8.0, (Segment(0.0, (0.0, 0.0)), Segment(1.0, cmd[:2], cmd[2])))
    mpc, x, rng = WalkingMPC(p, fast=fast, yaw=psi0), np.zeros(6), np.random.default_rng(3)
    c, s = np.cos(psi0), np.sin(psi0)
    R = np.array([[c, -s], [s, c]])
    vel, yaw = [], []
    for k in range(int(round(sc.duration / p.dt))):
        plan = mpc.step(x, sc.command(k * p.dt))
        x = A @ x + B @ plan.jerk[0]
        x[2:4] += R @ rng.normal(0.0, 0.01, 2)
        psi = float(plan.yaw[0])
        cp, sp = np.cos(psi), np.sin(psi)
        vel.append([cp * x[2] + sp * x[3], -sp * x[2] + cp * x[3]])  # R(ψ)ᵀ ċ
        yaw.append(psi)
    return np.array(vel), np.array(yaw)


@pytest.mark.parametrize("fast", [True, False], ids=["fast", "reference"])
@pytest.mark.parametrize("cmd", [(0.1, -0.03, 0.0), (0.1, 0.0, 0.1)], ids=["diagonal", "circle"])
@pytest.mark.parametrize("psi0", [-0.7, 2.5])
def test_walk_at_another_heading_is_the_same_walk_turned(psi0, cmd, fast):
    v0, y0 = _walk(0.0, cmd, fast)
    v1, y1 = _walk(psi0, cmd, fast)
    assert np.abs(v0).max() > 0.05  # it walked
    np.testing.assert_allclose(v1, v0, rtol=0, atol=1e-9)
    np.testing.assert_allclose(y1 - psi0, y0, rtol=0, atol=1e-9)
