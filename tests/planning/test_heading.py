"""The heading plan against the closed form of a rate-limited ramp, and its limits."""

import math

import numpy as np
import pytest

from centauro_gait.exceptions import ParameterError
from centauro_gait.planning.heading import HeadingState, plan_heading, rotation, wrap_angle


def ramp_heading(t: np.ndarray, wz: float, acc: float) -> np.ndarray:
    """ψ(t) from rest with ψ̈ = ±acc until ψ̇ = wz, then constant rate (closed form)."""
    t_ramp = abs(wz) / acc
    s = math.copysign(1.0, wz)
    quad = 0.5 * s * acc * np.minimum(t, t_ramp) ** 2
    return quad + wz * np.maximum(t - t_ramp, 0.0)


@pytest.mark.parametrize("wz", [0.2, -0.15, 0.05])
def test_heading_matches_closed_form(wz):
    M, dt, acc = 40, 0.05, 0.5
    plan = plan_heading(HeadingState(0.3, 0.0), wz, M, dt, wz_max=0.5, wz_acc_max=acc)
    t = dt * np.arange(M + 1)
    np.testing.assert_allclose(plan.psi, 0.3 + ramp_heading(t, wz, acc), atol=1e-12)
    assert np.all(np.abs(np.diff(plan.rate)) <= acc * dt + 1e-12)


def test_rate_clipped_and_straight():
    plan = plan_heading(HeadingState(0.0, 0.0), 2.0, 60, 0.05, wz_max=0.3, wz_acc_max=1.0)
    assert plan.rate.max() == pytest.approx(0.3)
    still = plan_heading(HeadingState(1.0, 0.0), 0.0, 20, 0.05, 0.3, 1.0)
    assert still.straight and np.all(still.psi == 1.0)
    np.testing.assert_allclose(still.to_world([1.0, 0.0])[0], [math.cos(1.0), math.sin(1.0)])


def test_rotation_and_wrap():
    R = rotation(np.array([0.0, math.pi / 2]))
    np.testing.assert_allclose(R[1] @ [1.0, 0.0], [0.0, 1.0], atol=1e-15)
    assert wrap_angle(3 * math.pi) == pytest.approx(-math.pi)


@pytest.mark.parametrize("field", ["wz_max", "wz_acc_max"])
def test_bad_limits(field):
    kwargs = {"wz_max": 0.3, "wz_acc_max": 1.0, field: 0.0}
    with pytest.raises(ParameterError, match=field):
        plan_heading(HeadingState(), 0.1, 10, 0.05, **kwargs)
