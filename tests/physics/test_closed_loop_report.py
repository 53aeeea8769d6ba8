"""Issue 19 item 1 on the built-in ``report`` itself (1 cm ZMP margin) in closed loop.

With the cart-table ZMP the closed-loop ``report`` fell at 41.56 s (docs/sim.md, *Closed
loop*; docs/data/closed_loop_report_1cm.json): the whole-body ZMP of the IK's motion is about
2 cm (median) off the cart-table ZMP while a leg swings (benchmarks/zmp_model_error.py,
docs/data/zmp_model_error.json), more than the margin. The closed loop plans with the swinging
legs' ZMP shift (``Params.zmp_model="swing_legs"``, :func:`closed_loop_planner_params`).
Measured on the files written (``sim.npz``: simulated base, CoM and wheel points; ``joints.npz``:
the IK's commands), not on the plan.
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

os.environ.setdefault("MUJOCO_GL", "egl")
pytest.importorskip("pinocchio")
pytest.importorskip("mujoco")

from centauro_gait.physics.closed_loop import closed_loop_ik, closed_loop_planner_params  # noqa: E402
from centauro_gait.runs.joints import read_joints  # noqa: E402
from centauro_gait.runs.sim import read_sim, read_sim_summary  # noqa: E402
from centauro_gait.scenario import load_scenario  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]


def _z_axis(quat_xyzw: np.ndarray) -> np.ndarray:
    q = quat_xyzw / np.linalg.norm(quat_xyzw, axis=1, keepdims=True)
    x, y, z, w = q.T
    return np.stack([2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)], axis=1)


def test_closed_loop_plans_report_with_the_swing_legs_model():
    """The closed loop's default planner model, and a scenario's own choice wins."""
    sc = load_scenario("report")
    assert sc.make_params().zmp_model == "cart_table"  # open loop: the report's model
    assert closed_loop_planner_params(sc).zmp_model == "swing_legs"
    assert closed_loop_planner_params(sc, "fixed").zmp_model == "cart_table"
    own = load_scenario("report")
    own = type(own)(own.name, own.duration, own.segments, own.pushes, {"zmp_model": "cart_table"})
    assert closed_loop_planner_params(own).zmp_model == "cart_table"


@pytest.fixture(scope="module")
def report_1cm(tmp_path_factory):
    """``walk --scenario report --physics`` (60 s in closed loop) in a child process."""
    d = tmp_path_factory.mktemp("report-1cm-physics")
    cmd = [sys.executable, "-m", "centauro_gait.cli", "walk", "--scenario", "report"]
    cmd += ["--out", str(d), "--physics", "--quiet", "--no-plots"]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    rc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800).returncode
    return d, rc


@pytest.mark.scenario
def test_report_1cm_closed_loop_stays_up_slips_under_1cm_and_tracks(report_1cm, slip):
    d, rc = report_1cm
    S, J = read_sim(d), read_joints(d)
    assert rc == 0 and not read_sim_summary(d)["falls"]
    assert S.t[-1] >= 60.0 - 2e-3
    n = len(S.t)
    drop = S.base_pos[0, 2] - S.base_pos[:, 2].min()
    cos = np.sum(_z_axis(S.base_quat) * _z_axis(J.q[:n, 3:7]), axis=1)
    tilt = np.degrees(np.arccos(np.clip(cos, -1, 1)).max())
    s = slip(S.wheel_pos, J.stance[:n], grace=50)
    print(f"\ndrop {drop * 1e3:.1f} mm, tilt off commanded {tilt:.2f} deg, slip {s * 1e3} mm")
    assert drop < 0.1 and tilt < 10.0
    assert s.max() <= 0.01  # every stance wheel (m)
    for a, b, v in load_scenario("report").segment_bounds():
        if not np.any(v):
            continue
        m = (S.t >= (a + b) / 2) & (S.t <= b)
        vm = (S.com[m][-1, :2] - S.com[m][0, :2]) / (S.t[m][-1] - S.t[m][0])
        axis = int(np.argmax(np.abs(v)))
        assert abs(vm[axis] - v[axis]) <= (0.10 if axis == 0 else 0.20) * abs(v[axis])
    acc = np.abs(np.diff(J.v[:, 6:], axis=0)) / float(J.t[1] - J.t[0])
    assert acc.max() <= closed_loop_ik().acc_max * (1 + 1e-9)  # the IK's bound (rad/s²)
