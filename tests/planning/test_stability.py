"""The static stability margin and the swing order chosen from it (Ma et al. 2005).

The candidates' margins are recomputed here with shapely from footholds written out leg by leg
(a loop over the legs' touchdowns, not the library's arrays), and the chosen order must be the
one with the largest minimum margin.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from shapely.geometry import MultiPoint, Point

from centauro_gait import Params
from centauro_gait.planning import stability
from centauro_gait.planning.envelope import stride_bound
from centauro_gait.planning.gait import CrawlGait, leg_sequence, slot_base


def _shapely_min_margin(p: Params, order, stride: np.ndarray, n: int = 240) -> float:
    """Smallest distance of the CoM to the boundary of its standing feet's hull over a stride
    (negative outside): the CoM at v t, foothold j at p̄_j + c(its mid-stance)."""
    T, slot, swing = p.T, p.slot_time, p.swing_time
    v = stride / T
    worst = math.inf
    for k in range(n):
        t = (k + 0.5) * T / n
        pts = []
        for j in range(4):
            i = order.index(j)
            lift, td = i * slot + (slot - swing), (i + 1) * slot
            if lift <= t < td:
                continue  # swinging
            last_td = td if t >= td else td - T
            pts.append(tuple(p.nominal_offsets[j] + v * (last_td + 0.5 * (T - swing))))
        hull = MultiPoint(pts).convex_hull
        com = Point(*(v * t))
        d = hull.exterior.distance(com)
        worst = min(worst, d if hull.covers(com) else -d)
    return worst


@pytest.mark.parametrize(
    "alpha, partition", [(0.5, "front-back"), (0.4, "front-back"), (0.6, "left-right")]
)
def test_chosen_order_has_the_largest_minimum_margin(alpha, partition):
    p = Params(alpha=alpha, partition=partition)
    assert len(set(stability.CANDIDATES)) == 6
    for deg in range(0, 360, 45):
        u = np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])
        stride = stride_bound(p, leg_sequence(u, p.nominal_offsets), u) * u
        margins = {c: _shapely_min_margin(p, c, stride) for c in stability.CANDIDATES}
        for c, m in margins.items():
            assert stability.min_margin(p, c, stride) == pytest.approx(m, abs=1e-9)
        chosen = stability.best_sequence(p, u)
        cyclic = next(c for c in stability.CANDIDATES if _same_cycle(c, chosen))
        assert margins[cyclic] >= max(margins.values()) - 1e-9
        # the others are worse here: the choice matters
        assert sorted(margins.values())[-2] < margins[cyclic]


def _same_cycle(a, b) -> bool:
    i = b.index(a[0])
    return tuple(b[i:] + b[:i]) == tuple(a)


def test_the_gait_swings_in_the_chosen_order():
    p = Params()
    for v in ((0.1, 0.0), (-0.06, 0.04), (0.0, -0.08)):
        v = np.array(v)
        gait = CrawlGait(p)
        for k in range(200):
            gait.update(k * p.dt, v)
        legs = [slot_base(x) for x in gait.slots.values() if x >= 0]
        seq = stability.best_sequence(p, v)
        i = seq.index(legs[0])
        expected = [seq[(i + m) % 4] for m in range(len(legs))]
        assert legs == expected
