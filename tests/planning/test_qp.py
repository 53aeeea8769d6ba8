from dataclasses import replace

import numpy as np
import pytest
from shapely.geometry import Point, box
from shapely.ops import unary_union

from centauro_gait import Params, WalkingMPC, build_qp, solve
from centauro_gait.planning.cart_table import discretize
from centauro_gait.planning.plan import make_plan
from centauro_gait.planning.qp.support import support_matrix, support_structure
from centauro_gait.planning.solve.backends import available_solvers


def _mid_walk_problem(steps=70, **params):
    """An MPC QP from the middle of a forward walk (a swing in progress)."""
    p = Params(**params)
    mpc = WalkingMPC(p)
    A, B = discretize(p.dt)
    x, v = np.zeros(6), np.array([0.1, 0.02])
    for _ in range(steps):
        plan = mpc.step(x, v)
        x = A @ x + B @ plan.jerk[0]
    return mpc, x, v


@pytest.mark.parametrize("support", ["report", "point"])
def test_sizes_and_constraint_accounting(support):
    mpc, x, v = _mid_walk_problem(support=support)
    qp = mpc.last_qp
    p = mpc.params
    assert qp.n_variables == 108
    assert qp.n_equalities == 6
    # ZMP: 2 systems x M knots x (4 square half-planes + 2 hull-diagonal half-planes),
    # footspan: 4 pairs x 2 M_P foothold combinations x 2 axes x 2 sides
    report_rows = 2 * p.M * 6 + 4 * 2 * p.M_P * 4
    assert report_rows == 304
    # point-contact rows (one-sided): 4 per knot + 3 Bézier points x 4 per interval
    expected = report_rows + (p.M * 4 + p.M * 12 if support == "point" else 0)
    assert qp.n_inequalities == expected
    assert 0 < qp.n_active_inequalities <= qp.n_inequalities
    assert qp.families["zmp_A"].stop - qp.families["zmp_A"].start == 3 * p.M


def test_hessian_positive_definite_and_symmetric():
    mpc, _, _ = _mid_walk_problem()
    H = mpc.last_qp.H
    np.testing.assert_allclose(H, H.T)
    assert np.linalg.eigvalsh(H).min() > 0


def _plan_of(x, mpc, plan0):
    """The trajectories of decision vector ``x`` on ``plan0``'s phase and footholds."""
    return make_plan(
        x,
        mpc.maps,
        plan0.phase,
        plan0.footholds[:, 0],
        plan0.v_ref,
        solver="",
        status="",
        iterations=0,
        setup_time=0,
        solve_time=0,
        objective=0,
    )


SOLVERS = [s for s in ("osqp", "daqp", "clarabel", "quadprog") if s in available_solvers()]


@pytest.mark.parametrize("other", SOLVERS)
@pytest.mark.parametrize("partition, alpha", [("front-back", 0.5), ("left-right", 0.4)])
def test_backends_agree_on_global_solution(other, partition, alpha):
    mpc, x, v = _mid_walk_problem(partition=partition, alpha=alpha)
    plan0 = mpc.last_plan
    qp = build_qp(
        mpc.params, plan0.phase, plan0.state[0], plan0.v_ref, plan0.footholds[:, 0], mpc.maps
    )
    ref = solve(qp, "proxsuite")
    res = solve(qp, other)
    pa, pb = (_plan_of(r.x, mpc, plan0) for r in (ref, res))
    for name in ("com", "com_vel", "zmp", "footholds"):
        np.testing.assert_allclose(
            getattr(pa, name), getattr(pb, name), atol=1e-3, err_msg=f"{name}: proxsuite vs {other}"
        )


def test_hull_rows_match_shapely_hull_of_two_squares():
    """The three two-sided rows of a fixed pair describe hull(square(p_a) ∪ square(p_b))."""
    p = Params()
    mpc, x, v = _mid_walk_problem(steps=1)
    phase = mpc.last_plan.phase
    rng = np.random.default_rng(3)
    n = mpc.maps.layout.n
    # a fake ZMP map that reads the auxiliary ZMP of knot k from two free coordinates
    for _trial in range(20):
        feet = p.nominal_offsets + rng.uniform(-0.15, 0.15, size=(4, 2))
        Z = np.zeros((p.M, 2, n))
        Z[:, 0, 0] = 1.0
        Z[:, 1, 1] = 1.0
        pp = p.replace(support="point")  # every support row active (no hybrid skip)
        sup = replace(
            support_structure(pp, mpc.maps, phase), Ls=np.stack([Z, Z]), cdat=np.zeros((2, p.M, 4))
        )
        rows = support_matrix(pp, phase, sup, feet)  # system A: rows (M, 3, ...)
        C, lo, hi = (a[0].reshape(3 * p.M, *a.shape[3:]) for a in rows)
        a, b = p.partition_legs[0]
        hx, hy = 0.5 * np.array(p.delta_p)
        hull = unary_union(
            [box(f[0] - hx, f[1] - hy, f[0] + hx, f[1] + hy) for f in feet[[a, b]]]
        ).convex_hull
        for z in rng.uniform(feet.min(0) - 0.1, feet.max(0) + 0.1, size=(200, 2)):
            v = np.zeros(n)
            v[:2] = z
            row = C[:3] @ v  # knot 1 (both feet fixed at the start)
            inside_rows = np.all(row >= lo[:3] - 1e-12) and np.all(row <= hi[:3] + 1e-12)
            pt = Point(z)
            if hull.exterior.distance(pt) > 1e-9:
                assert inside_rows == hull.contains(pt)


def test_plan_satisfies_constraints_and_consistency():
    mpc, x, v = _mid_walk_problem()
    plan = mpc.last_plan
    qp = mpc.last_qp
    viol = qp.violations(plan.x)
    assert max(viol.values()) < 1e-6
    # global state is the α-combination of the auxiliary ones (eq. 19-21)
    a = mpc.params.alpha
    np.testing.assert_allclose(plan.zmp, a * plan.zmp_A + (1 - a) * plan.zmp_B, atol=1e-9)


@pytest.mark.parametrize("partition", ["front-back", "left-right"])
def test_proxsuite_closed_loop(partition):
    """The ProxQP backend walks a start, a forward and a sideways segment in closed loop (it
    declared feasible QPs infeasible at looser infeasibility thresholds) and plans what DAQP
    plans on the same states."""
    p = Params(partition=partition)
    prox, ref = WalkingMPC(p, solver="proxsuite"), WalkingMPC(p, fast=False)
    A, B = discretize(p.dt)
    x = np.zeros(6)
    worst = 0.0
    for k in range(int(9.0 / p.dt)):
        t = k * p.dt
        v = np.array([0.1, 0.0]) if 1 < t < 6 else np.array([0.0, 0.08]) * (t >= 6)
        pa, pb = prox.step(x, v), ref.step(x, v)
        assert not pa.recovered
        worst = max(worst, np.abs(pa.com - pb.com).max(), np.abs(pa.footholds - pb.footholds).max())
        x = A @ x + B @ pb.jerk[0]
    assert worst < 1e-4, worst
