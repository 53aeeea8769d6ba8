"""The hip-axis geometry of CENTAURO's legs (wholebody/hip_yaw.py), checked on the model with
plain Pinocchio placements of the hip-yaw JOINT frames (which turn with the joint), not the
module's zero-angle frames: the wheel's ground point stays LEG_PLANE_OFFSET off the leg's plane
in every configuration of the leg, the distance r from the axis does not depend on the hip yaw,
and the in-plane coordinate is ±√(r² − o²)."""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from centauro_gait.legs import URDF_LEG  # noqa: E402
from centauro_gait.wholebody.hip_yaw import LEG_PLANE_OFFSET, HipAxisGeometry  # noqa: E402
from centauro_gait.wholebody.robot import load_robot  # noqa: E402


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _random_configurations(robot, n: int, seed: int = 0) -> np.ndarray:
    """``n`` configurations: random base pose and leg joints within their limits."""
    m = robot.model
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        q = pin.randomConfiguration(
            m, np.maximum(m.lowerPositionLimit, -3.0), np.minimum(m.upperPositionLimit, 3.0)
        )
        out.append(q)
    qs = np.array(out)
    qs[:, :3] = rng.uniform(-1.0, 1.0, (n, 3))
    return qs


def test_wheel_stays_off_the_leg_plane_by_the_offset(robot):
    """The ground point's coordinate along the joint frame's y axis (normal to the leg's plane)
    is ±LEG_PLANE_OFFSET to 0.1 mm in 200 random configurations, for every leg."""
    m, d = robot.model, robot.model.createData()
    hy = [m.getJointId(f"hip_yaw_{u}") for u in URDF_LEG]
    ys = []
    for q in _random_configurations(robot, 200):
        pin.framesForwardKinematics(m, d, q)
        ys.append(
            [
                d.oMi[j].actInv(d.oMf[f].translation)[1]
                for j, f in zip(hy, robot.contact_frames, strict=True)
            ]
        )
    ys = np.abs(np.array(ys))
    print(
        f"\n|y| of the ground points in the hip-yaw joint frames: {ys.min():.5f}-{ys.max():.5f} m"
    )
    assert np.abs(ys - LEG_PLANE_OFFSET).max() < 1e-4


def test_distance_from_the_axis_independent_of_hip_yaw(robot):
    """r of HipAxisGeometry equals the horizontal norm of the point in the turning joint frame
    (the axis is that frame's z), does not change when only the hip yaws change, is ≥ the
    offset, and the in-plane coordinate x satisfies x² + o² = r²."""
    m, d = robot.model, robot.model.createData()
    geo = HipAxisGeometry(robot)
    hy = [m.getJointId(f"hip_yaw_{u}") for u in URDF_LEG]
    iq = [m.joints[j].idx_q for j in hy]
    rng = np.random.default_rng(1)
    for q in _random_configurations(robot, 50, seed=2):
        pin.framesForwardKinematics(m, d, q)
        feet = np.array([d.oMf[f].translation for f in robot.contact_frames])
        r = geo.distances(d.oMi[1], feet)
        u = np.array([d.oMi[j].actInv(p) for j, p in zip(hy, feet, strict=True)])
        assert np.allclose(np.abs(m.joints[hy[0]].extract().axis), [0.0, 0.0, 1.0])
        assert np.allclose(r, np.hypot(u[:, 0], u[:, 1]), atol=1e-12)
        assert np.all(r >= LEG_PLANE_OFFSET - 1e-4)
        assert np.allclose(u[:, 0] ** 2 + LEG_PLANE_OFFSET**2, r**2, atol=2e-5)
        q2 = q.copy()
        q2[iq] += rng.uniform(-0.5, 0.5, 4)
        pin.framesForwardKinematics(m, d, q2)
        feet2 = np.array([d.oMf[f].translation for f in robot.contact_frames])
        assert np.abs(feet2 - feet).max() > 1e-3  # the wheels moved
        assert np.allclose(geo.distances(d.oMi[1], feet2), r, atol=1e-12)
