"""Bad input refused clearly, infeasible plans handled, property-based walks (hypothesis)."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from centauro_gait import InfeasibleQPError, ParameterError, Params, ScenarioError, WalkingMPC
from centauro_gait.legs import FOOTSPAN_PAIRS
from centauro_gait.planning.cart_table import discretize, push_increment
from centauro_gait.scenario import Push, Scenario, Segment, scenario_from_dict
from centauro_gait.walk.output import write_walk
from centauro_gait.walk.runner import run_scenario
from conftest import hull_contains, square_corners

settings.register_profile(
    "default", max_examples=6, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.register_profile(
    "long", max_examples=100, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
settings.load_profile(os.environ.get("CENTAURO_HYPOTHESIS", "default"))

#: Documented push limit of the property tests (N, for 0.3 s): well below the ~200 N lateral
#: push the planner survives without recovery (docs/robustness.md).
PUSH_LIMIT = 80.0


# ------------------------------------------------------------------ bad input
@pytest.mark.parametrize(
    "x, v, needle",
    [
        (np.full(6, np.nan), np.zeros(2), "x"),
        (np.zeros(5), np.zeros(2), "x"),
        (np.zeros(6), np.array([np.inf, 0.0]), "v_ref"),
        (np.zeros(6), np.zeros(4), "v_ref"),  # [vx, vy] or [vx, vy, wz] only
        (np.zeros(6), np.array([0.1, 0.0, np.nan]), "v_ref"),
    ],
)
def test_bad_state_or_reference(x, v, needle):
    with pytest.raises(ParameterError, match=needle):
        WalkingMPC().step(x, v)


def test_unknown_solver():
    with pytest.raises(ParameterError, match="solver"):
        WalkingMPC(solver="no-such-solver")


@pytest.mark.parametrize(
    "data, needle",
    [
        ({"segment": [{"start": 0.0, "v": [0.1, 0]}]}, "duration"),
        ({"duration": -1, "segment": [{"start": 0.0, "v": [0.1, 0]}]}, "duration"),
        ({"duration": 5, "bogus": 1, "segment": [{"start": 0.0, "v": [0, 0]}]}, "bogus"),
        (
            {"duration": 5, "segment": [{"start": 0.0, "v": [0, 0]}, {"start": 0.0, "v": [1, 0]}]},
            "segment",
        ),
        (
            {"duration": 5, "segment": [{"start": 2.0, "v": [0, 0]}, {"start": 1.0, "v": [1, 0]}]},
            "segment",
        ),
        ({"duration": 5, "segment": [{"start": 0.0, "v": [0, 0], "w": 1}]}, "w"),
        ({"duration": 5, "segment": [{"start": 0.0, "v": [0]}]}, "v"),
        (
            {
                "duration": 5,
                "segment": [{"start": 0.0, "v": [0, 0]}],
                "push": [{"start": 1, "duration": -0.3, "force": [0, 1]}],
            },
            "duration",
        ),
        (
            {"duration": 5, "segment": [{"start": 0.0, "v": [0, 0]}], "params": {"beta": 0.5}},
            "beta",
        ),
        (
            {"duration": 5, "segment": [{"start": 0.0, "v": [0, 0]}], "params": {"nope": 0.5}},
            "nope",
        ),
    ],
)
def test_bad_scenarios_name_the_field(data, needle):
    with pytest.raises(ScenarioError, match=needle):
        scenario_from_dict(data)


def test_cli_user_error_is_one_line(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text("duration = 5\n[params]\nalpha = 2.0\n[[segment]]\nstart = 0.0\nv = [0.1, 0]\n")
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "centauro_gait.cli",
            "walk",
            "--scenario",
            str(bad),
            "--out",
            str(tmp_path / "o"),
            "--quiet",
        ],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 2
    lines = [ln for ln in res.stderr.strip().splitlines() if ln]
    assert len(lines) == 1 and "alpha" in lines[0] and "Traceback" not in res.stderr


# ------------------------------------------------------ infeasible and recovery
def _pushed(force, recovery):
    return Scenario(
        "pushed",
        14.0,
        (Segment(0.0, (0.0, 0.0)), Segment(2.0, (0.1, 0.0))),
        (Push(8.0, 0.3, force),),
        {"recovery": recovery},
    )


def test_infeasible_qp_raises_typed_error_with_diagnostics():
    """The MPC itself (no runner, no fall detector) raises a typed error."""
    sc = _pushed((0.0, -1500.0), "off")
    p = sc.make_params()
    mpc, (A, B), x = WalkingMPC(p), discretize(p.dt), np.zeros(6)
    with pytest.raises(InfeasibleQPError) as info:
        for k in range(int(round(sc.duration / p.dt))):
            plan = mpc.step(x, sc.v_ref(k * p.dt))
            acc = sc.push_force(k * p.dt, (k + 1) * p.dt) / p.mass
            x = A @ x + B @ plan.jerk[0] + push_increment(acc, p.dt)
    diag = info.value.diagnostics
    assert diag.iteration is not None and diag.iteration > 160  # after the push at 8 s
    assert diag.solver and diag.status and diag.n_variables == 108


def test_push_beyond_recovery_is_a_fall_not_an_exception():
    """recovery="off": the runner's detector stops the walk before the QP fails."""
    tr = run_scenario(_pushed((0.0, -1500.0), "off"))
    assert tr.fall is not None and tr.fall["kind"] == "fall"
    assert 8.0 <= tr.fall["t"] <= 8.3 and "ZMP" in tr.fall["reason"]
    assert tr.t_end <= tr.fall["t"] + 1e-12


def test_recovery_reports_the_fall_instead_of_crashing():
    tr = run_scenario(_pushed((0.0, -1500.0), "soft"))
    assert tr.fall is not None and tr.fall["t"] >= 8.0
    assert "ZMP" in tr.fall["reason"] or "plan" in tr.fall["reason"]
    assert tr.fall["kind"] in ("fall", "solver") and tr.fall["t"] <= 8.3
    assert len(tr.t) < int(14.0 / tr.params.dt) and tr.t_end <= tr.fall["t"] + 1e-12


def test_velocity_beyond_limits_is_clipped_and_footspan_holds():
    p = Params()
    mpc = WalkingMPC(p)
    A, B = discretize(p.dt)
    x = np.zeros(6)
    u = np.array([1.0, -1.0]) / np.sqrt(2.0)
    for _ in range(200):
        plan = mpc.step(x, np.array([1.0, -1.0]))
        # scaled back along its direction onto the envelope, here the v_max box's y side
        np.testing.assert_allclose(plan.v_ref, p.max_speed(u) * u)
        np.testing.assert_allclose(plan.v_ref, [p.v_max[1], -p.v_max[1]])
        x = A @ x + B @ plan.jerk[0]
        _check_footspan(plan.footholds[:, 0], p)


# ------------------------------------------------------------ property tests
def _check_footspan(feet, p):
    for idx, (i, j) in enumerate(FOOTSPAN_PAIRS):
        lo, hi = p.footspan_bounds(idx)
        d = feet[i] - feet[j]
        assert np.all(d >= lo - 1e-6) and np.all(d <= hi + 1e-6), (i, j, d)


segments = st.lists(
    st.tuples(st.floats(-0.15, 0.15), st.floats(-0.1, 0.1), st.floats(3.0, 6.0)),
    min_size=1,
    max_size=3,
)


@pytest.mark.scenario
@given(
    segs=segments,
    partition=st.sampled_from(["front-back", "left-right"]),
    alpha=st.floats(0.35, 0.65),
    push=st.tuples(
        st.floats(-PUSH_LIMIT, PUSH_LIMIT), st.floats(-PUSH_LIMIT, PUSH_LIMIT), st.floats(2.0, 10.0)
    ),
)
def test_random_walks_keep_every_property(segs, partition, alpha, push):
    p = Params(partition=partition, alpha=alpha)
    t, seg_list = 1.0, [Segment(0.0, (0.0, 0.0))]
    for vx, vy, dur in segs:
        seg_list.append(Segment(round(t, 2), (vx, vy)))
        t += dur
    sc = Scenario("h", t + 2.0, tuple(seg_list), (Push(push[2], 0.3, (push[0], push[1])),))
    mpc = WalkingMPC(p)
    A, B = discretize(p.dt)
    x = np.zeros(6)
    prev_feet, prev_stance = None, None
    tol = 1e-6 + 0.5 * np.hypot(push[0], push[1]) / p.mass * p.dt**2
    for k in range(int(round(sc.duration / p.dt))):
        plan = mpc.step(x, sc.v_ref(k * p.dt))
        assert not plan.recovered
        feet, stance = mpc.foot_positions(plan, k * p.dt)
        assert stance.sum() >= 3
        assert np.all(np.isfinite(x))
        z = x[0:2] - x[4:6] / p.omega**2
        inside, excess = hull_contains(square_corners(feet[stance], p.delta_p), z, tol)
        assert inside, excess
        _check_footspan(plan.footholds[:, 0], p)
        if prev_feet is not None:
            still = stance & prev_stance
            assert np.all(feet[still] == prev_feet[still])
        prev_feet, prev_stance = feet, stance
        acc = sc.push_force(k * p.dt, (k + 1) * p.dt) / p.mass
        x = A @ x + B @ plan.jerk[0] + push_increment(acc, p.dt)


# ------------------------------------------------------------------ determinism
def test_same_scenario_gives_bit_identical_files(tmp_path):
    sc = Scenario(
        "det",
        8.0,
        (Segment(0.0, (0.0, 0.0)), Segment(1.0, (0.08, -0.03))),
        (Push(4.0, 0.3, (20.0, 10.0)),),
    )
    a = write_walk(run_scenario(sc), tmp_path / "a")
    b = write_walk(run_scenario(sc), tmp_path / "b")
    da, db = np.load(tmp_path / "a" / "trajectory.npz"), np.load(tmp_path / "b" / "trajectory.npz")
    assert da.files == db.files
    for key in da.files:
        if key == "mpc_time":  # wall-clock measurement, the only non-deterministic array
            continue
        assert da[key].tobytes() == db[key].tobytes(), key
    assert a["n_variables"] == b["n_variables"]
