"""Closed-loop switches of issue 19: leg-odometry state estimation and pushes known to the
balance controller (``Push.known``).

Each walk runs in a child process (MuJoCo's state stays out of the test process, as in
test_closed_loop.py) that prints what the test checks as JSON: the CoM the MPC planned from
(the loop's estimate) against MuJoCo's CoM at the same instants, and the external force the
balance controller was given at every tick against the scenario's pushes.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("pinocchio")
pytest.importorskip("mujoco")

ROOT = Path(__file__).resolve().parents[2]

CHILD = r"""
import json, sys
from dataclasses import replace
import numpy as np
import centauro_gait.physics.balance as balance
from centauro_gait.physics.closed_loop import closed_loop_params, run_closed_loop
from centauro_gait.scenario import Push, Scenario, Segment

mode = sys.argv[1]
given = []
control = balance.WholeBodyID.control
def spy(self, inp):
    given.append(np.asarray(inp.f_push, float).tolist())
    return control(self, inp)
balance.WholeBodyID.control = spy
import centauro_gait.planning.mpc as mpc_mod
planned = []  # (state the MPC got, its plan's knot-1 velocity and acceleration)
mpc_step = mpc_mod.WalkingMPC.step
def spy_mpc(self, x, v, **kw):
    plan = mpc_step(self, x, v, **kw)
    planned.append([np.asarray(x, float).tolist(), plan.com_vel[1].tolist(),
                    plan.com_acc[1].tolist()])
    return plan
mpc_mod.WalkingMPC.step = spy_mpc
segs = (Segment(0.0, (0.0, 0.0)), Segment(1.0, (0.1, 0.0)))
if mode == "known":
    pushes = (Push(1.2, 0.3, (0.0, -40.0), known=True), Push(2.0, 0.3, (30.0, 0.0)))
    sc, sim = Scenario("known", 2.6, segs, pushes), closed_loop_params()
elif mode == "observer":
    sc, sim = Scenario("observer", 2.0, segs, (), {"zmp_margin": 0.04}), closed_loop_params()
elif mode == "measured":
    sc = Scenario("measured", 6.0, segs, (), {"zmp_margin": 0.04})
    sim = closed_loop_params(planner_feedback="measured")
else:
    sc = Scenario("legs", 6.0, segs, (), {"zmp_margin": 0.04})
    sim = closed_loop_params(estimator="legs")
res = run_closed_loop(sc, sim)
S, traj = res.sim, res.trajectory
idx = np.round((traj.t - S.t[0]) / (S.t[1] - S.t[0])).astype(int)
ok = idx < S.n
err = np.linalg.norm(traj.com[ok, :2] - S.com[idx[ok], :2], axis=1)
print(json.dumps({"fall": res.fall, "n": int(S.n), "given": given, "com_err": err.tolist(),
                  "dcom": traj.com_vel[ok].tolist(), "dcom_sim": np.gradient(
                      S.com[:, :2], S.t, axis=0)[idx[ok]].tolist(),
                  "feet": traj.feet.tolist(), "stance": traj.stance.tolist(),
                  "wheels": S.wheel_pos[idx[ok], :, :2].tolist(), "planned": planned,
                  "rows": np.c_[traj.com, traj.com_vel, traj.com_acc].tolist(),
                  "com_sim": S.com[idx[ok], :2].tolist()}))
"""


def _child(mode: str) -> dict:
    env = {**os.environ, "PYTHONPATH": str(ROOT / "src"), "OPENBLAS_NUM_THREADS": "1"}
    res = subprocess.run(
        [sys.executable, "-c", CHILD, mode], env=env, capture_output=True, text=True, timeout=900
    )
    assert res.returncode == 0, res.stderr[-2000:]
    return json.loads(res.stdout.strip().splitlines()[-1])


def test_leg_odometry_in_closed_loop_walks_and_estimates_the_com():
    """6 s (stand, then 0.1 m/s forward) with the base and CoM from leg odometry: no fall, and
    the CoM the MPC planned from is MuJoCo's within a few mm (measured 1.2 mm at most on the
    same walk of report-margin4's first 6 s), its velocity within a few cm/s of MuJoCo's."""
    out = _child("legs")
    assert out["fall"] is None and out["n"] == 6000
    err = np.array(out["com_err"])
    dv = np.linalg.norm(np.array(out["dcom"]) - np.array(out["dcom_sim"]), axis=1)
    print(f"\nestimated CoM error: median {1e3 * np.median(err):.2f} mm, max {1e3 * err.max():.2f}")
    print(f"CoM velocity error: median {1e3 * np.median(dv):.2f} mm/s, max {1e3 * dv.max():.1f}")
    assert err.max() < 0.005
    assert np.median(dv) < 0.005


def test_a_known_push_reaches_the_balance_controller_and_an_unknown_one_does_not():
    out = _child("known")
    assert out["fall"] is None
    f = np.array(out["given"])  # (ticks, 2) the controller's external force
    t = np.arange(len(f)) * 0.001
    during_known = (t >= 1.2) & (t < 1.5 - 1e-9)
    np.testing.assert_allclose(f[during_known], [[0.0, -40.0]] * int(during_known.sum()))
    np.testing.assert_array_equal(f[~during_known], 0.0)  # the unknown push at 2 s is not given


def test_measured_feedback_freezes_the_measured_footholds():
    """``planner_feedback="measured"``: the MPC gets the measured time, contact flags and wheel
    positions. 6 s without a fall, and a leg's foothold in the plan right after its touchdown
    is where MuJoCo had the wheel at that MPC step (the planner froze the measurement, not its
    own landing point); the two differ by the wheels' tracking error, so the test can fail."""
    out = _child("measured")
    assert out["fall"] is None and out["n"] == 6000
    feet, stance = np.array(out["feet"]), np.array(out["stance"], dtype=bool)
    wheels = np.array(out["wheels"])
    k, j = np.nonzero(stance[1:] & ~stance[:-1])
    k = k + 1
    assert len(k) >= 3
    dev = np.linalg.norm(feet[k, j] - wheels[k, j], axis=1)
    print(f"\nfrozen footholds vs measured wheels: max {1e3 * dev.max():.2e} mm over {len(k)}")
    assert dev.max() < 1e-9


def test_the_mpc_plans_from_the_measured_position_and_the_observed_velocity():
    """The closed loop's default (``closed_loop_params``): the MPC gets MuJoCo's CoM position,
    the velocity ċ_pred + L (ċ − ċ_pred) with ċ_pred the previous plan's knot-1 velocity (from
    the plans the MPC returned) and L = ``state_gain``, and the previous plan's knot-1
    acceleration (``com_acc="plan"``); ``trajectory.npz`` holds the measured state."""
    from centauro_gait.physics.closed_loop import closed_loop_params

    sim = closed_loop_params()
    L = sim.state_gain
    assert sim.com_acc == "plan" and 0 < L < 1
    out = _child("observer")
    assert out["fall"] is None and out["n"] == 2000
    rows, com_sim = np.array(out["rows"]), np.array(out["com_sim"])
    np.testing.assert_allclose(rows[:, :2], com_sim, atol=1e-12)  # measured positions
    x = np.array([p[0] for p in out["planned"]])
    v1 = np.array([p[1] for p in out["planned"]])
    a1 = np.array([p[2] for p in out["planned"]])
    assert len(x) == len(rows) == 40
    np.testing.assert_allclose(x[:, :2], rows[:, :2], atol=1e-12)
    np.testing.assert_allclose(x[1:, 2:4], v1[:-1] + L * (rows[1:, 2:4] - v1[:-1]), atol=1e-9)
    np.testing.assert_allclose(x[1:, 4:6], a1[:-1], atol=1e-9)
    np.testing.assert_allclose(rows[1:, 4:6], a1[:-1], atol=1e-9)
    # the measurement differs from the prediction, so the blend is not the measurement
    assert np.abs(rows[1:, 2:4] - v1[:-1]).max() > 1e-5
