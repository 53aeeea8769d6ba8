"""The steering PD of the torque-controlled MuJoCo check (``SimParams.kp_steer`` / ``kd_steer``).

Checked on the compiled MuJoCo model itself (its actuator parameters, and the torque MuJoCo
computes from them), not on the library's own gain table; the closed-loop figure it is for
(the 30 s circle's stance-wheel slip) is checked by tests/physics/test_closed_loop_turning.py.
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("pinocchio")
mujoco = pytest.importorskip("mujoco")

from centauro_gait.exceptions import ParameterError  # noqa: E402
from centauro_gait.physics.closed_loop import closed_loop_params  # noqa: E402
from centauro_gait.physics.mjcf import build_model  # noqa: E402
from centauro_gait.physics.params import SimParams  # noqa: E402
from centauro_gait.wholebody.robot import load_robot  # noqa: E402


@pytest.fixture(scope="module")
def robot():
    return load_robot()


def _pd(sm, name: str) -> tuple[float, float]:
    """(K_p, K_d) of joint ``name``'s PD actuator as MuJoCo holds it (gain, −bias)."""
    a = mujoco.mj_name2id(sm.model, mujoco.mjtObj.mjOBJ_ACTUATOR, f"pd_{name}")
    assert sm.model.actuator_gainprm[a, 0] == -sm.model.actuator_biasprm[a, 1]
    return float(sm.model.actuator_gainprm[a, 0]), float(-sm.model.actuator_biasprm[a, 2])


def test_closed_loop_holds_the_four_steering_joints_and_nothing_else(robot):
    sm = build_model(robot, closed_loop_params())
    steer = {sm.joint_names[k] for k in sm.steer}
    assert steer == {n for n in robot.joint_names if n.startswith("ankle_yaw")}
    assert len(steer) == 4
    for name in robot.joint_names:
        kp, kd = _pd(sm, name)
        if name in steer:
            assert (kp, kd) == (300.0, 5.0)
        elif not name.startswith("j_wheel_"):
            assert (kp, kd) == (0.0, 0.0)  # every other joint torque-controlled


def test_default_wbid_check_is_pure_torque_control(robot):
    sm = build_model(robot, SimParams(controller="wbid"))
    for k in sm.steer:
        assert _pd(sm, sm.joint_names[k]) == (0.0, 0.0)


def test_mujoco_applies_the_steering_pd_toward_its_reference(robot):
    """MuJoCo's actuator force of a steering PD: K_p (q_ref − q) − K_d q̇."""
    sm = build_model(robot, closed_loop_params())
    d = mujoco.MjData(sm.model)
    k = int(sm.steer[0])
    a, dof = int(sm.pd_act[k]), int(sm.mj_v[k])
    d.qpos[sm.model.jnt_qposadr[sm.model.dof_jntid[dof]]] = 0.1
    d.qvel[dof] = 0.2
    d.ctrl[:] = 0.0
    d.ctrl[a] = 0.3
    mujoco.mj_forward(sm.model, d)
    assert np.isclose(d.actuator_force[a], 300.0 * (0.3 - 0.1) - 5.0 * 0.2)


@pytest.mark.parametrize("field", ["kp_steer", "kd_steer"])
@pytest.mark.parametrize("bad", [-1.0, float("nan"), float("inf")])
def test_bad_steering_gains_are_refused(field, bad):
    with pytest.raises(ParameterError, match=field):
        SimParams(**{field: bad})
