"""The speed envelope: stride bound, stride time following the speed, clip, cached path.

The stride bound is checked against a simulation of the placement it assumes (footholds at the
CoM of their mid-stance plus p̄_j, every leg stepping once per stride in the gait's order), not
against its own formula; the stride times against the swings the gait schedules.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from phase_oracle import oracle_phase

from centauro_gait import Params, WalkingMPC
from centauro_gait.legs import FOOTSPAN_PAIRS
from centauro_gait.planning import envelope
from centauro_gait.planning.cart_table import discretize
from centauro_gait.planning.gait import CrawlGait, slot_base
from centauro_gait.planning.swing_order import gait_sequence
from centauro_gait.scenario import Scenario, Segment

DIRECTIONS = [math.radians(a) for a in range(0, 360, 30)]


def _placement_spans(p: Params, seq, stride: np.ndarray, strides: int = 3) -> np.ndarray:
    """Differences p_i - p_j (n, 4, 2) at instants where both feet of a pair stand, for the
    footholds of :func:`envelope.stride_bound`'s model, simulated leg by leg over ``strides``."""
    T, slot = p.T, p.slot_time
    v = stride / T
    gap = slot - p.swing_time
    t = np.arange(0.0, strides * T, p.dt / 7) + T  # a stride of history before
    feet = np.empty((len(t), 4, 2))
    stand = np.ones((len(t), 4), dtype=bool)
    for j in range(4):
        i = seq.index(j)
        tds = np.array([(i + 1) * slot + m * T for m in range(-2, strides + 3)])
        last = tds[np.searchsorted(tds, t, side="right") - 1]
        feet[:, j] = p.nominal_offsets[j] + (last + 0.5 * (T - p.swing_time))[:, None] * v
        nxt_lift = last + T - p.swing_time  # the next lift-off: i slot + gap of the next stride
        assert np.allclose(nxt_lift, last + (T - slot) + gap)
        stand[:, j] = t < nxt_lift
    out = []
    for i, j in FOOTSPAN_PAIRS:
        both = stand[:, i] & stand[:, j]
        out.append(np.where(both[:, None], feet[:, i] - feet[:, j], np.nan))
    return np.stack(out, axis=1)


def _inside(p: Params, spans: np.ndarray, tol: float) -> bool:
    for idx in range(4):
        lo, hi = p.footspan_bounds(idx)
        d = spans[:, idx]
        d = d[~np.isnan(d[:, 0])]
        if np.any(d < lo - tol) or np.any(d > hi + tol):
            return False
    return True


@pytest.mark.parametrize("alpha, partition", [(0.5, "front-back"), (0.4, "left-right")])
def test_stride_bound_is_the_longest_stride_that_keeps_26(alpha, partition):
    p = Params(alpha=alpha, partition=partition)
    for a in DIRECTIONS:
        u = np.array([math.cos(a), math.sin(a)])
        seq = gait_sequence(p, u)
        S = envelope.stride_bound(p, seq, u)
        assert 0.25 < S < 0.5
        assert _inside(p, _placement_spans(p, seq, S * u), 1e-9)
        assert not _inside(p, _placement_spans(p, seq, 1.02 * S * u), 1e-9)


def test_stride_time_follows_the_speed_on_the_grid():
    p = Params()
    assert envelope.shortenings(Params(stride_mode="fixed")) == (0,)
    t4 = p.slot_time - p.swing_time
    for speed in (0.05, 0.1, 0.14, 0.17, 0.2):
        v = np.array([speed, 0.0])
        gait = CrawlGait(p)
        for k in range(60):
            gait.update(k * p.dt, v)
        s0, vals, swings = gait.swings(3.0, v, 9.0)
        bound = envelope.stride_bound(p, gait_sequence(p, v), v)
        T_want = min(p.T, bound / speed)
        for sw in swings[2:]:
            slot = sw.touchdown - (sw.lift_off - t4)
            T = 4 * slot
            # the longest stride time on the grid that fits, never below T_min, never above T
            assert T <= T_want + 1e-9 and (T + 4 * p.dt > T_want or T == pytest.approx(p.T))
            assert T >= p.T_min - 1e-9
            assert abs(slot / p.dt - round(slot / p.dt)) < 1e-9  # slot on the Δt grid
            assert (sw.touchdown - sw.lift_off) / p.dt == pytest.approx(
                round((sw.touchdown - sw.lift_off) / p.dt), abs=1e-9
            )
            assert sw.lift_off - (sw.touchdown - slot) == pytest.approx(t4)  # four-stance kept
        if speed * p.T <= bound:  # the Table 1 T where it reaches: plain slot values
            assert all(-2 <= x <= 3 for x in vals)
    legs = [slot_base(x) for x in gait.slots.values() if x >= 0]
    assert all(a != b for a, b in zip(legs[:-1], legs[1:], strict=True))


def test_max_speed_and_clip():
    p = Params()
    mpc = WalkingMPC(p)
    for a in DIRECTIONS:
        u = np.array([math.cos(a), math.sin(a)])
        vmax = p.max_speed(u)
        assert vmax == mpc.max_speed(3 * u)
        gait_limit = envelope.stride_bound(p, gait_sequence(p, u), u) / envelope.stride_time(
            p, envelope.shortenings(p)[-1]
        )
        box = min(p.v_max[i] / abs(u[i]) for i in range(2) if abs(u[i]) > 1e-12)
        assert vmax == pytest.approx(min(gait_limit, box))
        out = envelope.clip_to_envelope(p, 2 * u)
        assert np.linalg.norm(out) == pytest.approx(vmax) and out @ u == pytest.approx(vmax)
        inside = 0.9 * vmax * u
        np.testing.assert_array_equal(envelope.clip_to_envelope(p, inside), inside)
    assert p.max_speed((1.0, 0.0)) >= 0.2  # the report's stance reaches 0.2 m/s forward
    fixed = Params(stride_mode="fixed", v_max=(1.0, 1.0))
    assert fixed.max_speed((1.0, 0.0)) == pytest.approx(0.4 / 3.0)
    assert fixed.max_speed((0.0, -1.0)) == pytest.approx(0.4 / 1.5 / 3.0)


@pytest.mark.scenario
def test_cached_path_gives_the_reference_plan_when_the_stride_time_changes():
    segs = (
        Segment(0.0, (0.0, 0.0)),
        Segment(1.0, (0.2, 0.0)),
        Segment(5.5, (0.05, 0.1)),
        Segment(8.0, (-0.15, -0.06)),
    )
    sc = Scenario("stride", 11.0, segs)
    p = sc.make_params()
    ref = WalkingMPC(p, fast=False, solver_settings={"primal_tol": 1e-12})
    fast = WalkingMPC(p, fast=True)
    A, B = discretize(p.dt)
    x = np.zeros(6)
    shortened = set()
    for k in range(int(round(sc.duration / p.dt))):
        t = k * p.dt
        v = sc.v_ref(t)
        pa, pb = ref.step(x, v), fast.step(x, v)
        for arr in ("com", "zmp", "footholds"):
            assert np.abs(getattr(pa, arr) - getattr(pb, arr)).max() < 1e-6, (t, arr)
        oracle = oracle_phase(ref.gait, t, pa.v_ref, pa.phase.partition)
        for f in ("stance", "foothold", "walking", "interval_stance"):
            np.testing.assert_array_equal(getattr(pb.phase, f), getattr(oracle, f))
        np.testing.assert_allclose(pb.phase.weight, oracle.weight, atol=1e-12)
        for f in ("touchdown", "mid_stance"):
            np.testing.assert_allclose(getattr(pb.phase, f), getattr(oracle, f), atol=1e-9)
        shortened |= {round(s.touchdown - s.lift_off, 6) for s in pa.phase.swings}
        x = A @ x + B @ pa.jerk[0]
    assert len(shortened) >= 2 and 0.35 in shortened  # several stride times, down to T = 2 s
