"""The reduction of the cached strategy (issue 20): constant null space of (22), one Cholesky
per structure, the bounded structure cache, and the lead columns of (24)."""

import gc
import weakref

import numpy as np
import pytest

from centauro_gait import ParameterError, Params, WalkingMPC
from centauro_gait.planning.cart_table import discretize
from centauro_gait.planning.phase_cache import structure_key
from centauro_gait.planning.qp.consistency import consistency
from centauro_gait.planning.qp.footsteps import footstep_term, lead_times
from centauro_gait.planning.qp.layout import build_maps
from centauro_gait.planning.solve.reduction import (
    Nullspace,
    cholesky_inverse,
    left_mul_t,
    right_mul,
)
from centauro_gait.planning.solve.strategies import CachedStrategy
from centauro_gait.planning.solve.structure import StructureCache, default_cache_size


@pytest.mark.parametrize("alpha", [0.3, 0.5, 0.6])
def test_nullspace_bases_of_the_consistency_rows(alpha):
    """N and V₀ as matrices: A N = 0, A V₀ = I, NᵀN = I, NᵀV₀ = 0, against consistency (22)."""
    p = Params(alpha=alpha)
    lay = build_maps(p).layout
    A, _ = consistency(p, lay, np.zeros(6))
    ns = Nullspace.of(alpha)
    n = lay.n
    N = ns.rows_n(np.eye(n)).copy()  # rows of I times N: N itself
    V0 = ns.rows_v0(np.eye(n))
    np.testing.assert_allclose(A @ N, 0, atol=1e-15)
    np.testing.assert_allclose(A @ V0, np.eye(6), atol=1e-15)
    np.testing.assert_allclose(N.T @ N, np.eye(n - 6), atol=1e-15)
    np.testing.assert_allclose(N.T @ V0, 0, atol=1e-15)
    rng = np.random.default_rng(0)
    y, b = rng.normal(size=n - 6), rng.normal(size=6)
    np.testing.assert_allclose(ns.to_v(y, b), N @ y + V0 @ b, atol=1e-14)
    C = rng.normal(size=(5, n))
    np.testing.assert_allclose(ns.rows_back(C @ N, C @ V0, A), C, atol=1e-13)
    M = rng.normal(size=(n, n))
    H = M @ M.T + n * np.eye(n)
    np.testing.assert_allclose(ns.hessian_y(H), N.T @ H @ N, rtol=1e-13, atol=1e-12)


def test_triangular_products_equal_dense_solves():
    rng = np.random.default_rng(1)
    m = 30
    X = rng.normal(size=(m, m))
    H = X @ X.T + m * np.eye(m)
    Rinv = cholesky_inverse(np.asfortranarray(H.copy()))
    R = np.linalg.cholesky(H).T  # upper, H = RᵀR
    np.testing.assert_allclose(Rinv, np.linalg.inv(R), atol=1e-12)
    C = rng.normal(size=(40, m))
    want = np.linalg.solve(R.T, C.T).T  # C R⁻¹
    got = right_mul(Rinv, C.copy())
    assert got.flags.c_contiguous and got.base is None
    np.testing.assert_allclose(got, want, atol=1e-12)
    G = rng.normal(size=(m, 11))
    np.testing.assert_allclose(left_mul_t(Rinv, G), np.linalg.solve(R.T, G), atol=1e-12)
    with pytest.raises(np.linalg.LinAlgError):
        cholesky_inverse(np.asfortranarray(-H))


def _walk(mpc, steps, v=(0.1, 0.0), turn=(0.0, 0.06)):
    p = mpc.params
    A, B = discretize(p.dt)
    x = np.zeros(6)
    for k in range(steps):
        plan = mpc.step(x, np.array(v if k < steps // 2 else turn))
        x = A @ x + B @ plan.jerk[0]
    return plan


def test_structure_cache_is_bounded_and_drops_what_it_evicts():
    """An LRU of 8 holds 8 structures after a walk; an evicted structure (and the gradient maps
    memoised in it) is freed, not kept alive by another memo."""
    p = Params()
    mpc = WalkingMPC(p)
    ref = mpc.strategy.reference
    mpc.strategy = CachedStrategy(p, mpc.maps, ref, True, mpc.partition, cache_size=8)
    _walk(mpc, 30)
    sc = mpc.strategy.current.structures
    assert sc.cache_size == 8 and len(sc._cache) == 8
    first = weakref.ref(next(iter(sc._cache.values())))
    _walk(mpc, 12)
    gc.collect()
    assert first() is None
    info = mpc.strategy.cache_info()
    assert info["entries"] == 8 and info["limit_per_solver"] == 8
    assert info["misses"] > 8 and info["bytes"] > 8 * 100_000
    with pytest.raises(ParameterError, match="cache_size"):
        StructureCache(p, mpc.maps, cache_size=0)
    with pytest.raises(ParameterError, match="cache_size"):
        StructureCache(p, mpc.maps, cache_size=2.5)


def test_default_cache_size_holds_a_stride():
    """A steady stride meets T/Δt structures in a cycle: the default LRU holds it, so a second
    stride of steady walking hits on every iteration."""
    p = Params()
    assert default_cache_size(p) >= round(p.T / p.dt)
    mpc = WalkingMPC(p)
    A, B = discretize(p.dt)
    stride = int(round(p.T / p.dt))
    x, c = np.zeros(6), mpc.strategy.current
    for k in range(4 * stride):
        if k == 3 * stride:
            misses = c.misses
        plan = mpc.step(x, np.array([0.1, 0.0]))
        x = A @ x + B @ plan.jerk[0]
    assert misses > stride and c.misses == misses


def test_lead_columns_equal_the_footstep_family():
    """The lead part of G from the structure's indices equals (W L)ᵀ R_v of footstep_term (24)."""
    p = Params()
    mpc = WalkingMPC(p)
    phase = _walk(mpc, 50).phase
    sc = mpc.strategy.current.structures
    st, hit = sc.get(phase, structure_key(phase))
    assert hit
    term = footstep_term(p, mpc.maps, phase)  # with its lead R_v = -τ I
    want = term.WL.T @ term.Rv  # (n, 2): the velocity columns of (24)'s gradient map
    got = -sc.lead_columns(st, lead_times(phase)[st.fs_mask])
    assert np.abs(want).max() > 1.0  # the lead is exercised
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-9)
