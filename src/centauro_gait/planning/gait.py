"""Crawl gait computed from the velocity reference (Section 5, after Ma et al. 2005).

A stride of length T is cut into four slots of T/4. In each slot at most one leg
swings, for (1-β)T at the end of the slot; the first (β - 3/4)T of every slot is a
four-stance phase. The leg of a slot is decided from the velocity reference:

* the leg sequence for a walking direction d is, relative to d,
  hind-left, fore-left, hind-right, fore-right (the crawl order of Ma et al. 2005 that
  keeps the static stability margin largest); "left" and "hind" are read from the
  projections of the nominal feet p̄_j on the left normal of d and on d;
* the next leg is the one that follows the last swung leg in that sequence, so the
  cyclic order survives direction changes and a leg never swings in two consecutive slots;
* a slot's leg is committed ``gait_commit_slots`` slots before it starts (default 1), so a
  change of reference never cancels a lift-off the ZMP has already been shifted for;
* below ``v_min_step`` no step starts (a rest slot); the first slot after a rest is a
  preparation slot without swing, which leaves time to shift the ZMP.

Within the MPC horizon the current reference is assumed constant.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import Params

_EPS = 1e-9

REST, PREP = -1, -2


def leg_sequence(v: np.ndarray, nominal: np.ndarray) -> tuple[int, int, int, int]:
    """Swing order (array indices) for walking direction ``v``: HL, FL, HR, FR relative to v."""
    v = np.asarray(v, dtype=float)
    d = v / np.linalg.norm(v)
    n = np.array([-d[1], d[0]])
    lateral = nominal @ n
    forward = nominal @ d
    order = np.lexsort((np.arange(4), -lateral))  # most-left first, stable tie-break
    left, right = order[:2], order[2:]

    def hind_fore(pair: np.ndarray) -> tuple[int, int]:
        a, b = int(pair[0]), int(pair[1])
        return (a, b) if forward[a] <= forward[b] else (b, a)

    hl, fl = hind_fore(left)
    hr, fr = hind_fore(right)
    return (hl, fl, hr, fr)


@dataclass(frozen=True)
class Swing:
    """One swing of one leg: lift-off at ``lift_off``, touchdown at ``touchdown`` (s)."""

    leg: int
    slot: int
    lift_off: float
    touchdown: float


class CrawlGait:
    """Slot-by-slot crawl schedule; holds which leg was decided for every past slot."""

    def __init__(self, params: Params):
        self.params = params
        self.slots: dict[int, int] = {}  # slot index -> leg, REST or PREP
        self.last_leg: int | None = None

    # ---------------------------------------------------------------- decisions
    def slot_of(self, t: float) -> int:
        return int(np.floor(t / self.params.slot_time + _EPS))

    def _decide(self, prev: int, last_leg: int | None, v: np.ndarray) -> tuple[int, int | None]:
        walking = float(np.linalg.norm(v)) >= self.params.v_min_step and self.params.v_min_step >= 0
        if not walking or np.linalg.norm(v) == 0.0:
            return REST, last_leg
        if prev == REST:
            return PREP, last_leg
        seq = leg_sequence(v, self.params.nominal_offsets)
        leg = seq[0] if last_leg is None else seq[(seq.index(last_leg) + 1) % 4]
        return leg, leg

    def update(self, t: float, v_ref: np.ndarray) -> None:
        """Decide every slot that starts before the end of the slot after the current one.

        A slot's leg is committed one slot ahead (``gait_commit_slots``), so the ZMP shift
        that prepares a lift-off is never undone by a change of the reference.
        """
        s_now = self.slot_of(t) + self.params.gait_commit_slots
        s = max(self.slots) + 1 if self.slots else 0
        while s <= s_now:
            prev = self.slots.get(s - 1, REST)
            self.slots[s], self.last_leg = self._decide(prev, self.last_leg, v_ref)
            s += 1

    def predict(self, t: float, v_ref: np.ndarray, t_end: float, back: int = 8) -> list[int]:
        """Slot values from ``slot_of(t) - back`` to the slot containing ``t_end``.

        Undecided future slots are predicted with ``v_ref`` held constant.
        """
        s0 = self.slot_of(t) - back  # slots before 0 are rest: the robot starts standing
        s_end = self.slot_of(t_end)
        out, last, prev = [], self.last_leg, None
        for s in range(s0, s_end + 1):
            if s < 0:
                val = REST
            elif s in self.slots:
                val = self.slots[s]
            else:
                prev = self.slots.get(s - 1, REST) if prev is None else prev
                val, last = self._decide(prev, last, v_ref)
            out.append(val)
            prev = val
        self._first_slot = s0
        return out

    def swings(
        self, t: float, v_ref: np.ndarray, t_end: float
    ) -> tuple[int, list[int], tuple[Swing, ...]]:
        """(first slot index, slot values, swings) around ``t`` up to ``t_end``."""
        vals = self.predict(t, v_ref, t_end)
        s0 = self._first_slot
        return s0, vals, slot_swings(self.params, s0, vals)


def slot_swings(params: Params, s0: int, vals) -> tuple[Swing, ...]:
    """The swings of the slots ``s0, s0 + 1, ...`` with values ``vals``: the leg of a slot lifts
    off after the slot's four-stance phase, (β - 3/4)T, and touches down at the slot's end."""
    slot = params.slot_time
    gap = slot - params.swing_time
    return tuple(
        Swing(leg=v, slot=s0 + i, lift_off=(s0 + i) * slot + gap, touchdown=(s0 + i + 1) * slot)
        for i, v in enumerate(vals)
        if v >= 0
    )
