"""The closed loop's control tick computes what it computed before it was made cheaper (issue 19).

tests/physics/data/tick_reference.npz was recorded on 3aafee3 (re-recorded on e17a083, the same code
with the IK's acceleration bound acc_max, after which the tick was made cheaper; its ``turn02__``
part re-recorded on a7eee4e, whose swing hip-yaw posture weight on walks with a heading plan
changes the turning IK, key ``turn02_commit``) by benchmarks/record_tick_reference.py: at
sampled ticks of two closed-loop runs (report-margin4 walking forward, turn02 turning in place)
the inputs and internal state of the whole-body IK
and of the balance controller and what they returned. Here the same inputs and state go to the
current code.

Bounds, measured on 3aafee3 itself by perturbing the recorded q by 1e-15 (relative, a few
ulps; what another order of the same arithmetic does): the IK's velocities moved by at most
1.5e-12 rad/s, so IK outputs are checked to 1e-9. The balance QP's force distribution is
nearly free (its only cost is w_force = 1e-6 ‖f‖²: the internal forces between the wheels), so
its torques and forces moved by up to 5e-7 N·m / 7.4e-7 N (median 1.7e-8) and its accelerations
by < 1e-10 under the same perturbation: torques and forces are checked to 1e-5 (N·m, N),
accelerations to 1e-8 (m/s², rad/s²). Changing a gain by 1e-4 (kp_com × 1.0001) moves them by
3.5e-4 N·m and 4.3e-5 rad/s², far outside both.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from centauro_gait.physics.balance import WbidInput, WholeBodyID
from centauro_gait.physics.closed_loop import closed_loop_ik, closed_loop_params
from centauro_gait.physics.reference import WbidReference
from centauro_gait.wholebody.ik import PostureTargets, TaskTargets, WholeBodyIK
from centauro_gait.wholebody.robot import load_robot

DATA = Path(__file__).parent / "data" / "tick_reference.npz"
TOL = 1e-9  # IK outputs
TOL_FORCE = 1e-5  # balance torques (N·m) and forces (N)
TOL_ACC = 1e-8  # balance accelerations
REF_KEYS = ("com", "dcom", "ddcom", "feet", "dfeet", "ddfeet", "rot", "omega", "domega", "qj")


@pytest.fixture(scope="module")
def robot():
    return load_robot()


@pytest.fixture(scope="module")
def ref():
    with np.load(DATA) as z:
        return {k: z[k] for k in z.files}


def _case(ref, name):
    pre = f"{name}__"
    return {k[len(pre) :]: v for k, v in ref.items() if k.startswith(pre)}


def _close(a, b, what, tol=TOL):
    err = float(np.max(np.abs(np.asarray(a, dtype=float) - np.asarray(b, dtype=float))))
    assert err <= tol, f"{what}: max |difference| {err:.3g} > {tol:g}"


@pytest.mark.parametrize("name", ["margin4", "turn02"])
def test_ik_tick_matches_reference(robot, ref, name):
    c = _case(ref, name)
    post = PostureTargets(c["posture_q"], c["posture_R"], c["posture_knee"])
    ik = WholeBodyIK(robot, replace(closed_loop_ik(), dt=0.001), post)
    assert len(c["tick"]) > 100
    for k in range(len(c["tick"])):
        ik._axle_ref = [None if np.isnan(a[0]) else a.copy() for a in c["ik_axle_ref"][k]]
        s = c["ik_axle_s"][k]
        ik._axle_s = None if np.isnan(s[0]) else s.copy()
        ik._was_stance = c["ik_was_stance"][k].astype(bool)
        xp = c["ik_x_prev"][k]
        ik.x_prev = None if np.isnan(xp[0]) else xp.copy()
        yaw = float(c["ik_yaw"][k])
        target = TaskTargets(
            c["ik_com"][k],
            c["ik_com_vel"][k],
            c["ik_feet"][k],
            c["ik_feet_vel"][k],
            c["ik_stance"][k].astype(bool),
            None if np.isnan(yaw) else yaw,
            float(c["ik_yaw_rate"][k]),
        )
        x, info = ik.solve(c["ik_q"][k].copy(), target)
        what = f"{name} tick {int(c['tick'][k])}"
        _close(x, c["ik_x"][k], f"{what} IK velocity")
        _close(info.com_error, c["ik_com_error"][k], f"{what} IK CoM error")
        _close(info.feet_error, c["ik_feet_error"][k], f"{what} IK feet error")
        _close(info.knee_distance, c["ik_knee"][k], f"{what} IK knee distances")
        assert (info.status == "ok") == bool(c["ik_status_ok"][k]), what
        q_next, v = ik.integrate(c["ik_q"][k].copy(), x)
        _close(q_next, c["ik_q_next"][k], f"{what} IK q")
        _close(v, c["ik_v"][k], f"{what} IK v")


@pytest.mark.parametrize("name", ["margin4", "turn02"])
def test_balance_tick_matches_reference(robot, ref, name):
    c = _case(ref, name)
    wb = WholeBodyID(robot, closed_loop_params().wbid)
    for k in range(len(c["tick"])):
        rows = {key: c[f"wb_ref_{key}"][k : k + 1] for key in REF_KEYS}
        rows |= {key: c[f"wb_ref_{key}"][k : k + 1] for key in ("vj", "aj")}
        wb.anchor = c["wb_anchor"][k].copy()
        inp = WbidInput(
            q=c["wb_q"][k].copy(),
            v=c["wb_v"][k].copy(),
            ref=WbidReference(**rows),
            i=0,
            stance=c["wb_stance"][k].astype(bool),
            load=c["wb_load"][k].copy(),
            anchor_on=c["wb_anchor_on"][k].astype(bool),
            f_push=c["wb_f_push"][k].copy(),
        )
        tau, f = wb.control(inp)
        what = f"{name} tick {int(c['tick'][k])}"
        _close(tau, c["wb_tau"][k], f"{what} balance torques", TOL_FORCE)
        _close(f, c["wb_f"][k], f"{what} balance forces", TOL_FORCE)
        _close(wb.last_acc, c["wb_acc"][k], f"{what} balance accelerations", TOL_ACC)
        assert wb.relaxed == bool(c["wb_relaxed"][k]), what


def test_stance_changes_sampled(ref):
    """The sample covers lift-offs and touchdowns (the axle ramp, the anchors, swing tasks)."""
    for name in ("margin4", "turn02"):
        st = _case(ref, name)["ik_stance"].astype(bool)
        assert (~st).any(), f"{name}: no swing sampled"
        assert np.any(np.diff(st.sum(axis=1)) != 0), f"{name}: no stance change sampled"


def test_closed_loop_run_matches_reference(ref, monkeypatch):
    """The whole loop (measurement, references, IK, balance QP, records) over the first 1.5 s
    of report-margin4, from the recorded initial configuration of the IK.

    That start is injected because the robot is placed with its four wheels exactly touching
    the floor: the 9.9e-12 rad by which the current IK's convergence differs from 3aafee3's
    decides whether MuJoCo sees one or no wheel contact at t = 0 (contact distance −4e-17 m
    against +4e-17), and the first tick's velocities then differ by 0.13 m/s. From the same
    start 3aafee3 itself, with that start perturbed by 1e-11 rad, stayed within 7e-11 (sim and
    IK configurations) and 8e-8 (torques, forces) of its own run; bounds 1e-9 and 1e-5 as above.
    """
    from centauro_gait.physics import closed_loop as cl
    from centauro_gait.scenario import Scenario, load_scenario

    q0 = ref["run_ik_q"][0]
    converge = cl.converge

    def from_recorded_start(*args, **kwargs):
        q, it, err = converge(*args, **kwargs)
        assert np.abs(q - q0).max() < 1e-9  # the same start up to the IK's rounding
        return q0.copy(), it, err

    monkeypatch.setattr(cl, "converge", from_recorded_start)
    base = load_scenario(str(Path(__file__).parents[2] / "examples/scenarios/report-margin4.toml"))
    sc = Scenario(base.name, float(ref["run_duration"]), base.segments, base.pushes, base.params)
    res = cl.run_closed_loop(sc)
    assert res.fall is None
    e = int(ref["run_every"])
    _close(res.sim.q[::e], ref["run_sim_q"], "simulated configuration")
    _close(res.joints.q[::e], ref["run_ik_q"], "IK configuration")
    _close(res.sim.tau[::e], ref["run_tau"], "applied torques", TOL_FORCE)
    _close(res.sim.controller_forces[::e], ref["run_forces"], "balance forces", TOL_FORCE)
