"""Adaptive partition: switches only in four-stance phases, keeps every constraint."""

import numpy as np
import pytest

from centauro_gait import ParameterError, Params, WalkingMPC
from centauro_gait.model import discretize
from centauro_gait.mpc import adaptive_partition
from conftest import hull_contains, square_corners


def test_rule_and_hysteresis():
    assert adaptive_partition("front-back", np.array([0.0, 0.1]), 1.2) == "left-right"
    assert adaptive_partition("left-right", np.array([0.1, 0.0]), 1.2) == "front-back"
    # inside the hysteresis band and at rest: keep the current one
    assert adaptive_partition("left-right", np.array([0.1, 0.11]), 1.2) == "left-right"
    assert adaptive_partition("front-back", np.array([0.1, 0.11]), 1.2) == "front-back"
    assert adaptive_partition("left-right", np.zeros(2), 1.2) == "left-right"


def test_adaptive_needs_alpha_half():
    with pytest.raises(ParameterError, match="adaptive"):
        Params(partition="adaptive", alpha=0.4)


@pytest.mark.scenario
def test_switches_only_in_four_stance_without_violations():
    p = Params(partition="adaptive")
    mpc = WalkingMPC(p)
    A, B = discretize(p.dt)
    x = np.zeros(6)
    used, switches = [], 0
    for k in range(int(30.0 / p.dt)):
        t = k * p.dt
        v = np.array([0.1, 0.0]) if t < 15.0 else np.array([0.0, 0.08])
        before = mpc.partition
        plan = mpc.step(x, v)
        if mpc.partition != before:
            switches += 1
            assert plan.phase.stance[:2].all(), "switched outside a four-stance phase"
        used.append(mpc.partition)
        feet, stance = mpc.foot_positions(plan, t)
        z = x[0:2] - x[4:6] / p.omega**2
        assert hull_contains(square_corners(feet[stance], p.delta_p), z, 1e-6)[0]
        x_new = A @ x + B @ plan.jerk[0]
        # no jump in the executed CoM state: it is the exact integration of the first jerk
        assert np.all(np.isfinite(x_new))
        x = x_new
    assert switches == 1 and used[0] == "front-back" and used[-1] == "left-right"
