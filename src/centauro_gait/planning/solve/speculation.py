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

import numpy as np

from ..gait import REST, CrawlGait
from ..stability import CANDIDATES

#: Idle time (s) :meth:`.strategies.CachedStrategy.speculate` may spend per prefetch (the classes in
#: :func:`command_classes` order: rest, the swing orders at the held shortening, then at 0).
SPECULATION_BUDGET = 0.015


def command_classes(shortenings, first: bool = False) -> list[tuple]:
    """The command classes a step may meet (:attr:`..gait.CrawlGait.forced`): rest, and walking
    in each cyclic swing order of :data:`..stability.CANDIDATES` with each shortening of
    ``shortenings`` (Δt). Straight walking decides its slots from these alone (the swing order
    of the direction, the shortening of the speed, or rest): a command falls in one of them.
    ``first``: no leg has swung yet, the first swing is the order's first leg: every rotation of
    each order is a class of its own."""
    out: list[tuple] = [(REST,)]
    rot = range(4) if first else range(1)
    for k in dict.fromkeys(shortenings):
        out += [(seq[i:] + seq[:i], int(k)) for seq in CANDIDATES for i in rot]
    return out


def class_gait(gait: CrawlGait, t: float, cls: tuple) -> CrawlGait:
    """A copy of ``gait`` updated to ``t`` in the command class ``cls``, straight."""
    g = copy.copy(gait)
    g.slots = dict(gait.slots)
    g.forced, g.wz = cls, 0.0
    g.update(t, np.zeros(2))
    return g
