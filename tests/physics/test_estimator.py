"""The leg-odometry estimator (physics/estimator.py) against the IK's own configurations.

A turning walk made by the MPC and transferred by the IK at 1 kHz (``joints.npz``) is a motion
whose stance wheels do not slide (by 0.04 mm at most, tests/wholebody/test_turning_ik.py): the
estimator gets only what a robot's sensors give (base quaternion and angular velocity, joint
positions and velocities, stance flags) and must find the base position and the CoM that the
file holds (``q[:, :3]``, ``com``, written by the IK from its configurations), and the CoM
velocity of finite differences of ``com``.
"""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from centauro_gait.exceptions import ParameterError  # noqa: E402
from centauro_gait.physics.estimator import LegOdometry  # noqa: E402
from centauro_gait.runs.summary import RunSummary, write_summary  # noqa: E402
from centauro_gait.runs.trajectory import write_trajectory  # noqa: E402
from centauro_gait.scenario import Scenario, Segment  # noqa: E402
from centauro_gait.walk.runner import run_scenario  # noqa: E402
from centauro_gait.wholebody.pipeline import run_ik_on_dir  # noqa: E402
from centauro_gait.wholebody.robot import load_robot  # noqa: E402


@pytest.fixture(scope="module")
def circle(tmp_path_factory):
    """joints.npz arrays of an 8 s walk on a circle (0.1 m/s, 0.1 rad/s) with a side step."""
    segs = (Segment(0.0, (0.0, 0.0)), Segment(1.0, (0.1, 0.0), 0.1), Segment(5.5, (0.0, 0.05)))
    sc = Scenario("estimator", 8.0, segs, (), {})
    d = tmp_path_factory.mktemp("estimator")
    write_trajectory(d, run_scenario(sc))
    write_summary(d, RunSummary(params=sc.make_params().to_dict()))
    run_ik_on_dir(d, progress=False)
    with np.load(d / "joints.npz") as data:
        return {k: data[k] for k in data.files}


def _run(J, every: int = 1):
    robot = load_robot()
    est = LegOdometry(robot, J["q"][0], J["stance"][0])
    base, com, dcom = [], [], []
    for i in range(0, len(J["t"]), every):
        q, v = J["q"][i], J["v"][i]
        qe, ve, c, dc = est.update(q[3:7], v[3:6], q[7:], v[6:], J["stance"][i])
        base.append(qe[:3])
        com.append(c)
        dcom.append(dc)
    return np.array(base), np.array(com), np.array(dcom)


def test_leg_odometry_finds_the_base_and_the_com(circle):
    J = circle
    base, com, dcom = _run(J)
    e_base = np.linalg.norm(base - J["q"][:, :3], axis=1).max()
    e_com = np.linalg.norm(com - J["com"], axis=1).max()
    dt = np.diff(J["t"])[:, None]
    fd = np.diff(J["com"], axis=0) / dt  # the velocity applied from q_i to q_{i+1}
    e_dcom = np.linalg.norm(dcom[:-1] - fd, axis=1)
    print(
        f"\nbase error max {1e3 * e_base:.3f} mm, CoM {1e3 * e_com:.3f} mm, CoM velocity "
        f"median {1e3 * np.median(e_dcom):.3f} mm/s, max {1e3 * e_dcom.max():.3f} mm/s"
    )
    touchdowns = int((J["stance"][1:] & ~J["stance"][:-1]).sum())
    assert touchdowns >= 5  # the anchors changed at every one
    assert np.ptp(J["q"][:, :2], axis=0).max() > 0.1  # and the base travelled
    assert e_base < 1e-3
    assert e_com < 1e-3
    assert np.median(e_dcom) < 2e-3 and e_dcom.max() < 2e-2


def test_a_sliding_wheel_shows_in_the_estimate(circle):
    """The estimator trusts the stance wheels: if every anchor is off by 2 cm (as after a
    slide), so is the base; the test fails if the estimate ignored the anchors."""
    J = circle
    robot = load_robot()
    est = LegOdometry(robot, J["q"][0], J["stance"][0])
    est.anchors[J["stance"][0]] += np.array([0.02, 0.0, 0.0])
    q, v = J["q"][1], J["v"][1]
    qe, *_ = est.update(q[3:7], v[3:6], q[7:], v[6:], J["stance"][1])
    assert qe[0] - q[0] == pytest.approx(0.02, abs=1e-4)


def test_bad_inputs_name_the_field(circle):
    robot = load_robot()
    with pytest.raises(ParameterError, match="stance0"):
        LegOdometry(robot, circle["q"][0], np.zeros(4, bool))
    with pytest.raises(ParameterError, match="q0"):
        LegOdometry(robot, circle["q"][0][:10], np.ones(4, bool))
    est = LegOdometry(robot, circle["q"][0], np.ones(4, bool))
    with pytest.raises(ParameterError, match="stance"):
        est.update(
            circle["q"][0][3:7], np.zeros(3), circle["q"][0][7:], np.zeros(robot.nv - 6), [1]
        )
