"""Cheap gait phases: :func:`centauro_gait.planning.phase.build_phase` cached by relative structure.

A :class:`~centauro_gait.planning.gait.GaitPhase` is a function of the slot values around ``t0``
(``vals``, from the first considered slot ``s0``) and of ``t0`` itself. Everything but the
absolute times is invariant under a shift of whole slots: a phase at ``t0`` with slots
``vals`` from ``s0`` is the phase at ``t0' = t0 + (τ(s0') - τ(s0))`` with the same ``vals``
from ``s0'`` (τ(s) the start of slot s: s T/4 less the lag of the shortened slots before it,
counted relative to slot s0: :func:`relative_values`), times shifted by ``τ(s0') - τ(s0)``. So a
phase is built once (by ``build_phase``, the reference) per key ``(vals, t0 - τ(s0))`` and
re-stamped with the new times afterwards.

The slot values themselves come from :meth:`CrawlGait.swings`, whose prediction of undecided
slots costs ~0.2 ms (a numpy ``leg_sequence`` per predicted slot). They are a pure function of
the decided slots inside the window, the last swung leg, the slot before the window and the
velocity reference, so they are cached by exactly that key.

The structure key (what the QP Hessian and row layout depend on: stance, foothold indices,
designation weights, footspan combinations) is computed once per cached phase.
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from .gait import REST, CrawlGait, Swing, slot_base, slot_swings, slot_timing, slot_value
from .phase import GaitPhase, phase_from_slots

#: Slots considered before the current one (``CrawlGait.predict``'s ``back``).
_BACK = 8


@dataclass(frozen=True)
class _Template:
    phase: GaitPhase
    start0: float  # start time (s) of the template's first considered slot
    structure: tuple
    uid: int


def relative_values(vals: tuple[int, ...]) -> tuple[tuple[int, ...], int]:
    """(``vals`` with every slot's lag counted from the first slot's, that lag in Δt).

    A shortened slot makes every later slot start earlier: its value carries that lag
    (:func:`~.gait.slot_timing`), which grows by the shortening at every shortened slot. The
    phase depends on the lags only through the slot times relative to the first slot's start,
    so the relative values (and the offset of ``t0`` from that start) are the key, not the
    absolute lags, which never repeat while the stride is shortened (fast walks and turns).
    """
    lag0 = slot_timing(vals[0])[1]
    if lag0 == 0:
        return vals, 0
    rel = []
    for v in vals:
        short, lag = slot_timing(v)
        rel.append(slot_value(slot_base(v), short, lag - lag0))
    return tuple(rel), lag0


def structure_key(phase: GaitPhase) -> tuple:
    """What the QP Hessian and constraint structure depend on (not ``walking``: cost data)."""
    return (
        phase.stance.tobytes(),
        phase.interval_stance.tobytes(),
        phase.foothold.tobytes(),
        np.round(phase.weight, 12).tobytes(),
        phase.footspan_combos,
        phase.partition,
    )


def canonical_values(vals: tuple[int, ...], current: int) -> tuple:
    """``vals`` with the past slots that cannot influence the phase replaced by ``None``.

    ``vals[current]`` is the slot holding ``t0``. Scanning the past slots from the newest,
    once every leg's last swing has been seen, older slots matter to nothing in the phase:
    the mid-stance of a current foothold starts at its leg's last touchdown, the designation
    weight interpolates from its last breakpoint (a swing of any leg or a rest slot, newer
    than or equal to the pair's last swing), and every walking-time difference
    used by the lead is taken after those instants.
    """
    seen: set[int] = set()  # legs, not values: a value also carries its slot's timing
    for i in range(current - 1, -1, -1):
        v = vals[i]
        if v >= 0:
            seen.add(slot_base(v))
            if len(seen) == 4:
                return (None,) * i + vals[i:]
    return vals


def adjacent_legs(vals: tuple[int, ...]) -> frozenset:
    """The leg pairs {a, b} that swing in two adjacent slots somewhere in ``vals``.

    The designation weights use them (``phase._consecutive``: ``inset_along`` for a pair along
    the walking direction) over every considered slot, the past ones that
    :func:`canonical_values` drops included: they belong in the template key.
    """
    bases = [slot_base(v) for v in vals]
    pairs = zip(bases[:-1], bases[1:], strict=True)
    return frozenset((min(x, y), max(x, y)) for x, y in pairs if x >= 0 and y >= 0)


class PhaseCache:
    """``build_phase`` with memoisation; :meth:`build` returns the same phase (to ~1e-15 s).

    Args:
        max_size: Entries kept per cache (least recently used dropped).
    """

    def __init__(self, max_size: int = 2048):
        self.max_size = max_size
        self._vals: OrderedDict[tuple, tuple[int, ...]] = OrderedDict()
        self._phases: OrderedDict[tuple, _Template] = OrderedDict()
        #: templates of :meth:`speculate` (command classes of the next step), apart from the
        #: LRU and few (``spec_size``): they are many per period and mostly never met, and
        #: every kept object lengthens the garbage collector's full collections
        self._spec: OrderedDict[tuple, _Template] = OrderedDict()
        self.spec_size = 128  # two partitions of 49 classes before the first swing
        self._swings: dict[tuple, tuple[Swing, ...]] = {}
        # (inputs, s0, vals, canonical, start of slot s0) of the last call
        self._last_slots: tuple | None = None
        self._uid = 0
        self.hits = 0
        self.misses = 0
        self.speculated = 0  # templates built by :meth:`speculate` (idle time)

    def _put(self, cache: OrderedDict, key, value) -> None:
        cache[key] = value
        if len(cache) > self.max_size:
            cache.popitem(last=False)

    def slot_values(self, gait: CrawlGait, t0: float, v_ref: np.ndarray) -> tuple[int, tuple]:
        """(s0, vals) as ``gait.swings(t0, v_ref, t0 + horizon + 2T)`` gives them."""
        p = gait.params
        s_t = gait.slot_of(t0)
        s0 = s_t - _BACK
        s_end = gait.slot_of(t0 + p.horizon + 2 * p.T)
        slots = gait.slots
        window = tuple(slots.get(s) if s >= 0 else REST for s in range(s0, s_end + 1))
        key = (window, gait.last_leg, slots.get(s0 - 1, REST), v_ref.tobytes(), gait.wz)
        vals = self._vals.get(key)
        if vals is None:
            s0_, vals_, _ = gait.swings(t0, v_ref, t0 + p.horizon + 2 * p.T)
            assert s0_ == s0
            vals = tuple(vals_)
            self._put(self._vals, key, vals)
        else:
            self._vals.move_to_end(key)
        return s0, vals

    def build(
        self, gait: CrawlGait, t0: float, v_ref: np.ndarray, partition: str | None = None
    ) -> tuple[GaitPhase, tuple, int]:
        """(phase, structure key, template id); phase equals ``build_phase(gait, t0, v_ref,
        partition)``. Phases with the same template id differ only by a whole number of slots
        in their absolute times."""
        p = gait.params
        if partition is None:
            partition = "front-back" if p.partition == "adaptive" else p.partition
        v_ref = np.asarray(v_ref, dtype=float)
        s_t = gait.slot_of(t0)
        # the slot values change only when the gait decides a slot, the window of slots moves
        # or the reference changes (slots are only ever added to gait.slots)
        s_end = gait.slot_of(t0 + p.horizon + 2 * p.T)
        inputs = (s_t, s_end, len(gait.slots), gait.last_leg, v_ref.tobytes(), gait.wz)
        last = self._last_slots
        if last is not None and last[0] == inputs:
            s0, vals, canon, start0 = last[1:]
        else:
            s0, vals = self.slot_values(gait, t0, v_ref)
            rel, lag0 = relative_values(vals)
            canon = (canonical_values(rel, s_t - s0), adjacent_legs(rel))
            start0 = s0 * p.slot_time - lag0 * p.dt
            self._last_slots = (inputs, s0, vals, canon, start0)
        return self._phase(gait, t0, s0, vals, canon, start0, partition)

    def speculate(self, gait: CrawlGait, t0: float, partition: str) -> tuple:
        """(phase, structure key, template id, built) of ``gait`` (a copy with a forced command
        class, :attr:`.gait.CrawlGait.forced`, updated to ``t0``): its slot values predicted
        directly (not memoised by reference: the class has none), the template kept like
        :meth:`build`'s, so that a step whose command falls in that class finds it."""
        p = gait.params
        vals = tuple(gait.predict(t0, np.zeros(2), t0 + p.horizon + 2 * p.T))
        s0 = gait._first_slot
        rel, lag0 = relative_values(vals)
        canon = (canonical_values(rel, gait.slot_of(t0) - s0), adjacent_legs(rel))
        start0 = s0 * p.slot_time - lag0 * p.dt
        misses = self.misses
        phase, key, uid = self._phase(gait, t0, s0, vals, canon, start0, partition, spec=True)
        built = self.misses != misses
        self.misses, self.speculated = misses, self.speculated + built
        return phase, key, uid, built

    def _phase(self, gait, t0, s0, vals, canon, start0, partition, spec=False) -> tuple:
        """The phase of the slot values ``vals`` (from ``s0``, canonical form ``canon``, slot
        ``s0`` starting at ``start0``), from its template or built (``spec``: for
        :meth:`speculate`, hits not counted, a new template kept in the speculated store)."""
        p = gait.params
        offset = int(round((t0 - start0) * 1e9))
        key = (canon, offset, partition)
        tpl = self._phases.get(key)
        if tpl is None and key in self._spec:
            tpl = self._spec[key]
            if not spec:  # a class met by a step: the template is the walk's own now
                self._put(self._phases, key, self._spec.pop(key))
        if tpl is None:
            self.misses += 1
            phase = phase_from_slots(gait, t0, s0, vals, partition)
            for arr in (phase.stance, phase.foothold, phase.weight, phase.walking):
                arr.flags.writeable = False
            self._uid += 1
            tpl = _Template(phase, start0, structure_key(phase), self._uid)
            if spec:
                self._spec[key] = tpl
                if len(self._spec) > self.spec_size:
                    self._spec.popitem(last=False)
            else:
                self._put(self._phases, key, tpl)
            return phase, tpl.structure, tpl.uid
        self.hits += not spec
        if key in self._phases:
            self._phases.move_to_end(key)
        ref = tpl.phase
        shift = start0 - tpl.start0
        swings = self._swings.get((s0, vals))
        if swings is None:  # the same for every iteration of a slot
            swings = slot_swings(p, s0, vals)
            self._swings = {(s0, vals): swings}
        phase = GaitPhase(
            t0=t0,
            times=t0 + p.dt * np.arange(p.M + 1),
            stance=ref.stance,
            foothold=ref.foothold,
            weight=ref.weight,
            touchdown=ref.touchdown + shift,
            mid_stance=ref.mid_stance + shift,
            footspan_combos=ref.footspan_combos,
            swings=swings,
            walking=ref.walking,
            interval_stance=ref.interval_stance,
            slot0=s0,
            slot_values=vals,
            slot_time=ref.slot_time,
            partition=partition,
        )
        return phase, tpl.structure, tpl.uid
