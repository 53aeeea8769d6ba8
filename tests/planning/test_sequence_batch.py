"""The batched margins of the swing-order choice (issue 20) against the one-order-at-a-time code.

``_old_static_margins`` / ``_old_best_sequence`` / ``_old_best_turning`` are the implementation
the batched :func:`stability.candidate_margins` replaced, kept here verbatim as the reference:
the margins must agree to the last bits (≤ 1e-12 m) and the chosen orders exactly, over many
random directions, stride times, duties, stances and footspan bounds.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from centauro_gait import Params
from centauro_gait.planning import stability, swing_order
from centauro_gait.planning.envelope import stride_bound
from centauro_gait.planning.gait import leg_sequence


def _old_static_margins(params, sequence, stride, T=None, turn=0.0):
    _, com, feet = stability.stride_footholds(params, sequence, stride, T, turn)
    out = np.empty(len(com))
    swinging = np.isnan(feet[:, :, 0])
    for j in range(-1, 4):
        sel = ~swinging.any(axis=1) if j < 0 else swinging[:, j]
        if sel.any():
            legs = [i for i in range(4) if i != j]
            out[sel] = stability.polygon_distances(com[sel], feet[sel][:, legs])
    return out


def _old_best_sequence(params, direction):
    u = stability._unit(direction)
    lateral = leg_sequence(u, params.nominal_offsets)
    stride = stride_bound(params, lateral, u) * u
    margins = [float(_old_static_margins(params, c, stride).min()) for c in stability.CANDIDATES]
    best = stability.CANDIDATES[int(np.argmax(np.round(np.asarray(margins), 9)))]
    i = best.index(lateral[0])
    return tuple(best[i:] + best[:i])


def _old_best_turning(params, wz):
    margins = [
        float(_old_static_margins(params, c, np.zeros(2), turn=wz * params.T).min())
        for c in stability.CANDIDATES
    ]
    return stability.CANDIDATES[int(np.argmax(np.round(np.asarray(margins), 9)))]


def _random_params(rng) -> Params:
    return Params(
        T=float(rng.choice([2.0, 2.4, 3.0, 3.6])),
        beta=float(rng.choice([0.8, 0.85, 0.9])),
        stance_length=float(rng.uniform(0.7, 1.1)),
        stance_width=float(rng.uniform(0.38, 0.62)),
        alpha=float(rng.choice([0.4, 0.5, 0.6])),
        partition=str(rng.choice(["front-back", "left-right"])),
    )


def _directions(rng, n):
    ang = np.concatenate([rng.uniform(0, 2 * np.pi, n), np.arange(0, 360, 15) * np.pi / 180])
    return np.stack([np.cos(ang), np.sin(ang)], axis=1) * rng.uniform(0.01, 0.2, (len(ang), 1))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_batched_margins_and_orders_equal_the_one_at_a_time_code(seed):
    rng = np.random.default_rng(seed)
    p = Params() if seed == 0 else _random_params(rng)
    for d in _directions(rng, 40):
        u = d / np.hypot(*d)
        stride = stride_bound(p, leg_sequence(u, p.nominal_offsets), u) * u
        batch = stability.candidate_margins(p, stability.CANDIDATES, stride)
        for row, c in zip(batch, stability.CANDIDATES, strict=True):
            ref = _old_static_margins(p, c, stride)
            np.testing.assert_allclose(row, ref, rtol=0, atol=1e-12)
            np.testing.assert_allclose(stability.static_margins(p, c, stride), ref, 0, 1e-12)
        assert stability.best_sequence(p, d) == _old_best_sequence(p, d)


@pytest.mark.parametrize("seed", [0, 3])
def test_phase_end_minima_equal_the_minima_over_every_sample(seed):
    """Also at strides far beyond the envelope (CoM outside, negative margins, polygons that
    may not be convex: then ``None`` and every sample is evaluated)."""
    rng = np.random.default_rng(seed)
    p = Params() if seed == 0 else _random_params(rng)
    fallbacks = 0
    for d in _directions(rng, 30):
        u = d / np.hypot(*d)
        bound = stride_bound(p, leg_sequence(u, p.nominal_offsets), u)
        for scale in (0.0, 0.3, 1.0, 2.5, 6.0):
            stride = scale * bound * u
            with np.errstate(invalid="ignore"):  # polygons degenerate at 6x the stride
                ref = np.array(
                    [_old_static_margins(p, c, stride).min() for c in stability.CANDIDATES]
                )
                fast = stability._phase_end_minima(p, stability.CANDIDATES, stride)
                got = stability.candidate_min_margins(p, stability.CANDIDATES, stride)
            if fast is None:
                fallbacks += scale <= 1.0
            else:
                np.testing.assert_allclose(fast[0], ref, rtol=0, atol=1e-12)
                assert fast[1] > 0.0
            np.testing.assert_array_equal(got, np.round(ref, 9))
    assert fallbacks == 0  # up to the envelope's stride, the phase ends are the path taken


def test_turning_orders_equal_the_one_at_a_time_code():
    rng = np.random.default_rng(5)
    for p in (Params(), _random_params(rng)):
        for wz in np.concatenate([rng.uniform(-0.5, 0.5, 12), [0.0, 0.1, -0.1]]):
            assert stability.best_turning_sequence(p, wz) == _old_best_turning(p, float(wz))
            for c in stability.CANDIDATES:
                ref = _old_static_margins(p, c, np.zeros(2), turn=wz * p.T)
                got = stability.static_margins(p, c, np.zeros(2), turn=wz * p.T)
                np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)


def test_every_order_is_a_rotation_of_a_candidate():
    p = Params()
    for deg in range(0, 360, 7):
        u = (math.cos(math.radians(deg)), math.sin(math.radians(deg)))
        seq = stability.best_sequence(p, u)
        assert sorted(seq) == [0, 1, 2, 3]
        assert seq[0] == leg_sequence(np.array(u), p.nominal_offsets)[0]


def test_a_direction_met_again_in_other_bits_reuses_only_what_is_proven():
    """The memo's reuse of a direction within 1e-9 (:func:`swing_order._reused`) against the old
    code at that direction: at random directions (reused), and at the boundaries between two
    orders (found by bisection: the reuse must not carry an order across)."""
    rng = np.random.default_rng(11)
    p = _random_params(rng)
    swing_order._RECENT.pop(p, None)
    reused = 0
    for d in _directions(rng, 25):
        u = d / np.hypot(*d)
        seq = swing_order.gait_sequence(p, u)
        assert seq == _old_best_sequence(p, u)
        for k in range(1, 4):
            w = u + rng.normal(size=2) * 1e-16 * k
            hit = swing_order._reused(p, stability._unit(w))
            reused += hit is not None
            assert swing_order.gait_sequence(p, w) == _old_best_sequence(p, w)
    assert reused > 50
    # boundaries: bisect the angle between neighbours with different orders
    ang = np.linspace(0, 2 * np.pi, 73)
    orders = [_old_best_sequence(p, (np.cos(a), np.sin(a))) for a in ang]
    found = 0
    for a0, a1, s0, s1 in zip(ang[:-1], ang[1:], orders[:-1], orders[1:], strict=True):
        if s0 == s1:
            continue
        for _ in range(60):
            am = 0.5 * (a0 + a1)
            if _old_best_sequence(p, (np.cos(am), np.sin(am))) == s0:
                a0 = am
            else:
                a1 = am
        found += 1
        swing_order.gait_sequence(p, np.array([np.cos(a0), np.sin(a0)]))  # the memo holds a0's
        for a in (a0, a1, a1 + 1e-15, a0 - 1e-15):
            w = np.array([np.cos(a), np.sin(a)])
            assert swing_order.gait_sequence(p, w) == _old_best_sequence(p, w)
    assert found >= 2
