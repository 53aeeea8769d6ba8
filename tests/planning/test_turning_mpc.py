"""Turning in the MPC itself (receding loop executing the first interval of each plan).

* Rotation equivariance: a walk started at heading ψ0 with the stance and state turned by ψ0
  gives the straight walk's plans turned by R(ψ0) (the frame of the QP is the heading's).
* A circle: [0.1 m/s, 0, 0.1 rad/s] walks a circle of radius v/ω = 1 m (fitted with scipy).
"""

import math

import numpy as np
import pytest
from scipy.optimize import least_squares

from centauro_gait.planning.mpc import WalkingMPC
from centauro_gait.planning.params import Params


def walk(mpc: WalkingMPC, x0: np.ndarray, cmds) -> list:
    x, plans = x0.copy(), []
    for cmd in cmds:
        plan = mpc.step(x, cmd)
        plans.append(plan)
        x = plan.state[1]
    return plans


@pytest.mark.parametrize("fast", [True, False])
def test_rotation_equivariance(fast):
    psi = 0.7
    R = np.array([[math.cos(psi), -math.sin(psi)], [math.sin(psi), math.cos(psi)]])
    cmds = [np.array([0.1, 0.03])] * 60
    straight = walk(WalkingMPC(Params(), fast=fast), np.zeros(6), cmds)
    turned = walk(WalkingMPC(Params(), fast=fast, yaw=psi), np.zeros(6), cmds)
    for a, b in zip(straight, turned, strict=True):
        np.testing.assert_allclose(b.com, a.com @ R.T, atol=1e-9)
        np.testing.assert_allclose(b.footholds, a.footholds @ R.T, atol=1e-9)
        np.testing.assert_allclose(b.zmp, a.zmp @ R.T, atol=1e-9)
        assert np.all(b.yaw == psi)


@pytest.mark.scenario
def test_circle_radius_and_yaw_rate():
    v, wz = 0.1, 0.1
    plans = walk(WalkingMPC(Params()), np.zeros(6), [np.array([v, 0.0, wz])] * 800)
    com = np.array([p.com[0] for p in plans])
    yaw = np.array([p.yaw[0] for p in plans])
    half = com[len(com) // 2 :]

    def res(q):
        return np.hypot(half[:, 0] - q[0], half[:, 1] - q[1]) - q[2]

    centre_radius = least_squares(res, [0.0, 1.0, 1.0]).x
    assert abs(centre_radius[2] - v / wz) <= 0.05 * v / wz
    rate = np.diff(yaw[len(yaw) // 2 :]) / 0.05
    assert abs(rate.mean() - wz) <= 0.1 * wz
    assert not any(p.recovered for p in plans)
