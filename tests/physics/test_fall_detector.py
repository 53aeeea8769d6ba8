"""The 1 kHz fall detector (:func:`centauro_gait.physics.loop.fall_reason`) against issue 19's
criterion of a fall: the base tilted 10° or more off its planned orientation, or its height
0.1 m or more off the plan. Rotations are built with scipy, independently of the detector's
own quaternion algebra."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from centauro_gait.physics.loop import fall_reason
from centauro_gait.physics.params import SimParams

PLAN_ROT = Rotation.from_euler("zyx", [0.7, 0.05, -0.04])  # a turned, slightly tilted plan


def _q(rot: Rotation, z: float) -> np.ndarray:
    """A floating-base configuration (x, y, z, quaternion xyzw) with no joints."""
    return np.concatenate([[0.3, -0.2, z], rot.as_quat()])


@pytest.mark.parametrize("axis", [(1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.6, -0.8, 0.0)])
@pytest.mark.parametrize("deg, falls", [(9.9, False), (10.1, True), (30.0, True)])
def test_tilt_bound_is_ten_degrees_off_the_plan(axis, deg, falls):
    off = Rotation.from_rotvec(np.radians(deg) * np.asarray(axis))
    reason = fall_reason(_q(off * PLAN_ROT, 0.9), _q(PLAN_ROT, 0.9), 0.0, False, SimParams())
    assert (reason is not None) == falls, reason
    if falls:
        assert "tilted" in reason


def test_yaw_off_the_plan_is_not_a_tilt():
    """A heading error (rotation about the vertical) leaves the base z axis where it is."""
    yawed = Rotation.from_euler("z", 1.0) * PLAN_ROT
    assert fall_reason(_q(yawed, 0.9), _q(PLAN_ROT, 0.9), 0.0, False, SimParams()) is None


@pytest.mark.parametrize(
    "dz, falls", [(-0.099, False), (0.099, False), (-0.101, True), (0.101, True)]
)
def test_height_bound_is_a_tenth_of_a_metre(dz, falls):
    z_offset = 0.02  # the simulated base's constant offset from the plan (initial placement)
    q = _q(PLAN_ROT, 0.9 + z_offset + dz)
    reason = fall_reason(q, _q(PLAN_ROT, 0.9), z_offset, False, SimParams())
    assert (reason is not None) == falls, reason


def test_another_body_on_the_floor_is_a_fall():
    q = _q(PLAN_ROT, 0.9)
    assert "other than the wheels" in fall_reason(q, q, 0.0, True, SimParams())


def test_bounds_are_parameters():
    q_plan = _q(PLAN_ROT, 0.9)
    q = _q(Rotation.from_rotvec([math.radians(15.0), 0, 0]) * PLAN_ROT, 0.9)
    assert fall_reason(q, q_plan, 0.0, False, SimParams(max_tilt=math.radians(20.0))) is None
    assert fall_reason(q, q_plan, 0.0, False, SimParams()) is not None


def test_recorded_physics_bisection_holds_under_the_detector():
    """docs/data/studies_physics_push.parquet was measured with the looser 20° / 0.15 m
    detector: every probe it counts as survived must also be survived under the current
    bounds, or its table (docs/robustness.md, docs/studies.md) would overstate the pushes."""
    pq = pytest.importorskip("pyarrow.parquet")
    path = Path(__file__).parents[2] / "docs" / "data" / "studies_physics_push.parquet"
    rows = [r for r in pq.read_table(path).to_pylist() if r["survived"]]
    assert rows, "no survived probe in the recorded study"
    p = SimParams()
    for r in rows:
        assert not r["sim_fell"]
        assert r["tilt_error_max_deg"] < math.degrees(p.max_tilt), r["key"]
        assert r["base_height_drop_max"] < p.max_height_error, r["key"]
