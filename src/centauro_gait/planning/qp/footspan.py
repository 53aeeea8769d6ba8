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
