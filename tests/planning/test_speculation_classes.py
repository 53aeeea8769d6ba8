"""The command classes prefetch speculates when the next command is not told (issue 20).

``reachable_orders`` samples the gait's swing order at evenly spaced directions so that the
speculation skips the cycles no straight walk chooses; these tests check that sample against
the gait's own choice (``swing_order.gait_sequence``) at random directions off the sample grid,
and that every random command (direction, speed, from rest or while walking) still falls in
one of the classes built from it, which a gait copy forced to that class reproduces.
"""

import math

import numpy as np
import pytest

from centauro_gait.planning.envelope import shortening_for
from centauro_gait.planning.gait import CrawlGait
from centauro_gait.planning.params import Params
from centauro_gait.planning.planner import clip_velocity
from centauro_gait.planning.solve.speculation import (
    class_gait,
    command_classes,
    reachable_orders,
)
from centauro_gait.planning.stability import CANDIDATES
from centauro_gait.planning.swing_order import gait_sequence

VARIANTS = pytest.mark.parametrize(
    "kw",
    [{}, {"alpha": 0.4}, {"support": "point", "alpha": 0.6}, {"partition": "left-right"}],
    ids=["default", "alpha0.4", "point-alpha0.6", "left-right"],
)


@VARIANTS
def test_reachable_orders_hold_the_gait_order_of_random_directions(kw):
    p = Params(**kw)
    orders = reachable_orders(p)
    assert 1 <= len(orders) <= len(CANDIDATES) * 4
    rng = np.random.default_rng(5)
    for a in rng.uniform(0.0, 2.0 * np.pi, 150):
        u = np.array([np.cos(a), np.sin(a)])
        assert tuple(gait_sequence(p, u)) in orders, f"direction {np.degrees(a):.3f} deg"


def test_reachable_orders_leave_out_cycles_with_table_1():
    """With Table 1 fewer classes than every cycle are speculated (the point of the sample):
    the classes after the first swing are rest plus one per reachable cycle and shortening."""
    p = Params()
    orders = reachable_orders(p)
    classes = command_classes([1, 0], False, orders)
    assert len(classes) < len(command_classes([1, 0], False))
    walking = [c for c in classes if c != classes[0]]
    assert len(walking) == 2 * len({c[0] for c in walking})
    for seq, _ in walking:
        assert seq in CANDIDATES  # the cycle's canonical entry


@VARIANTS
def test_random_commands_fall_in_a_reachable_class(kw):
    p = Params(**kw)
    orders = reachable_orders(p)
    rng = np.random.default_rng(8)
    for trial in range(20):
        g = CrawlGait(p)
        v0 = clip_velocity(rng.uniform(-0.15, 0.15, 2), p)
        t = 0.0
        for _ in range(int(rng.integers(0, 40))):
            g.update(t, v0)
            t += p.dt
        v = clip_velocity(rng.uniform(-0.2, 0.2, 2), p)
        k = shortening_for(p, v)
        first = g.last_leg is None
        classes = command_classes([k], first, orders)
        seq = tuple(gait_sequence(p, v))
        if not first:
            seq = next(c for c in CANDIDATES if any(seq == c[i:] + c[:i] for i in range(4)))
        assert (seq, k) in classes, f"trial {trial}"
        forced = class_gait(g, t, (seq, k))
        g.update(t, v)
        assert forced.slots == g.slots, f"trial {trial}"
        t_end = t + p.horizon + 2 * p.T
        assert forced.predict(t, np.zeros(2), t_end) == g.predict(t, v, t_end), f"trial {trial}"


def test_orders_sampled_in_chunks_give_the_same_orders():
    """``sample_orders`` with no time left samples one batch of the order table per call (the
    idle periods of ``speculate``): done after ``ORDER_SAMPLES / TABLE_BATCH`` calls, with the
    orders of one full sample."""
    from centauro_gait.planning import swing_order
    from centauro_gait.planning.solve import speculation

    full = reachable_orders(Params(alpha=0.45))
    p = Params(alpha=0.45, w_jerk=Params().w_jerk * (1 + 1e-9))  # another key, same orders
    calls = 1
    while not speculation.sample_orders(p, until=0.0):
        assert len(swing_order._TABLE[p][0]) == calls * swing_order.TABLE_BATCH
        calls += 1
    assert calls == math.ceil(speculation.ORDER_SAMPLES / swing_order.TABLE_BATCH)
    assert len(swing_order._TABLE[p][0]) == speculation.ORDER_SAMPLES
    assert reachable_orders(p) == full
