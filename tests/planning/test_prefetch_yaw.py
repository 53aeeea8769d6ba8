"""Yaw-rate command classes of the prefetch that is not told the next command (issue 20).

A turning command decides its slots from rest, a swing order and a shortening like a straight
one (the order of a turn in place is its sense's, the shortening the larger of the speed's and
the yaw rate's): ``prefetch()`` (a joystick) builds the classes of the changes a turning walk
may meet, and their turning data (turning map, turn times). Checked here: a gait forced to
the class reproduces the gait driven by the turning command (the gait's own decisions, the
independent reference), one-axis changes of a turning command come first in the build order,
and in the MPC every unannounced yaw-rate change of turning walks finds its phase, structure
and turning data prepared while the plans stay the plain fast path's (1e-12 m) and the
reference path's (1e-6 m).
"""

import copy

import numpy as np
import pytest
from shared_walks import TIGHT, assert_counts_match, counts
from test_cached import _global_dev

from centauro_gait import WalkingMPC
from centauro_gait.planning import stability, swing_order
from centauro_gait.planning.cart_table import discretize
from centauro_gait.planning.gait import CrawlGait
from centauro_gait.planning.params import Params
from centauro_gait.planning.planner import clip_velocity
from centauro_gait.planning.solve import cached
from centauro_gait.planning.solve.speculation import class_gait, turn_classes, turning_orders
from centauro_gait.planning.stability import CANDIDATES
from centauro_gait.planning.swing_order import gait_sequence


def _walked(p: Params, cmd, steps: int) -> tuple[CrawlGait, float]:
    """A gait driven ``steps`` knots by ``cmd`` = (vx, vy, wz) from rest, and the next time."""
    g, t = CrawlGait(p), 0.0
    v = clip_velocity(np.asarray(cmd[:2], dtype=float), p)
    g.wz = float(cmd[2])
    for _ in range(steps):
        g.update(t, v)
        t += p.dt
    return g, t


def _driven(gait: CrawlGait, t: float, cmd) -> tuple[CrawlGait, np.ndarray]:
    """(a copy of ``gait`` updated to ``t`` by the command ``cmd`` = (vx, vy, wz), its clipped
    linear part); ``gait`` unchanged."""
    g = copy.copy(gait)
    g.slots, g.wz = dict(gait.slots), float(cmd[2])
    v = clip_velocity(np.asarray(cmd[:2], dtype=float), gait.params)
    g.update(t, v)
    return g, v


def _matching_class(gait: CrawlGait, t: float, cmd, classes) -> int | None:
    """Index in ``classes`` of the first class whose forced gait decides and predicts the slots
    of ``gait`` driven by ``cmd`` at ``t`` (None: none does)."""
    p = gait.params
    driven, v = _driven(gait, t, cmd)
    t_end = t + p.horizon + 2 * p.T
    want = driven.predict(t, v, t_end)
    for i, cls in enumerate(classes):
        g = class_gait(gait, t, cls)
        if g.slots == driven.slots and g.predict(t, np.zeros(2), t_end) == want:
            return i
    return None


def test_turn_in_place_orders_are_the_gait_orders_of_random_rates():
    p = Params()
    rng = np.random.default_rng(3)
    for wz in rng.uniform(-2.0 * p.wz_max, 2.0 * p.wz_max, 40):
        sense = 1 if wz > 0 else -1
        assert tuple(gait_sequence(p, None, float(wz))) in turning_orders(p, sense), wz
    assert all(o in CANDIDATES for o in turning_orders(p))


#: (held command, changed command) pairs: each one-axis change of a turning command.
ONE_AXIS = [
    ((0.1, 0.0, 0.1), (0.1, 0.0, 0.0)),  # the yaw rate stopped
    ((0.1, 0.0, 0.1), (0.0, 0.0, 0.1)),  # the speed stopped: a turn in place
    ((0.1, 0.0, 0.1), (0.1, 0.0, 0.15)),  # the rate up one step of the envelope
    ((0.12, 0.02, -0.15), (0.12, 0.02, -0.1)),  # the rate down one step
    ((0.1, 0.0, 0.1), (0.0, 0.0, -0.1)),  # the speed stopped, the other sense
    ((0.0, 0.0, -0.1), (0.0, 0.0, 0.1)),  # a turn in place, the sense flipped
    ((0.0, 0.0, 0.1), (0.0, 0.0, 0.15)),  # a turn in place, the rate up
    ((0.0, 0.0, 0.15), (0.1, 0.0, 0.15)),  # walking started at the same rate
    ((0.1, 0.0, 0.1), (0.0, 0.0, 0.0)),  # stop
    ((0.1, 0.0, 0.0), (0.1, 0.0, 0.1)),  # a turn started while walking (straight held)
    ((0.1, 0.0, 0.0), (0.0, 0.0, 0.1)),  # a turn in place started (straight held)
]


@pytest.mark.parametrize("held,new", ONE_AXIS)
@pytest.mark.parametrize("steps", [50, 67, 81])
def test_one_axis_changes_of_a_turn_are_early_classes(held, new, steps):
    """The class of each one-axis change is among the first six built (rest and the one-axis
    changes before the other orders; not turning, the straight walk's four orders at the held
    shortening before them), and its forced gait is the gait driven by the command."""
    p = Params()
    g, t = _walked(p, held, steps)
    ahead, v = _driven(g, t, held)
    classes = turn_classes(ahead, v, held[2] != 0.0)
    i = _matching_class(g, t, new, classes)
    assert i is not None, f"no class for {new} held {held}"
    assert i <= 5, f"class {classes[i]} of {new} is {i}th"


def test_random_turning_commands_fall_in_a_class():
    """Random held turning commands and random changes within one step of the envelope of
    the held shortening: the changed command falls in one of the classes (the full list)."""
    from centauro_gait.planning.envelope import shortenings

    p = Params()
    rng = np.random.default_rng(11)
    found = 0
    for trial in range(60):
        held = (*rng.uniform(-0.12, 0.12, 2) * rng.integers(0, 2), rng.uniform(-0.2, 0.2))
        new = (*rng.uniform(-0.12, 0.12, 2) * rng.integers(0, 2), rng.uniform(-0.2, 0.2))
        g, t = _walked(p, held, int(rng.integers(0, 90)))
        ahead, v = _driven(g, t, held)
        changed, v_new = _driven(g, t, new)
        k_held, k_new = ahead._short(v), changed._short(v_new)
        if abs(k_new - k_held) > 1 and k_new != 0:
            continue  # beyond the neighbouring shortenings: left to the step
        assert k_new in shortenings(p)
        classes = turn_classes(ahead, v, True)
        assert _matching_class(g, t, new, classes) is not None, f"trial {trial}: {held} -> {new}"
        found += 1
    assert found >= 30


#: Turning walks of one-axis changes (commands held 30 steps each after a rest).
WALKS = {
    "turns": [
        (0.0, 0.0, 0.0),
        (0.1, 0.0, 0.0),
        (0.1, 0.0, 0.1),
        (0.1, 0.0, 0.15),
        (0.0, 0.0, 0.15),
        (0.0, 0.0, -0.15),
        (0.08, 0.03, -0.15),
        (0.08, 0.03, 0.0),
        (0.0, 0.0, 0.0),
    ],
    "circle": [(0.0, 0.0, 0.0), (0.1, 0.0, 0.1), (0.0, 0.0, -0.1), (0.1, 0.0, -0.1), (0, 0, 0)],
}


@pytest.mark.parametrize("walk", sorted(WALKS))
def test_unannounced_yaw_changes_meet_prepared_structures(walk, monkeypatch):
    """Not told the next command, every change of these turning walks finds its phase
    template, structure and turning data (no turn map, no turn times made in the step) and,
    turning in place, its swing order (no evaluation in the step), and the plans are the
    reference's (1e-6 m) and those of the same prefetch without the speculation (1e-12 m)."""
    from centauro_gait.planning.solve import strategies

    monkeypatch.setattr(strategies, "SPECULATION_BUDGET", float("inf"))  # no time cut-off
    made = []
    for name in ("turn_map", "turn_times"):
        orig = getattr(cached, name)

        def counted(*a, _orig=orig, _name=name):
            made.append(_name)
            return _orig(*a)

        monkeypatch.setattr(cached, name, counted)
    swing_order._cached_turning.cache_clear()  # the turn-in-place orders of a rate: not yet met
    rates, order_of = [], stability.best_turning_sequence
    monkeypatch.setattr(
        stability, "best_turning_sequence", lambda p, wz: rates.append(wz) or order_of(p, wz)
    )
    p = Params()
    ref = WalkingMPC(p, fast=False, solver_settings=TIGHT)
    plain, pre = WalkingMPC(p, fast=True), WalkingMPC(p, fast=True)
    A, B = discretize(p.dt)
    cmds = [c for c in WALKS[walk] for _ in range(30)]
    x, changes, turning_changes = np.zeros(6), 0, 0
    for k, cmd in enumerate(cmds):
        before, phases, n_made = counts(pre.strategy), pre.strategy.phases.misses, len(made)
        n_rates = len(rates)
        pb = pre.step(x, cmd)  # first: the others' steps would memoise a new order for it
        after, in_step = counts(pre.strategy), (made[n_made:], rates[n_rates:])
        pa, pp = ref.step(x, cmd), plain.step(x, cmd)
        assert _global_dev(pa, pb) < 1e-6, f"step {k}: speculating planner vs reference"
        assert _global_dev(pp, pb) < 1e-12, f"step {k}: speculation changed the plan"
        assert np.abs(pp.yaw - pb.yaw).max() == 0.0, f"step {k}"
        if k > 0 and cmd != cmds[k - 1]:
            changes += 1
            assert after["misses"] == before["misses"], f"step {k}: a structure built"
            assert pre.strategy.phases.misses == phases, f"step {k}: a phase template built"
            assert not in_step[0], f"step {k}: {in_step[0]} made in the step"
            assert not in_step[1], f"step {k}: the turn-in-place order of {in_step[1]} rad/s"
            turning_changes += pre._turn is not None
        pre.prefetch()
        plain.prefetch(speculate=False)
        x = A @ x + B @ pa.jerk[0]
    assert_counts_match(pre.strategy)
    assert changes == len(WALKS[walk]) - 1
    assert turning_changes >= changes - 2  # the first start and a stop may not turn
    assert pre.strategy.cache_info()["speculated"] > 0


def test_straight_walk_keeps_turn_maps_off_its_cached_structures():
    """A straight walk held (``prefetch()``) prepares the turning data of the held command's
    next structure for a turn started next, but drops those of the call before: after 120
    steps at most the structures met in the last two steps carry a turn map (not every
    structure of the cache, 0.16 MB each with Table 1: issue 20's memory bound). Counted on
    the structure cache's own entries, the plans compared with the plain fast path's."""
    p = Params()
    A, B = discretize(p.dt)
    held, plain = WalkingMPC(p, fast=True), WalkingMPC(p, fast=True)
    x = np.zeros(6)
    v = np.array([0.1, 0.03])
    for _ in range(120):
        a, b = held.step(x, v), plain.step(x, v)
        assert np.abs(a.state - b.state).max() <= 1e-12
        held.prefetch()
        x = A @ x + B @ a.jerk[0]
    cache = held.strategy.solvers[held.partition].structures._cache
    turned = [st for st in cache.values() if st.turn_map is not None]
    assert len(cache) > 20
    assert len(turned) <= 2, f"{len(turned)} of {len(cache)} cached structures keep a turn map"
