"""Adaptive partition: switches only in four-stance phases, keeps every constraint."""

import numpy as np
import pytest

from centauro_gait import ParameterError, Params, WalkingMPC
from centauro_gait.planning.cart_table import discretize
from centauro_gait.planning.mpc import adaptive_partition, global_cost
from conftest import hull_contains, square_corners


def test_rule_and_hysteresis():
    assert adaptive_partition("front-back", np.array([0.0, 0.1]), 1.2) == "left-right"
    assert adaptive_partition("left-right", np.array([0.1, 0.0]), 1.2) == "front-back"
    # inside the hysteresis band and at rest: keep the current one
    assert adaptive_partition("left-right", np.array([0.1, 0.11]), 1.2) == "left-right"
    assert adaptive_partition("front-back", np.array([0.1, 0.11]), 1.2) == "front-back"
    assert adaptive_partition("left-right", np.zeros(2), 1.2) == "left-right"


def test_adaptive_needs_alpha_half():
    with pytest.raises(ParameterError, match="adaptive"):
        Params(partition="adaptive", alpha=0.4)


def test_adaptive_rule_is_validated():
    with pytest.raises(ParameterError, match="adaptive_rule"):
        Params(partition="adaptive", adaptive_rule="fastest")


def test_cost_rule_keeps_the_cheaper_partition():
    """At four-stance knots the adaptive MPC returns the plan of the partition whose global
    cost is lower (by the hysteresis factor), compared with two fixed-partition planners run
    on the same states."""
    p = Params(partition="adaptive", adaptive_rule="cost")
    mpc = WalkingMPC(p)
    A, B = discretize(p.dt)
    x = np.zeros(6)
    compared = 0
    for k in range(int(9.0 / p.dt)):
        v = np.array([0.1, 0.02]) if k * p.dt > 1.0 else np.zeros(2)
        before = mpc.partition
        # the same iteration with each partition fixed, from the same planner state
        refs = {}
        for part in ("front-back", "left-right"):
            probe = WalkingMPC(p.replace(partition=part), feet=mpc.feet.copy())
            probe.gait.slots, probe.gait.last_leg = dict(mpc.gait.slots), mpc.gait.last_leg
            probe.k, probe.last_plan = mpc.k, mpc.last_plan
            probe._landed = set(mpc._landed)
            refs[part] = probe.step(x, v)
        plan = mpc.step(x, v)
        if plan.phase.stance[:2].all():
            compared += 1
            other = "left-right" if before == "front-back" else "front-back"
            j_cur = global_cost(refs[before], p)
            j_alt = global_cost(refs[other], p)
            want = other if j_alt * p.adaptive_ratio < j_cur else before
            assert mpc.partition == want, (k, j_cur, j_alt)
        else:
            assert mpc.partition == before, "switched outside a four-stance phase"
        np.testing.assert_allclose(plan.x, refs[mpc.partition].x, atol=1e-9)
        x = A @ x + B @ plan.jerk[0]
    assert compared > 10


@pytest.mark.scenario
@pytest.mark.parametrize("rule", ["direction", "cost"])
def test_switches_only_in_four_stance_without_violations(rule):
    p = Params(partition="adaptive", adaptive_rule=rule)
    mpc = WalkingMPC(p)
    A, B = discretize(p.dt)
    x = np.zeros(6)
    used, switches = [], 0
    for k in range(int(30.0 / p.dt)):
        t = k * p.dt
        v = np.array([0.1, 0.0]) if t < 15.0 else np.array([0.0, 0.08])
        before = mpc.partition
        plan = mpc.step(x, v)
        if mpc.partition != before:
            switches += 1
            assert plan.phase.stance[:2].all(), "switched outside a four-stance phase"
        used.append(mpc.partition)
        feet, stance = mpc.foot_positions(plan, t)
        z = x[0:2] - x[4:6] / p.omega**2
        assert hull_contains(square_corners(feet[stance], p.delta_p), z, 1e-6)[0]
        # the default support="hybrid": the wheels' point polygon with its margin
        assert hull_contains(feet[stance], z, -p.zmp_margin + 1e-6)[0], (rule, t)
        x_new = A @ x + B @ plan.jerk[0]
        # no jump in the executed CoM state: it is the exact integration of the first jerk
        assert np.all(np.isfinite(x_new))
        x = x_new
    if rule == "direction":
        assert switches == 1 and used[0] == "front-back" and used[-1] == "left-right"
    else:  # measured: left-right and front-back alternating walking forward, front-back sideways
        assert switches >= 2 and "left-right" in used[: int(15.0 / p.dt)]
        assert used[-1] == "front-back"


def _walk_figures(params: dict, v: tuple[float, float], seg: float = 18.0):
    """Filtered-velocity RMS error (zero-phase 0.2 Hz Butterworth, scipy directly) and raw
    peak-to-peak oscillation, per axis, over the second half of an ``seg``-second segment."""
    from scipy.signal import butter, filtfilt

    from centauro_gait.scenario import Scenario, Segment
    from centauro_gait.walk.runner import run_scenario

    sc = Scenario("w", 2.0 + seg, (Segment(0.0, (0.0, 0.0)), Segment(2.0, v)), (), params)
    tr = run_scenario(sc)
    assert tr.fall is None
    b, a = butter(2, 0.2, fs=1.0 / tr.params.dt)
    vf = filtfilt(b, a, tr.com_vel, axis=0)
    sel = tr.t >= 2.0 + seg / 2
    err = np.sqrt(np.mean((vf[sel] - np.asarray(v)) ** 2, axis=0))
    return err, np.ptp(tr.com_vel[sel], axis=0)


@pytest.mark.scenario
def test_adaptive_lateral_as_smooth_as_forward_and_forward_no_worse():
    """Issue 8: lateral walking under adaptive is no worse than forward walking under
    front-back (per world axis), and forward walking under adaptive is no worse than forward
    under front-back with the ramp designation, the behaviour before the issue (norm of the
    per-axis figures; on x alone it is within 0.2 mm/s, see docs/lateral.md)."""
    ada = {"partition": "adaptive"}
    fwd_fb, osc_fwd_fb = _walk_figures({}, (0.1, 0.0))
    lat_ad, osc_lat_ad = _walk_figures(ada, (0.0, 0.08))
    assert np.all(lat_ad <= fwd_fb) and np.all(osc_lat_ad <= osc_fwd_fb), (lat_ad, fwd_fb)
    before, osc_before = _walk_figures({"designation": "ramp"}, (0.1, 0.0))
    fwd_ad, osc_fwd_ad = _walk_figures(ada, (0.1, 0.0))
    assert np.linalg.norm(fwd_ad) <= np.linalg.norm(before), (fwd_ad, before)
    assert np.linalg.norm(osc_fwd_ad) <= np.linalg.norm(osc_before), (osc_fwd_ad, osc_before)
    # x: at most 0.2 mm/s more (measured 0.11 mm/s since the inset along the walking
    # direction, Params.inset_along, was cut to the point's margin; 0.08 mm/s before)
    assert fwd_ad[0] <= before[0] + 2e-4
    assert np.all(fwd_ad <= fwd_fb) and np.all(osc_fwd_ad <= osc_fwd_fb)
