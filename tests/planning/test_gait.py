import numpy as np
import pytest

from centauro_gait import CrawlGait, Params, build_phase, leg_sequence
from centauro_gait.planning.gait import PREP, REST


@pytest.mark.parametrize(
    "v, expected",
    [
        # report labels 1 FL, 2 FR, 3 RR, 4 RL; order hind-left, fore-left, hind-right, fore-right
        ((1.0, 0.0), (4, 1, 3, 2)),
        ((-1.0, 0.0), (2, 3, 1, 4)),
        ((0.0, 1.0), (3, 4, 2, 1)),
        ((0.0, -1.0), (1, 2, 4, 3)),
    ],
)
def test_leg_sequence_relative_to_direction(v, expected):
    seq = leg_sequence(np.array(v), Params().nominal_offsets)
    assert tuple(i + 1 for i in seq) == expected


def _run_gait(p, v, duration):
    gait = CrawlGait(p)
    phases = []
    for k in range(int(round(duration / p.dt))):
        t = k * p.dt
        gait.update(t, v)
        phases.append(build_phase(gait, t, v))
    return gait, phases


@pytest.mark.parametrize("v", [(0.1, 0.0), (0.0, -0.05), (-0.06, 0.06)])
def test_crawl_one_leg_at_a_time_and_every_leg_each_stride(v):
    p = Params()
    v = np.array(v)
    gait, phases = _run_gait(p, v, 12.0)
    stance = np.array([ph.stance[0] for ph in phases])
    assert stance.sum(axis=1).min() >= 3
    swing_time = (~stance).sum(axis=0) * p.dt
    # after the start-up (rest + preparation) every leg swings (1-β)T once per stride
    strides = (12.0 - 2 * p.slot_time) / p.T
    assert np.all(swing_time >= np.floor(strides) * p.swing_time - 1e-9)
    legs = [x for x in gait.slots.values() if x >= 0]
    assert all(a != b for a, b in zip(legs[:-1], legs[1:], strict=True))


def test_rest_then_preparation_before_first_swing():
    p = Params()
    gait = CrawlGait(p)
    gait.update(0.0, np.zeros(2))
    gait.update(p.slot_time, np.array([0.1, 0.0]))
    vals = [gait.slots[s] for s in sorted(gait.slots)]
    assert vals[:2] == [REST, REST] and vals[2] == PREP


def test_foothold_indices_and_footspan_combos():
    p = Params()
    v = np.array([0.1, 0.0])
    _, phases = _run_gait(p, v, 6.0)
    for ph in phases:
        # index increases by one at each touchdown, never beyond M_P
        assert ph.foothold.max() <= p.M_P
        assert np.all(np.diff(ph.foothold, axis=0) >= 0)
        for combos in ph.footspan_combos:
            assert len(combos) <= 2 * p.M_P
            assert (0, 0) not in combos


def test_designation_weight_is_one_leg_while_other_swings():
    p = Params()
    v = np.array([0.1, 0.0])
    _, phases = _run_gait(p, v, 9.0)
    for ph in phases:
        for s, (a, b) in enumerate(p.partition_legs):
            w = ph.weight[:, s]
            assert np.all((w >= 0) & (w <= 1))
            assert np.all(w[~ph.stance[:, a]] == 1.0)
            assert np.all(w[~ph.stance[:, b]] == 0.0)


@pytest.mark.parametrize("partition", ["front-back", "left-right"])
@pytest.mark.parametrize("angle", [0.0, 90.0, 37.0, 180.0, -120.0])
@pytest.mark.parametrize("alpha", [0.5, 0.4])
@pytest.mark.parametrize("support", ["report", "hybrid"])
def test_diagonal_designation_keeps_the_support_inside_the_stance_triangle(
    partition, angle, alpha, support
):
    """While a leg swings, the global designated point α d_A + (1-α) d_B with the nominal
    feet lies inside the triangle of the three stance feet by at least ``zmp_margin``, and for
    ``support="report"`` the whole δp-square around it (shapely, independent of gait.py)."""
    import shapely
    from shapely.geometry import Polygon

    p = Params(partition=partition, alpha=alpha, support=support)
    feet = p.nominal_offsets
    v = 0.1 * np.array([np.cos(np.radians(angle)), np.sin(np.radians(angle))])
    _, phases = _run_gait(p, v, 9.0)
    hx, hy = 0.5 * np.asarray(p.delta_p)
    # the δp-square's ring (its first corner repeated, as shapely's box gives it) or the point
    offs = [(hx, -hy), (hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy)]
    offs = np.array(offs if support == "report" else [(0.0, 0.0)])
    corners: dict[tuple, list] = {}  # stance legs -> points to check in their triangle
    checked = 0
    for ph in phases:
        for k in np.flatnonzero(ph.stance.sum(axis=1) == 3):
            d = np.zeros(2)
            for s, (a, b) in enumerate(ph.pairs):
                w = ph.weight[k, s]
                d += (alpha if s == 0 else 1 - alpha) * ((1 - w) * feet[a] + w * feet[b])
            legs = tuple(np.flatnonzero(ph.stance[k]))
            corners.setdefault(legs, []).append(d + offs)
            checked += 1
    for legs, pts in corners.items():  # each triangle against all its points at once
        tri = Polygon(feet[list(legs)])
        pts = np.concatenate(pts)
        geoms = shapely.points(pts)
        inside = shapely.covers(tri, geoms)
        assert inside.all(), (legs, pts[~inside][:3])
        dist = shapely.distance(tri.exterior, geoms)
        assert dist.min() >= p.zmp_margin - 1e-9, (legs, pts[np.argmin(dist)], dist.min())
    assert checked > 50


@pytest.mark.parametrize("base", [0, 1, 2, 3, REST, PREP])
def test_slot_values_round_trip_their_timing(base):
    """A slot value keeps its leg (or REST / PREP), shortening and lag for any lag, negative
    ones too (the plans re-stamped in measured time, planning/realtime.py), and its sign
    tells a leg slot (≥ 0) from a rest or preparation slot."""
    from centauro_gait.planning.gait import slot_base, slot_timing, slot_value

    for short in (0, 1, 5):
        for lag in (0, 3, 15, 1234, -1, -7, -1234):
            v = slot_value(base, short, lag)
            assert slot_base(v) == base
            assert slot_timing(v) == (short, lag)
            assert (v >= 0) == (base >= 0)
