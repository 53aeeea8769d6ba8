"""Command classes of the next step, for prefetch when the next command is not known.

A straight walk decides its slots from the command through three things only: rest (below
``v_min_step``), the cyclic swing order of its direction (one of
:data:`..stability.CANDIDATES`; before the first swing also its first leg) and the shortening
of its speed (:func:`..envelope.shortening_for`). A copy of the gait forced to such a class
(:attr:`..gait.CrawlGait.forced`) predicts exactly the slots of every command in it, so the
phase and structure of each class can be built in idle time
(:meth:`.strategies.CachedStrategy.speculate`) and a command change of a joystick finds them.

A yaw rate adds nothing else (issue 20, yaw20 pass): a turning command decides its slots from
the same three, with the shortening the larger of its speed's and its yaw rate's
(:func:`..envelope.turn_shortening`) and, turning in place, the swing order of its sense
(:func:`..stability.best_turning_sequence`, :func:`turning_orders`): the classes of a turn are
the same forced gaits, at the shortenings a change of the yaw rate reaches, in the order of
:func:`turn_classes` (one-axis changes of the held command first). What a turn adds to the
step is data of a structure (its turning map and the times of its turning terms,
:meth:`.cached.CachedQPSolver.turn_data`), built for the classes too.
"""

from __future__ import annotations

import copy
import time

import numpy as np

from ..envelope import shortening_for, shortenings, turn_shortening
from ..gait import REST, CrawlGait
from ..params import Params
from ..stability import CANDIDATES
from ..swing_order import TABLE_SAMPLES, gait_sequence, sample_table, table_order

#: Thread CPU time (s) :meth:`.strategies.CachedStrategy.speculate` may spend per prefetch (the
#: classes in :func:`turn_classes` order: a straight walk's rest, the swing orders at the held
#: shortening, then at 0, then the turning ones). CPU time, not wall time: on a shared machine
#: a wall budget is cut by the neighbours' time slices and leaves classes to the step (issue
#: 20's held run).
SPECULATION_BUDGET = 0.015
#: Directions (evenly spaced) at which :func:`reachable_orders` asks the gait's swing order
#: (every 6th of the order table's, :func:`..swing_order.table_order`, whose records they are).
ORDER_SAMPLES = 120
assert TABLE_SAMPLES % ORDER_SAMPLES == 0

#: Yaw rates (fractions of ``wz_max``, each in both senses) at which :func:`turning_orders` asks
#: the gait's turn-in-place order (with Table 1 one order per sense at every rate).
TURN_SAMPLES = (0.25, 0.5, 0.75, 1.0)

#: Per parameters, the orders of :func:`reachable_orders` once sampled (a few parameter sets;
#: the oldest dropped beyond 32).
_ORDERS: dict[Params, dict] = {}
#: The same for the turn-in-place orders, per sense of the yaw rate (+1: counter-clockwise),
#: and the next rate of :func:`_turn_rates` to sample.
_TURNS: dict[Params, tuple[dict, int]] = {}


def sample_orders(params: Params, until: float) -> bool:
    """Record the directions of :func:`reachable_orders` left for ``params``, the first
    :data:`ORDER_SAMPLES` of the order table's (:func:`..swing_order.sample_table`, batches of
    :data:`..swing_order.TABLE_BATCH`, one at least) until the thread CPU time ``until``
    (``time.thread_time``; a few ms in all, the first idle periods of
    :meth:`.strategies.CachedStrategy.speculate`, which does only this until they are done).
    True: all sampled."""
    if params in _ORDERS:
        return True
    if not sample_table(params, until, ORDER_SAMPLES):
        return False
    step = TABLE_SAMPLES // ORDER_SAMPLES
    _keep(
        _ORDERS, params, dict.fromkeys(table_order(params, i * step) for i in range(ORDER_SAMPLES))
    )
    return True


def _turn_rates(params: Params) -> list[float]:
    return [sense * f * params.wz_max for f in TURN_SAMPLES for sense in (1.0, -1.0)]


def sample_turns(params: Params, until: float) -> bool:
    """Sample the yaw rates of :func:`turning_orders` left for ``params`` until the thread CPU
    time ``until`` (~0.7 ms each, 8 rates: one or two idle periods, after
    :func:`sample_orders`). True: all sampled."""
    rates = _turn_rates(params)

    def record(got: dict, i: int) -> None:
        got[1 if rates[i] > 0 else -1][tuple(gait_sequence(params, None, rates[i]))] = None

    return _sample(_TURNS, params, {1: {}, -1: {}}, len(rates), record, until)


def _sample(store: dict, params: Params, empty: dict, n: int, record, until: float) -> bool:
    """The resumable sampling of :func:`sample_orders` and :func:`sample_turns`: ``record``
    (got, i) the samples of ``params`` left from the next one on, one at least, until the
    thread CPU time ``until``; ``store`` keeps (got, next index) per parameter set (``empty``
    the first got), the oldest set dropped beyond 32. True: all ``n`` sampled."""
    got, i = store.get(params, (empty, 0))
    first = i
    while i < n and (i == first or time.thread_time() < until):
        record(got, i)
        i += 1
    _keep(store, params, (got, i))
    return i >= n


def _keep(store: dict, params: Params, value) -> None:
    """``store[params] = value``, the oldest parameter set dropped beyond 32."""
    store[params] = value
    if len(store) > 32:
        store.pop(next(iter(store)))


def turning_orders(params: Params, sense: int = 0) -> tuple[tuple[int, ...], ...]:
    """The swing orders a turn in place chooses (:func:`..swing_order.gait_sequence` without a
    linear command: the :data:`..stability.CANDIDATES` entry, first leg its first) at the yaw
    rates of :data:`TURN_SAMPLES` of the ``sense`` (+1 counter-clockwise, -1 clockwise, 0
    both), in the order met (sampled now what :func:`sample_turns` left). With Table 1
    (0, 3, 2, 1) counter-clockwise and (0, 1, 2, 3) clockwise, two cycles no straight walk
    chooses (:func:`reachable_orders`); a turn that also translates walks in its direction's
    order (a straight one)."""
    sample_turns(params, float("inf"))
    got = _TURNS[params][0]
    senses = (1, -1) if sense == 0 else (sense,)
    return tuple(dict.fromkeys(o for s in senses for o in got[s]))


def warm_turn_orders(gait: CrawlGait) -> None:
    """Evaluate now (memoised per rate, :func:`..swing_order.gait_sequence`) the turn-in-place
    order of the held yaw rate ``gait.wz`` and of its opposite, which a step stopping the
    speed of a turn or flipping the sense of a turn in place decides its slots with: ~0.7 ms
    each the first time a rate is met, otherwise spent in that step (issue 20's turning walk,
    a turn in place at -0.1 rad/s after a circle at 0.1 rad/s)."""
    if gait.wz != 0.0:
        for wz in (gait.wz, -gait.wz):
            gait_sequence(gait.params, None, wz)


def turn_classes(gait: CrawlGait, v: np.ndarray, turning: bool) -> list[tuple]:
    """The command classes of the next step, straight and turning, in build order (the budget
    of :meth:`.strategies.CachedStrategy.speculate` cuts the list), for ``gait`` updated with
    the held command: linear ``v`` (clipped) and yaw rate ``gait.wz``. With k the held
    command's shortening (the larger of its speed's k_v and its yaw rate's k_w,
    :func:`..envelope.turn_shortening`), O its swing order, S the straight orders
    (:func:`reachable_orders`) and T± the turn-in-place orders of each sense
    (:func:`turning_orders`), after rest:

    * not ``turning`` (neither the held command nor the heading turns): S at k and at 0 (the
      straight walk's classes, first as before the yaw classes); T at 0 (a turn in place
      started), O at k + 1 (a turn started while walking), T at 1;
    * turning while translating: O at k_v (the yaw rate stopped), T of its sense at k_w (the
      speed stopped), O at k ± 1 (the yaw rate changed by one step of the envelope), T of
      the other sense at k_w; then S at k, k_v and 0;
    * turning in place: T of the other sense at k (the sense flipped), O at k ± 1 (the rate
      changed), S at k (walking started at the same rate), S at k + 1 and at 0;

    then, turning, every order at each of these shortenings. Each class once, only the
    shortenings of :func:`..envelope.shortenings`. One-axis changes of the command come first:
    a change of two at once (walking started while the rate grows) may be cut by the budget,
    and is not among a straight walk's classes."""
    groups, _ = _class_groups(gait, v, turning)
    valid = shortenings(gait.params)
    out = [(REST,)] + [(seq, k) for orders, k in groups if k in valid for seq in orders]
    return list(dict.fromkeys(out))


def turn_starts(gait: CrawlGait, v: np.ndarray) -> set[tuple]:
    """The classes of :func:`turn_classes` (not turning) that a turn started at the next step
    meets besides the held command's own structure: T at 0 and at 1 (a turn in place), O at
    k + 1 (a turn while walking). Only these get their turning data in the idle time of a
    straight walk: a turn map is 0.16 MB with Table 1, and on every class it kept a third
    more memory than the walk's own caches (issue 20's memory bound)."""
    _, starts = _class_groups(gait, v, False)
    valid = shortenings(gait.params)
    return {(seq, k) for orders, k in starts if k in valid for seq in orders}


def _class_groups(gait: CrawlGait, v: np.ndarray, turning: bool) -> tuple[list, list]:
    """(groups, turn-start groups) of :func:`turn_classes`: (orders, shortening) pairs in build
    order, and (not ``turning``) those :func:`turn_starts` names."""
    p = gait.params
    key = tuple if gait.last_leg is None else _cycle  # before the first swing: its first leg
    straight = list(dict.fromkeys(key(o) for o in reachable_orders(p)))
    t_pos, t_neg = ([key(o) for o in turning_orders(p, s)] for s in (1, -1))
    held, translating = gait._short(v), gait._translating(v)
    k_v = shortening_for(p, v) if translating else 0
    k_w = turn_shortening(p, gait.wz)
    same, other = (t_pos, t_neg) if gait.wz > 0 else (t_neg, t_pos)
    own = []
    if gait._walking(v):  # memoised per direction or rate: the held step's own order
        own = [key(gait_sequence(p, v if translating else None, gait.wz))]
    up, down = held + 1, held - 1
    starts: list = []
    if not turning:
        starts = [(t_pos + t_neg, 0), (own, up), (t_pos + t_neg, 1)]
        groups = [(straight, held), (straight, 0), *starts]
    elif translating:
        groups = [(own, k_v), (same, k_w), (own, up), (own, down), (other, k_w)]
        groups += [(straight, held), (straight, k_v), (straight, 0)]
    else:
        groups = [(other, held), (own, up), (own, down), (straight, held), (straight, up)]
        groups.append((straight, 0))
    if turning:  # a straight walk's two-axis changes are left to the step: every class is
        # built and dropped again each period, and the tail doubled a straight walk's idle
        # work (median 8.9 -> 16.4 ms on `report`) and its allocations (memory bound)
        every = straight + t_pos + t_neg
        groups += [(every, k) for k in (held, 0, k_v, k_w, up, down)]
    return groups, starts


def reachable_orders(params: Params) -> tuple[tuple[int, ...], ...]:
    """The swing orders straight walking chooses (:func:`..stability.best_sequence`, rotated to
    the first leg it starts with) at :data:`ORDER_SAMPLES` directions, in the order met
    (sampled now what :func:`sample_orders` left). With Table 1 four of the six
    :data:`..stability.CANDIDATES` cycles, each with one first leg: the other classes were a
    third of the speculation's work after the first swing and 40 of its 49 classes before it.
    An order of a sector narrower than the samples' spacing would only be left to the step
    (built there, the plan unchanged)."""
    sample_orders(params, float("inf"))
    return tuple(_ORDERS[params])


def _cycle(seq: tuple) -> tuple:
    """The :data:`..stability.CANDIDATES` entry of the cyclic order of ``seq``."""
    return next(c for c in CANDIDATES if any(tuple(seq) == c[i:] + c[:i] for i in range(4)))


def command_classes(shortenings, first: bool = False, orders=None) -> list[tuple]:
    """The command classes a step may meet (:attr:`..gait.CrawlGait.forced`): rest, and walking
    in each cyclic swing order with each shortening of ``shortenings`` (Δt). Straight walking
    decides its slots from these alone (the swing order of the direction, the shortening of the
    speed, or rest): a command falls in one of them. ``orders``: the swing orders to include
    (e.g. :func:`reachable_orders`, as the gait starts them), None: every rotation of each
    :data:`..stability.CANDIDATES` cycle. ``first``: no leg has swung yet, the first swing is
    the order's first leg: each rotation is a class of its own; after it only the cycle
    matters (one class per cycle)."""
    if orders is None:
        orders = [c[i:] + c[:i] for c in CANDIDATES for i in range(4)]
    seqs = list(dict.fromkeys(tuple(s) if first else _cycle(s) for s in orders))
    out: list[tuple] = [(REST,)]
    for k in dict.fromkeys(shortenings):
        out += [(seq, int(k)) for seq in seqs]
    return out


def class_gait(gait: CrawlGait, t: float, cls: tuple) -> CrawlGait:
    """A copy of ``gait`` updated to ``t`` in the command class ``cls``, straight."""
    g = copy.copy(gait)
    g.slots = dict(gait.slots)
    g.forced, g.wz = cls, 0.0
    g.update(t, np.zeros(2))
    return g
