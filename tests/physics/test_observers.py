"""The drift observer of the closed loop (physics/observers.py), on synthetic velocities."""

from __future__ import annotations

import numpy as np

from centauro_gait.physics.observers import drift_update


def test_drift_integrates_the_velocity_the_plan_missed_and_is_bounded():
    d = np.zeros(2)
    lost = np.array([0.002, -0.001])  # m/s lost per MPC period (planned - measured)
    for n in range(1, 11):
        d = drift_update(d, np.zeros(2), lost, tau=1.0, bound=0.1)
        np.testing.assert_allclose(d, n * lost, rtol=1e-12)  # an integral: n steps of e/τ
    for _ in range(200):  # a lasting error (a push the planner must answer) saturates
        d = drift_update(d, np.zeros(2), 10 * lost, tau=1.0, bound=0.1)
    np.testing.assert_allclose(d, [0.1, -0.1])
    # no error, no change; a measured velocity above the plan's brings it back
    np.testing.assert_array_equal(drift_update(d, lost, lost, 1.0, 0.1), d)
    assert np.all(np.abs(drift_update(d, np.array([0.05, -0.05]), np.zeros(2), 1.0, 0.1)) < 0.1)
