"""The gait phase over the horizon: what the QP needs to know about the gait, and its builder.

A :class:`GaitPhase` is computed from the crawl schedule (:mod:`.gait`) at the start of every
MPC iteration: stance and foothold index of every leg at every knot, the designation weights of
the auxiliary supports (Section 3.2), the standing foothold combinations of the footspan
constraint (26), the walking flags of the tracking cost (23) and the lead times of (24).
:func:`build_phase` is its one builder (the phase cache of :mod:`.phase_cache` re-stamps the
phases it built).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..legs import DIAGONAL, FOOTSPAN_PAIRS, PARTITIONS
from .gait import _EPS, REST, CrawlGait, Swing, slot_grid, slot_swings
from .params import Params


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
        interval_stance: (M, 4) bool, the leg stands over the whole interval (t_k-1, t_k),
            k = 1..M (a lift-off or touchdown strictly inside an interval, where T/4 and β
            put gait events off the knot grid, makes the leg a non-support there).
        walking: (M+1,) bool, the knot lies in a slot where a leg swings (not rest or
            preparation): the velocity reference is tracked only there.
        slot0, slot_values: the slots considered (index of the first, and their values:
            a leg, REST or PREP, with the slot's timing, ``gait.slot_value``).
        slot_time: the nominal slot T/4 (s); a slot lasts T/4 - kΔt (``gait.slot_bounds``).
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
    interval_stance: np.ndarray
    slot0: int
    slot_values: tuple[int, ...]
    slot_time: float
    partition: str = "front-back"

    @property
    def pairs(self) -> tuple[tuple[int, int], tuple[int, int]]:
        """(I_A, I_B) of the partition in use, as array indices."""
        return PARTITIONS[self.partition]

    def slot_grid(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(bases, starts, ends) of the slots considered (:func:`.gait.slot_grid`)."""
        dt = float(self.times[1] - self.times[0])
        return slot_grid(self.slot_time, dt, self.slot0, self.slot_values)

    def walk_time(self, ta, tb):
        """Signed time spent in walking slots between ``ta`` and ``tb`` (s; arrays broadcast).

        W(b) - W(a) with W the walking time accumulated since the first considered slot
        (piecewise linear; beyond the last considered slot the last value is assumed to go on).
        """
        bases, starts, ends = self.slot_grid()
        xs = np.concatenate([starts, ends[-1:]])
        cum = np.zeros(len(bases) + 1)
        np.cumsum((bases >= 0) * (ends - starts), out=cum[1:])
        extend = bool(len(bases)) and bases[-1] >= 0

        def W(t):
            w = np.interp(t, xs, cum)
            return w + np.maximum(0.0, np.asarray(t) - xs[-1]) if extend else w

        out = W(tb) - W(ta)
        return float(out) if np.ndim(out) == 0 else out

    def swing_at(self, leg: int, t: float) -> Swing | None:
        for s in self.swings:
            if s.leg == leg and s.lift_off - _EPS <= t < s.touchdown - _EPS:
                return s
        return None


def _support_weight(
    times: np.ndarray,
    a: int,
    b: int,
    grid: tuple[np.ndarray, np.ndarray, np.ndarray],
    params: Params,
    share: float = 0.5,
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
    middle of the pair). ``grid``: (bases, starts, ends) of the slots (``gait.slot_grid``).

    λ is ``params.inset_along`` for a pair along the walking direction (its two legs swing in
    consecutive slots somewhere in ``grid``: one side of the crawl, hind then fore), where a
    larger inset sways the ZMP along the walking direction and makes the walk run fast
    (``Params.inset_along``), and ``params.inset_across(share)`` otherwise, ``share`` the part
    of the global ZMP this pair's system carries (α for I_A, 1 - α for I_B, eqs. (14)-(15)).
    """
    gap = params.slot_time - params.swing_time
    diagonal = params.designation == "diagonal"
    lam = params.inset_along if _consecutive(grid[0], a, b) else params.inset_across(share)
    xs: list[float] = []
    ys: list[float] = []
    for v, start, end in zip(*grid, strict=True):
        if v in (a, b):
            y = 1.0 if v == a else 0.0
            xs += [start + gap, end]
            ys += [y, y]
        elif diagonal and v >= 0:
            # the other pair stands on its partner q of the swinging leg v; this pair's
            # point is its leg diagonal to q, moved by the inset toward its other leg
            q = next(j for j in range(4) if j not in (a, b, v))
            y_diag = 1.0 if DIAGONAL[q] == b else 0.0
            y = (1.0 - lam) * y_diag + lam * (1.0 - y_diag)
            xs += [start + gap, end]
            ys += [y, y]
        elif v == REST:
            xs += [start + 0.5 * (end - start), end]
            ys += [0.5, 0.5]
    if not xs:
        return np.full(times.shape, 0.5)
    return np.interp(times, np.array(xs), np.array(ys))


def _consecutive(bases: np.ndarray, a: int, b: int) -> bool:
    """Legs a and b swing in two adjacent slots somewhere in the slots ``bases``."""
    x, y = bases[:-1], bases[1:]
    return bool(np.any(((x == a) & (y == b)) | ((x == b) & (y == a))))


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
    dt = float(times[1] - times[0]) if len(times) > 1 else params.dt
    grid = slot_grid(params.slot_time, dt, s0, vals)
    shares = (params.alpha, 1.0 - params.alpha)
    weight = np.stack(
        [
            _support_weight(times, a, b, grid, params, sh)
            for (a, b), sh in zip(pairs, shares, strict=True)
        ],
        axis=1,
    )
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
    """Gait phase over the horizon starting at ``t0`` (the gait must be updated to ``t0``).

    ``partition`` is the concrete partition to use (default: the parameters', front-back
    for ``"adaptive"``).
    """
    p = gait.params
    if partition is None:
        partition = "front-back" if p.partition == "adaptive" else p.partition
    s0, vals, _ = gait.swings(t0, v_ref, t0 + p.horizon + 2 * p.T)
    return phase_from_slots(gait, t0, s0, tuple(vals), partition)


def phase_from_slots(
    gait: CrawlGait, t0: float, s0: int, vals: tuple[int, ...], partition: str = "front-back"
) -> GaitPhase:
    """The phase at ``t0`` from the slot values ``vals`` (from slot ``s0``), vectorised over legs
    and swings: a leg swings on [lift-off, touchdown), its foothold index counts the touchdowns
    after ``t0``; the mid-stance of a foothold lies between its touchdown and the next lift-off.
    (``tests/planning/phase_oracle.py`` holds an independent loop implementation.)
    """
    p = gait.params
    M, M_P, slot = p.M, p.M_P, p.slot_time
    times = t0 + p.dt * np.arange(M + 1)
    t_look = t0 + p.horizon + 2 * p.T
    swings = slot_swings(p, s0, vals)
    legs = np.array([s.leg for s in swings], dtype=int)
    lift = np.array([s.lift_off for s in swings])
    td = np.array([s.touchdown for s in swings])
    onehot = legs[:, None] == np.arange(4)[None, :]  # (S, 4)
    future = td > t0 + _EPS

    def stance_index(tt: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        swing = (tt[None, :] >= lift[:, None] - _EPS) & (tt[None, :] < td[:, None] - _EPS)
        landed = (tt[None, :] >= td[:, None] - _EPS) & future[:, None]
        st = ~((onehot.T.astype(int) @ swing.astype(int)) > 0)
        return st.T, (onehot.T.astype(int) @ landed.astype(int)).T

    stance, foothold = stance_index(times)
    # a leg supports the interval (t_k-1, t_k) unless one of its swings overlaps it
    overlap = (lift[:, None] < times[None, 1:] - _EPS) & (td[:, None] > times[None, :-1] + _EPS)
    interval_stance = ~((onehot.T.astype(int) @ overlap.astype(int)) > 0).T
    if foothold.size and int(foothold.max()) > M_P:
        raise RuntimeError("internal: more touchdowns in the horizon than M_P (validation gap)")
    touchdown = np.full((4, M_P), np.nan)
    mid = np.full((4, M_P + 1), np.nan)
    for j in range(4):
        mine = legs == j
        fut, past = mine & future, mine & ~future
        ftd, flift = td[fut], lift[fut]
        touchdown[j, : min(M_P, len(ftd))] = ftd[:M_P]
        starts = np.concatenate([[td[past][-1] if past.any() else np.nan], ftd])
        for i in range(min(M_P + 1, len(starts))):
            if np.isfinite(starts[i]):
                end = flift[i] if i < len(flift) else starts[i] + p.beta * p.T
                mid[j, i] = 0.5 * (starts[i] + end)
    weight = designation_weights(times, PARTITIONS[partition], s0, vals, stance, p)
    bounds = np.array(sorted({t0, t_look} | set(lift.tolist()) | set(td.tolist())))
    mids = 0.5 * (bounds[:-1] + bounds[1:])
    probe = np.concatenate([mids[bounds[1:] > t0 + _EPS], times])
    pst, pidx = stance_index(probe)
    combos = footspan_combos(pst, pidx, M_P)
    _, slot_starts, _ = slot_grid(slot, p.dt, s0, vals)
    slot_idx = np.searchsorted(slot_starts, times + _EPS * slot, side="right") - 1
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
        walking=np.asarray(vals)[slot_idx] >= 0,
        interval_stance=interval_stance,
        slot0=s0,
        slot_values=tuple(vals),
        slot_time=slot,
        partition=partition,
    )
