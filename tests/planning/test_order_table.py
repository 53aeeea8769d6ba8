"""The swing-order table of idle time (issue 20): :func:`swing_order._proven` against the
one-order-at-a-time reference of ``test_sequence_batch`` (``_old_best_sequence``).

A new walking direction in an MPC step takes its order from the nearest recorded table
direction when a Lipschitz bound proves it the same; it must never differ from the reference,
at random directions and right at the boundaries between two orders (found by bisection),
and it must apply to most directions (else the step still pays for the evaluation).
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import MultiPoint
from shapely.geometry.polygon import orient
from test_sequence_batch import _old_best_sequence, _random_params

from centauro_gait import Params
from centauro_gait.planning import stability, swing_order


def _unit(a: float) -> np.ndarray:
    return np.array([math.cos(a), math.sin(a)])


def _params(seed: int) -> Params:
    return Params() if seed == 0 else _random_params(np.random.default_rng(seed))


@pytest.mark.parametrize("seed", [0, 4])
def test_table_orders_equal_the_reference_at_random_directions(seed):
    p = _params(seed)
    swing_order._TABLE.pop(p, None)
    assert swing_order._proven(p, _unit(0.3)) is None  # nothing recorded yet
    assert swing_order.sample_table(p, float("inf"))
    assert len(swing_order._TABLE[p][0]) == swing_order.TABLE_SAMPLES
    rng = np.random.default_rng(seed + 100)
    proven = 0
    angles = rng.uniform(0.0, 2.0 * math.pi, 300)
    for a in angles:
        got = swing_order._proven(p, _unit(a))
        if got is not None:
            proven += 1
            assert got == _old_best_sequence(p, _unit(a)), a
    assert proven > 0.8 * len(angles)


@pytest.mark.parametrize("seed", [0, 4, 7])
def test_table_orders_do_not_cross_an_order_boundary(seed):
    p = _params(seed)
    swing_order._TABLE.pop(p, None)
    swing_order.sample_table(p, float("inf"))
    ang = np.linspace(0.0, 2.0 * math.pi, 145)
    orders = [_old_best_sequence(p, _unit(a)) for a in ang]
    found = 0
    for a0, a1, s0, s1 in zip(ang[:-1], ang[1:], orders[:-1], orders[1:], strict=True):
        if s0 == s1:
            continue
        for _ in range(55):
            am = 0.5 * (a0 + a1)
            if _old_best_sequence(p, _unit(am)) == s0:
                a0 = am
            else:
                a1 = am
        found += 1
        for a in (a0, a1, *(b + e for b in (a0, a1) for e in (-1e-3, -1e-5, 1e-5, 1e-3))):
            want = _old_best_sequence(p, _unit(a))
            got = swing_order._proven(p, _unit(a))
            assert got is None or got == want, a
            assert swing_order.gait_sequence(p, _unit(a)) == want
    assert found >= 2


def test_the_table_is_sampled_coarse_first_within_the_budget():
    """A call with no time left records one batch (none told not to: the speculation's call
    after its classes, issue 20); the first ones are every 6th (3°, the
    reachable orders' directions), then every 3rd, then the rest."""
    p = Params(stance_width=0.51)
    swing_order._TABLE.pop(p, None)
    assert not swing_order.sample_table(p, 0.0, at_least_one=False)  # the speculation's last
    assert len(swing_order._TABLE[p][0]) == 0
    assert not swing_order.sample_table(p, 0.0)
    assert len(swing_order._TABLE[p][0]) == swing_order.TABLE_BATCH
    order = swing_order._TABLE_ORDER
    assert sorted(order) == list(range(swing_order.TABLE_SAMPLES))
    assert all(k % 6 == 0 for k in order[:120]) and all(k % 3 == 0 for k in order[:240])


@pytest.mark.parametrize("seed", [0, 4, 7])
def test_batched_records_equal_those_made_one_at_a_time(seed):
    """The table's records come in batches (``_records``, one array arithmetic for many
    directions): every field equals that of ``_best`` for the same direction, bit for bit, at
    every table direction (the batch falls back to ``_best`` where its argument fails)."""
    p = _params(seed)
    ks = list(range(swing_order.TABLE_SAMPLES))
    us = swing_order._table_units(ks)
    got = [r for i in range(0, len(ks), 50) for r in stability._records(p, us[i : i + 50])]
    for u, rec in zip(us, got, strict=True):
        want = stability._best(p, u)[1]
        assert len(rec) == len(want)
        for a, b in zip(rec, want, strict=True):
            assert np.array_equal(np.asarray(a), np.asarray(b)), (u, rec, want)


def _hull_edges(params: Params, stride: np.ndarray) -> tuple[float, float]:
    """(smallest cross product of consecutive edges (m²), longest edge (m)) of the support
    polygons over every sample of one stride of every candidate, from shapely's convex hull of
    the standing feet of ``stability.stride_footholds`` (the reference model)."""
    least, longest = np.inf, 0.0
    for seq in stability.CANDIDATES:
        _, _, feet = stability.stride_footholds(params, seq, stride)
        for f in feet:
            hull = MultiPoint([tuple(x) for x in f if not np.isnan(x[0])]).convex_hull
            ring = np.array(orient(hull, 1.0).exterior.coords)[:-1]
            e = np.roll(ring, -1, axis=0) - ring
            nxt = np.roll(e, -1, axis=0)
            least = min(least, float((e[:, 0] * nxt[:, 1] - e[:, 1] * nxt[:, 0]).min()))
            longest = max(longest, float(np.hypot(e[:, 0], e[:, 1]).max()))
    return least, longest


def test_batched_records_carry_the_polygons_of_the_reference_model():
    """The smallest turn and longest edge of a record (the proof's convexity terms) are those
    of shapely's hulls of the reference model's standing feet over every sample."""
    p = _params(4)
    ks = list(range(0, swing_order.TABLE_SAMPLES, 37))
    for k, rec in zip(ks, stability._records(p, swing_order._table_units(ks)), strict=True):
        least, longest = _hull_edges(p, rec[2])
        assert abs(rec[4] - least) <= 1e-12 and abs(rec[7] - longest) <= 1e-12, k
