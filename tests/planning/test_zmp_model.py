"""The swing-leg ZMP model (``Params.zmp_model="swing_legs"``, planning/multibody.py).

* the shift (S) against the whole-body ZMP computed by Pinocchio (centroidal momentum) on a
  scripted swing executed by the whole-body IK: the model explains most of the ZMP the
  cart-table model misses;
* its vertical mass against the model's leg mass (Pinocchio subtree);
* the QP: only the bounds of the polygon rows (12) move, by −N d; the default (cart-table)
  QP is unchanged; standing (no swing in the horizon) both models give the same plan;
* the cached fast path carries the shift (its plans are the reference's:
  tests/planning/test_cached.py ``swing-legs``);
* the fixed-footstep baseline moves its polygon bounds by the same shift (its plan's shifted ZMP
  inside the stance feet's hull, scipy); the NLP baseline refuses the model.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from centauro_gait.exceptions import ParameterError
from centauro_gait.planning.gait import Swing
from centauro_gait.planning.mpc import WalkingMPC
from centauro_gait.planning.multibody import polygon_shift, swing_zmp_shift
from centauro_gait.planning.params import Params
from centauro_gait.planning.qp.build import build_qp
from centauro_gait.planning.qp.point_polygon import mask_legs, point_sets, polygon_halfplanes

pin = pytest.importorskip("pinocchio")

DT = 0.001


def _scripted_swing(leg: int, stride: np.ndarray, T: float = 0.6, H: float = 0.1, pad=0.2):
    """The IK's motion (q, v per 1 ms) for one swing of ``leg`` over ``stride`` with apex H,
    the CoM held at (0, 0, h), the other feet standing; and the swing's data."""
    from centauro_gait.physics.closed_loop import closed_loop_ik
    from centauro_gait.wholebody.ik import TaskTargets, WholeBodyIK
    from centauro_gait.wholebody.posture import converge, initial_posture
    from centauro_gait.wholebody.robot import load_robot

    robot, p = load_robot(), Params()
    ikp = replace(closed_loop_ik(), dt=DT)
    q0, posture, _ = initial_posture(
        robot, p.stance_length, p.stance_width, p.h, com_xy=(0.0, 0.0), params=ikp
    )
    ik = WholeBodyIK(robot, ikp, posture)
    feet0 = np.column_stack([p.nominal_offsets, np.zeros(4)])
    com = np.array([0.0, 0.0, p.h])
    q, _, _ = converge(ik, q0, TaskTargets(com, np.zeros(3), feet0, np.zeros((4, 3))), tol=1e-9)
    ik.reset_wheel_axles()
    n = int(round((T + 2 * pad) / DT))
    Q, V = np.zeros((n, robot.nq)), np.zeros((n, robot.nv))
    for i in range(n):
        s = min(max((i * DT - pad) / T, 0.0), 1.0)
        feet, fv = feet0.copy(), np.zeros((4, 3))
        feet[leg, :2] += s**3 * (10 - 15 * s + 6 * s * s) * stride
        fv[leg, :2] = 30 * s**2 * (1 - s) ** 2 / T * stride
        feet[leg, 2] = H * 64 * s**3 * (1 - s) ** 3
        fv[leg, 2] = H * 192 * s**2 * (1 - s) ** 2 * (1 - 2 * s) / T
        stance = np.ones(4, dtype=bool)
        stance[leg] = not 0.0 < s < 1.0
        x, _ = ik.solve(q, TaskTargets(com, np.zeros(3), feet, fv, stance))
        Q[i] = q
        q, V[i] = ik.integrate(q, x)
    return robot, Q, V, feet0[:, :2], Swing(leg, 0, pad, pad + T), p


def _wholebody_minus_cart_table(robot, Q, V, p: Params, w: int = 10):
    """(n, 2) whole-body ZMP (Pinocchio's centroidal momentum, rate by central differences
    over 2w ticks) minus the cart-table ZMP of the same CoM; (n, 2) CoM."""
    model = robot.model
    data = model.createData()
    M = pin.computeTotalMass(model)
    n = len(Q)
    hg, c = np.zeros((n, 6)), np.zeros((n, 3))
    for i in range(n):
        vi = 0.5 * (V[i - 1] + V[i]) if i > 0 else V[i]
        pin.computeCentroidalMomentum(model, data, Q[i], vi)
        hg[i], c[i] = data.hg.vector, data.com[0]
    dh = np.full_like(hg, np.nan)
    dh[w:-w] = (hg[2 * w :] - hg[: -2 * w]) / (2 * w * DT)
    acc = dh[:, :3] / M
    den = p.g + acc[:, 2]
    wb = c[:, :2] - c[:, 2:3] * acc[:, :2] / den[:, None]
    wb += np.column_stack([-dh[:, 4], dh[:, 3]]) / (M * den)[:, None]
    return wb - (c[:, :2] - p.h / p.g * acc[:, :2]), c[:, :2]


@pytest.mark.parametrize(
    "leg, stride", [(0, (0.25, 0.05)), (2, (-0.2, 0.0)), (1, (0.05, -0.15))], ids=str
)
def test_swing_shift_against_pinocchio(leg, stride):
    """On a scripted swing (not the closed-loop run the defaults were fitted on) the shift (S)
    removes most of what the cart-table ZMP misses: rms residual ≤ 45 % of the rms of the
    whole-body correction (measured 33 % on the first case), and a model without the legs
    (d = 0) would leave 100 %."""
    robot, Q, V, feet, swing, p = _scripted_swing(leg, np.asarray(stride))
    ref, com = _wholebody_minus_cart_table(robot, Q, V, p)
    landing = feet.copy()
    landing[leg] += stride
    t = np.arange(len(Q)) * DT
    pred = swing_zmp_shift(p, t, [swing], feet, landing, com)
    ok = np.all(np.isfinite(ref), axis=1)
    rms = np.sqrt(np.mean(ref[ok] ** 2))
    res = np.sqrt(np.mean((ref[ok] - pred[ok]) ** 2))
    assert rms > 5e-3  # the effect is there (m)
    assert res <= 0.45 * rms, (res, rms)
    # outside the swing the legs stand: no shift
    assert np.all(pred[(t <= swing.lift_off) | (t >= swing.touchdown)] == 0.0)


def test_vertical_mass_against_leg_mass():
    """m_z (the mass that follows the foot vertically, fitted) is one leg's mass below the hip
    yaw (Pinocchio subtree) within 25 %: the fitted mass is physical, not a free gain."""
    from centauro_gait.wholebody.robot import load_robot

    model = load_robot().model
    data = model.createData()
    pin.centerOfMass(model, data, pin.neutral(model), True)  # subtree masses in data.mass
    masses = [data.mass[model.getJointId(f"hip_yaw_{i}")] for i in (1, 2, 3, 4)]
    assert np.ptp(masses) < 1e-6
    assert abs(Params().swing_leg_mass / masses[0] - 1.0) <= 0.25, (masses[0],)


def _walking_qp(p: Params, steps: int = 25):
    mpc = WalkingMPC(p, fast=False)
    x = np.zeros(6)
    v = np.array([0.1, 0.0])
    for _ in range(steps):
        plan = mpc.step(x, v)
        x = np.r_[plan.com[1], plan.com_vel[1], plan.com_acc[1]]
    phase = mpc.strategy.phase(mpc.gait, mpc.t, v, mpc.partition)
    return phase, x, v, mpc.feet.copy(), mpc.maps


def test_only_polygon_bounds_move():
    """With the model the QP differs from the cart-table one only in the upper bounds of the
    polygon rows, by −N·d (N the outward edge normals of the hull of the row's legs)."""
    p0 = Params()
    p1 = p0.replace(zmp_model="swing_legs")
    phase, x, v, feet, maps = _walking_qp(p0)
    assert any(phase.times[0] < s.touchdown and s.lift_off < phase.times[-1] for s in phase.swings)
    q0 = build_qp(p0, phase, x, v, feet, maps)
    q1 = build_qp(p1, phase, x, v, feet, maps)
    np.testing.assert_array_equal(q0.C, q1.C)
    np.testing.assert_array_equal(q0.H, q1.H)
    np.testing.assert_array_equal(q0.g, q1.g)
    np.testing.assert_array_equal(q0.l, q1.l)
    fam = q0.families["zmp_point"]
    outside = np.ones(len(q0.u), dtype=bool)
    outside[fam] = False
    np.testing.assert_array_equal(q0.u[outside], q1.u[outside])
    d = polygon_shift(p1, phase, x, v, feet)
    sets = point_sets(p0, phase)
    u0, u1 = q0.u[fam], q1.u[fam]
    np.testing.assert_array_equal(np.isfinite(u0), np.isfinite(u1))
    du = np.where(np.isfinite(u0), u1 - np.where(np.isfinite(u0), u0, 0.0), 0.0)
    du = du.reshape(p0.M, 4, 4)
    moved = 0
    for k, q in zip(*np.nonzero(sets), strict=True):
        N, _ = polygon_halfplanes(feet[mask_legs(int(sets[k, q]))], 0.0)
        np.testing.assert_allclose(du[k, q, : len(N)], -N @ d[k, q], atol=1e-12)
        moved += bool(np.any(d[k, q] != 0))
    assert moved > 0


def test_default_is_cart_table_and_standing_is_unchanged():
    """The default model is the report's; standing still (no swing) the model changes no
    plan (the shift is 0 without a swing in the horizon)."""
    assert Params().zmp_model == "cart_table"
    plans = []
    for model in ("cart_table", "swing_legs"):
        mpc = WalkingMPC(Params(zmp_model=model), fast=False)
        plans.append(mpc.step(np.zeros(6), np.zeros(2)))
    np.testing.assert_allclose(plans[0].com, plans[1].com, atol=1e-9)


def test_fast_path_carries_the_model():
    """The cached path applies the shift to its polygon rows at each step's state
    (``CachedQPSolver._model_hi``): the default picks it with the model, and its plans are
    the reference's (tests/planning/test_cached.py ``swing-legs``)."""
    assert WalkingMPC(Params(zmp_model="swing_legs")).fast


def test_bad_model_is_refused():
    with pytest.raises(ParameterError, match="zmp_model must be one of"):
        Params(zmp_model="whole_body")
    with pytest.raises(ParameterError, match="swing_leg_mass"):
        Params(swing_leg_mass=-1.0)
    with pytest.raises(ParameterError, match="support='report'"):
        Params(zmp_model="swing_legs", support="report")


def test_cart_table_walk_refuses_the_model(tmp_path):
    """The open-loop walk executes the cart-table model, whose ZMP a plan with the swing-leg
    shift leaves by design: refused before any work (one line naming the field, exit 2); the
    closed loop in MuJoCo plans with it (tests/physics/test_closed_loop.py)."""
    import subprocess
    import sys

    from centauro_gait.scenario import scenario_from_dict
    from centauro_gait.walk.runner import run_scenario

    data = {"duration": 4.0, "segment": [{"start": 0.0, "v": [0.1, 0.0]}]}
    sc = scenario_from_dict({**data, "params": {"zmp_model": "swing_legs"}})
    with pytest.raises(ParameterError, match="zmp_model='swing_legs'.*--physics"):
        run_scenario(sc)
    toml = tmp_path / "s.toml"
    toml.write_text(
        'duration = 4.0\n[params]\nzmp_model = "swing_legs"\n'
        "[[segment]]\nstart = 0.0\nv = [0.1, 0.0]\n"
    )
    cmd = [sys.executable, "-m", "centauro_gait.cli", "walk", "--scenario", str(toml)]
    res = subprocess.run(cmd + ["--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert len(res.stderr.strip().splitlines()) == 1 and "zmp_model" in res.stderr


def test_fixed_baseline_keeps_the_shifted_zmp_inside():
    """The fixed-footstep baseline (eq. 13) with the model: at every knot of plans made while a
    leg swings, the plan's ZMP plus the swinging legs' shift d lies inside the hull of the stance
    feet (scipy, conftest.hull_contains); the plan differs from the cart-table one at the same
    state, and with the cart-table model the same check fails for some knot (d matters)."""
    from centauro_gait.planning.baselines.fixed_footsteps import FixedFootstepMPC
    from conftest import hull_contains

    p1 = Params(zmp_model="swing_legs")
    mpc = FixedFootstepMPC(p1)
    twin = FixedFootstepMPC(Params())
    x, v = np.zeros(6), np.array([0.1, 0.0])
    checked, ignored_outside, differs = 0, 0, 0.0
    for i in range(50):
        plan = mpc.step(x, v)
        other = twin.step(x, v)  # same state, command and clock (heuristic feet), cart-table rows
        d = polygon_shift(p1, plan.phase, x, plan.v_ref, plan.footholds[:, 0])
        if i >= 25 and np.abs(d).max() > 1e-3:
            checked += 1
            differs = max(differs, float(np.abs(plan.com - other.com).max()))
            for k in range(1, p1.M + 1):
                st = plan.phase.stance[k]
                legs = np.flatnonzero(st)
                feet = plan.footholds[legs, plan.phase.foothold[k, legs]]
                inside, excess = hull_contains(feet, plan.zmp[k] + d[k - 1, 0], 1e-6)
                assert inside, (i, k, excess)
                ot = other.footholds[legs, other.phase.foothold[k, legs]]
                ignored_outside += not hull_contains(ot, other.zmp[k] + d[k - 1, 0], 1e-6)[0]
        x = np.r_[plan.com[1], plan.com_vel[1], plan.com_acc[1]]
    assert checked >= 5 and differs > 1e-4 and ignored_outside > 0


def test_nlp_baseline_refuses_the_model():
    from centauro_gait.planning.baselines.nlp import NLPPlanner

    with pytest.raises(ParameterError, match="zmp_model='swing_legs'.*cart_table"):
        NLPPlanner(Params(zmp_model="swing_legs"))
