"""Fast MPC path (issue 3): same plans, same QPs and same phases as the reference path."""

import dataclasses

import numpy as np
import pytest
from phase_oracle import oracle_phase
from shared_walks import TIGHT, plain_walk, reference_walk

from centauro_gait import InfeasibleQPError, ParameterError, Params, WalkingMPC, build_qp
from centauro_gait.cli import build_parser
from centauro_gait.planning.cart_table import discretize, push_increment
from centauro_gait.planning.phase import build_phase
from centauro_gait.planning.phase_cache import PhaseCache, structure_key
from centauro_gait.planning.planner import clip_velocity
from centauro_gait.planning.solve.cached import CachedQPSolver
from centauro_gait.scenario import Push, Scenario, Segment, load_scenario
from conftest import random_segments


def _scenario(duration=20.0, push=True, turn=8.0, **params) -> Scenario:
    """Start from rest, forward, a push, a direction change, a stop, backward."""
    segs = (
        Segment(0.0, (0.0, 0.0)),
        Segment(1.5, (0.1, 0.0)),
        Segment(turn, (0.03, -0.06)),
        Segment(turn + 5.0, (0.0, 0.0)),
        Segment(turn + 8.0, (-0.08, 0.02)),
    )
    pushes = (Push(6.0, 0.3, (0.0, -50.0)),) if push else ()
    return Scenario("fast-check", duration, segs, pushes, params)


def _lockstep(sc: Scenario, steps: int | None = None, **fast_kw):
    """Run the reference and the fast path on the same measured states (the reference's)."""
    p = sc.make_params()
    ref = WalkingMPC(p, fast=False, solver_settings=TIGHT)
    fast = WalkingMPC(p, fast=True)
    if fast_kw:
        solver = CachedQPSolver(p, fast.maps, **fast_kw)
        fast.strategy.solvers[fast.partition] = fast.strategy.current = solver
    A, B = discretize(p.dt)
    x = np.zeros(6)
    K = int(round(sc.duration / p.dt)) if steps is None else steps
    for k in range(K):
        t = k * p.dt
        v = sc.v_ref(t)
        pa, pb = ref.step(x, v), fast.step(x, v)
        yield k, ref, fast, pa, pb
        acc = sc.push_force(t, t + p.dt) / p.mass
        x = A @ x + B @ pa.jerk[0] + push_increment(acc, p.dt)


def _global_dev(pa, pb) -> float:
    return max(
        np.abs(pa.com - pb.com).max(),
        np.abs(pa.zmp - pb.zmp).max(),
        np.abs(pa.footholds - pb.footholds).max(),
    )


@pytest.mark.parametrize(
    "params",
    [
        {},
        {"support": "point"},
        {"partition": "adaptive"},
        {"partition": "left-right", "alpha": 0.4, "support": "report"},
        {"partition": "front-back", "alpha": 0.6},
        {"partition": "left-right", "alpha": 0.6, "push": False},
        {"zmp_model": "swing_legs"},
        {"zmp_model": "swing_legs", "support": "point", "partition": "adaptive"},
    ],
    ids=[
        "default",
        "point",
        "adaptive",
        "left-right-0.4-report",
        "front-back-0.6",
        "left-right-0.6-no-push",
        "swing-legs",
        "swing-legs-point-adaptive",
    ],
)
def test_fast_path_gives_the_reference_plan(params):
    params = dict(params)
    sc = _scenario(push=params.pop("push", True), **params)
    worst, fast = 0.0, None
    for k, _ref, mpc, pa, pb in _lockstep(sc):
        fast = mpc
        dev = _global_dev(pa, pb)
        worst = max(worst, dev)
        assert dev < 1e-6, f"step {k} (t = {pa.t[0]:.2f} s): CoM/ZMP/foothold deviation {dev:.2e}"
        np.testing.assert_array_equal(pa.phase.stance, pb.phase.stance)
        np.testing.assert_array_equal(pa.phase.foothold, pb.phase.foothold)
    hits = fast.strategy.current.hits
    print(f"\n{params}: largest deviation {worst:.1e} m, structure cache hits {hits}/{k + 1}")
    assert hits > 0  # the cached path was exercised, not only the miss path


def test_fast_path_with_a_small_cache_gives_the_reference_plan():
    """An LRU of 4 structures (every stride evicts and rebuilds them, memoised gradient maps
    dropped with them) on a point-support walk with push and turns: still the reference plan."""
    sc = _scenario(duration=12.0, turn=6.0, support="point", partition="left-right", alpha=0.6)
    p = sc.make_params()
    fast = WalkingMPC(p, fast=True)
    fast.strategy.solvers[fast.partition] = fast.strategy.current = CachedQPSolver(
        p, fast.maps, cache_size=4
    )
    for k, (v, x, pa) in enumerate(reference_walk(sc)):  # _lockstep's walk, shared
        dev = _global_dev(pa, fast.step(x, v))
        assert dev < 1e-6, f"step {k}: CoM/ZMP/foothold deviation {dev:.2e}"
    c = fast.strategy.current
    assert len(c.structures._cache) == 4 and c.misses > 100 and c.hits > 0


@pytest.mark.parametrize(
    "params",
    [{}, {"support": "point", "partition": "left-right", "alpha": 0.6}, {"partition": "adaptive"}],
    ids=["default", "point-left-right", "adaptive-cost"],
)
def test_prefetch_keeps_the_plan_and_takes_the_builds_out_of_the_step(params):
    """A planner calling ``CachedStrategy.prefetch`` after every step: its plans are the plain
    fast path's (bit for bit: the same builds, done earlier) and the reference's (1e-6 m); a
    step whose reference equals the last one never builds a structure, only a change of
    reference (which prefetch cannot foresee) leaves builds to the step."""
    sc = _scenario(duration=12.0, turn=6.0, **params)
    p = sc.make_params()
    pre = WalkingMPC(p, fast=True)
    v_last, step_builds, changes = None, 0, 0
    # the reference's and the plain fast path's plans on the reference's states (shared)
    plain_info, plain_plans = plain_walk(sc)
    for k, ((v, x, pa), pb) in enumerate(zip(reference_walk(sc), plain_plans, strict=True)):
        before = sum(s.misses for s in pre.strategy.solvers.values())
        pc = pre.step(x, v)
        built = sum(s.misses for s in pre.strategy.solvers.values()) - before
        if v_last is not None and np.array_equal(pc.v_ref, v_last):
            assert built == 0, f"step {k}: a structure built in the step despite prefetch"
        else:
            step_builds, changes = step_builds + built, changes + 1
        assert _global_dev(pa, pc) < 1e-6, f"step {k}: prefetching planner vs reference"
        for f in ("com", "zmp", "footholds"):
            np.testing.assert_array_equal(getattr(pc, f), getattr(pb, f), err_msg=f"step {k}")
        v = clip_velocity(np.asarray(v, dtype=float), p)  # as step clips it
        pre.strategy.prefetch(pre.gait, pre.t, v, pre.partition, pc, pre.feet)
        v_last = v
    info = pre.strategy.cache_info()
    assert info["misses"] == step_builds and 0 < changes < 10
    # the same structures were built, most of them in idle time
    assert info["misses"] + info["prefetched"] >= plain_info["misses"]
    assert info["prefetched"] > 10 * info["misses"]


def _canonical_rows(C, lo, hi) -> np.ndarray:
    """Finite one-sided rows [c, bound] (c·v ≤ bound), sorted: a row set independent of order."""
    rows = [np.r_[C[i], hi[i]] for i in np.flatnonzero(np.isfinite(hi))]
    rows += [np.r_[-C[i], -lo[i]] for i in np.flatnonzero(np.isfinite(lo))]
    R = np.array(rows).reshape(-1, C.shape[1] + 1)
    return R[np.lexsort(np.round(R, 8).T[::-1])]


def _assert_same_qp(qa, qb):
    np.testing.assert_allclose(qb.H, qa.H, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(qb.g, qa.g, rtol=1e-10, atol=1e-9)
    np.testing.assert_allclose(qb.A, qa.A, atol=0)
    np.testing.assert_allclose(qb.b, qa.b, atol=0)
    assert qa.families == qb.families
    for name, sl in qa.families.items():
        if name == "zmp_point":  # same half-planes, possibly in another order per polygon
            ca = _canonical_rows(qa.C[sl], qa.l[sl], qa.u[sl])
            cb = _canonical_rows(qb.C[sl], qb.l[sl], qb.u[sl])
            assert ca.shape == cb.shape, name
            np.testing.assert_allclose(cb, ca, atol=1e-9, err_msg=name)
            continue
        np.testing.assert_array_equal(np.isfinite(qa.l[sl]), np.isfinite(qb.l[sl]), err_msg=name)
        np.testing.assert_array_equal(np.isfinite(qa.u[sl]), np.isfinite(qb.u[sl]), err_msg=name)
        act = np.isfinite(qa.l[sl]) | np.isfinite(qa.u[sl])
        np.testing.assert_allclose(qb.C[sl][act], qa.C[sl][act], atol=1e-9, err_msg=name)
        for bound in ("l", "u"):
            a, b = getattr(qa, bound)[sl], getattr(qb, bound)[sl]
            fin = np.isfinite(a)
            np.testing.assert_allclose(b[fin], a[fin], atol=1e-12, err_msg=f"{name}.{bound}")


def _random_scenario(seed: int, **params) -> Scenario:
    segs = random_segments(np.random.default_rng(seed), 1.0, 10.0, 0.0, (2.0, 5.0))
    return Scenario(f"random-{seed}", 10.0, tuple(segs), (), params)


@pytest.mark.parametrize(
    "seed, params",
    [
        (1, {}),
        (2, {"partition": "left-right", "alpha": 0.4}),
        (3, {"support": "report"}),
        (4, {"support": "point"}),
        (5, {"partition": "adaptive"}),
    ],
)
def test_cached_qp_equals_build_qp_on_random_phases(seed, params):
    """The QP the fast path solves (H, g, rows and bounds, rebuilt from its least-distance
    data as C = M R) is build_qp's, at random iterations of random walks, hits and misses."""
    rng = np.random.default_rng(seed)
    sc = _random_scenario(seed, **params)
    K = int(round(sc.duration / sc.make_params().dt))
    picks = set(rng.choice(np.arange(K), size=20, replace=False).tolist())
    seen, prev = {True: 0, False: 0}, 0
    for k, ref, fast, _pa, pb in _lockstep(sc):
        hit, prev = fast.strategy.current.hits > prev, fast.strategy.current.hits
        if k not in picks:
            continue
        seen[hit] += 1
        x0 = fast.strategy.current.last["b"]  # the measured state
        qa = build_qp(ref.params, pb.phase, x0, pb.v_ref, fast.feet, ref.maps)
        _assert_same_qp(qa, fast.last_qp)
        # the objective from the least-distance form, ½(‖y‖² - ‖w‖²), is ½vᵀHv + gᵀv
        assert abs(pb.objective - qa.objective(pb.x)) <= 1e-8 * max(1.0, abs(pb.objective))
    print(f"\ncompared {seen[True]} cache hits and {seen[False]} misses")
    assert seen[True] + seen[False] == len(picks)


def test_cached_structure_serves_other_feet_and_references():
    """A structure built for one iteration gives build_qp's QP for other feet, x0 and v_ref."""
    sc = _scenario(duration=6.0, push=False)
    rng = np.random.default_rng(7)
    for k, ref, fast, _pa, pb in _lockstep(sc):
        if k not in (40, 70, 100):
            continue
        f = fast.strategy.current
        phase = pb.phase
        key = structure_key(phase)
        for _ in range(3):
            feet = fast.feet + rng.uniform(-0.01, 0.01, (4, 2))
            x0 = pb.state[0] + rng.normal(0, 1e-3, 6)
            v = pb.v_ref + rng.uniform(-0.02, 0.02, 2)
            st, hit = f.structures.get(phase, key)
            assert hit
            try:
                f.solve(phase, key, x0, v, feet)
            except InfeasibleQPError:
                pass  # the QP data of the attempt is still what is compared
            _assert_same_qp(build_qp(ref.params, phase, x0, v, feet, ref.maps), f.assemble_qp())


def test_warm_start_does_not_change_the_solution():
    p = Params()
    cold, warm = WalkingMPC(p), WalkingMPC(p)
    cold.strategy.current.warm_start = False
    A, B = discretize(p.dt)
    x, v = np.zeros(6), np.array([0.1, 0.02])
    it_cold, it_warm, worst = [], [], 0.0
    for _ in range(240):
        pc, pw = cold.step(x, v), warm.step(x, v)
        worst = max(worst, _global_dev(pc, pw))
        it_cold.append(pc.iterations)
        it_warm.append(pw.iterations)
        x = A @ x + B @ pc.jerk[0]
    assert worst < 1e-8, worst
    # the shifted working set is a real warm start
    assert np.median(it_warm) < 0.5 * np.median(it_cold), (np.median(it_warm), np.median(it_cold))


def _quick() -> Scenario:
    """Fast enough that the stride is shortened (``stride_mode="speed"``)."""
    segs = (Segment(0.0, (0.0, 0.0)), Segment(1.0, (0.19, 0.0)))
    return Scenario("quick", 12.0, segs, (), {})


def _quick_turns() -> Scenario:
    """Shortened slots and direction changes every 3 s (random, seeded, up to 0.19 m/s per
    axis): the swing order changes while the lags grow, so a leg swings twice, with two slot
    values, before every other leg has swung (8 times in this walk)."""
    rng = np.random.default_rng(0)
    v = [(0.0, 0.0)] + [tuple(rng.uniform(-0.19, 0.19, 2)) for _ in range(8)]
    segs = tuple(Segment(0.0 if i == 0 else 1.0 + 3.0 * (i - 1), vi) for i, vi in enumerate(v))
    return Scenario("quick-turns", 26.0, segs, (), {})


@pytest.mark.parametrize("walk", ["mixed", "report", "quick", "quick-turns"])
@pytest.mark.parametrize("source", ["cache", "builder"])
def test_phase_cache_and_builder_equal_the_oracle(source, walk):
    """Cached and built phases equal the loop oracle field by field (rest, start, turn, stop;
    ``report``: forward, lateral, then backward with forward swings still in the window of
    considered slots, where the designation weights depend on slots the canonical values
    drop; ``quick``: shortened slots, whose lags grow at every shortened slot)."""
    if walk in ("quick", "quick-turns"):
        sc = _quick() if walk == "quick" else _quick_turns()
    else:
        sc = _scenario(duration=18.0, push=False) if walk == "mixed" else load_scenario("report")
    p = sc.make_params()
    mpc = WalkingMPC(p, fast=walk == "report")
    cache = PhaseCache()
    A, B = discretize(p.dt)
    x = np.zeros(6)
    missed = []  # times of the cache's misses
    for k in range(int(sc.duration / p.dt)):
        v = np.asarray(sc.v_ref(k * p.dt), dtype=float)
        mpc._freeze_touchdowns()
        mpc.gait.update(mpc.t, v)
        want = oracle_phase(mpc.gait, mpc.t, v)
        if source == "cache":
            n_miss = cache.misses
            got, _, _ = cache.build(mpc.gait, mpc.t, v)
            if cache.misses > n_miss:
                missed.append(mpc.t)
        else:
            got = build_phase(mpc.gait, mpc.t, v)
        for f in dataclasses.fields(want):
            a, b = getattr(want, f.name), getattr(got, f.name)
            if f.name == "swings":
                assert [(s.leg, s.slot) for s in a] == [(s.leg, s.slot) for s in b]
                np.testing.assert_allclose(
                    [(s.lift_off, s.touchdown) for s in b],
                    [(s.lift_off, s.touchdown) for s in a],
                    atol=1e-12,
                )
            elif isinstance(a, np.ndarray) and a.dtype.kind == "f":
                np.testing.assert_allclose(b, a, atol=1e-12, err_msg=f"{f.name} at step {k}")
            elif isinstance(a, np.ndarray):
                np.testing.assert_array_equal(b, a, err_msg=f"{f.name} at step {k}")
            else:
                assert a == b, (f.name, k)
        x = A @ x + B @ mpc.step(x, v).jerk[0]
    if source == "cache":
        assert cache.hits > 0 and cache.misses > 0
        if walk == "quick":  # once the window of slots holds only shortened ones, every hit
            assert max(missed) < 9.0, missed[-5:]


def test_fast_path_fails_where_the_reference_fails():
    """A 1500 N push makes the reference QP infeasible; the fast path must raise on the same
    state, not plan."""
    sc = _scenario(duration=12.0, turn=9.0, partition="left-right", alpha=0.6, recovery="off")
    sc = Scenario(sc.name, sc.duration, sc.segments, (Push(6.0, 0.3, (0.0, -1500.0)),), sc.params)
    p = sc.make_params()
    ref, fast = WalkingMPC(p, fast=False, solver_settings=TIGHT), WalkingMPC(p, fast=True)
    A, B = discretize(p.dt)
    x = np.zeros(6)
    for k in range(int(round(sc.duration / p.dt))):
        t = k * p.dt
        v = sc.v_ref(t)
        try:
            pa = ref.step(x, v)
        except InfeasibleQPError:
            with pytest.raises(InfeasibleQPError):
                fast.step(x, v)
            break
        pb = fast.step(x, v)
        assert _global_dev(pa, pb) < 1e-6, k
        acc = sc.push_force(t, t + p.dt) / p.mass
        x = A @ x + B @ pa.jerk[0] + push_increment(acc, p.dt)
    else:
        pytest.skip("the reference walked the whole scenario: nothing to compare")


def test_fast_path_raises_on_infeasible_qp():
    x = np.zeros(6)
    x[0] = 1.0  # CoM 1 m off the stance: the ZMP cannot reach the support polygon
    with pytest.raises(InfeasibleQPError) as err:
        WalkingMPC(Params(recovery="off"), fast=True).step(x, np.zeros(2))
    assert err.value.diagnostics.solver == "daqp-fast"


def test_fast_path_checks_the_returned_solution(monkeypatch):
    """A solver answer that violates the constraints is refused, not turned into a plan."""
    mpc = WalkingMPC(Params(recovery="off"), fast=True)
    x = np.zeros(6)
    mpc.step(x, np.array([0.1, 0.0]))
    real = mpc.strategy.current._daqp

    def corrupt(*args):
        y, f, flag, info = real(*args)
        return y + 0.05, f, flag, info

    monkeypatch.setattr(mpc.strategy.current, "_daqp", corrupt)
    with pytest.raises(InfeasibleQPError) as err:
        mpc.step(x, np.array([0.1, 0.0]))
    assert err.value.diagnostics.violated_families


def test_fast_flag_selection_and_cli():
    assert WalkingMPC(Params()).fast
    assert not WalkingMPC(Params(), solver="osqp").fast
    with pytest.raises(ParameterError, match="fast=True"):
        WalkingMPC(Params(), solver="osqp", fast=True)
    args = build_parser().parse_args(["walk", "--scenario", "report", "--out", "x", "--naive"])
    assert args.naive


def test_polygon_halfplanes_equal_qhull():
    """The monotone-chain hull of 3-4 feet gives Qhull's half-planes (as a set)."""
    from scipy.spatial import ConvexHull

    from centauro_gait.planning.qp.point_polygon import polygon_halfplanes

    def qhull(points, margin):
        eq = ConvexHull(points).equations
        return eq[:, :2], -eq[:, 2] - margin

    rng = np.random.default_rng(0)
    for _ in range(500):
        P = rng.uniform(-1, 1, (int(rng.integers(3, 5)), 2))
        a = np.column_stack(qhull(P, 0.01))
        b = np.column_stack(polygon_halfplanes(P, 0.01))
        a, b = (r[np.lexsort(np.round(r, 9).T[::-1])] for r in (a, b))
        assert a.shape == b.shape
        np.testing.assert_allclose(b, a, atol=1e-12)


def test_joint_mpc_needs_the_auxiliary_jerk_regularisation():
    for fast in (True, False):
        with pytest.raises(ParameterError, match="w_aux_jerk must be > 0"):
            WalkingMPC(Params(w_aux_jerk=0.0), fast=fast)


@pytest.mark.parametrize("weight", ["w_zmp_aux", "w_foot_reg"])
def test_semidefinite_hessian_falls_back_to_the_reference_path(weight):
    """Valid zero weights that leave the Hessian semidefinite: the default planner warns and
    plans on the reference path (same walk as ``fast=False``), ``fast=True`` names the weight."""
    sc = _scenario(duration=7.0, push=False, **{weight: 0.0})
    p = sc.make_params()
    with pytest.raises(ParameterError, match=weight):
        WalkingMPC(p, fast=True).step(np.zeros(6), (0.1, 0.0))
    auto, ref = WalkingMPC(p), WalkingMPC(p, fast=False)
    A, B = discretize(p.dt)
    x = np.zeros(6)
    with pytest.warns(UserWarning, match=f"{weight}=0"):
        for k in range(int(round(sc.duration / p.dt))):
            v = sc.v_ref(k * p.dt)
            pa, pb = auto.step(x, v), ref.step(x, v)
            assert np.abs(pa.com - pb.com).max() < 1e-9
            assert np.abs(pa.zmp - pb.zmp).max() < 1e-9
            x = A @ x + B @ pa.jerk[0]
    assert not auto.fast
    assert x[0] > 0.1  # it walked forward


def test_canonical_values_keep_every_legs_last_swing():
    """A leg that swung twice (with two slot values: a shortened slot changes the lag of the
    later one) before another leg's last swing counts once: the other leg's last swing, which
    its foothold's mid-stance starts from, stays in the key (:func:`canonical_values`)."""
    from centauro_gait.planning.gait import slot_value
    from centauro_gait.planning.phase_cache import canonical_values

    # oldest → newest: leg 2, leg 0 (lag 0), leg 1, leg 3, leg 0 (lag 1), then the current slot
    vals = (slot_value(2), slot_value(0), slot_value(1), slot_value(3), slot_value(0, 0, 1), 5)
    out = canonical_values(vals, current=5)
    assert out[0] == vals[0], out  # leg 2's last swing is kept
    # with every leg seen, older slots are dropped
    older = (slot_value(1),) + vals
    assert canonical_values(older, current=6)[0] is None
