"""The swing-order table of idle time (issue 20): :func:`stability._proven` against the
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
from test_sequence_batch import _old_best_sequence, _random_params

from centauro_gait import Params
from centauro_gait.planning import stability


def _unit(a: float) -> np.ndarray:
    return np.array([math.cos(a), math.sin(a)])


def _params(seed: int) -> Params:
    return Params() if seed == 0 else _random_params(np.random.default_rng(seed))


@pytest.mark.parametrize("seed", [0, 4])
def test_table_orders_equal_the_reference_at_random_directions(seed):
    p = _params(seed)
    stability._TABLE.pop(p, None)
    assert stability._proven(p, _unit(0.3)) is None  # nothing recorded yet
    assert stability.sample_table(p, float("inf"))
    assert len(stability._TABLE[p][0]) == stability.TABLE_SAMPLES
    rng = np.random.default_rng(seed + 100)
    proven = 0
    angles = rng.uniform(0.0, 2.0 * math.pi, 300)
    for a in angles:
        got = stability._proven(p, _unit(a))
        if got is not None:
            proven += 1
            assert got == _old_best_sequence(p, _unit(a)), a
    assert proven > 0.8 * len(angles)


@pytest.mark.parametrize("seed", [0, 4, 7])
def test_table_orders_do_not_cross_an_order_boundary(seed):
    p = _params(seed)
    stability._TABLE.pop(p, None)
    stability.sample_table(p, float("inf"))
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
            got = stability._proven(p, _unit(a))
            assert got is None or got == want, a
            assert stability.gait_sequence(p, _unit(a)) == want
    assert found >= 2


def test_the_table_is_sampled_coarse_first_within_the_budget():
    """A call with no time left records one direction at most; the first ones are every 6th
    (3°, the reachable orders' directions), then every 3rd, then the rest."""
    p = Params(stance_width=0.51)
    stability._TABLE.pop(p, None)
    assert not stability.sample_table(p, 0.0)
    assert len(stability._TABLE[p][0]) <= 1
    order = stability._TABLE_ORDER
    assert sorted(order) == list(range(stability.TABLE_SAMPLES))
    assert all(k % 6 == 0 for k in order[:120]) and all(k % 3 == 0 for k in order[:240])
