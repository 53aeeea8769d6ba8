"""A path of ``[[waypoint]]`` tables walked in closed loop in MuJoCo (issue 18's path
follower through issue 19's loop): ``walk --physics`` in a child process, checked on the
written files (``sim.npz``: the simulated CoM and wheel points; ``joints.npz``: the planned
stance; ``summary.json``: what the follower reports), with the tests' own slip measure."""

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

from centauro_gait.runs.joints import read_joints  # noqa: E402
from centauro_gait.runs.sim import read_sim  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
#: Off to the left of the start heading: the follower turns toward it while walking.
GOAL = (0.4, 0.15)
PATH = f"duration = 18.0\n[[waypoint]]\nx = {GOAL[0]}\ny = {GOAL[1]}\n"


@pytest.fixture(scope="module")
def walked(tmp_path_factory):
    d = tmp_path_factory.mktemp("path-physics")
    (d / "path.toml").write_text(PATH)
    out = d / "run"
    cmd = [sys.executable, "-m", "centauro_gait.cli", "walk", "--scenario", str(d / "path.toml")]
    cmd += ["--out", str(out), "--physics", "--quiet", "--no-plots"]
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src")}
    proc = subprocess.run(cmd, env=env, capture_output=True, text=True, timeout=1800)
    return out, proc


@pytest.mark.scenario
def test_waypoint_is_reached_by_the_simulated_robot(walked, slip):
    out, proc = walked
    assert proc.returncode == 0, proc.stderr[-2000:]
    summary = json.loads((out / "summary.json").read_text())
    assert summary["fall"] is None
    (wp,) = summary["waypoints"]
    assert wp["reached_at"] is not None
    S, J = read_sim(out), read_joints(out)
    assert S.t[-1] >= 18.0 - 2e-3
    d = np.hypot(S.com[:, 0] - GOAL[0], S.com[:, 1] - GOAL[1])
    late = S.t >= wp["reached_at"]
    print(f"\nreached at {wp['reached_at']:.2f} s; after it the CoM within {d[late].max():.3f} m")
    assert d[late].max() <= 0.05  # issue 18 item 3: reached within 5 cm, and it stays there
    s = slip(S.wheel_pos, J.stance[: len(S.t)], grace=50)
    assert s.max() <= 0.01, s
