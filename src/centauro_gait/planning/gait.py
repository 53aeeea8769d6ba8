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

from ..legs import DIAGONAL, FOOTSPAN_PAIRS, PARTITIONS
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


@dataclass(frozen=True)
class GaitPhase:
    """Everything the QP needs to know about the gait over the horizon t_0..t_M.

    Attributes:
        t0: Time of knot 0 (s).
        times: (M+1,) knot times.
        stance: (M+1, 4) bool, leg on the ground at the knot (lift-off ≤ t < touchdown is swing).
        foothold: (M+1, 4) int, foothold index: 0 = current (fixed data), i ≥ 1 = i-th predicted.
        weight: (M+1, 2) weight w of the second leg of each auxiliary pair: the auxiliary ZMP
            of system s stays in the δp-square around (1 - w) p_a + w p_b (designation rule).
        touchdown: (4, M_P) touchdown time of each predicted foothold (nan: not in lookahead).
        mid_stance: (4, M_P + 1) expected mid-stance time of each foothold (nan: unknown).
        footspan_combos: for each pair of FOOTSPAN_PAIRS, the foothold-index combinations
            (c_i, c_j) that stand on the ground at the same time, now or later (not (0, 0)).
        swings: the swings considered.
        walking: (M+1,) bool, the knot lies in a slot where a leg swings (not rest or
            preparation): the velocity reference is tracked only there.
        slot0, slot_values: the slots considered (index of the first, and their values:
            a leg, REST or PREP).
        partition: the partition in use for this horizon (``"front-back"``/``"left-right"``).
    """

    t0: float
    times: np.ndarray
    stance: np.ndarray
    foothold: np.ndarray
    weight: np.ndarray
    touchdown: np.ndarray
    mid_stance: np.ndarray
    footspan_combos: tuple[tuple[tuple[int, int], ...], ...]
    swings: tuple[Swing, ...]
    walking: np.ndarray
    slot0: int
    slot_values: tuple[int, ...]
    slot_time: float
    partition: str = "front-back"

    @property
    def pairs(self) -> tuple[tuple[int, int], tuple[int, int]]:
        """(I_A, I_B) of the partition in use, as array indices."""
        return PARTITIONS[self.partition]

    def walk_time(self, ta, tb):
        """Signed time spent in walking slots between ``ta`` and ``tb`` (s; arrays broadcast).

        W(b) - W(a) with W the walking time accumulated since the first considered slot
        (piecewise linear; beyond the last considered slot the last value is assumed to go on).
        """
        vals = np.asarray(self.slot_values)
        xs = (self.slot0 + np.arange(len(vals) + 1)) * self.slot_time
        cum = np.zeros(len(vals) + 1)
        np.cumsum((vals >= 0) * self.slot_time, out=cum[1:])
        extend = bool(len(vals)) and vals[-1] >= 0

        def W(t):
            w = np.interp(t, xs, cum)
            return w + np.maximum(0.0, np.asarray(t) - xs[-1]) if extend else w

        out = W(tb) - W(ta)
        return float(out) if np.ndim(out) == 0 else out

    def key(self) -> tuple:
        """Hashable structure of the phase (what the Hessian and row layout depend on)."""
        return (
            self.stance.tobytes(),
            self.foothold.tobytes(),
            np.round(self.weight, 12).tobytes(),
            self.footspan_combos,
            self.walking.tobytes(),
            self.partition,
        )

    def swing_at(self, leg: int, t: float) -> Swing | None:
        for s in self.swings:
            if s.leg == leg and s.lift_off - _EPS <= t < s.touchdown - _EPS:
                return s
        return None


def _stance_and_index(
    leg_swings: list[Swing], t0: float, times: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    stance = np.ones(times.shape, dtype=bool)
    index = np.zeros(times.shape, dtype=int)
    for s in leg_swings:
        stance &= ~((times >= s.lift_off - _EPS) & (times < s.touchdown - _EPS))
        if s.touchdown > t0 + _EPS:
            index += times >= s.touchdown - _EPS
    return stance, index


def _support_weight(
    times: np.ndarray, a: int, b: int, s0: int, vals: list[int], params: Params
) -> np.ndarray:
    """Designation weight y(t) of leg b in the pair (a, b), piecewise linear in time.

    y = 1 while a swings (b is the only support), y = 0 while b swings. While a leg v of the
    *other* pair swings (``designation="diagonal"``, default), that pair's system stands on
    the partner q of v, and this pair's point is its leg diagonal to q moved by λ =
    ``params.inset`` toward its other leg: the global designated point
    α p_q + (1-α)((1-λ) p_diag(q) + λ p_other) is then inside the stance triangle, close to
    the diagonal q-diag(q), which is what a crawl needs (little ZMP travel between
    swings). Between these breakpoints (four-stance phases, and the other pair's swings
    under ``designation="ramp"``) y moves linearly; in rest slots it returns to ½ (the
    middle of the pair).
    """
    slot, gap = params.slot_time, params.slot_time - params.swing_time
    diagonal = params.designation == "diagonal"
    lam = params.inset
    xs: list[float] = []
    ys: list[float] = []
    for i, v in enumerate(vals):
        start = (s0 + i) * slot
        if v in (a, b):
            y = 1.0 if v == a else 0.0
            xs += [start + gap, start + slot]
            ys += [y, y]
        elif diagonal and v >= 0:
            # the other pair stands on its partner q of the swinging leg v; this pair's
            # point is its leg diagonal to q, moved by the inset toward its other leg
            q = next(j for j in range(4) if j not in (a, b, v))
            y_diag = 1.0 if DIAGONAL[q] == b else 0.0
            y = (1.0 - lam) * y_diag + lam * (1.0 - y_diag)
            xs += [start + gap, start + slot]
            ys += [y, y]
        elif v == REST:
            xs += [start + slot / 2, start + slot]
            ys += [0.5, 0.5]
    if not xs:
        return np.full(times.shape, 0.5)
    return np.interp(times, np.array(xs), np.array(ys))


def designation_weights(
    times: np.ndarray,
    pairs: tuple[tuple[int, int], tuple[int, int]],
    s0: int,
    vals: list[int] | tuple[int, ...],
    stance: np.ndarray,
    params: Params,
) -> np.ndarray:
    """(len(times), 2) designation weights of both auxiliary pairs (:func:`_support_weight`),
    exactly 1 / 0 where the first / second leg of the pair swings."""
    vl = list(vals)
    weight = np.stack([_support_weight(times, a, b, s0, vl, params) for a, b in pairs], axis=1)
    for s, (a, b) in enumerate(pairs):
        weight[~stance[:, a], s] = 1.0
        weight[~stance[:, b], s] = 0.0
    return weight


def footspan_combos(stance: np.ndarray, index: np.ndarray, M_P: int) -> tuple:
    """Foothold-index combinations (c_i, c_j) of every FOOTSPAN_PAIRS pair standing together.

    ``stance``, ``index``: (n, 4) at probe instants; (0, 0) and indices beyond M_P left out.
    """
    combos = []
    for i, j in FOOTSPAN_PAIRS:
        ci, cj = index[:, i], index[:, j]
        ok = stance[:, i] & stance[:, j] & (ci <= M_P) & (cj <= M_P) & ((ci > 0) | (cj > 0))
        combos.append(tuple(sorted(set(zip(ci[ok].tolist(), cj[ok].tolist(), strict=True)))))
    return tuple(combos)


def build_phase(
    gait: CrawlGait, t0: float, v_ref: np.ndarray, partition: str | None = None
) -> GaitPhase:
    """Gait phase over the horizon starting at ``t0`` (gait must be updated to ``t0``).

    ``partition`` is the concrete partition to use (default: the parameters', front-back
    for ``"adaptive"``).
    """
    p = gait.params
    if partition is None:
        partition = "front-back" if p.partition == "adaptive" else p.partition
    pairs = PARTITIONS[partition]
    M, M_P = p.M, p.M_P
    times = t0 + p.dt * np.arange(M + 1)
    t_look = t0 + p.horizon + 2 * p.T
    s0, vals, swings = gait.swings(t0, v_ref, t_look)

    stance = np.ones((M + 1, 4), dtype=bool)
    foothold = np.zeros((M + 1, 4), dtype=int)
    touchdown = np.full((4, M_P), np.nan)
    mid = np.full((4, M_P + 1), np.nan)
    per_leg = [[s for s in swings if s.leg == j] for j in range(4)]
    for j in range(4):
        stance[:, j], foothold[:, j] = _stance_and_index(per_leg[j], t0, times)
        future = [s for s in per_leg[j] if s.touchdown > t0 + _EPS]
        past = [s for s in per_leg[j] if s.touchdown <= t0 + _EPS]
        for i, s in enumerate(future[:M_P]):
            touchdown[j, i] = s.touchdown
        # mid-stance of foothold i: between its touchdown and the next lift-off
        starts = [past[-1].touchdown if past else np.nan] + [s.touchdown for s in future]
        ends = [s.lift_off for s in future]
        for i in range(M_P + 1):
            if i < len(starts) and np.isfinite(starts[i]):
                end = ends[i] if i < len(ends) else starts[i] + p.beta * p.T
                mid[j, i] = 0.5 * (starts[i] + end)
    if int(foothold.max()) > M_P:
        raise RuntimeError("internal: more touchdowns in the horizon than M_P (validation gap)")

    weight = designation_weights(times, pairs, s0, vals, stance, p)

    # foothold combinations standing at the same time (now or later within the lookahead)
    bounds = sorted({t0, t_look} | {s.lift_off for s in swings} | {s.touchdown for s in swings})
    probe = np.array(
        [0.5 * (x + y) for x, y in zip(bounds[:-1], bounds[1:], strict=True) if y > t0 + _EPS]
        + list(times)
    )
    st_idx = [_stance_and_index(per_leg[j], t0, probe) for j in range(4)]
    combos = footspan_combos(
        np.stack([st for st, _ in st_idx], axis=1), np.stack([ix for _, ix in st_idx], axis=1), M_P
    )
    return GaitPhase(
        t0=t0,
        times=times,
        stance=stance,
        foothold=foothold,
        weight=weight,
        touchdown=touchdown,
        mid_stance=mid,
        footspan_combos=combos,
        swings=swings,
        walking=np.array([vals[gait.slot_of(t) - s0] >= 0 for t in times]),
        slot0=s0,
        slot_values=tuple(vals),
        slot_time=p.slot_time,
        partition=partition,
    )
