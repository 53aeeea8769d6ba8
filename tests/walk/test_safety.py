"""The fall detector (walk.safety) and the runner's stop at the first sign of a fall.

The reference is independent of the detector: shapely polygons of the written feet, the
executed motion between knots integrated by sub-steps of the exact discretisation, and a
closed loop of the MPC run here without any detector.
"""

from __future__ import annotations

import numpy as np
import pytest
from shapely.geometry import MultiPoint, Point

from centauro_gait.exceptions import InfeasibleQPError, ParameterError, QPDiagnostics
from centauro_gait.planning.cart_table import discretize, push_increment
from centauro_gait.planning.params import Params
from centauro_gait.planning.registry import make_planner
from centauro_gait.runs.summary import read_summary
from centauro_gait.runs.trajectory import read_trajectory
from centauro_gait.scenario import Push, Scenario, Segment
from centauro_gait.walk import runner as runner_mod
from centauro_gait.walk import safety
from centauro_gait.walk.output import write_walk
from centauro_gait.walk.runner import run_scenario

SUB = 21  # sub-steps per interval of the reference (the detector samples 25 points)


# ------------------------------------------------------------------ reference checker
def _outside(point, feet) -> float:
    """Distance (m) of ``point`` outside the hull of ``feet`` (0 inside), with shapely."""
    poly = MultiPoint([tuple(map(float, f)) for f in feet]).convex_hull
    pt = Point(float(point[0]), float(point[1]))
    return 0.0 if poly.covers(pt) else float(poly.distance(pt))


def _zmp(x, omega):
    return x[0:2] - x[4:6] / omega**2


def _interval_states(x, u, acc, dt):
    """States at SUB sub-steps of (0, Δt] under jerk u and push acceleration acc."""
    out = []
    for s in np.linspace(0.0, dt, SUB)[1:]:
        A, B = discretize(s)
        out.append(A @ x + B @ u + push_increment(acc, s))
    return out


def _knot_violates(x, u, acc, feet, stance, p: Params) -> bool:
    """The reference test of knot k and its interval (wheels' polygon, hybrid/point)."""
    if not np.all(np.isfinite(x)) or np.hypot(x[2], x[3]) > safety.speed_cap(p):
        return True
    f = feet[stance]
    if _outside(_zmp(x, p.omega), f) > safety.ZMP_TOLERANCE:
        return True
    if _outside(x[0:2] + x[2:4] / p.omega, f) > safety.DCM_BOUND:
        return True
    return any(
        _outside(_zmp(xs, p.omega), f) > safety.ZMP_TOLERANCE
        for xs in _interval_states(x, u, acc, p.dt)
    )


def _reference_walk(sc: Scenario):
    """Closed loop without detector up to the first knot the reference checker rejects."""
    p = sc.make_params()
    mpc = make_planner("joint", p, fast=None)
    A, B = discretize(p.dt)
    x, rows = np.zeros(6), []
    for k in range(int(round(sc.duration / p.dt))):
        t = k * p.dt
        plan = mpc.step(x, sc.v_ref(t))
        feet, stance = mpc.foot_positions(plan, t)
        acc = sc.push_force(t, t + p.dt) / p.mass
        if _knot_violates(x, plan.jerk[0], acc, feet, stance, p):
            return rows, k
        rows.append((x.copy(), plan.jerk[0].copy()))
        x = A @ x + B @ plan.jerk[0] + push_increment(acc, p.dt)
        # as run_scenario's loop, told the next command (the warm start changes the last bits)
        mpc.prefetch(v_ref=sc.v_ref(t + p.dt))
    return rows, None


def _walk(segs, pushes=(), duration=8.0, **params):
    return Scenario("fall", duration, tuple(Segment(a, b) for a, b in segs), tuple(pushes), params)


#: The failing example of issue 16 (its push direction and segment times are not given: +x,
#: 1 s and 7 s); a 1500 N lateral push (ZMP first); a 300 N push (the DCM sees it first).
ISSUE16 = dict(
    partition="adaptive", T=2.07, beta=0.759, zmp_margin=0.0237, stance_length=0.791,
    stance_width=0.663,
)  # fmt: skip
FALLS = {
    "issue16": lambda: _walk(
        [(0.0, (0.0, 0.0)), (1.0, (-0.087, -0.069)), (7.0, (-0.111, -0.035))],
        [Push(1.15, 0.3, (112.0, 0.0))],
        duration=14.0,
        **ISSUE16,
    ),
    "push-1500": lambda: _walk(
        [(0.0, (0.0, 0.0)), (1.0, (0.1, 0.0))], [Push(4.0, 0.3, (0.0, -1500.0))]
    ),
    "push-300": lambda: _walk(
        [(0.0, (0.0, 0.0)), (1.0, (0.1, 0.0))], [Push(4.0, 0.3, (0.0, 300.0))]
    ),
}


@pytest.fixture
def unrefused(monkeypatch):
    """The MPC without its up-front feasibility refusal (``planning.feasibility``), which now
    refuses the issue's parameter set: the detector is the safety net behind that refusal."""
    import centauro_gait.planning.mpc as mpc_mod

    monkeypatch.setattr(mpc_mod, "check_walkable", lambda params: None, raising=False)


# ------------------------------------------------------------------ falls
@pytest.mark.parametrize("name", list(FALLS))
def test_fall_is_cut_at_the_first_violating_knot(name, tmp_path, unrefused):
    sc = FALLS[name]()
    ref_rows, k_ref = _reference_walk(sc)
    assert k_ref is not None, "the reference walk must fall"
    tr = run_scenario(sc)
    assert tr.fall is not None and tr.fall["kind"] == "fall", tr.fall
    if name == "push-300":  # its ZMP stays inside until 6.0 s (safety.DCM_BOUND's docstring)
        assert "DCM" in tr.fall["reason"] and tr.fall["t"] < 5.0
    t_ref = k_ref * tr.params.dt
    assert abs(tr.fall["t"] - t_ref) <= 0.1, (tr.fall, t_ref)
    # cut at the first violating knot: every row before it, none after the fall
    assert len(tr.t) == k_ref
    assert tr.t_end <= tr.fall["t"] + 1e-12
    ref_x = np.array([r[0] for r in ref_rows])
    np.testing.assert_array_equal(tr.com, ref_x[:, 0:2])
    np.testing.assert_array_equal(tr.com_vel, ref_x[:, 2:4])
    np.testing.assert_array_equal(tr.jerk, np.array([r[1] for r in ref_rows]))
    # the written files: no row after the fall, the fall in summary.json
    write_walk(tr, tmp_path)
    back = read_trajectory(tmp_path)
    assert back.n_knots == k_ref and np.all(back.t < tr.fall["t"])
    assert np.all(np.abs(back.com_vel) < safety.speed_cap(tr.params))
    summ = read_summary(tmp_path)
    assert summ.fall["kind"] == "fall" and summ.fall["t"] == pytest.approx(tr.fall["t"])
    assert summ.fall["reason"] == tr.fall["reason"]


def test_issue16_example_is_refused_or_reported_at_the_first_knot_outside(monkeypatch):
    """The issue's walk (old runner: fall reported at 4.75 s, CoM at 12 m/s; exit 0 in the
    issue's variant): refused up front, or (behind the refusal) a fall at the first knot."""
    try:
        tr = run_scenario(FALLS["issue16"]())
    except ParameterError as exc:
        assert "beta" in str(exc) or "T" in str(exc)
        import centauro_gait.planning.mpc as mpc_mod

        monkeypatch.setattr(mpc_mod, "check_walkable", lambda params: None, raising=False)
        tr = run_scenario(FALLS["issue16"]())
    assert tr.fall["kind"] == "fall" and "ZMP" in tr.fall["reason"]
    assert tr.fall["t"] < 3.5
    assert np.hypot(*tr.com_vel.T).max() < 0.5


# ------------------------------------------------------------------ unit cases
def _feet():
    return np.array([[0.45, 0.25], [0.45, -0.25], [-0.45, -0.25], [-0.45, 0.25]])


def test_excursion_between_knots_is_caught():
    """Knots inside, the cubic outside: ZMP on the front edge, CoM moving out, pushed back."""
    p = Params()
    feet, stance = _feet(), np.ones(4, dtype=bool)
    a_p = -6.4  # m/s² push back: z(s) = z0 + v s + a_p s²/2 returns to z0 at Δt
    x = np.array([0.4495, 0.0, -a_p * p.dt / 2, 0.0, 0.0, 0.0])
    u, acc = np.zeros(2), np.array([a_p, 0.0])
    A, B = discretize(p.dt)
    x1 = A @ x + B @ u + push_increment(acc, p.dt)
    assert _outside(_zmp(x, p.omega), feet) == 0.0
    assert _outside(_zmp(x1, p.omega), feet) == 0.0
    worst = max(_outside(_zmp(s, p.omega), feet) for s in _interval_states(x, u, acc, p.dt))
    assert worst > 1.5e-3
    assert safety.check_knot(0.0, x, feet, stance, p) is None
    assert safety.check_knot(p.dt, x1, feet, stance, p) is None
    bad = safety.check_interval(1.0, x, u, acc, feet, stance, p)
    assert bad is not None and bad.test == "zmp" and "between knots" in bad.reason
    assert 1.0 < bad.t < 1.0 + p.dt
    assert f"{worst * 1e3:.1f}" in bad.reason  # the excursion the reference sees


@pytest.mark.parametrize("i", [0, 2, 5])
def test_non_finite_state(i):
    p = Params()
    x = np.zeros(6)
    x[i] = np.nan
    bad = safety.check_state(2.0, x, p)
    assert bad is not None and bad.test == "state" and bad.t == 2.0
    feet = _feet()
    feet[1, 0] = np.inf
    bad = safety.check_knot(2.0, np.zeros(6), feet, np.ones(4, dtype=bool), p)
    assert bad is not None and bad.test == "state"


def test_speed_cap_and_dcm():
    p = Params()
    feet, stance = _feet(), np.ones(4, dtype=bool)
    fast = np.array([0.0, 0.0, 1.0, 1.0, 0.0, 0.0])  # 1.41 m/s > 5 |v_max| = 1.17 m/s
    assert safety.check_knot(0.0, fast, feet, stance, p).test == "speed"
    # ξ = c + ċ/ω beyond the front edge (x = 0.45) by the bound ± 10 mm, with the CoM 0.1 m
    # past the edge, the ZMP inside (c̈ > 0) and the speed under the cap
    c, a = 0.55, (0.55 - 0.44) * p.omega**2
    for extra, test in ((0.01, "dcm"), (-0.01, None)):
        v = (0.45 + safety.DCM_BOUND + extra - c) * p.omega
        assert v < safety.speed_cap(p)
        bad = safety.check_knot(0.0, np.array([c, 0.0, v, 0.0, a, 0.0]), feet, stance, p)
        assert (bad.test if bad else None) == test, bad


def test_report_support_uses_the_square_hull():
    """support="report": the ZMP may leave the wheels' polygon by up to δp/2."""
    p = Params(support="report")
    feet, stance = _feet(), np.ones(4, dtype=bool)
    x = np.array([0.45 + 0.02, 0.0, 0.0, 0.0, 0.0, 0.0])  # 20 mm out, inside the 25 mm squares
    assert safety.check_knot(0.0, x, feet, stance, p) is None
    assert safety.check_knot(0.0, x, feet, stance, Params()).test == "zmp"
    x[0] = 0.45 + 0.025 + 0.002
    assert safety.check_knot(0.0, x, feet, stance, p).test == "zmp"


def test_signed_distance_matches_shapely():
    rng = np.random.default_rng(3)
    for _ in range(50):
        f = rng.normal(size=(rng.integers(3, 5), 2))
        pts = rng.normal(size=(10, 2))
        d = safety.signed_distance(pts, safety.convex_hull(f))
        poly = MultiPoint([tuple(q) for q in f]).convex_hull
        for q, dq in zip(pts, d, strict=True):
            out = _outside(q, f)
            assert (dq == pytest.approx(-out, abs=1e-12)) if out > 0 else dq >= 0
            if out == 0:
                assert dq == pytest.approx(poly.exterior.distance(Point(q)), abs=1e-12)


# ------------------------------------------------------------------ solver failure
def test_solver_failure_returns_the_walk_so_far(monkeypatch, tmp_path):
    sc = _walk([(0.0, (0.0, 0.0)), (0.5, (0.1, 0.0))], duration=2.0, recovery="off")
    full = run_scenario(sc)
    real = runner_mod.make_planner

    def failing(*args, **kwargs):
        mpc = real(*args, **kwargs)
        step, count = mpc.step, [0]

        def step_or_fail(x, v):
            count[0] += 1
            if count[0] > 20:
                raise InfeasibleQPError("MPC QP infeasible", QPDiagnostics("x", "infeasible", 20))
            return step(x, v)

        mpc.step = step_or_fail
        return mpc

    monkeypatch.setattr(runner_mod, "make_planner", failing)
    tr = run_scenario(sc)
    assert tr.fall["kind"] == "solver" and tr.fall["t"] == pytest.approx(20 * tr.params.dt)
    assert "QP failed" in tr.fall["reason"] and "infeasible" in tr.fall["reason"]
    assert len(tr.t) == 20
    np.testing.assert_array_equal(tr.com, full.com[:20])
    summ = write_walk(tr, tmp_path)
    assert summ["fall"]["kind"] == "solver" and read_trajectory(tmp_path).n_knots == 20


# ------------------------------------------------------------------ healthy walks
def _healthy_check(tr):
    """No reference violation on the written arrays; the detector agrees."""
    p = tr.params
    assert tr.fall is None
    for k in range(len(tr.t)):
        x = np.concatenate([tr.com[k], tr.com_vel[k], tr.com_acc[k]])
        assert not _knot_violates(x, tr.jerk[k], tr.push_acc[k], tr.feet[k], tr.stance[k], p), k
    assert safety.first_violation(tr, p) is None


@pytest.mark.scenario
def test_report_scenario_raises_nothing(walks):
    tr = walks("report")
    assert tr.fall is None and safety.first_violation(tr, tr.params) is None


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_short_random_walks_raise_nothing(seed):
    rng = np.random.default_rng(seed)
    v = (float(rng.uniform(-0.15, 0.15)), float(rng.uniform(-0.1, 0.1)))
    force = tuple(float(f) for f in rng.uniform(-80.0, 80.0, 2))
    partition = ["front-back", "left-right", "adaptive"][seed]
    sc = _walk(
        [(0.0, (0.0, 0.0)), (0.5, v)], [Push(2.5, 0.3, force)], duration=5.0, partition=partition
    )
    _healthy_check(run_scenario(sc))


def test_report_support_records_the_excursion_outside_the_wheels(tmp_path):
    sc = _walk([(0.0, (0.0, 0.0)), (0.5, (0.12, 0.0))], duration=5.0, support="report")
    tr = run_scenario(sc)
    _ = tr.fall is None or pytest.fail(f"healthy report walk fell: {tr.fall}")
    p, worst = tr.params, 0.0
    for k in range(len(tr.t)):
        x = np.concatenate([tr.com[k], tr.com_vel[k], tr.com_acc[k]])
        f = tr.feet[k][tr.stance[k]]
        states = [x, *_interval_states(x, tr.jerk[k], tr.push_acc[k], p.dt)]
        worst = max(worst, *(_outside(_zmp(s, p.omega), f) for s in states))
    fig = write_walk(tr, tmp_path)["figures"]["max_zmp_outside_point_polygon_continuous"]
    assert worst > 1e-3  # the report's model leaves the wheels' polygon (not a fall)
    assert fig == pytest.approx(worst, abs=1e-4)
