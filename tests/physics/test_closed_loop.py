"""Closed-loop walking in MuJoCo (issue 19): ``centauro-gait walk --physics``.

The figures are measured on the files written (``sim.npz``: the simulated CoM, base and wheel
points; ``joints.npz``: the IK's commands), not on the planner's matrices. The online references
are checked against the plans they were built from, re-evaluated here.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")  # before MuJoCo is imported: headless rendering
pytest.importorskip("pinocchio")
pytest.importorskip("mujoco")

from centauro_gait.planning.cart_table import discretize  # noqa: E402
from centauro_gait.planning.mpc import WalkingMPC  # noqa: E402
from centauro_gait.planning.params import Params  # noqa: E402
from centauro_gait.runs.joints import read_joints  # noqa: E402
from centauro_gait.runs.sim import read_sim, read_sim_summary  # noqa: E402
from centauro_gait.scenario import Push, load_scenario  # noqa: E402
from centauro_gait.walk.instants import gait_instants  # noqa: E402
from centauro_gait.wholebody.online import OnlineReferences, poly_eval, quintic  # noqa: E402

#: The first 11 s of ``report`` (stand 3 s, 0.1 m/s forward, the planner's 1 cm ZMP margin),
#: the walk the push tests push. Their undisturbed walk is ``report`` itself (:func:`report_dir`),
#: whose first 11 s this walk equals bit for bit up to the push (:func:`_same_until`).
PUSH_BASE = (
    "duration = 11.0\n"
    "[[segment]]\nstart = 0.0\nv = [0.0, 0.0]\n[[segment]]\nstart = 3.0\nv = [0.1, 0.0]\n"
)
TILT_MAX = np.radians(10.0)
DROP_MAX = 0.1
SLIP_MAX = 0.01


def test_quintic_meets_its_boundary_conditions():
    rng = np.random.default_rng(3)
    x0, v0, a0, x1, v1, a1 = rng.normal(size=(6, 2))
    T = 0.37
    c = quintic(x0, v0, a0, x1, v1, a1, T)
    for tau, want in ((0.0, (x0, v0, a0)), (T, (x1, v1, a1))):
        got = poly_eval(c, tau)
        for g, w in zip(got, want, strict=True):
            assert np.allclose(g, w, atol=1e-9)
    # against finite differences of its own position
    h = 1e-5
    p = [poly_eval(c, 0.2 + k * h)[0] for k in (-1, 0, 1)]
    assert np.allclose((p[2] - p[0]) / (2 * h), poly_eval(c, 0.2)[1], atol=1e-6)


@pytest.fixture(scope="module")
def online():
    """References built online from a receding-horizon walk on the cart-table model with a
    disturbance the plans do not know (velocity kicks), sampled at 1 kHz."""
    p = Params()
    A, B = discretize(p.dt)
    mpc = WalkingMPC(p)
    refs = OnlineReferences(p, mpc.feet.copy(), np.zeros(2))
    n_mpc = int(round(p.dt / refs.tick))
    x = np.zeros(6)
    rng = np.random.default_rng(0)
    samples, plans = [], []
    for k in range(int(9.0 / p.dt)):
        t = k * p.dt
        plan = mpc.step(x, np.array([0.1, 0.0]) if t >= 1.0 else np.zeros(2))
        refs.new_plan(t, plan)
        plans.append(plan)
        for i in range(k * n_mpc, (k + 1) * n_mpc):
            samples.append(refs.at(i))
        x = A @ x + B @ plan.jerk[0]
        x[2:4] += rng.normal(0.0, 0.01, 2)  # unknown kicks of 1 cm/s: re-plans jump
    return refs, samples, plans, mpc


def test_online_references_are_continuous_across_replans(online):
    """Positions, velocities and accelerations of the IK's references change by O(δt) per
    tick although every plan starts from a kicked state."""
    refs, samples, _, _ = online
    dt = refs.tick
    for name in ("com", "feet"):
        pos = np.array([getattr(s, name) for s in samples])
        vel = np.array([getattr(s, "d" + name) for s in samples])
        acc = np.array([getattr(s, "dd" + name) for s in samples])
        assert np.abs(np.diff(pos, axis=0)).max() < 1.5 * dt  # |velocity| < 1.5 m/s
        assert np.abs(np.diff(vel, axis=0)).max() < 50 * dt  # velocity continuous
        # the position is the integral of the velocity (no hidden jump)
        drift = pos[1:] - pos[:-1] - 0.5 * dt * (vel[1:] + vel[:-1])
        assert np.abs(drift).max() < 1e-5
        assert np.abs(acc).max() < 50.0  # |acceleration| < 50 m/s²
        if name == "com":
            assert np.abs(np.diff(acc, axis=0)).max() < 2.0  # jerk < 2000 m/s³
    plan_vel = np.array([s.plan_com[1] for s in samples])
    jump = np.abs(np.diff(plan_vel, axis=0)).max()
    assert (
        jump > 10 * np.abs(np.diff([s.dcom for s in samples], axis=0)).max()
    )  # the plan itself jumps at the re-plans (the kicks); the blended reference does not


def test_online_swings_follow_the_plans(online):
    """Every swing lifts off and touches down at the plan's times and lands on the foothold
    the planner froze for it."""
    refs, samples, plans, mpc = online
    dt = refs.tick
    stance = np.array([s.stance for s in samples])
    planned = {
        (s.leg, round(s.lift_off, 6), round(s.touchdown, 6)) for p in plans for s in p.phase.swings
    }
    assert len(refs.landed) >= 6
    for leg, t0, t1, target in refs.landed:
        assert (leg, round(t0, 6), round(t1, 6)) in planned
        i0, i1 = int(np.ceil(t0 / dt - 1e-9)), int(np.ceil(t1 / dt - 1e-9))
        assert not stance[i0, leg] and stance[i1, leg] and stance[i0 - 1, leg]
        assert np.allclose(samples[i1].feet[leg], [*target, 0.0], atol=1e-12)
    last = {leg: target for leg, _, _, target in refs.landed}
    for leg, target in last.items():
        if not any(sw is not None and sw.leg == leg for sw in refs.swings):
            assert np.allclose(mpc.feet[leg], target, atol=1e-12)
    load = np.array([s.load for s in samples])
    assert np.all(load[~stance] == 0) and load.max() == 1.0
    assert np.abs(np.diff(load, axis=0)).max() <= dt / refs.load_ramp + 1e-9


# ------------------------------------------------------------------ closed loop in MuJoCo
def _z_axis(quat_xyzw: np.ndarray) -> np.ndarray:
    q = quat_xyzw / np.linalg.norm(quat_xyzw, axis=1, keepdims=True)
    x, y, z, w = q.T
    return np.stack([2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)], axis=1)


def _tilt(quat_xyzw: np.ndarray, quat_ref: np.ndarray | None = None) -> np.ndarray:
    """Angle (rad) of the base z axis to the vertical, or to the z axis of ``quat_ref`` (the
    commanded base orientation: the IK itself tilts the base by up to ≈ 11° on ``report``)."""
    ref = np.array([0.0, 0.0, 1.0]) if quat_ref is None else _z_axis(quat_ref)
    return np.arccos(np.clip(np.sum(_z_axis(quat_xyzw) * ref, axis=-1), -1, 1))


def _walk_physics(out: Path, scenario: str) -> int:
    """``centauro-gait walk --scenario ... --physics`` in a child process (MuJoCo's state stays
    out of the test process: in-process, a later ``mujoco.Renderer`` aborted); its exit status."""
    cmd = [sys.executable, "-m", "centauro_gait.cli", "walk", "--scenario", scenario]
    cmd += ["--out", str(out), "--physics", "--quiet", "--no-plots"]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2] / "src")}
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800).returncode


@pytest.fixture(scope="module")
def report_dir(tmp_path_factory):
    """``walk --scenario report --physics`` (60 s in closed loop, the planner's 1 cm margin),
    files only."""
    d = tmp_path_factory.mktemp("report-physics")
    return d, _walk_physics(d, "report")


def test_closed_loop_plans_report_with_the_swing_legs_model():
    """The closed loop's planner models the swinging legs' ZMP shift by default
    (``zmp_model="swing_legs"``, planning/multibody.py), and so does the fixed-footstep
    baseline (the same shift of its polygon bounds); the NLP baseline and a scenario that sets
    ``zmp_model`` keep theirs; the open-loop walk keeps the report's cart-table model."""
    from centauro_gait.physics.closed_loop import closed_loop_planner_params

    sc = load_scenario("report")
    assert sc.make_params().zmp_model == "cart_table"
    assert closed_loop_planner_params(sc).zmp_model == "swing_legs"
    assert closed_loop_planner_params(sc, "fixed").zmp_model == "swing_legs"
    assert closed_loop_planner_params(sc, "nlp").zmp_model == "cart_table"
    own = type(sc)(sc.name, sc.duration, sc.segments, sc.pushes, {"zmp_model": "cart_table"})
    assert closed_loop_planner_params(own).zmp_model == "cart_table"


@pytest.mark.scenario
def test_report_closed_loop_stays_up_and_tracks(report_dir, slip):
    """Issue 19 item 1 on ``report`` itself (1 cm margin). With the cart-table ZMP model the
    same walk fell at 41.56 s (docs/sim.md, *Closed loop*; the whole-body ZMP of the IK's
    motion is ~2 cm off the cart-table ZMP while a leg swings, docs/data/zmp_model_error.json)."""
    d, rc = report_dir
    S, J = read_sim(d), read_joints(d)
    summ = read_sim_summary(d)
    assert rc == 0 and not summ["falls"]
    assert S.t[-1] >= 60.0 - 2e-3
    drop = S.base_pos[0, 2] - S.base_pos[:, 2].min()
    tilt = _tilt(S.base_quat, J.q[: len(S.t), 3:7]).max()
    print(
        f"\nbase height drop {drop * 1e3:.1f} mm, tilt off the commanded base "
        f"{np.degrees(tilt):.2f} deg (to the vertical {np.degrees(_tilt(S.base_quat).max()):.2f})"
    )
    assert drop < DROP_MAX and tilt < TILT_MAX
    s = slip(S.wheel_pos, J.stance[: len(S.t)], grace=50)
    print(f"stance-wheel slip (mm) {np.round(s * 1e3, 1)}")
    assert s.max() <= SLIP_MAX
    sc = load_scenario("report")
    for a, b, v in sc.segment_bounds():
        if not np.any(v):
            continue
        m = (S.t >= (a + b) / 2) & (S.t <= b)
        vm = (S.com[m][-1, :2] - S.com[m][0, :2]) / (S.t[m][-1] - S.t[m][0])
        print(f"segment {a:g}-{b:g} s: v_ref {v}, simulated mean {np.round(vm, 4)}")
        axis = int(np.argmax(np.abs(v)))
        tol = 0.10 if axis == 0 else 0.20
        assert abs(vm[axis] - v[axis]) <= tol * abs(v[axis])


@pytest.mark.scenario
def test_report_closed_loop_files_and_timing(report_dir):
    d, rc = report_dir
    summ = json.loads((d / "summary.json").read_text())
    traj = np.load(d / "trajectory.npz")
    # the files of the walk as it went: all 1200 knots and no fall, or a fall reported as one
    # (exit 3, ``fall`` in the summary) with the knots before it only (survival: the test above)
    if summ["fall"] is None:
        assert rc == 0 and len(traj["t"]) == 1200
    else:
        assert rc == 3 and traj["t"][-1] < summ["fall"]["t"] and len(traj["t"]) < 1200
    # the MPC planned from the measured state: its knots are the simulated CoM
    S = read_sim(d)
    k = np.searchsorted(S.t, traj["t"][::40] - 1e-9)
    assert np.abs(traj["com"][::40] - S.com[k, :2]).max() < 1e-9
    cl = read_sim_summary(d)["closed_loop"]
    assert cl["pushes_known_to_controller"] is False
    for part in ("ik", "wbid", "mujoco", "tick", "mpc"):
        assert cl["timing"][part]["median_ms"] > 0
    assert cl["timing"]["wall_per_simulated"] > 0


@pytest.mark.scenario
def test_report_closed_loop_commands_are_continuous(report_dir):
    from centauro_gait.wholebody.ik import JOINT_ACC_BOUND

    d, _ = report_dir
    J = read_joints(d)
    acc = np.abs(np.diff(J.v[:, 6:], axis=0)) / float(J.t[1] - J.t[0])
    print(f"\nmax |q̈| of the commanded joint velocities: {acc.max():.0f} rad/s²")
    assert acc.max() <= JOINT_ACC_BOUND


def _push_instant(free: Path, kind: str) -> float:
    """The gait instant of the undisturbed closed-loop walk ``free`` after 8 s (its stance
    flags in joints.npz, 1 ms; :func:`centauro_gait.walk.instants.gait_instants`)."""
    J = read_joints(free)
    return gait_instants(J.t, J.stance, after=8.0)[kind]


@pytest.fixture(scope="module", params=["four-stance", "lift-off", "mid-swing"])
def pushed(request, tmp_path_factory, report_dir):
    """:data:`PUSH_BASE` with the report's push (60 N, 0.3 s, −y) at a gait instant of the
    undisturbed run (``report``, :func:`report_dir`), unknown to the planner and the
    controllers."""
    start = round(_push_instant(report_dir[0], request.param), 3)
    assert start < 11.0 - 1.0  # the pushed walk goes on for a second at least
    d = tmp_path_factory.mktemp(f"push-physics-{request.param}")
    toml = d / "push.toml"
    toml.write_text(
        PUSH_BASE + f"[[push]]\nstart = {start}\nduration = 0.3\nforce = [0.0, -60.0]\n"
    )
    out = d / "run"
    return out, _walk_physics(out, str(toml)), Push(start, 0.3, (0.0, -60.0)), request.param


def _landed(run: Path) -> dict:
    """{(leg, touchdown (s)): landing point (2,) m} of ``sim_summary.json``'s ``landed``."""
    landed = read_sim_summary(run)["closed_loop"]["landed"]
    return {(e["leg"], round(e["touchdown"], 6)): np.array(e["foothold"]) for e in landed}


def _wheel_points(run: Path, settle: int = 50) -> dict:
    """{(leg, touchdown (s)): simulated wheel point (2,) m ``settle`` ms after the touchdown}
    (the touchdowns of joints.npz's stance flags, the points of sim.npz)."""
    S, J = read_sim(run), read_joints(run)
    st = J.stance[: len(S.t)].astype(bool)
    out = {}
    for j in range(4):
        for k in np.flatnonzero(~st[:-1, j] & st[1:, j]) + 1:
            if k + settle < len(S.t):
                out[j, round(float(J.t[k]), 6)] = S.wheel_pos[k + settle, j, :2]
    return out


def _after(a: dict, b: dict, t0: float) -> dict:
    """{key: a - b} of the touchdowns after t0 in both."""
    return {k: a[k] - b[k] for k in sorted(a, key=lambda k: k[1]) if k[1] > t0 and k in b}


def _same_until(run: Path, free: Path, t: float) -> None:
    """The closed loop is deterministic: up to ``t`` (s), the simulated state (sim.npz) and the
    IK's commands (joints.npz) of ``run`` are those of ``free`` bit for bit, so what differs
    after ``t`` is what happened at ``t`` (the two runs' only difference), not run-to-run noise."""
    for read, keys in ((read_sim, ("base_pos", "base_quat", "com", "q", "wheel_pos", "tau")),
                       (read_joints, ("q", "v", "stance"))):  # fmt: skip
        a, b = read(run), read(free)
        n = int(np.searchsorted(a.t, t - 1e-9))
        assert n > 1000 and np.array_equal(a.t[:n], b.t[:n])
        for k in keys:
            assert np.array_equal(getattr(a, k)[:n], getattr(b, k)[:n]), (read.__name__, k)


@pytest.mark.scenario
def test_unknown_push_survived_and_footsteps_adapt(pushed, report_dir, slip):
    """Issue 19 item 2 on ``report``'s first 11 s (its 1 cm margin): the report's push, unknown
    to the planner and the controllers, at three gait instants: survived (no fall, base within
    10° of the IK's, every stance wheel's slip <= 1 cm) and the footholds placed after the push
    differ from the undisturbed walk's, which the pushed walk equals bit for bit up to the push
    (the closed loop is deterministic: no run-to-run noise to exceed), both the planned landing
    points and the simulated wheels; the first lands toward the push
    (-y). The adaptation is a few mm, not cm: the planner answers this push mostly with its ZMP
    inside the 1 cm-margin polygon (on the cart-table model, with the push in its own model, the
    footholds move 3.9-6.2 mm), and the closed loop's observers give 132 mm/s of the push's 154
    back to the CoM within 1.7 s (debug run, :func:`centauro_gait.physics.observers.drift_update`).
    Figures: ``python benchmarks/closed_loop_pushes.py --zmp-margin 0.01 --directions=-y
    --open-loop`` (docs/data/closed_loop_pushes_report.json)."""
    out, rc, push, kind = pushed
    S, J = read_sim(out), read_joints(out)
    summ = read_sim_summary(out)
    assert rc == 0 and not summ["falls"]
    assert summ["closed_loop"]["pushes_known_to_controller"] is False
    i = int(round(push.start / 0.001))
    n_stance = int(J.stance[i].sum())
    assert n_stance == (4 if kind == "four-stance" else 3), (kind, J.stance[i])
    tilt = _tilt(S.base_quat, J.q[: len(S.t), 3:7]).max()
    drop = S.base_pos[0, 2] - S.base_pos[:, 2].min()
    assert tilt < TILT_MAX and drop < DROP_MAX and S.t[-1] >= 11.0 - 2e-3
    s = slip(S.wheel_pos, J.stance[: len(S.t)], grace=50)
    assert s.max() <= SLIP_MAX, s
    free, rc_free = report_dir  # the undisturbed walk: report, whose first 11 s PUSH_BASE are
    assert rc_free == 0
    _same_until(out, free, push.start)  # no run-to-run noise: any difference is the push's
    for points in (_landed, _wheel_points):
        d = _after(points(out), points(free), push.start)
        shift = np.array([np.linalg.norm(v) for v in d.values()])
        print(
            f"\n{kind} {points.__name__}: after the push - undisturbed (mm) "
            f"{np.round(np.array(list(d.values())) * 1e3, 1).tolist()}"
        )
        assert len(d) >= 2
        assert shift.max() > 0.0
        if points is _landed:  # the first foothold placed after the push: toward it
            assert next(iter(d.values()))[1] < 0.0
