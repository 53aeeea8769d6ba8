"""The working-set solve of the prefetch path (``solve/cached.py``, *Working set ahead*): on the
working set of a solve ahead, the step's least-distance QP is solved as an equality problem and
accepted only as a KKT point of the whole QP. Checked against DAQP solving the same QPs cold at a
tight tolerance, and in the MPC: the steps that use it give the reference path's plans."""

import daqp
import numpy as np
from test_cached import TIGHT, _global_dev, _scenario

from centauro_gait import WalkingMPC
from centauro_gait.planning.cart_table import discretize, push_increment
from centauro_gait.planning.solve import cached, working_set


def _ldp(rng, n=30, m=90):
    """Rows around a feasible point z0 away from the origin (many are active at the optimum),
    and the slacks, to move the bounds with z0."""
    A = rng.normal(size=(m, n))
    z0 = rng.normal(scale=0.3, size=n)
    below, above = rng.uniform(0.05, 1.0, size=m), rng.uniform(0.05, 1.0, size=m)
    return A, z0, below, above


def _cold(A, lo, hi):
    sense = np.zeros(len(lo), dtype=np.int32)
    z, _, flag, info = daqp.solve(np.eye(A.shape[1]), np.zeros(A.shape[1]), A, hi, lo, sense,
                                  primal_tol=1e-12)  # fmt: skip
    assert flag >= 1
    return z, info["lam"]


def test_working_set_solve_is_the_optimum_and_rejects_wrong_sets():
    rng = np.random.default_rng(3)
    accepted = rejected = 0
    for _ in range(40):
        A, z0, below, above = _ldp(rng)
        lo, hi = A @ z0 - below, A @ z0 + above
        z_ref, lam = _cold(A, lo, hi)
        ws = working_set.working_set(A, working_set.sense_of(lam, lo, hi), 1, 2)
        assert ws is not None
        got = working_set.solve_on(
            ws, A, lo, hi, 1e-12
        )  # the optimal working set: accepted, same z
        assert got is not None
        np.testing.assert_allclose(got[0], z_ref, atol=1e-9)
        np.testing.assert_allclose(got[2]["lam"], lam, atol=1e-8)
        accepted += 1
        # the bounds moved (another state): the old set is accepted only if it is optimal
        z1 = z0 + rng.normal(scale=0.05, size=len(z0))
        lo2, hi2 = A @ z1 - below, A @ z1 + above
        z2, _ = _cold(A, lo2, hi2)
        got = working_set.solve_on(ws, A, lo2, hi2, 1e-12)
        if got is None:
            rejected += 1
        else:
            np.testing.assert_allclose(got[0], z2, atol=1e-9)
    assert accepted == 40 and rejected > 10  # wrong sets do occur and are refused


def test_prefetch_path_uses_the_working_set_and_keeps_the_plan(monkeypatch):
    """The steps solved on the working set ahead (most by its affine maps) keep the plan."""
    affine = []
    solve_affine = cached.solve_affine

    def counted(*args):
        got = solve_affine(*args)
        affine.append(got is not None)
        return got

    monkeypatch.setattr(cached, "solve_affine", counted)
    sc = _scenario(duration=12.0, turn=6.0)  # start, push at 6 s, turn, stop
    p = sc.make_params()
    ref = WalkingMPC(p, fast=False, solver_settings=TIGHT)
    pre = WalkingMPC(p, fast=True)
    A, B = discretize(p.dt)
    x, direct = np.zeros(6), 0
    for k in range(int(round(sc.duration / p.dt))):
        t = k * p.dt
        v = sc.v_ref(t)
        pa, pb = ref.step(x, v), pre.step(x, v)
        assert _global_dev(pa, pb) < 1e-6, f"step {k}"
        direct += pb.iterations == 0  # solved on the working set ahead, no DAQP iteration
        pre.prefetch(v_ref=sc.v_ref(t + p.dt))
        acc = sc.push_force(t, t + p.dt) / p.mass
        x = A @ x + B @ pa.jerk[0] + push_increment(acc, p.dt)
    assert direct > 100 and sum(affine) > 100


def _shifted(A, Mb, Wb, wz0, lo, hi, b):
    """The least-distance bounds at the state ``b`` as the cached solver forms them:
    C v = A (z - w_z) + M_b b with w_z = w_z0 + W_b b (``CachedQPSolver._shifted``)."""
    shift = A @ (wz0 + Wb @ b) - Mb @ b
    return lo + shift, hi + shift


def test_affine_solution_is_the_working_set_solve_at_every_state():
    """The maps of ``affine_solution`` (made once per working set) give, at states around the
    one the set was found at, what ``solve_on`` gives on the bounds formed at that state: the
    same accept/reject decisions, the same z and multipliers, which DAQP solving cold confirms."""
    rng = np.random.default_rng(5)
    agree = accepted = rejected = 0
    for _ in range(30):
        A, z0, below, above = _ldp(rng)
        n, m = A.shape[1], A.shape[0]
        Mb, Wb = rng.normal(size=(m, 6)), rng.normal(scale=0.2, size=(n, 6))
        wz0 = rng.normal(scale=0.3, size=n)
        b0 = rng.normal(size=6)
        # bounds around z0 at b0 (original units: lo <= A (z - w_z) + M_b b <= hi)
        c = A @ (z0 - wz0 - Wb @ b0) + Mb @ b0
        lo, hi = c - below, c + above
        lo[::7] = -np.inf  # one-sided rows, as the point-contact polygons
        dl, du = _shifted(A, Mb, Wb, wz0, lo, hi, b0)
        _, lam = _cold(A, np.maximum(dl, -1e30), np.minimum(du, 1e30))
        ws = working_set.working_set(A, working_set.sense_of(lam, dl, du), 1, 2)
        aff = working_set.affine_solution(ws, A, Mb, Wb, wz0, lo, hi, b0)
        assert aff is not None
        for scale in (0.0, 1e-3, 0.02, 0.2):
            b = b0 + rng.normal(scale=scale, size=6)
            dl, du = _shifted(A, Mb, Wb, wz0, lo, hi, b)
            on = working_set.solve_on(ws, A, np.maximum(dl, -1e30), np.minimum(du, 1e30), 1e-12)
            got = working_set.solve_affine(aff, b, 1e-12)
            agree += (on is None) == (got is None)
            if got is None:
                rejected += 1
                continue
            accepted += 1
            z_cold, lam_cold = _cold(A, np.maximum(dl, -1e30), np.minimum(du, 1e30))
            np.testing.assert_allclose(got[0], z_cold, atol=1e-9)
            np.testing.assert_allclose(got[2]["lam"], lam_cold, atol=1e-8)
            if on is not None:
                np.testing.assert_allclose(got[0], on[0], atol=1e-12)
                np.testing.assert_allclose(got[2]["lam"], on[2]["lam"], atol=1e-12)
    # the decisions agree with solve_on's (a row within rounding of the tolerance may differ)
    assert agree >= 118 and accepted >= 40 and rejected >= 10


def test_affine_solution_refuses_an_infinite_active_bound():
    rng = np.random.default_rng(8)
    A, z0, below, above = _ldp(rng)
    lo, hi = A @ z0 - below, A @ z0 + above
    _, lam = _cold(A, lo, hi)
    sense = working_set.sense_of(lam, lo, hi)
    ws = working_set.working_set(A, sense, 1, 2)
    r = ws.rows[0]
    (lo if ws.lower[0] else hi)[r] = np.inf if not ws.lower[0] else -np.inf
    n = A.shape[1]
    assert working_set.affine_solution(ws, A, np.zeros((90, 6)), np.zeros((n, 6)), np.zeros(n), lo,
                                       hi, np.zeros(6)) is None  # fmt: skip
