"""Commands a motor can follow under an unknown push (issue 19, item 5), in closed loop.

A 60 N x 0.3 s push in +y (the mirror of the report's -y push, which the planner answers with a
larger step: the next swing is re-aimed by up to 0.25 m while it flies) at the four-stance
instant before the first lift-off after 8 s, unknown to the planner and the controllers. Before
``IKParams.acc_max`` the swinging fore knee's commanded velocity went 0 -> 8.8 rad/s (its limit)
and back at up to 1433 rad/s² (benchmarks/closed_loop_pushes.py). Checked on the written files:
no fall, the commanded joint accelerations within ``JOINT_ACC_BOUND``, stance wheels slip < 1 cm.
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

from centauro_gait.runs.joints import read_joints  # noqa: E402
from centauro_gait.runs.sim import read_sim, read_sim_summary  # noqa: E402
from centauro_gait.scenario import scenario_from_dict  # noqa: E402
from centauro_gait.walk.instants import gait_instants  # noqa: E402
from centauro_gait.walk.runner import run_scenario  # noqa: E402

WALK = {
    "duration": 11.0,
    "params": {"zmp_margin": 0.04},
    "segment": [{"start": 0.0, "v": [0.0, 0.0]}, {"start": 3.0, "v": [0.1, 0.0]}],
}


@pytest.fixture(scope="module")
def pushed_left(tmp_path_factory):
    """The closed-loop walk with the push; the instant from the planned crawl schedule (the
    closed loop keeps the schedule of the plan: :mod:`centauro_gait.wholebody.online`)."""
    plan = run_scenario(scenario_from_dict(WALK))
    start = round(gait_instants(plan.t, plan.stance, after=8.0)["four-stance"], 3)
    d = tmp_path_factory.mktemp("push-left")
    toml = d / "push.toml"
    toml.write_text(
        "duration = 11.0\n[params]\nzmp_margin = 0.04\n"
        "[[segment]]\nstart = 0.0\nv = [0.0, 0.0]\n[[segment]]\nstart = 3.0\nv = [0.1, 0.0]\n"
        f"[[push]]\nstart = {start}\nduration = 0.3\nforce = [0.0, 60.0]\n"
    )
    out = d / "run"
    cmd = [sys.executable, "-m", "centauro_gait.cli", "walk", "--scenario", str(toml)]
    cmd += ["--out", str(out), "--physics", "--quiet", "--no-plots"]
    env = {**os.environ, "PYTHONPATH": str(Path(__file__).resolve().parents[2] / "src")}
    rc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800).returncode
    return out, rc, start


@pytest.mark.scenario
def test_pushed_walk_commands_stay_within_the_acceleration_bound(pushed_left, slip):
    from centauro_gait.wholebody.ik import JOINT_ACC_BOUND

    out, rc, start = pushed_left
    summ = read_sim_summary(out)
    assert rc == 0 and not summ["falls"]
    assert summ["closed_loop"]["pushes_known_to_controller"] is False
    J, S = read_joints(out), read_sim(out)
    assert int(J.stance[int(round(start / 0.001))].sum()) == 4  # pushed in four-stance
    acc = np.abs(np.diff(J.v[:, 6:], axis=0)) / float(J.t[1] - J.t[0])
    s = slip(S.wheel_pos, J.stance[: len(S.t)], grace=50)
    print(f"\npush at {start} s: max |q̈| {acc.max():.0f} rad/s², slip {np.round(s * 1e3, 1)} mm")
    assert acc.max() <= JOINT_ACC_BOUND
    assert s.max() < 0.01
