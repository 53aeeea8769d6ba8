"""Footspan constraint (26): lo ≤ p_i - p_j ≤ hi for every pair of Table 1, per axis.

Table 1's pairs read as p_i - p_j for (1,2), (4,3), (2,3), (1,4): left minus right, front minus
rear (``legs.FOOTSPAN_PAIRS``). The rows bind footholds that stand on the ground at the same
time, now or later within the lookahead (``GaitPhase.footspan_combos``): differences of
footholds, linear whether they are data or variables. Structure: 4 pairs × 2M_P combinations
× 2 axes two-sided rows; unused combinations stay, inactive.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cached_property

import numpy as np

from ...legs import FOOTSPAN_PAIRS
from ..params import Params
from .layout import Layout


@dataclass(frozen=True)
class FootspanRows:
    """Rows of (26): C v + F vec(feet) within [lo, hi] where ``active``.

    Attributes:
        C: (n_fs, n) foothold-difference rows on the predicted footholds.
        F: (n_fs, 8) the same on the current footholds (data).
        active: (n_fs,) bool, the row binds a standing combination.
        lo, hi: (n_fs,) the Table 1 bounds of each row's pair and axis (m).
    """

    C: np.ndarray
    F: np.ndarray
    active: np.ndarray
    lo: np.ndarray
    hi: np.ndarray

    def bounds(self, feet: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(lo, hi) of C v for the current feet (inactive rows: ±inf)."""
        off = self.F @ np.reshape(feet, 8)
        lo, hi = self.lo - off, self.hi - off
        if not self.all_active:
            lo[~self.active] = -np.inf
            hi[~self.active] = np.inf
        return lo, hi

    @cached_property
    def all_active(self) -> bool:
        """Every row binds (the cached strategy keeps only those): no ±inf to set."""
        return bool(self.active.all())

    def subset(self, rows: np.ndarray) -> FootspanRows:
        """The rows ``rows`` only (the cached strategy keeps the active ones)."""
        return FootspanRows(
            C=self.C[rows],
            F=self.F[rows],
            active=self.active[rows],
            lo=self.lo[rows],
            hi=self.hi[rows],
        )


def n_footspan_rows(M_P: int) -> int:
    return len(FOOTSPAN_PAIRS) * 2 * M_P * 2


def footspan_rows(params: Params, lay: Layout, combos: tuple) -> FootspanRows:
    """The rows of (26) for the standing foothold combinations ``combos`` of each pair."""
    M_P, n = params.M_P, lay.n
    n_fs = n_footspan_rows(M_P)
    C = np.zeros((n_fs, n))
    F = np.zeros((n_fs, 8))
    active = np.zeros(n_fs, dtype=bool)
    lo, hi = np.empty(n_fs), np.empty(n_fs)
    for pidx, (i, j) in enumerate(FOOTSPAN_PAIRS):
        r0 = 4 * M_P * pidx
        b_lo, b_hi = params.footspan_bounds(pidx)
        lo[r0 : r0 + 4 * M_P] = np.tile(b_lo, 2 * M_P)
        hi[r0 : r0 + 4 * M_P] = np.tile(b_hi, 2 * M_P)
        if len(combos[pidx]) > 2 * M_P:
            raise RuntimeError("internal: more footspan combinations than the structure holds")
        for slot, (ci, cj) in enumerate(combos[pidx]):
            r = r0 + 2 * slot
            for ax in range(2):
                for leg, idx, sign in ((i, ci, 1.0), (j, cj, -1.0)):
                    if idx > 0:
                        C[r + ax, lay.foothold(leg, idx) + ax] += sign
                    else:
                        F[r + ax, 2 * leg + ax] += sign
            active[r : r + 2] = True
    return FootspanRows(C=C, F=F, active=active, lo=lo, hi=hi)


def foothold_intervals(phase, beta_T: float) -> tuple[np.ndarray, np.ndarray]:
    """(start, end) (4, M_P + 1) of the stance of each foothold index (s, absolute).

    Index 0, the current foothold, started in the past (-inf) and ends at the leg's next lift-off;
    index i ≥ 1 starts at the touchdown of the leg's i-th future swing and ends at the lift-off of
    the one after it, or βT later when that is beyond the gait's lookahead (``beta_T``, s).
    """
    M_P = phase.touchdown.shape[1]
    t0 = float(phase.times[0])
    start = np.full((4, M_P + 1), np.nan)
    end = np.full((4, M_P + 1), np.nan)
    start[:, 0] = -np.inf
    for j in range(4):
        fut = [s for s in phase.swings if s.leg == j and s.touchdown > t0 + 1e-9]
        lifts = [s.lift_off for s in fut] + [np.inf] * (M_P + 2)
        end[j, 0] = lifts[0]
        for i in range(1, M_P + 1):
            if i <= len(fut):
                start[j, i] = fut[i - 1].touchdown
                end[j, i] = lifts[i] if np.isfinite(lifts[i]) else start[j, i] + beta_T
    return start, end


def turned_footspan_rows(fs: FootspanRows, combos: tuple, phase, heading, params) -> FootspanRows:
    """(26) in the body frame of the planned heading: lo ≤ R(δψ)ᵀ (p_i - p_j) ≤ hi.

    ``fs`` are the rows of :func:`footspan_rows` in the frame of knot 0's heading; ``heading`` the
    :class:`~centauro_gait.planning.heading.HeadingPlan`. A pair of footholds stands together over
    [a, b] (:func:`foothold_intervals`, from now on); while the body turns under them their
    difference turns in the body frame, so the rows are written twice, at δψ(a) and δψ(b): the
    extreme headings of a turn of one sign (a pair of two current footholds, data only, keeps the
    current heading: :meth:`WalkingMPC._limit_heading` keeps the turn within what it allows).
    The result has twice the rows of ``fs``.
    """
    M_P = params.M_P
    t0 = float(phase.times[0])
    start, end = foothold_intervals(phase, params.beta * params.T)
    n_pairs = len(fs.lo) // 2
    angles = np.zeros((2, n_pairs))
    for pidx, (i, j) in enumerate(FOOTSPAN_PAIRS):
        for slot, (ci, cj) in enumerate(combos[pidx]):
            a = max(start[i, ci], start[j, cj], t0)
            b = max(min(end[i, ci], end[j, cj]), a)
            r = (4 * M_P * pidx + 2 * slot) // 2
            if ci == 0 and cj == 0:  # both data: nothing to plan, the heading plan respects them
                continue
            angles[:, r] = heading.relative(np.array([a, b]) - t0, params.dt)

    def turn(rows: np.ndarray, th: np.ndarray) -> np.ndarray:
        x, y = rows[0::2], rows[1::2]
        c, s = np.cos(th)[:, None], np.sin(th)[:, None]
        out = np.empty_like(rows)
        out[0::2], out[1::2] = c * x + s * y, -s * x + c * y
        return out

    return FootspanRows(
        C=np.vstack([turn(fs.C, th) for th in angles]),
        F=np.vstack([turn(fs.F, th) for th in angles]),
        active=np.concatenate([fs.active, fs.active]),
        lo=np.concatenate([fs.lo, fs.lo]),
        hi=np.concatenate([fs.hi, fs.hi]),
    )
