"""Baselines of issue 7: fixed-footstep MPC (eq. 13) and the exact NLP (eq. 12).

Geometry is checked with scipy's ConvexHull (conftest.hull_contains), independently of the
constraint code under test.
"""

from __future__ import annotations

import numpy as np
import pytest

from centauro_gait.cli import main as cli_main
from centauro_gait.exceptions import ParameterError
from centauro_gait.legs import FOOTSPAN_PAIRS
from centauro_gait.planning.baselines.global_problem import build_global_problem, global_from_qp
from centauro_gait.planning.baselines.nlp_problem import NLPProblem, random_guess
from centauro_gait.planning.cart_table import discretize
from centauro_gait.planning.mpc import WalkingMPC
from centauro_gait.planning.params import Params
from centauro_gait.planning.qp.build import build_qp
from centauro_gait.planning.registry import make_planner
from centauro_gait.scenario import Scenario, Segment
from centauro_gait.walk.runner import run_scenario
from conftest import hull_contains, square_corners

FORWARD = Scenario("forward", 10.0, (Segment(0.0, (0.0, 0.0)), Segment(1.0, (0.1, 0.0))))

_CACHE: dict = {}


def instances():
    """(problem, joint-QP global solution) at a few states of a joint-QP forward walk."""
    if "inst" not in _CACHE:
        p = Params()
        mpc = WalkingMPC(p)
        A, B = discretize(p.dt)
        x = np.zeros(6)
        out = []
        for k in range(int(7.0 / p.dt) + 1):
            t = k * p.dt
            v = np.array([0.1, 0.0]) if t >= 1.0 else np.zeros(2)
            plan = mpc.step(x, v)
            if k in (100, 120, 135):
                pb = build_global_problem(
                    p, plan.phase, x, plan.v_ref, plan.footholds[:, 0], mpc.maps
                )
                out.append((pb, global_from_qp(plan.x, mpc.maps), plan))
            x = A @ x + B @ plan.jerk[0]
        _CACHE["inst"] = out
    return _CACHE["inst"]


def _walk(planner: str):
    if planner not in _CACHE:
        _CACHE[planner] = run_scenario(FORWARD, planner=planner)
    return _CACHE[planner]


def _footspan_excess(params: Params, feet: np.ndarray) -> float:
    """Largest violation of (26) among the pairs in ``feet`` (dict leg -> position)."""
    worst = 0.0
    for idx, (i, j) in enumerate(FOOTSPAN_PAIRS):
        if i in feet and j in feet:
            lo, hi = params.footspan_bounds(idx)
            d = feet[i] - feet[j]
            worst = max(worst, float(np.max(lo - d)), float(np.max(d - hi)))
    return worst


# ------------------------------------------------------------------ fixed footsteps
@pytest.mark.parametrize("planner", ["fixed", "nlp"])
def test_baseline_walks_with_zmp_in_point_polygon(planner):
    tr = _walk(planner)
    assert tr.stance.sum(axis=1).min() == 3  # it did step
    worst = -np.inf
    for k in range(len(tr.t)):
        inside, excess = hull_contains(tr.feet[k][tr.stance[k]], tr.zmp[k], 1e-6)
        worst = max(worst, excess)
        assert inside, f"t={tr.t[k]:.2f}: ZMP {tr.zmp[k]} outside the point polygon by {excess}"
    # it walks forward: every leg stepped and the last stride tracks the reference
    assert (~tr.stance[tr.t > 4.0]).any(axis=0).all()
    last = tr.t >= tr.t[-1] - tr.params.T
    assert tr.com_vel[last, 0].mean() == pytest.approx(0.1, abs=0.02)
    assert tr.com[-1, 0] > 0.5
    assert abs(tr.com_vel[last, 1].mean()) < 0.02


def test_fixed_footholds_follow_the_heuristic_and_freeze_at_touchdown():
    tr = _walk("fixed")
    p = tr.params
    moved = np.linalg.norm(np.diff(tr.footholds, axis=0), axis=2)
    # footholds only change at touchdown instants (a leg landing), never in stance
    both = tr.stance[1:] & tr.stance[:-1]
    assert moved[both].max(initial=0.0) == 0.0
    # landed feet keep the nominal lateral offsets (the heuristic at v_ref = (0.1, 0))
    final = tr.footholds[-1]
    np.testing.assert_allclose(final[:, 1], p.nominal_offsets[:, 1] + tr.com[-1, 1], atol=0.02)


# ------------------------------------------------------------------ NLP derivatives
@pytest.mark.parametrize("support", ["point", "square"])
def test_nlp_gradient_and_jacobian_match_finite_differences(support):
    pb, w_qp, _ = instances()[0]
    nlp = NLPProblem(pb, support)
    rng = np.random.default_rng(3)
    for _ in range(3):
        w = random_guess(nlp, rng)
        f, grad = nlp.objective(w)
        J = nlp.jacobian(w)
        h = 1e-6
        g_fd = np.zeros(nlp.n)
        J_fd = np.zeros_like(J)
        for i in range(nlp.n):
            e = np.zeros(nlp.n)
            e[i] = h
            g_fd[i] = (nlp.objective(w + e)[0] - nlp.objective(w - e)[0]) / (2 * h)
            J_fd[:, i] = (nlp.constraints(w + e) - nlp.constraints(w - e)) / (2 * h)
        np.testing.assert_allclose(grad, g_fd, rtol=1e-6, atol=1e-6 * (1 + abs(f)))
        np.testing.assert_allclose(J, J_fd, rtol=1e-6, atol=1e-8)
        assert np.abs(J).max() > 0


def test_common_objective_is_the_qp_cost_on_global_vectors():
    """J(w) equals the joint QP's cost (aux. terms off) at v(w), up to one constant."""
    pb, _, plan = instances()[1]
    p = pb.params.replace(w_zmp_aux=0.0, w_aux_jerk=0.0)
    qp = build_qp(p, plan.phase, pb.x0, pb.v_ref, pb.feet)
    lay = qp.layout
    rng = np.random.default_rng(0)
    diffs = []
    for _ in range(3):
        w = rng.normal(size=pb.n)
        v = np.zeros(lay.n)
        v[lay.xA0] = v[lay.xB0] = pb.x0
        v[lay.UA] = v[lay.UB] = w[: pb.n_U]
        v[lay.P] = w[pb.n_U :]
        diffs.append(qp.objective(v) - pb.cost(w))
    np.testing.assert_allclose(diffs, diffs[0], atol=1e-6 * (1 + abs(diffs[0])))


# ------------------------------------------------------------------ NLP solutions
def test_nlp_solution_satisfies_support_polygon_and_footspan():
    for pb, _, _ in instances():
        nlp = NLPProblem(pb, "point")
        res = nlp.solve(nlp.heuristic_guess())
        assert res.ok, res.status
        U, P = pb.split(res.w)
        Z = pb.zmp(U)
        F = pb.footholds(P)
        ph = pb.phase
        for k in range(1, pb.params.M + 1):
            legs = np.flatnonzero(ph.stance[k])
            feet = F[legs, ph.foothold[k, legs]]
            inside, excess = hull_contains(feet, Z[k], 1e-7)
            assert inside, f"knot {k}: ZMP outside the point polygon by {excess}"
            fs = _footspan_excess(pb.params, dict(zip(legs.tolist(), feet, strict=True)))
            assert fs <= 1e-7, f"knot {k}: footspan (26) violated by {fs}"


def test_qp_solution_is_feasible_for_the_square_nlp_and_nlp_is_not_worse():
    """The joint QP's global (U, P) lies in the NLP's feasible set with the δp-square hull.

    Checked: for every knot k = 1..M, the QP's global ZMP z_k is inside the convex hull of
    the δp-squares around the stance feet (ConvexHull of their corners), and the footspan
    rows (26) hold. It is NOT in general inside the point-contact polygon (12) (the NLP's
    default support): DESIGN.md, decomposition with δp-squares. Then SLSQP started from the
    QP's solution on the square-hull NLP ends with a common objective ≤ the QP's.
    """
    point_excess = []
    for pb, w_qp, _ in instances():
        U, P = pb.split(w_qp)
        Z, F, ph = pb.zmp(U), pb.footholds(P), pb.phase
        for k in range(1, pb.params.M + 1):
            legs = np.flatnonzero(ph.stance[k])
            feet = F[legs, ph.foothold[k, legs]]
            corners = square_corners(feet, pb.params.delta_p)
            inside, excess = hull_contains(corners, Z[k], 1e-6)
            assert inside, f"knot {k}: QP ZMP outside the δp-square hull by {excess}"
            point_excess.append(hull_contains(feet, Z[k], 0.0)[1])
        nlp = NLPProblem(pb, "square")
        w0 = nlp.from_global(w_qp)
        assert nlp.zmp_violation(w0) <= 1e-9
        assert nlp.footspan_violation(w0) <= 1e-6
        res = nlp.solve(w0)
        assert res.ok, res.status
        assert res.cost <= pb.cost(w_qp) + 1e-6 * (1 + abs(pb.cost(w_qp)))
    print(f"\nQP ZMP beyond the point polygon: up to {max(point_excess) * 1e3:.1f} mm")


def test_trust_constr_agrees_with_slsqp():
    pb, _, _ = instances()[0]
    nlp = NLPProblem(pb, "point")
    w0 = nlp.heuristic_guess()
    a = nlp.solve(w0, "SLSQP")
    b = nlp.solve(w0, "trust-constr")
    assert a.ok and b.zmp_violation <= 1e-6
    assert b.cost == pytest.approx(a.cost, rel=1e-5, abs=1e-5)


def test_nlp_random_init_option_and_errors():
    p = Params()
    pl = make_planner("nlp", p, random_init=1)
    plan = pl.step(np.zeros(6), np.zeros(2))
    assert plan.footholds.shape == (4, 1 + p.M_P, 2)
    assert plan.jerk.shape == (p.M, 2)
    with pytest.raises(ParameterError, match="planner"):
        make_planner("bogus", p)
    with pytest.raises(ParameterError, match="support"):
        make_planner("nlp", p, support="disc")
    with pytest.raises(ParameterError, match="method"):
        make_planner("nlp", p, method="Nelder-Mead")


# ------------------------------------------------------------------ CLI
def test_cli_planner_fixed_writes_trajectory(tmp_path):
    scen = tmp_path / "short.toml"
    scen.write_text(
        "duration = 4.0\n[[segment]]\nstart = 0.0\nv = [0.0, 0.0]\n"
        "[[segment]]\nstart = 1.0\nv = [0.1, 0.0]\n"
    )
    out = tmp_path / "run"
    rc = cli_main(
        [
            "walk",
            "--scenario",
            str(scen),
            "--out",
            str(out),
            "--planner",
            "fixed",
            "--no-plots",
            "--quiet",
        ]
    )
    assert rc == 0
    with np.load(out / "trajectory.npz") as data:
        assert data["com"].shape == (80, 2)
        assert data["com"][-1, 0] > 0.005  # started walking (slow start-up: preparation slot)
    import json

    assert json.loads((out / "summary.json").read_text())["planner"] == "fixed"
