"""Command classes of the next step, for prefetch when the next command is not known.

A straight walk decides its slots from the command through three things only: rest (below
``v_min_step``), the cyclic swing order of its direction (one of
:data:`..stability.CANDIDATES`; before the first swing also its first leg) and the shortening
of its speed (:func:`..envelope.shortening_for`). A copy of the gait forced to such a class
(:attr:`..gait.CrawlGait.forced`) predicts exactly the slots of every command in it, so the
phase and structure of each class can be built in idle time
(:meth:`.strategies.CachedStrategy.speculate`) and a command change of a joystick finds them.
"""

from __future__ import annotations

import copy
import time

import numpy as np

from ..gait import REST, CrawlGait
from ..params import Params
from ..stability import CANDIDATES, TABLE_SAMPLES, table_order

#: Thread CPU time (s) :meth:`.strategies.CachedStrategy.speculate` may spend per prefetch (the
#: classes in :func:`command_classes` order: rest, the swing orders at the held shortening,
#: then at 0). CPU time, not wall time: on a shared machine a wall budget is cut by the
#: neighbours' time slices and leaves classes to the step (issue 20's held run).
SPECULATION_BUDGET = 0.015
#: Directions (evenly spaced) at which :func:`reachable_orders` asks the gait's swing order
#: (every 6th of the order table's, :func:`..stability.table_order`, whose records they are).
ORDER_SAMPLES = 120
assert TABLE_SAMPLES % ORDER_SAMPLES == 0

#: Per parameters, the orders met so far and the next direction to sample (a few parameter
#: sets; the oldest dropped beyond 32).
_ORDERS: dict[Params, tuple[dict, int]] = {}


def sample_orders(params: Params, until: float) -> bool:
    """Sample the directions of :func:`reachable_orders` left for ``params`` until the thread
    CPU time ``until`` (``time.thread_time``; ~0.3 ms each, 120 directions: a few idle
    periods of :meth:`.strategies.CachedStrategy.speculate`, which does only this until they
    are done). True: all sampled."""
    got, i = _ORDERS.get(params, ({}, 0))
    first = i
    while i < ORDER_SAMPLES and (i == first or time.thread_time() < until):  # one at least
        got[tuple(table_order(params, i * (TABLE_SAMPLES // ORDER_SAMPLES)))] = None
        i += 1
    _ORDERS[params] = (got, i)
    if len(_ORDERS) > 32:
        _ORDERS.pop(next(iter(_ORDERS)))
    return i >= ORDER_SAMPLES


def reachable_orders(params: Params) -> tuple[tuple[int, ...], ...]:
    """The swing orders straight walking chooses (:func:`..stability.best_sequence`, rotated to
    the first leg it starts with) at :data:`ORDER_SAMPLES` directions, in the order met
    (sampled now what :func:`sample_orders` left). With Table 1 four of the six
    :data:`..stability.CANDIDATES` cycles, each with one first leg: the other classes were a
    third of the speculation's work after the first swing and 40 of its 49 classes before it.
    An order of a sector narrower than the samples' spacing would only be left to the step
    (built there, the plan unchanged)."""
    sample_orders(params, float("inf"))
    return tuple(_ORDERS[params][0])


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
