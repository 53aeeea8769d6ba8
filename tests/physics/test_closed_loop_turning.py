"""Turning walks in closed loop in MuJoCo (issue 18 item 6, issue 19 item 5): ``walk --physics``.

The issue's turning walks (turns in place at 0.1 and 0.2 rad/s for 90° and back, the 30 s walk
on the 1 m circle at 0.1 m/s), walked by the CLI in a child process; checked on the written
files only (``sim.npz``: the simulated base and wheel points; ``trajectory.npz``: the planned
heading ``yaw``; ``joints.npz``: the planned stance), with scipy's Rotation for the base yaw.
They are marked ``scenario`` (``-m "not scenario"`` leaves no turning walk in physics). The
online heading reference itself is checked against an integration of the plans' headings
(trapezoid of the knots' rates).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
pytest.importorskip("pinocchio")
pytest.importorskip("mujoco")

from scipy.spatial.transform import Rotation  # noqa: E402

from centauro_gait.planning.cart_table import discretize  # noqa: E402
from centauro_gait.planning.mpc import WalkingMPC  # noqa: E402
from centauro_gait.planning.params import Params  # noqa: E402
from centauro_gait.runs.joints import read_joints  # noqa: E402
from centauro_gait.runs.sim import read_sim, read_sim_summary  # noqa: E402
from centauro_gait.scenario import load_scenario  # noqa: E402
from centauro_gait.wholebody.online import OnlineReferences  # noqa: E402

TILT_MAX = np.radians(10.0)
DROP_MAX = 0.1
SLIP_MAX = 0.01
#: Bound (rad) on |simulated base yaw - planned heading|: measured 0.0057, 0.0100 and 0.0065 on
#: turn01, turn02 and the circle (``yaw_err_to_plan_max_rad`` of docs/data/closed_loop_turn.json;
#: 0.0058 and 0.0072 on the 9 s turn and arc this module walked before); three times as margin.
YAW_TOL = 0.03

ROOT = Path(__file__).resolve().parents[2]


def _walk_physics(out: Path, scenario: Path) -> subprocess.CompletedProcess:
    """``centauro-gait walk --scenario ... --physics`` in a child process (as
    tests/physics/test_closed_loop.py: MuJoCo's state stays out of the test process)."""
    cmd = [sys.executable, "-m", "centauro_gait.cli", "walk", "--scenario", str(scenario)]
    cmd += ["--out", str(out), "--physics", "--quiet", "--no-plots"]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    return subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800)


def _base_yaw(quat_xyzw: np.ndarray) -> np.ndarray:
    R = Rotation.from_quat(quat_xyzw).as_matrix()
    return np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))


def test_online_heading_reference_follows_the_plans():
    """The heading of the online references equals every plan's ψ₀ at its knot and is C¹:
    its position is the integral of its rate (trapezoid per tick), its rate is continuous."""
    p = Params()
    A, B = discretize(p.dt)
    mpc = WalkingMPC(p)
    refs = OnlineReferences(p, mpc.feet.copy(), np.zeros(2))
    derived = OnlineReferences(p, mpc.feet.copy(), np.zeros(2))  # rates from the plans' yaw
    n_mpc = int(round(p.dt / refs.tick))
    x = np.zeros(6)
    yaw, rate, knots, yaw_derived = [], [], [], []
    for k in range(int(6.0 / p.dt)):
        t = k * p.dt
        cmd = np.array([0.0, 0.0, 0.2 if t < 3.0 else -0.1])
        r0 = mpc.heading.rate
        plan = mpc.step(x, cmd)
        refs.new_plan(t, plan, (r0, mpc.heading.rate))
        derived.new_plan(t, plan)
        knots.append(plan.yaw[0])
        for i in range(k * n_mpc, (k + 1) * n_mpc):
            s = refs.at(i)
            yaw.append(s.yaw)
            rate.append(s.dyaw)
            yaw_derived.append(derived.at(i).yaw)
        x = A @ x + B @ plan.jerk[0]
    yaw, rate = np.array(yaw), np.array(rate)
    assert np.allclose(yaw[::n_mpc], knots, atol=1e-12)
    dt = refs.tick
    assert np.abs(yaw[1:] - yaw[:-1] - 0.5 * dt * (rate[1:] + rate[:-1])).max() < 1e-9
    assert np.abs(np.diff(rate)).max() <= p.wz_acc_max * dt + 1e-12
    assert rate.max() > 0.19 and rate[-1] < -0.09  # it turned both ways
    assert np.abs(np.array(yaw_derived) - yaw).max() < 1e-9  # new_plan without the rates


# ------------------------------------------------- the issue's turning walks (long, CI only)
def _turn_in_place(wz: float) -> str:
    t90 = np.pi / 2 / wz
    rows = ((0.0, "[0.0, 0.0]"), (2.0, f"[0.0, 0.0, {wz}]"), (2.0 + t90, f"[0.0, 0.0, {-wz}]"))
    rows += ((2.0 + 2 * t90, "[0.0, 0.0]"),)
    segs = "".join(f"[[segment]]\nstart = {s!r}\nv = {v}\n" for s, v in rows)
    return f"duration = {2 + 2 * t90 + 4:.2f}\n" + segs


LONG = {
    "turn01": _turn_in_place(0.1),
    "turn02": _turn_in_place(0.2),
    "circle": "duration = 30.0\n[[segment]]\nstart = 0.0\nv = [0.0, 0.0]\n"
    "[[segment]]\nstart = 2.0\nv = [0.1, 0.0, 0.1]\n",
}
#: Measured by ``python benchmarks/bench_closed_loop.py --turn`` (docs/data/closed_loop_turn.json):
#: none now. turn02 was a strict xfail (stance-wheel slip 11.6 mm on RL) until the swing's hip
#: yaw got its own posture weight on walks with a heading plan (IKParams.w_posture_hip_yaw,
#: hip_yaw_walks "heading"; benchmarks/turn_slip_mechanism.py gives the mechanism).
LONG_XFAIL: dict[str, str] = {}


@pytest.fixture(scope="module")
def long_walk(request, tmp_path_factory):
    """``walk --physics`` of LONG[name] (name: the indirect parameter of the test)."""
    d = tmp_path_factory.mktemp(f"long-{request.param}")
    toml = d / f"{request.param}.toml"
    toml.write_text(LONG[request.param])
    out = d / "run"
    return request.param, out, _walk_physics(out, toml)


@pytest.mark.scenario
@pytest.mark.parametrize(
    "long_walk",
    [
        pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=LONG_XFAIL[n]))
        if n in LONG_XFAIL
        else n
        for n in sorted(LONG)
    ],
    indirect=True,
)
def test_issue_turning_walks_in_closed_loop(long_walk, slip):
    """Issue 18 item 6 / issue 19 item 5 on the simulated files: the whole walk without a fall
    (none in the summaries, height drop < 0.1 m, tilt off the commanded base < 10°),
    stance-wheel slip ≤ 1 cm, the simulated base yaw within YAW_TOL of the planned heading, the
    base's yaw rate over the
    second half of each turning command within 10 %, the circle's radius within 5 %, and the
    commanded |q̈| within JOINT_ACC_BOUND."""
    from scipy.optimize import least_squares

    from centauro_gait.wholebody.ik import JOINT_ACC_BOUND

    name, out, proc = long_walk
    assert proc.returncode == 0, proc.stderr[-2000:]
    S, J = read_sim(out), read_joints(out)
    traj = np.load(out / "trajectory.npz")
    n = len(S.t)
    assert not read_sim_summary(out)["falls"]
    assert json.loads((out / "summary.json").read_text())["fall"] is None
    assert S.t[-1] >= load_scenario(str(out.parent / f"{name}.toml")).duration - 2e-3  # all of it
    assert S.base_pos[0, 2] - S.base_pos[:, 2].min() < DROP_MAX
    z = Rotation.from_quat(S.base_quat).apply([0.0, 0.0, 1.0])
    z_ik = Rotation.from_quat(J.q[:n, 3:7]).apply([0.0, 0.0, 1.0])
    assert np.arccos(np.clip(np.sum(z * z_ik, axis=1), -1, 1)).max() < TILT_MAX
    assert slip(S.wheel_pos, J.stance[:n], grace=50).max() <= SLIP_MAX
    yaw = _base_yaw(S.base_quat)
    err = np.abs(yaw - yaw[0] - np.interp(S.t, traj["t"], traj["yaw"]))
    print(f"\n{name}: |simulated base yaw - planned heading| max {err.max():.4f} rad")
    assert err.max() <= YAW_TOL
    cmd, t_k = traj["cmd"], traj["t"]
    starts = np.flatnonzero(np.r_[True, np.any(np.diff(cmd, axis=0) != 0, axis=1)])
    ends = np.r_[starts[1:], len(t_k)]
    for a, b in zip(starts, ends, strict=True):
        wz, t0, t1 = cmd[a, 2], t_k[a], t_k[b - 1] + float(traj["dt"])
        if wz == 0.0:
            continue
        m = (S.t >= (t0 + t1) / 2) & (S.t <= t1)
        rate = np.polyfit(S.t[m], yaw[m], 1)[0]
        print(f"\n{name} {t0:.1f}-{t1:.1f} s: yaw rate {rate:.4f} for {wz}")
        assert abs(rate - wz) <= 0.1 * abs(wz)
        if np.any(cmd[a, :2]):
            xy = S.com[m, :2]

            def res(q, xy=xy):
                return np.hypot(xy[:, 0] - q[0], xy[:, 1] - q[1]) - q[2]

            r_cmd = np.hypot(*cmd[a, :2]) / abs(wz)
            radius = least_squares(res, [xy[:, 0].mean(), xy[:, 1].mean(), r_cmd]).x[2]
            print(f"radius {radius:.3f} m for {r_cmd:.3f}")
            assert abs(radius - r_cmd) <= 0.05 * r_cmd
    acc = np.abs(np.diff(J.v[:, 6:], axis=0)) / float(J.t[1] - J.t[0])
    assert acc.max() <= JOINT_ACC_BOUND


def test_turning_physics_needs_the_joint_planner(tmp_path):
    """Only the joint planner plans a heading: a turning walk with ``--planner fixed`` is a
    user mistake (exit 2, one line naming the planner), before any simulation."""
    toml = tmp_path / "turn.toml"
    toml.write_text(LONG["turn01"])
    cmd = [sys.executable, "-m", "centauro_gait.cli", "walk", "--scenario", str(toml)]
    cmd += ["--out", str(tmp_path / "run"), "--physics", "--quiet", "--planner", "fixed"]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 2, proc.stderr
    assert "planner='fixed'" in proc.stderr and "Traceback" not in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1
