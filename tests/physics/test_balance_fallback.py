"""The balance controller's relaxed fallback (physics/balance.py): a QP without solution is
replaced by one that keeps only what physics and the motors impose, counted, never silent.

Checked against Pinocchio's RNEA (the floating-base equations and the returned torques) and the
hard bounds written out here, not the controller's own matrices.
"""

from __future__ import annotations

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")
pytest.importorskip("daqp")

from centauro_gait.exceptions import WbidError  # noqa: E402
from centauro_gait.physics.balance import (  # noqa: E402
    WbidInput,
    WbidParams,
    WholeBodyID,
    reference_from_plan,
)
from centauro_gait.planning.params import Params  # noqa: E402
from centauro_gait.wholebody.posture import initial_posture  # noqa: E402
from centauro_gait.wholebody.robot import load_robot  # noqa: E402

G = 9.81


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def standing(robot):
    """The nominal stance as a 10-sample standing reference and its input at sample 5."""
    p = Params()
    q0, _, _ = initial_posture(robot, p.stance_length, p.stance_width, p.h)
    n = 10
    data = robot.create_data()
    com = pin.centerOfMass(robot.model, data, q0).copy()
    pin.framesForwardKinematics(robot.model, data, q0)
    feet = np.array([data.oMf[f].translation for f in robot.contact_frames])
    ref = reference_from_plan(
        np.arange(n) * 0.001,
        np.tile(q0, (n, 1)),
        np.zeros((n, robot.nv)),
        np.tile(com, (n, 1)),
        np.tile(feet, (n, 1, 1)),
    )
    on = np.ones(4, dtype=bool)
    return WbidInput(q0, np.zeros(robot.nv), ref, 5, on, np.ones(4), on, np.zeros(2))


def _rim_jacobians(robot, q):
    """Jacobians of the wheel bodies' material points at contact_j (frames added to a copy)."""
    from centauro_gait.legs import URDF_LEG

    model = robot.model.copy()
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    fids = []
    for j in range(4):
        jid = model.getJointId(f"j_wheel_{URDF_LEG[j]}")
        p = data.oMf[robot.contact_frames[j]].translation
        placement = data.oMi[jid].inverse() * pin.SE3(np.eye(3), p)
        fids.append(model.addFrame(pin.Frame(f"rim{j}", jid, placement, pin.FrameType.OP_FRAME)))
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    return [pin.getFrameJacobian(model, data, f, lwa)[:3] for f in fids]


def _check_physics(robot, inp, wb, tau, f, mu):
    """Newton-Euler (RNEA) with the returned accelerations and forces, torque limits,
    pushing forces inside the friction pyramid."""
    data = robot.create_data()
    gen = pin.rnea(robot.model, data, inp.q, inp.v, wb.last_acc).copy()
    for j, J in enumerate(_rim_jacobians(robot, inp.q)):
        gen -= J.T @ f[j]
    assert np.abs(gen[:6]).max() < 1e-6 * robot.mass * G
    np.testing.assert_allclose(gen[6:], tau, atol=1e-6)
    assert np.all(np.abs(tau) <= robot.model.effortLimit[6:] + 1e-9)
    assert np.all(f[:, 2] >= -1e-9)
    assert np.all(np.abs(f[:, :2]) <= mu * f[:, 2:3] + 1e-6)


def test_feasible_qp_does_not_fall_back(robot, standing):
    wb = WholeBodyID(robot, WbidParams())
    tau, f = wb.control(standing)
    assert not wb.relaxed and wb.fallbacks == []
    _check_physics(robot, standing, wb, tau, f, wb.p.mu)
    assert np.all(f[:, 2] >= wb.p.f_min - 1e-6)  # the minimum load holds in the hard QP
    # standing: the four wheels carry the weight
    assert abs(f[:, 2].sum() - robot.mass * G) < 0.02 * robot.mass * G


def test_infeasible_qp_falls_back_to_the_relaxed_one(robot, standing):
    # a minimum load of 3 kN per wheel (12 kN on a 1.15 kN robot standing still) is beyond
    # what the knees' torque limits allow with the wheels held on the floor: no solution
    wp = WbidParams(f_min=3000.0, f_max_ratio=20.0)
    wb = WholeBodyID(robot, wp)
    tau, f = wb.control(standing)
    assert wb.relaxed and wb.fallbacks == [(5, wb.fallbacks[0][1])]
    assert wb.fallbacks[0][1] < 1  # daqp's flag of the hard QP
    _check_physics(robot, standing, wb, tau, f, wp.mu)
    assert np.all(np.isfinite(tau))
    # the relaxed QP still holds the robot up: the floor carries about its weight
    assert abs(f[:, 2].sum() - robot.mass * G) < 0.1 * robot.mass * G
    # the next feasible step is solved by the hard QP again
    wb.p = WbidParams()
    wb.control(standing)
    assert not wb.relaxed and len(wb.fallbacks) == 1


def test_a_relaxed_qp_without_solution_is_an_error(robot, standing, monkeypatch):
    wb = WholeBodyID(robot, WbidParams())
    monkeypatch.setattr(WholeBodyID, "_solve", lambda self, *a: (np.zeros(wb.nv + 12), -1))
    with pytest.raises(WbidError, match="relaxed QP"):
        wb.control(standing)
