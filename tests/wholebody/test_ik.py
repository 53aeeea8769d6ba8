"""Tests of the whole-body IK (issue 4): references, model, hierarchy, limits, output files.

Limits, CoM and contact points are re-derived here from the URDF (xml.etree) and plain
Pinocchio calls on the written ``joints.npz``, independently of the IK's internal tables.
"""

from __future__ import annotations

import csv
import xml.etree.ElementTree as ET
from dataclasses import replace

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio")

from centauro_gait.exceptions import IKError, ParameterError  # noqa: E402
from centauro_gait.legs import URDF_LEG  # noqa: E402
from centauro_gait.planning.params import Params  # noqa: E402
from centauro_gait.runs.joints import read_joints, write_csv  # noqa: E402
from centauro_gait.runs.summary import RunSummary, read_params, write_summary  # noqa: E402
from centauro_gait.runs.trajectory import read_trajectory, write_trajectory  # noqa: E402
from centauro_gait.wholebody.ik import (  # noqa: E402
    KNEE_PAIRS,
    IKParams,
    PostureTargets,
    TaskTargets,
    WholeBodyIK,
)
from centauro_gait.wholebody.pipeline import prepare, run_ik, run_ik_on_dir, track  # noqa: E402
from centauro_gait.wholebody.posture import check_stance, initial_posture, stance_targets  # noqa: E402
from centauro_gait.wholebody.references import build_references, com_reference  # noqa: E402
from centauro_gait.wholebody.robot import load_robot  # noqa: E402
from centauro_gait.wholebody.scripted_crawl import scripted_crawl  # noqa: E402

MM = 1e-3
PARAMS = Params()


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def walk_dir(tmp_path_factory):
    """A 4 s scripted crawl (with lateral sway and a push) transferred at 1 kHz."""
    d = tmp_path_factory.mktemp("walk")
    traj = scripted_crawl(duration=4.0, v=(0.1, 0.0), sway=0.03, push=(2.0, 2.1, 0.0, -0.3))
    write_trajectory(d, traj)
    write_summary(d, RunSummary(params=PARAMS.to_dict()))
    res = run_ik_on_dir(d, progress=False)
    write_csv(d, read_joints(d))  # joints.csv is written on request only (--csv)
    with np.load(d / "joints.npz") as data:
        joints = {k: data[k] for k in data.files}
    return d, res, joints


def _fk(robot, q):
    """Independent FK: CoM (N,3), contacts (N,4,3), knee frames and leg chains in base frame."""
    m = robot.model
    d = m.createData()
    contacts = [m.getFrameId(f"contact_{u}") for u in URDF_LEG]
    chain = [
        [m.getFrameId(f"{n}_{u}") for n in ("hip2", "knee", "ankle1", "ankle2", "contact")]
        for u in URDF_LEG
    ]
    com, feet, chains = [], [], []
    for qi in q:
        com.append(pin.centerOfMass(m, d, qi).copy())
        pin.updateFramePlacements(m, d)
        feet.append([d.oMf[f].translation.copy() for f in contacts])
        R, p0 = d.oMi[1].rotation, d.oMi[1].translation
        chains.append([[(d.oMf[f].translation - p0) @ R for f in c] for c in chain])
    return np.array(com), np.array(feet), np.array(chains)


# ----------------------------------------------------------------------------- model
def test_robot_model(robot):
    assert robot.nq == 46 and robot.nv == 45
    assert robot.mass == pytest.approx(117.118, abs=1e-3)
    assert robot.active_v.size == 41  # wheels excluded
    feet = np.array([_fk(robot, robot.q_homing[None])[1][0]])[0]
    # report order FL, FR, RR, RL: signs of x and y
    assert np.all(np.sign(feet[:, 0]) == [1, 1, -1, -1])
    assert np.all(np.sign(feet[:, 1]) == [1, -1, -1, 1])
    # homing_balanced from the SRDF, parsed independently
    srdf = ET.parse(robot.srdf_path).getroot()
    gs = next(g for g in srdf.iter("group_state") if g.get("name") == "homing_balanced")
    for j in gs.iter("joint"):
        idx = robot.model.joints[robot.model.getJointId(j.get("name"))].idx_q
        assert robot.q_homing[idx] == pytest.approx(float(j.get("value")))


# ------------------------------------------------------------------------ references
def test_com_reference_is_exact_piecewise_cubic():
    from scipy.integrate import solve_ivp

    traj = scripted_crawl(duration=2.0, sway=0.03, push=(0.6, 1.1, 0.3, -0.4))
    refs = build_references(traj, PARAMS.h, PARAMS.swing_time, rate=1000.0)
    # independent integration of x''' = u_k from each knot state (acc includes the push)
    for k in range(traj.n_knots):
        x0 = np.concatenate([traj.com[k], traj.com_vel[k], traj.com_acc[k] + traj.push_acc[k]])
        u = traj.jerk[k]

        def f(_t, x, u=u):
            return np.concatenate([x[2:4], x[4:6], u])

        mask = (refs.t >= traj.t[k] - 1e-9) & (refs.t < traj.t[k] + traj.dt - 1e-9)
        taus = np.clip(refs.t[mask] - traj.t[k], 0.0, traj.dt)
        sol = solve_ivp(f, (0.0, traj.dt), x0, t_eval=taus, rtol=1e-12, atol=1e-14)
        assert np.allclose(refs.com[mask, :2], sol.y[:2].T, atol=1e-10)
        assert np.allclose(refs.com_vel[mask, :2], sol.y[2:4].T, atol=1e-9)
    assert np.allclose(refs.com[:, 2], PARAMS.h)
    # not an interpolation of the knots: mid-interval points differ from the chord
    mid = com_reference(traj, traj.t[:-1] + traj.dt / 2, PARAMS.h)[0][:, :2]
    chord = (traj.com[:-1] + traj.com[1:]) / 2
    assert np.abs(mid - chord).max() > 1e-6


def test_swing_references_start_and_stop_at_rest():
    traj = scripted_crawl(duration=4.0)
    refs = build_references(traj, PARAMS.h, PARAMS.swing_time, rate=1000.0, lift_height=0.1)
    dt = 1e-3
    assert len(refs.swings) >= 4
    for seg in refs.swings:
        if seg.t1 > refs.t[-1]:
            continue  # still swinging at the end of the file
        i0 = int(np.argmin(np.abs(refs.t - seg.t0)))
        i1 = int(np.argmin(np.abs(refs.t - seg.t1)))
        p = refs.feet[:, seg.leg]
        v_lift = np.linalg.norm(p[i0 + 1] - p[i0]) / dt
        v_land = np.linalg.norm(p[i1] - p[i1 - 1]) / dt
        v_mid = np.linalg.norm(p[(i0 + i1) // 2 + 1] - p[(i0 + i1) // 2]) / dt
        assert v_lift < 1e-3 and v_land < 1e-3
        assert v_mid > 0.05  # the foot does move in between
        assert p[(i0 + i1) // 2, 2] == pytest.approx(0.1, abs=1e-3)
        assert np.allclose(p[i0, :2], seg.p0, atol=1e-12)
        assert np.allclose(p[i1, :2], seg.p1, atol=1e-12)
    # stance feet do not move in the references and stand on the ground
    st = refs.stance[1:] & refs.stance[:-1]
    moves = np.linalg.norm(np.diff(refs.feet, axis=0), axis=2)
    assert moves[st].max() == 0.0
    assert np.all(refs.feet[refs.stance][:, 2] == 0.0)


# --------------------------------------------------------------------- reachability
def test_nominal_stance_reachable_and_bad_stance_not(robot):
    chk = check_stance(robot, PARAMS.stance_length, PARAMS.stance_width, PARAMS.h)
    assert chk.reachable and chk.converged and chk.task_error < 1e-6
    assert chk.min_margin_legs > 0.3
    com, feet, _ = _fk(robot, chk.q[None])
    assert np.allclose(com[0], [0, 0, PARAMS.h], atol=1e-6)
    expect = np.column_stack([PARAMS.nominal_offsets, np.zeros(4)])
    assert np.allclose(feet[0], expect, atol=1e-6)
    too_high = check_stance(robot, 0.9, 0.5, 1.05, max_iter=1500)
    assert not too_high.reachable
    with pytest.raises(IKError):
        initial_posture(robot, 0.9, 0.5, 1.05)


# -------------------------------------------------------------------------- walking
def test_tracking_errors_below_1mm(robot, walk_dir):
    _, _, J = walk_dir
    com, feet, _ = _fk(robot, J["q"])
    assert np.linalg.norm(com - J["com_ref"], axis=1).max() <= 1 * MM
    assert np.linalg.norm(feet - J["feet_ref"], axis=2).max() <= 1 * MM
    # the walk really walks and swings
    assert J["com_ref"][-1, 0] - J["com_ref"][0, 0] > 0.2
    assert J["feet_ref"][..., 2].max() > 0.09


def test_stance_feet_do_not_slide(robot, walk_dir):
    _, _, J = walk_dir
    _, feet, _ = _fk(robot, J["q"])
    stance = J["stance"]
    worst = 0.0
    for leg in range(4):
        start = None
        for i in range(len(stance)):
            if stance[i, leg] and start is None:
                start = i
            if start is not None:
                if not stance[i, leg]:
                    start = None
                    continue
                worst = max(worst, np.linalg.norm(feet[i, leg] - feet[start, leg]))
    assert worst <= 1 * MM


def _axle_turn(robot, q, stance) -> float:
    """Largest angle (rad) between a stance wheel's axle and its axle at touchdown (own FK:
    the wheel joints' axes from the URDF joint models, rotated by Pinocchio's placements)."""
    m = robot.model
    d = m.createData()
    jids = [m.getJointId(f"j_wheel_{u}") for u in URDF_LEG]
    local = []
    for j in jids:
        jm = m.joints[j]
        local.append(
            np.asarray(jm.extract().axis)
            if "Unaligned" in jm.shortname()
            else np.eye(3)["XYZ".index(jm.shortname()[-1])]
        )
    axles = np.empty((len(q), 4, 3))
    for i, qi in enumerate(q):
        pin.forwardKinematics(m, d, qi)
        axles[i] = [d.oMi[j].rotation @ a for j, a in zip(jids, local, strict=True)]
    worst = 0.0
    for leg in range(4):
        start = None
        for i in range(len(q)):
            if not stance[i, leg]:
                start = None
                continue
            start = i if start is None else start
            c = float(np.clip(axles[i, leg] @ axles[start, leg], -1.0, 1.0))
            worst = max(worst, float(np.arccos(c)))
    return worst


def test_stance_wheels_keep_their_axle(robot, walk_dir):
    """The axle task keeps each standing wheel's axle close to its touchdown direction (less
    steering and camber under load); without it (w_wheel_axle = 0) the IK turns standing wheels
    far more."""
    d, _, J = walk_dir
    with_task = _axle_turn(robot, J["q"][::5], J["stance"][::5])
    traj, params = read_trajectory(d), read_params(d)
    free = run_ik(traj, params, ik_params=IKParams(w_wheel_axle=0.0))  # in memory
    without = _axle_turn(robot, free.q[::5], free.stance[::5])
    print(
        f"\nlargest stance-wheel axle turn: {np.degrees(with_task):.3f}° with the task, "
        f"{np.degrees(without):.2f}° without"
    )
    # measured: 5.1° with the task (a level-2 task, it yields to the CoM and feet), 24.9° without
    assert with_task < np.radians(7.0)
    assert without > 4 * with_task


def test_joint_limits_from_urdf(robot, walk_dir):
    _, _, J = walk_dir
    urdf = ET.parse(robot.urdf_path).getroot()
    names = list(J["joint_names"])
    assert names[0] == "root_joint" and len(names) == 40
    q, v = J["q"], J["v"]
    n_checked = 0
    for jel in urdf.iter("joint"):
        if jel.get("type") not in ("revolute", "prismatic"):
            continue
        lim = jel.find("limit")
        lo, hi = float(lim.get("lower", 0.0)), float(lim.get("upper", 0.0))  # URDF default 0
        i = names.index(jel.get("name")) - 1  # 1-dof joints follow the free-flyer
        qi, vi = q[:, 7 + i], v[:, 6 + i]
        assert qi.min() >= lo - 1e-9, jel.get("name")
        assert qi.max() <= hi + 1e-9, jel.get("name")
        assert np.abs(vi).max() <= float(lim.get("velocity")) + 1e-6, jel.get("name")
        if jel.get("name").startswith("j_wheel"):
            assert np.all(qi == 0.0) and np.all(vi == 0.0)
        n_checked += 1
    assert n_checked == 39
    # quaternion stays normalised
    assert np.allclose(np.linalg.norm(q[:, 3:7], axis=1), 1.0, atol=1e-9)


def test_knee_clearance_kept(robot, walk_dir):
    _, res, J = walk_dir
    clearances = IKParams().knee_clearances()
    _, _, chains = _fk(robot, J["q"][::5])
    # along the axis separating adjacent legs, every point of the leg chain (hip pitch,
    # knee, ankle, wheel, contact) of one leg stays at least the pair's clearance from the other
    for (i, j, ax), clearance in zip(KNEE_PAIRS, clearances, strict=True):
        sep = chains[:, i, :, ax].min(axis=1) - chains[:, j, :, ax].max(axis=1)
        assert sep.min() >= clearance - 1e-6, (i, j, sep.min())
    knees = chains[:, :, 1]
    d = np.linalg.norm(knees[:, :, None] - knees[:, None], axis=3)
    assert d[:, ~np.eye(4, dtype=bool)].min() >= clearances.min() - 1e-6


def test_knee_constraint_is_what_keeps_the_clearance(robot):
    """A level-2 knee target pulling the front and rear knees together: the clearance holds."""
    q0, post, _ = initial_posture(robot, PARAMS.stance_length, PARAMS.stance_width, PARAMS.h)
    target = stance_targets((0.0, 0.0), PARAMS.stance_length, PARAMS.stance_width, PARAMS.h)
    pull = PostureTargets(
        post.q_posture, post.base_rotation, post.knee_distance - np.array([0.2, 0.2, 0.0, 0.0])
    )
    mins = {}
    for clr in (0.0, 0.26):
        prm = IKParams(knee_clearance=clr, knee_clearance_front=clr, w_knee=100.0, gain_knee=50.0)
        ik = WholeBodyIK(robot, prm, pull)
        q, mn = q0.copy(), np.inf
        for _ in range(800):
            q, _, info = ik.step(q, target)
            mn = min(mn, info.knee_distance.min())
        mins[clr] = mn
    assert mins[0.0] < 0.25  # without the constraint the knees do come closer
    assert mins[0.26] >= 0.26 - 1e-5


def test_output_files(walk_dir):
    d, res, J = walk_dir
    N = J["t"].shape[0]
    assert J["q"].shape == (N, 46) and J["v"].shape == (N, 45)
    assert J["com_ref"].shape == (N, 3) and J["feet_ref"].shape == (N, 4, 3)
    assert np.allclose(np.diff(J["t"]), 1e-3)
    traj = read_trajectory(d)
    assert J["t"][-1] == pytest.approx(traj.t_end)
    with open(d / "joints.csv") as fh:
        reader = csv.reader(fh)
        header = next(reader)
        first = np.array(next(reader), dtype=float)
    assert header[:8] == [
        "t",
        "base_x",
        "base_y",
        "base_z",
        "base_qx",
        "base_qy",
        "base_qz",
        "base_qw",
    ]
    assert header[8:] == list(J["joint_names"][1:])
    assert np.allclose(first[1:], J["q"][0], atol=1e-7)
    assert res.files["npz"] == d / "joints.npz"


# ------------------------------------------------------------------------- hierarchy
@pytest.fixture(scope="module")
def prepared():
    traj = scripted_crawl(duration=1.5)
    return prepare(traj, PARAMS)


def _conflicting(post: PostureTargets) -> PostureTargets:
    """Waist 1 rad off in yaw and every joint 0.8 rad off its posture: incompatible."""
    q = post.q_posture.copy()
    q[7:] += 0.8
    R = pin.rpy.rpyToMatrix(0.0, 0.0, 1.0)
    return PostureTargets(q, R, post.knee_distance)


def test_level2_cannot_change_level1_at_a_step(prepared):
    tr = prepared
    ikp = replace(tr.ik.p, w_waist=100.0)
    i = 700
    dt = ikp.dt
    target = TaskTargets(
        tr.refs.com[i],
        (tr.refs.com[i + 1] - tr.refs.com[i]) / dt,
        tr.refs.feet[i],
        (tr.refs.feet[i + 1] - tr.refs.feet[i]) / dt,
    )
    q = tr.q0.copy()
    out = {}
    for name, post in (("ok", tr.posture), ("conflict", _conflicting(tr.posture))):
        ik = WholeBodyIK(tr.robot, ikp, post)
        A1 = ik.build(q, target)[0]
        for mode in ("hierarchical", "weighted"):
            x, _ = ik.solve(q, target, mode)
            out[name, mode] = A1 @ x
    assert np.abs(out["ok", "hierarchical"] - out["conflict", "hierarchical"]).max() < 1e-7
    assert np.abs(out["ok", "weighted"] - out["conflict", "weighted"]).max() > 1e-3


def test_hierarchy_keeps_level1_errors_weighted_degrades(prepared):
    tr = prepared
    ikp = replace(tr.ik.p, w_waist=100.0)
    err = {}
    for name, post in (("ok", tr.posture), ("conflict", _conflicting(tr.posture))):
        for mode in ("hierarchical", "weighted"):
            res = track(WholeBodyIK(tr.robot, ikp, post), tr.refs, tr.q0, mode)
            err[name, mode] = max(res.com_error.max(), res.feet_error.max())
    # hierarchical: level-1 errors unchanged up to the second-order error of the 1 kHz
    # integration at high joint speed (well below the 1 mm budget)
    assert err["conflict", "hierarchical"] <= 1 * MM
    assert err["conflict", "hierarchical"] - err["ok", "hierarchical"] < 0.3 * MM
    # weighted single QP of the same tasks: level-1 tracking degrades
    assert err["conflict", "weighted"] > 1 * MM
    assert err["conflict", "weighted"] > 5 * err["conflict", "hierarchical"]


def test_parameter_errors():
    with pytest.raises(ParameterError, match="knee_clearance"):
        IKParams(knee_clearance=-0.1)
    with pytest.raises(ParameterError, match="knee_clearance_front"):
        IKParams(knee_clearance_front=1.5)
    with pytest.raises(ParameterError, match="gain_com"):
        IKParams(gain_com=2000.0)
    traj = scripted_crawl(duration=1.0)
    with pytest.raises(ParameterError, match="lift_height"):
        build_references(traj, 0.73, 0.6, lift_height=-1.0)
    with pytest.raises(ParameterError, match="rate"):
        build_references(traj, 0.73, 0.6, rate=0.0)


def test_parameter_errors_acc_max_and_solver():
    for bad in (0.0, -1.0, float("nan"), float("inf")):
        with pytest.raises(ParameterError, match="acc_max"):
            IKParams(acc_max=bad)
    with pytest.raises(ParameterError, match="solver"):
        IKParams(solver="no-such-solver")
    assert IKParams(acc_max=None).acc_max is None


def test_parameter_errors_hip_yaw_posture():
    for bad in (-0.1, float("nan"), float("inf")):
        with pytest.raises(ParameterError, match="w_posture_hip_yaw"):
            IKParams(w_posture_hip_yaw=bad)
    with pytest.raises(ParameterError, match="hip_yaw_walks"):
        IKParams(hip_yaw_walks="turning")
    assert IKParams().w_posture_hip_yaw == 0.05 and IKParams().hip_yaw_walks == "heading"


def _hip_yaw_in_swing(
    tr, w, n_stand: int = 50, n_swing: int = 300, yaw: float | None = 0.0, walks="heading"
) -> tuple[np.ndarray, float]:
    """Hip yaw (rad) of leg 0 at each step of the IK from tr.q0: standing for ``n_stand`` steps,
    then leg 0 swinging with its foot target 5 cm up; the posture target of that hip yaw is
    0.2 rad off the start (the IK's posture task). ``yaw``: the targets' heading (rad; None: no
    heading task, a straight walk's targets). Returns (angles, target)."""
    iq = int(tr.robot.leg_v[0, 0]) + 1
    post = tr.posture
    q_post = post.q_posture.copy()
    q_post[iq] = tr.q0[iq] + 0.2
    ikp = replace(tr.ik.p, w_posture_hip_yaw=w, hip_yaw_walks=walks)
    ik = WholeBodyIK(tr.robot, ikp, PostureTargets(q_post, post.base_rotation, post.knee_distance))
    com, feet, _, _ = ik.measure(tr.q0)
    lifted = feet.copy()
    lifted[0, 2] += 0.05
    z3, z43 = np.zeros(3), np.zeros((4, 3))
    stand, swing = np.ones(4, dtype=bool), np.array([False, True, True, True])
    q, out = tr.q0.copy(), []
    for k in range(n_stand + n_swing):
        up = k >= n_stand
        target = TaskTargets(com, z3, lifted if up else feet, z43, swing if up else stand, yaw)
        q, _, _ = ik.step(q, target)
        out.append(q[iq])
    return np.array(out), float(q_post[iq])


def test_hip_yaw_posture_weight_acts_in_swing_only(prepared):
    """``w_posture_hip_yaw`` changes nothing while the leg stands (the same steps to the bit as
    without it) and, in the swing, pulls the hip yaw toward its posture: with 0.1 it covers more
    than twice the share of a 0.2 rad offset within 0.3 s that it covers with the legs' 0.01
    (measured: 0.73 and 0.26; targets without a heading, the weight on every step)."""
    n_stand = 50
    a, target = _hip_yaw_in_swing(prepared, None, n_stand, yaw=None, walks="all")
    b, _ = _hip_yaw_in_swing(prepared, 0.1, n_stand, yaw=None, walks="all")
    assert np.array_equal(a[:n_stand], b[:n_stand])
    start = a[n_stand - 1]
    moved_a, moved_b = (a[-1] - start) / (target - start), (b[-1] - start) / (target - start)
    print(
        f"\nshare of the 0.2 rad offset covered in the swing: {moved_a:.3f} (None), {moved_b:.3f}"
    )
    assert moved_b > 0.5 and moved_b > 2 * moved_a


def test_hip_yaw_posture_weight_only_on_heading_steps(prepared):
    """With ``hip_yaw_walks="heading"`` (the default) the weight acts only on targets with a
    ``yaw``: targets without one (a straight walk's) give the same steps to the bit as
    ``w_posture_hip_yaw=None``; with a ``yaw`` the swing's hip yaw covers more than twice the
    share of its 0.2 rad offset that it covers without the weight (measured: 0.235 and 0.032;
    the heading task holds the base's yaw, which without it turns with the hip)."""
    n_stand = 50
    a, target = _hip_yaw_in_swing(prepared, None, n_stand, yaw=None)
    b, _ = _hip_yaw_in_swing(prepared, 0.1, n_stand, yaw=None)
    assert np.array_equal(a, b)
    c, _ = _hip_yaw_in_swing(prepared, None, n_stand)
    d, _ = _hip_yaw_in_swing(prepared, 0.1, n_stand)
    assert np.array_equal(c[:n_stand], d[:n_stand])
    start = c[n_stand - 1]
    moved_c, moved_d = (c[-1] - start) / (target - start), (d[-1] - start) / (target - start)
    assert moved_d > 2 * moved_c and moved_d > 0.2


def _jump_run(tr, acc_max, steps: int = 400) -> tuple[np.ndarray, float]:
    """Steps of the IK from tr.q0 on a fixed target whose first foot jumps by 5 cm in x after
    10 steps: (|q̈| (rad/s²) of the joints per step, the foot's error (m) at the end)."""
    ikp = replace(tr.ik.p, acc_max=acc_max)
    ik = WholeBodyIK(tr.robot, ikp, tr.posture)
    com, feet, _, _ = ik.measure(tr.q0)
    z3, z43 = np.zeros(3), np.zeros((4, 3))
    moved = feet.copy()
    moved[0, 0] += 0.05
    q, vs = tr.q0.copy(), []
    for k in range(steps):
        q, v, _ = ik.step(q, TaskTargets(com, z3, moved if k >= 10 else feet, z43))
        vs.append(v)
    err = float(np.linalg.norm(ik.measure(q)[1][0] - moved[0]))
    return _joint_acc(np.array(vs), ikp.dt), err


def test_acceleration_bound_holds_where_a_reference_jumps(prepared):
    """A foot target that jumps by 5 cm asks for far more than IKParams.acc_max: without the
    bound the joints jump; with it every step's |q̈| stays within it and the foot still gets
    there (the bound slows the reaching, it does not stop it)."""
    free, _ = _jump_run(prepared, None)
    bound = IKParams().acc_max
    acc, err = _jump_run(prepared, bound)
    print(
        f"\n|q̈| max: unbounded {free.max():.0f}, bounded {acc.max():.1f} rad/s²; error {err:.2e} m"
    )
    assert free.max() > 3 * bound
    # DAQP holds a bound to its primal tolerance (~1e-6 rad/s per 1 ms step: 1e-3 rad/s²)
    assert acc.max() <= bound + 1e-2 and err < 1e-3


def _joint_acc(v: np.ndarray, dt: float) -> np.ndarray:
    """(N-1, nj) |q̈| (rad/s²) of the joints from successive commanded velocities of joints.npz."""
    return np.abs(np.diff(v[:, 6:], axis=0)) / dt


def test_joint_velocities_continuous_at_lift_off(walk_dir):
    """Commands a motor can follow (issue 19, item 5): the written joint velocities change by
    at most JOINT_ACC_BOUND · δt per step, lift-offs and touchdowns included; switching the
    axle task on and off (axle_ramp = 0) jumps by several rad/s in one step at the lift-offs."""
    from centauro_gait.wholebody.ik import JOINT_ACC_BOUND

    d, res, J = walk_dir
    dt = float(J["t"][1] - J["t"][0])
    acc = _joint_acc(J["v"], dt)
    stance = J["stance"]
    lift = np.flatnonzero((stance[:-1] & ~stance[1:]).any(axis=1))
    assert len(lift) >= 3  # the crawl lifts legs
    print(f"\nmax |q̈| {acc.max():.0f} rad/s² (bound {JOINT_ACC_BOUND:g})")
    assert acc.max() <= JOINT_ACC_BOUND
    traj = read_trajectory(d)
    switched = run_ik(
        traj, read_params(d), ik_params=IKParams(axle_ramp=0.0, acc_max=None), max_time=2.0
    )
    acc0 = _joint_acc(switched.v, dt)
    lift0 = lift[lift < len(acc0) - 2]
    jump = max(acc0[k - 1 : k + 2].max() for k in lift0)
    assert jump > 10 * JOINT_ACC_BOUND  # the cause: a task switch at lift-off
