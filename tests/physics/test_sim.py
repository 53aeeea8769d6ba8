"""Tests of the MuJoCo physics check (issue 9).

A short walk (≈2.5 strides) is planned with the MPC, transferred by the IK and played in
MuJoCo once per module. The checks re-derive what they compare against: the model mass
from the URDF's ``<mass>`` tags, kinematics from Pinocchio, the slip from the recorded wheel
points and the planned stance, the CoM from Pinocchio on the simulated configurations.
"""

from __future__ import annotations

import json
import os
import shutil
import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is imported: headless rendering
pin = pytest.importorskip("pinocchio")
mujoco = pytest.importorskip("mujoco")

from centauro_gait.cli import main  # noqa: E402
from centauro_gait.physics import sim  # noqa: E402
from centauro_gait.scenario import Scenario, Segment  # noqa: E402
from centauro_gait.walk.output import write_walk  # noqa: E402
from centauro_gait.walk.runner import run_scenario  # noqa: E402
from centauro_gait.wholebody.ik import IKParams  # noqa: E402
from centauro_gait.wholebody.pipeline import run_ik_on_dir  # noqa: E402
from centauro_gait.wholebody.robot import load_robot  # noqa: E402

G = 9.81
#: Bounds the short walk must meet (docs/sim.md).
# m, per wheel and stance run. The issue targets 1 cm; this walk measures 10.6 mm on FL
# (docs/sim.md), so the test guards 1.5 cm against regressions and does not claim the target.
SLIP_BOUND = 0.015
COM_ERR_BOUND = 0.03  # m
TILT_ERR_BOUND = np.radians(5.0)
#: Bounds of the same walk with the whole-body inverse-dynamics controller (docs/sim.md: it
#: measures 6.6 mm ground-point slip, 2.7 mm sliding, 17 mm CoM error, 0.14 % of the samples
#: with the CoP on a support edge). The ground-point bound is the issue's 1 cm.
WBID_SLIP_BOUND = 0.01
SLIDE_BOUND = 0.005
WBID_COM_ERR_BOUND = 0.025
WBID_EDGE_FRACTION_BOUND = 0.01
#: The joint PD + feed-forward playback (the controller of the first version).
PD = sim.SimParams(controller="pd")


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def sim_model(robot):
    return sim.build_model(robot, sim.SimParams())


@pytest.fixture(scope="module")
def walk_dir(tmp_path_factory):
    """8 s: 1 s standing, then 0.1 m/s forward (≈2.3 strides of T = 3 s), IK at 1 kHz."""
    out = tmp_path_factory.mktemp("simwalk")
    sc = Scenario("sim-short", 8.0, (Segment(0.0, (0.0, 0.0)), Segment(1.0, (0.1, 0.0))))
    traj = run_scenario(sc)
    assert traj.fall is None
    write_walk(traj, out)
    run_ik_on_dir(out, progress=False)
    return out


@pytest.fixture(scope="module")
def walk_dir_pd(walk_dir, tmp_path_factory):
    """The same walk through the IK without the stance-wheel axle task (``w_wheel_axle=0``):
    the configuration of the ``pd`` figures this test was written for (with the axle task the
    joint-PD playback of this 8 s walk slips 18.2 mm instead of 10.6 mm, while on the whole
    ``report`` scenario it slips less, 24.8 mm instead of 47.5 mm; docs/sim.md)."""
    out = tmp_path_factory.mktemp("simwalk_pd")
    for name in ("trajectory.npz", "summary.json"):
        shutil.copy(walk_dir / name, out / name)
    run_ik_on_dir(out, ik_params=IKParams(w_wheel_axle=0.0), progress=False)
    return out


@pytest.fixture(scope="module")
def walked(walk_dir_pd):
    """The joint-PD playback (``controller="pd"``)."""
    return sim.simulate_dir(walk_dir_pd, PD)


def test_mujoco_mass_is_the_urdf_mass(robot, sim_model):
    urdf_mass = sum(float(m.get("value")) for m in ET.parse(robot.urdf_path).getroot().iter("mass"))
    assert sim_model.mass == pytest.approx(urdf_mass, abs=1e-4)
    assert sim_model.mass == pytest.approx(robot.mass, abs=1e-4)  # 117.118 kg, not 90 kg
    assert sim_model.model.nq == robot.nq  # free joint (7) + 39 hinges, as Pinocchio
    assert sim_model.model.nv == robot.nv


def test_joint_mapping_round_trips_and_matches_kinematics(robot, sim_model):
    rng = np.random.default_rng(3)
    m = sim_model.model
    d = mujoco.MjData(m)
    pdata = robot.create_data()
    for _ in range(3):
        q = pin.randomConfiguration(robot.model, -np.ones(robot.nq), np.ones(robot.nq))
        q[:3] = rng.uniform(-1, 1, 3)
        v = rng.uniform(-1, 1, robot.nv)
        qpos, qvel = sim.pin_to_mj(sim_model, q, v)
        q2, v2 = sim.mj_to_pin(sim_model, qpos, qvel)
        np.testing.assert_allclose(q2, q, atol=1e-12)
        np.testing.assert_allclose(v2, v, atol=1e-12)
        # same world positions / velocities of the wheel ground points and the same CoM
        d.qpos[:], d.qvel[:] = qpos, qvel
        mujoco.mj_forward(m, d)
        pin.forwardKinematics(robot.model, pdata, q, v)
        pin.updateFramePlacements(robot.model, pdata)
        for j, f in enumerate(robot.contact_frames):
            b = sim_model.contact_bodies[j]
            np.testing.assert_allclose(d.xpos[b], pdata.oMf[f].translation, atol=1e-9)
        # velocities: a small step along v moves every body the same in both models
        eps = 1e-6
        qpos1 = qpos.copy()
        mujoco.mj_integratePos(m, qpos1, qvel, eps)
        d.qpos[:] = qpos1
        mujoco.mj_forward(m, d)
        q1 = pin.integrate(robot.model, q, v * eps)
        pin.framesForwardKinematics(robot.model, pdata, q1)
        for j, f in enumerate(robot.contact_frames):
            b = sim_model.contact_bodies[j]
            np.testing.assert_allclose(d.xpos[b], pdata.oMf[f].translation, atol=1e-9)
        d.qpos[:] = qpos
        mujoco.mj_forward(m, d)
        com = pin.centerOfMass(robot.model, pdata, q)
        # 1e-6: mj_saveLastXML writes inertial data with 6 significant digits
        np.testing.assert_allclose(d.subtree_com[sim_model.root_body], com, atol=1e-6)


def test_standing_carries_the_weight_and_stays(robot):
    """The nominal stance held for 1 s: floor forces carry m g, nothing moves."""
    from centauro_gait.planning.params import Params
    from centauro_gait.wholebody.posture import initial_posture

    p = Params()
    q0, _, _ = initial_posture(robot, p.stance_length, p.stance_width, p.h, com_xy=np.zeros(2))
    n = 1001
    plan = sim.PlannedMotion(
        t=np.arange(n) * 1e-3,
        q=np.tile(q0, (n, 1)),
        v=np.zeros((n, robot.nv)),
        stance=np.ones((n, 4), dtype=bool),
        com_ref=np.tile(pin.centerOfMass(robot.model, robot.create_data(), q0), (n, 1)),
        feet_ref=np.zeros((n, 4, 3)),
    )
    res = sim.simulate(plan, PD, robot)
    assert res.fall is None
    late = res.t > 0.5
    total = res.contact_forces[late].sum(axis=1)
    np.testing.assert_allclose(total[:, 2].mean(), robot.mass * G, rtol=0.01)
    assert np.abs(total[:, :2]).max() < 0.02 * robot.mass * G
    assert res.contact[late].all()
    assert np.linalg.norm(res.com[-1] - res.com[0]) < 5e-3
    assert sim.wheel_slip(res).max() < 1e-3
    idx, marg = sim.cop_margins(res, stride=50)
    # CoP well inside the 0.9 x 0.5 m rectangle once the robot stands: at sample 0 the wheels
    # are placed exactly touching the floor (distance ~1e-17 m), and how many of them MuJoCo
    # counts in contact there is decided by 1e-11 m rounding of the converged posture (the
    # IK's acc_max moved it by 2e-6 rad: one wheel, a point hull, margin 0)
    assert idx[0] == 0 and np.nanmin(marg[1:]) > 0.1


def test_feedforward_balances_the_floating_base(robot, walk_dir):
    plan = sim.load_planned_motion(walk_dir)
    n = 3000
    lsq = sim.feedforward(robot, plan, sim.SimParams(distribution="lsq"), n)
    qp = sim.feedforward(robot, plan, PD, n)
    data = robot.create_data()
    for i in (0, 1500, 2500):
        a = (plan.v[i] - plan.v[i - 1]) / plan.dt if i else np.zeros(robot.nv)
        vbar = 0.5 * (plan.v[i] + plan.v[max(i - 1, 0)])
        tau = pin.rnea(robot.model, data, plan.q[i], vbar, a).copy()
        pin.computeJointJacobians(robot.model, data, plan.q[i])
        pin.updateFramePlacements(robot.model, data)
        for j, f in enumerate(robot.contact_frames):
            J = pin.getFrameJacobian(robot.model, data, f, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)
            tau -= J[:3].T @ lsq.forces[i, j]
        assert np.abs(tau[:6]).max() < 1e-6  # no residual wrench on the base
        np.testing.assert_allclose(tau[6:], lsq.tau[i], atol=1e-6)
        np.testing.assert_allclose(lsq.forces[i, :, 2].sum(), robot.mass * G, rtol=0.05)
    # swing wheels carry nothing; the QP distribution never pulls
    assert np.all(lsq.forces[:n][~plan.stance[:n]] == 0.0)
    assert qp.forces[:, :, 2].min() >= -1e-6


def test_load_weights_ramp():
    st = np.ones((1000, 4), dtype=bool)
    st[400:600, 1] = False
    lam = sim.load_weights(st, 1e-3, 0.1)
    assert np.all(lam[:, 0] == 1.0)
    assert lam[399, 1] == pytest.approx(0.01) and lam[300, 1] == pytest.approx(1.0)
    assert np.all(lam[400:600, 1] == 0.0)
    assert lam[600, 1] == pytest.approx(0.01) and lam[700, 1] == pytest.approx(1.0)
    assert np.all(np.diff(lam[600:700, 1]) > 0)


def test_short_walk_stays_up(robot, walk_dir, walked):
    res, fig = walked
    assert res.fall is None and not fig["falls"]
    assert res.n == len(sim.load_planned_motion(walk_dir).t)
    plan = res.plan
    # tilt relative to the planned base, recomputed from the recorded quaternions
    zs = np.array([pin.Quaternion(*qq[[3, 0, 1, 2]]).matrix()[:, 2] for qq in res.base_quat])
    zp = np.array([pin.Quaternion(*qq[[6, 3, 4, 5]]).matrix()[:, 2] for qq in plan.q])
    tilt = np.arccos(np.clip(np.sum(zs * zp, axis=1), -1, 1))
    assert tilt.max() < TILT_ERR_BOUND
    assert np.degrees(tilt.max()) == pytest.approx(fig["tilt_error_max_deg"], abs=1e-6)
    assert np.abs(res.base_pos[:, 2] - plan.q[:, 2]).max() < 0.03
    # CoM: MuJoCo's record equals Pinocchio's CoM of the simulated configurations
    data = robot.create_data()
    for i in range(0, res.n, 997):
        np.testing.assert_allclose(
            res.com[i], pin.centerOfMass(robot.model, data, res.q[i]), atol=1e-6
        )
    err = np.linalg.norm(res.com - plan.com_ref, axis=1)
    assert err.max() < COM_ERR_BOUND
    assert fig["com_err_max"] == pytest.approx(err.max())
    assert not res.other_contact.any()


def test_slip_and_contacts(walked):
    res, fig = walked
    stance = res.plan.stance
    grace = int(round(res.params.slip_grace / res.plan.dt))
    slip = np.zeros(4)
    for j in range(4):  # independent: stance runs from the flags
        s = stance[:, j]
        starts = [i for i in range(len(s)) if s[i] and (i == 0 or not s[i - 1])]
        for a in starts:
            b = a
            while b < len(s) and s[b]:
                b += 1
            a0 = a + grace
            xy = res.wheel_pos[a0:b, j, :2]
            slip[j] = max(slip[j], np.linalg.norm(xy - xy[0], axis=1).max())
    np.testing.assert_allclose(list(fig["slip_per_wheel"].values()), slip, atol=1e-12)
    assert slip.max() < SLIP_BOUND
    # planned swing wheels are off the floor in the middle 60 % of every swing (near lift-off
    # and touchdown the swing height is a few mm only), stance wheels are on it
    mid = np.zeros_like(stance)
    for j in range(4):
        s = stance[:, j]
        edges = np.flatnonzero(np.diff(s.astype(int)))
        for a, b in zip(edges[::2] + 1, edges[1::2] + 1, strict=False):  # swing a..b-1
            if not s[a]:
                w = int(0.2 * (b - a))
                mid[a + w : b - w, j] = True
    assert mid.any()
    assert not res.contact[mid].any()
    assert res.contact[stance].mean() > 0.9
    # total floor force ≈ weight on average (no sustained vertical acceleration)
    fz = res.contact_forces[:, :, 2].sum(axis=1)
    assert fz.mean() == pytest.approx(res.mass * G, rel=0.02)


def test_weak_gains_are_detected_as_a_fall(robot, walk_dir):
    """The check can fail: PD without feed-forward at 1/50 of the gains sags and falls."""
    plan = sim.load_planned_motion(walk_dir)
    p = replace(PD, kp_leg=100.0, kd_leg=5.0, feedforward=False, duration=3.0)
    res = sim.simulate(plan, p, robot)
    assert res.fall is not None
    assert "off the plan" in res.fall["reason"] or "floor" in res.fall["reason"]
    assert res.n < len(plan.t)


def test_cli_simulate_writes_the_files(walk_dir, capsys):
    rc = main(["simulate", str(walk_dir), "--no-plots", "--duration", "0.5"])
    assert rc == 0
    with np.load(walk_dir / "sim.npz") as d:
        n = d["t"].shape[0]
        assert n == 501
        assert d["base_pos"].shape == (n, 3) and d["base_quat"].shape == (n, 4)
        assert d["com"].shape == (n, 3)
        assert d["contact_forces"].shape == (n, 4, 3) and d["contact"].shape == (n, 4)
    summ = json.loads((walk_dir / "sim_summary.json").read_text())
    assert summ["falls"] is False and set(summ["slip_per_wheel"]) == {"FL", "FR", "RR", "RL"}
    assert "CoM error max" in capsys.readouterr().out


def test_cli_simulate_user_errors(tmp_path, capsys):
    assert main(["simulate", str(tmp_path)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "joints.npz" in err[0]


def test_plot_and_gif(robot, walked, walk_dir_pd):
    """The pictures of centauro_gait.plots.sim, drawn from the files simulate_dir wrote."""
    from PIL import Image

    from centauro_gait.plots import sim as psim

    png = psim.plot_com_zmp(walk_dir_pd)
    gif, how = psim.write_gif(walk_dir_pd, max_frames=3, robot=robot, size=(96, 72))
    with Image.open(png) as im:
        assert im.size == (
            round(psim.FIGURE_SIZE[0] * psim.DPI),
            round(psim.FIGURE_SIZE[1] * psim.DPI),
        )
    with Image.open(gif) as im:
        assert im.n_frames == 3 and im.size == (96, 72)
    assert how.startswith(("mujoco.Renderer", "matplotlib"))


# --------------------------------------------------------------------------- wbid controller


def _rim_jacobian(robot, q, j):
    """Jacobian of the wheel body's material point at contact_j, from a frame added to a
    copy of the model (independent of the controller's skew-matrix formula)."""
    from centauro_gait.legs import URDF_LEG

    model = robot.model.copy()
    data = model.createData()
    pin.framesForwardKinematics(model, data, q)
    jid = model.getJointId(f"j_wheel_{URDF_LEG[j]}")
    p = data.oMf[robot.contact_frames[j]].translation
    placement = data.oMi[jid].inverse() * pin.SE3(np.eye(3), p)
    fid = model.addFrame(pin.Frame("rim", jid, placement, pin.FrameType.OP_FRAME))
    data = model.createData()
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    return pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]


def test_wbid_qp_satisfies_dynamics_friction_and_loads(robot, walk_dir):
    from centauro_gait.physics.balance import (
        WbidInput,
        WbidParams,
        WholeBodyID,
        reference_from_plan,
    )

    plan = sim.load_planned_motion(walk_dir)
    n = 4000
    ref = reference_from_plan(
        plan.t[:n], plan.q[:n], plan.v[:n], plan.com_ref[:n], plan.feet_ref[:n]
    )
    lam = sim.load_weights(plan.stance[:n], plan.dt, 0.1)
    wp = WbidParams()
    wb = WholeBodyID(robot, wp)
    data = robot.create_data()
    three = [i for i in range(1000, n) if plan.stance[i].sum() == 3 and lam[i].max() == 1]
    assert three
    for i in (500, three[len(three) // 2]):
        q = plan.q[i].copy()
        v = 0.5 * (plan.v[i] + plan.v[i - 1])
        inp = WbidInput(q, v, ref, i, plan.stance[i], lam[i], plan.stance[i], np.zeros(2))
        tau, f = wb.control(inp)
        a = wb.last_acc
        # Newton-Euler with Pinocchio's RNEA: M a + h - Σ J_jᵀ f_j = (0, τ)
        gen = pin.rnea(robot.model, data, q, v, a).copy()
        for j in range(4):
            if plan.stance[i, j]:
                gen -= _rim_jacobian(robot, q, j).T @ f[j]
            else:
                assert np.abs(f[j]).max() < 1e-9  # swing wheels carry nothing
        assert np.abs(gen[:6]).max() < 1e-6 * robot.mass * G
        np.testing.assert_allclose(gen[6:], tau, atol=1e-6)
        assert np.all(np.abs(tau) <= robot.model.effortLimit[6:] + 1e-9)
        st = plan.stance[i]
        assert np.all(f[st, 2] >= lam[i, st] * wp.f_min - 1e-6)
        assert np.all(np.abs(f[st, :2]) <= wp.mu * f[st, 2:3] + 1e-6)
        # the wheels are locked: q̈_w from the lock law (wheel angles of the plan are 0)
        np.testing.assert_allclose(a[robot.wheel_v], -wp.kd_wheel * v[robot.wheel_v], atol=1e-9)


@pytest.fixture(scope="module")
def walked_wbid(walk_dir):
    plan = sim.load_planned_motion(walk_dir)
    return sim.simulate(plan, sim.SimParams(controller="wbid"), load_robot())


def test_wbid_short_walk_balances(robot, walked, walked_wbid):
    res = walked_wbid
    assert res.fall is None and res.n == len(res.plan.t)
    fig = sim.sim_figures(res)
    plan = res.plan
    err = np.linalg.norm(res.com - plan.com_ref, axis=1)
    assert err.max() < WBID_COM_ERR_BOUND
    assert fig["com_err_max"] == pytest.approx(err.max())
    # sliding re-integrated from the recorded contact velocities, per planned stance run
    grace = int(round(res.params.slip_grace / plan.dt))
    slide = np.zeros(4)
    for j in range(4):
        s = np.r_[False, plan.stance[:, j], False]
        starts = np.flatnonzero(s[1:] & ~s[:-1])
        ends = np.flatnonzero(~s[1:] & s[:-1])
        for a, b in zip(starts, ends, strict=True):
            disp = np.zeros(2)
            for i in range(a + grace, b):
                disp += res.slide_vel[i, j, :2] * plan.dt
                slide[j] = max(slide[j], np.hypot(*disp))
    np.testing.assert_allclose(list(fig["sliding_per_wheel"].values()), slide, atol=1e-12)
    assert slide.max() < SLIDE_BOUND
    assert fig["slip_max"] < WBID_SLIP_BOUND  # ground-point displacement, the 1 cm
    # CoP of the measured forces inside the hull of the wheels in contact (shapely, own code)
    from shapely.geometry import MultiPoint, Point

    fz = res.contact_forces[:, :, 2]
    margins = []
    for i in range(0, res.n, 20):
        on = res.contact[i]
        if on.sum() < 3:
            margins.append(-1.0)
            continue
        cop = (fz[i, on, None] * res.contact_pos[i, on, :2]).sum(0) / fz[i, on].sum()
        hull = MultiPoint([tuple(p) for p in res.contact_pos[i, on, :2]]).convex_hull
        d = hull.exterior.distance(Point(*cop))
        margins.append(d if hull.contains(Point(*cop)) else -d)
    margins = np.array(margins)
    assert np.mean(margins < 1e-3) < WBID_EDGE_FRACTION_BOUND
    # fewer samples on a support edge than the joint-PD playback of the same plan
    _, marg_pd = sim.cop_margins(walked[0], stride=20)
    assert np.mean(margins < 1e-3) < np.mean(marg_pd[np.isfinite(marg_pd)] < 1e-3)


def test_sliding_velocity_matches_pinocchio(robot, walked_wbid):
    """slide_vel (MuJoCo mj_jac at the contact) equals the velocity of the wheel body's point
    at the recorded contact position from Pinocchio, with v from differences of q (wheels in
    steady contact)."""
    from centauro_gait.legs import URDF_LEG

    res = walked_wbid
    model = robot.model
    data = model.createData()
    checked = 0
    for i in range(1500, res.n - 21, 97):
        # MuJoCo's (semi-implicit) Euler step is q_i = q_{i-1} ⊕ v_i δt: the backward
        # difference is the velocity of the recorded state i. The free joint integrates the
        # world-frame linear velocity separately from the rotation (not an SE(3) screw).
        v = pin.difference(model, res.q[i - 1], res.q[i]) / res.plan.dt
        R = pin.Quaternion(*res.q[i, [6, 3, 4, 5]]).matrix()
        v[:3] = R.T @ (res.q[i, :3] - res.q[i - 1, :3]) / res.plan.dt
        pin.forwardKinematics(model, data, res.q[i], v)
        for j in np.flatnonzero(res.contact[i - 20 : i + 21].all(axis=0)):
            jid = model.getJointId(f"j_wheel_{URDF_LEG[j]}")
            Rw, ow = data.oMi[jid].rotation, data.oMi[jid].translation
            w = Rw @ data.v[jid].angular
            vp = Rw @ data.v[jid].linear + np.cross(w, res.contact_pos[i, j] - ow)
            np.testing.assert_allclose(res.slide_vel[i, j], vp, atol=1e-6)  # 0.001 mm/s
            checked += 1
    assert checked > 100
