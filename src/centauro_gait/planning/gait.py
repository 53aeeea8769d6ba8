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

* the swing order is the cyclic crawl order with the largest static stability margin for the
  walking direction (:func:`centauro_gait.planning.swing_order.gait_sequence`);
* with ``stride_mode="speed"`` a slot is shortened by whole Δt when the reference needs a shorter
  stride time (:func:`centauro_gait.planning.envelope.shortening_for`), decided and committed
  with the slot's leg.

Within the MPC horizon the current reference is assumed constant.

**Slot values.** A slot's value carries its leg (0..3, or REST / PREP) and its timing: the
shortening k (Δt) of this slot and the lag (Δt, the shortenings of all earlier slots), as
``base + 8 (k + SPAN · lag)`` (negative bases: minus that). A slot with k = lag = 0, every slot of
``stride_mode="fixed"``, has the plain value of its leg. Slot s then lasts T/4 - kΔt from
s T/4 - lag Δt: every function of the slot values (the phase, its memoisation in
:mod:`.phase_cache`) is a function of the timing too; the gait's lag never decreases, so two
windows of values with the same timing relative to the nominal grid are the same slots. A
negative lag (a slot later than the nominal grid) is encoded from lag code ``NEG_LAG`` on; the
gait never decides one, the plans re-stamped in measured time carry them
(:func:`.realtime.restamp`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .params import Params

_EPS = 1e-9

REST, PREP = -1, -2
#: Range of the shortening k in a slot value (see the module docstring).
SPAN = 4096
#: Lag codes from here on are the negative lags NEG_LAG - code (module docstring).
NEG_LAG = 1 << 20


def slot_value(base: int, short: int = 0, lag: int = 0) -> int:
    """The value of a slot with leg (or REST / PREP) ``base``, shortening ``short`` and ``lag``."""
    code = short + SPAN * (lag if lag >= 0 else NEG_LAG - lag)
    return base + 8 * code if base >= 0 else base - 8 * code


def slot_base(value: int) -> int:
    """The leg (0..3), REST or PREP of a slot value."""
    return value % 8 if value >= 0 else -((-value) % 8)


def slot_timing(value: int) -> tuple[int, int]:
    """(shortening, lag) in Δt of a slot value."""
    code = value // 8 if value >= 0 else (-value) // 8
    lag = code // SPAN
    return code % SPAN, lag if lag < NEG_LAG else NEG_LAG - lag


def slot_grid(slot: float, dt: float, s0: int, vals) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(bases, starts, ends) (n,) of the slots ``s0, s0 + 1, ...`` with values ``vals``, for the
    nominal slot T/4 = ``slot`` and the step ``dt`` (s)."""
    vals = [int(v) for v in vals]
    timing = np.array([slot_timing(v) for v in vals], dtype=float).reshape(-1, 2)
    idx = s0 + np.arange(len(vals))
    starts = idx * slot - timing[:, 1] * dt
    ends = (idx + 1) * slot - (timing[:, 1] + timing[:, 0]) * dt
    return np.array([slot_base(v) for v in vals], dtype=int), starts, ends


def slot_bounds(params: Params, s: int, value: int) -> tuple[float, float]:
    """(start, end) (s) of slot ``s`` with value ``value`` (module docstring)."""
    short, lag = slot_timing(value)
    slot, dt = params.slot_time, params.dt
    return s * slot - lag * dt, (s + 1) * slot - (lag + short) * dt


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
        self.slots: dict[int, int] = {}  # slot index -> slot value (leg, REST or PREP, timing)
        self.last_leg: int | None = None
        self._v = np.zeros(2)  # the reference of the last update (extrapolates future slots)
        #: Yaw-rate command (rad/s) the slots are decided with (set by the planner before
        #: :meth:`update`): a turn in place walks when |wz| r ≥ ``v_min_step``, r the largest
        #: nominal foot distance from the CoM (the feet's speed on their circle).
        self.wz = 0.0
        self._radius = float(np.max(np.linalg.norm(params.nominal_offsets, axis=1)))
        self._short_key: tuple | None = None  # the last (v, wz) of :meth:`_short`, its value
        self._short_value = 0
        #: A command class instead of the reference (idle-time speculation of the MPC's
        #: prefetch, :func:`.solve.strategies.command_classes`): ``None`` (the reference
        #: decides), ``(REST,)`` (every undecided slot rests) or ``(sequence, shortening)``
        #: (walking in that cyclic swing order, slots shortened by that many Δt).
        self.forced: tuple | None = None

    # ---------------------------------------------------------------- decisions
    def slot_of(self, t: float) -> int:
        """Index of the slot holding ``t``; beyond the decided slots, the slots the last update's
        reference predicts (their length: :func:`.envelope.shortening_for`)."""
        slot = self.params.slot_time
        if not self.slots:
            return int(np.floor(t / slot + _EPS))
        last = len(self.slots) - 1  # decided from 0 on, contiguous
        value = self.slots[last]
        if -8 < value < 8 and self._short(self._v) == 0:  # nominal slots only: the plain grid
            return int(np.floor(t / slot + _EPS))
        start, end = slot_bounds(self.params, last, value)
        if t >= start - _EPS * slot:
            if t < end - _EPS * slot:
                return last
            nxt = slot_value(REST, self._short(self._v), sum(slot_timing(value)))
            s_start, s_end = slot_bounds(self.params, last + 1, nxt)
            return last + 1 + int(np.floor((t - s_start) / (s_end - s_start) + _EPS))
        s = last - 1
        while s >= 0 and slot_bounds(self.params, s, self.slots[s])[0] > t + _EPS * slot:
            s -= 1
        return s if s >= 0 else int(np.floor(t / slot + _EPS))

    def _walking(self, v: np.ndarray) -> bool:
        speed = max(float(np.linalg.norm(v)), abs(self.wz) * self._radius)
        return speed >= self.params.v_min_step and self.params.v_min_step >= 0 and speed > 0.0

    def _translating(self, v: np.ndarray) -> bool:
        """The linear reference alone would walk (else: a turn in place, or rest)."""
        speed = float(np.linalg.norm(v))
        return speed >= self.params.v_min_step and speed > 0.0

    def _short(self, v: np.ndarray) -> int:
        """Shortening (Δt) of a slot decided with reference ``v`` and the yaw rate ``wz``: the
        larger of the speed's (:func:`.envelope.shortening_for`) and the turn's
        (:func:`.envelope.turn_shortening`); 0 at rest."""
        if self.forced is not None:
            return 0 if self.forced[0] == REST else self.forced[1]
        key = (np.asarray(v, dtype=float).tobytes(), self.wz)  # memoised: a pure function
        if key != self._short_key:  # of (v, wz) met several times per step (issue 20)
            self._short_key, self._short_value = key, self._shortening(v)
        return self._short_value

    def _shortening(self, v: np.ndarray) -> int:
        from .envelope import shortening_for, turn_shortening

        if not self._walking(v):
            return 0
        lin = shortening_for(self.params, v) if self._translating(v) else 0
        return max(lin, turn_shortening(self.params, self.wz))

    def _decide(self, prev: int, last_leg: int | None, v: np.ndarray) -> tuple[int, int | None]:
        lag = sum(slot_timing(prev))
        forced = self.forced
        rest = not self._walking(v) if forced is None else forced[0] == REST
        if rest:
            return slot_value(REST, 0, lag), last_leg
        short = self._short(v)
        if slot_base(prev) == REST:
            return slot_value(PREP, short, lag), last_leg
        from .swing_order import gait_sequence

        if forced is not None:
            seq = forced[0]
        else:
            seq = gait_sequence(self.params, v if self._translating(v) else None, self.wz)
        leg = seq[0] if last_leg is None else seq[(seq.index(last_leg) + 1) % 4]
        return slot_value(leg, short, lag), leg

    def update(self, t: float, v_ref: np.ndarray) -> None:
        """Decide every slot that starts before the end of the slot after the current one.

        A slot's leg and length are committed one slot ahead (``gait_commit_slots``), so the
        ZMP shift that prepares a lift-off is never undone by a change of the reference.
        """
        self._v = np.asarray(v_ref, dtype=float).copy()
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
    off after the slot's four-stance phase, (β - 3/4)T of Table 1, and touches down at the slot's
    end (:func:`slot_bounds`)."""
    gap = params.slot_time - params.swing_time
    out = []
    for i, v in enumerate(vals):
        if v >= 0:
            start, end = slot_bounds(params, s0 + i, v)
            out.append(Swing(leg=slot_base(v), slot=s0 + i, lift_off=start + gap, touchdown=end))
    return tuple(out)
