"""The global ZMP inside the wheels' point-contact polygon, ``zmp_margin`` inside (eq. 12).

Beyond the report's decomposition (``support="point"`` and ``"hybrid"``): the half-planes (12)
of the hull of the stance feet are linear in the ZMP when the feet are data. They are imposed

* at knot k when every stance foot stands on its current (fixed) foothold, and at knot 1 (the
  next executed knot) always, with the stance feet that are fixed (a foot landing at t_1 is left
  out: the triangle of the other three lies inside the polygon);
* between knots, on every interval [t_k-1, t_k] whose supporting feet (those standing over the
  whole interval, ``GaitPhase.interval_stance``: a leg lifting off or landing inside the interval
  does not count) are all fixed, through the Bézier control points P1, P2, P3 of the cubic ZMP
  (``layout._bezier_zmp``): the whole executed interval then stays inside, not just samples.

Structure: 4 points (knot, P1, P2, P3) × 4 edges one-sided rows per knot; each (knot, point)
uses the polygon of a set of legs (a bitmask) or none.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.spatial import ConvexHull

from ..params import Params
from ..phase import GaitPhase
from .layout import Maps

_BITS = np.array([1, 2, 4, 8])


def point_sets(params: Params, phase: GaitPhase) -> np.ndarray:
    """(M, 4) leg bitmask of the polygon bounding (knot k, point q), 0 where none."""
    M = params.M
    sets = np.zeros((M, 4), dtype=np.int64)
    fixk = phase.stance & (phase.foothold == 0)
    all_fixed = np.all(fixk == phase.stance, axis=1)
    use0 = (fixk[1:].sum(axis=1) >= 3) & (all_fixed[1:] | (np.arange(1, M + 1) == 1))
    sets[:, 0] = np.where(use0, fixk[1:] @ _BITS, 0)
    if params.zmp_between_knots:  # the legs standing over the whole interval, all fixed
        legs = phase.interval_stance
        fixed = np.all((legs & (phase.foothold[:-1] == 0)) == legs, axis=1)
        use1 = fixed & (legs.sum(axis=1) >= 3)
        sets[:, 1:] = np.where(use1, legs @ _BITS, 0)[:, None]
    return sets


def mask_legs(mask: int) -> list[int]:
    """Legs (array indices) of a bitmask."""
    return [j for j in range(4) if mask >> j & 1]


def polygon_halfplanes(points: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """(N (m, 2), d (m,)): N z ≤ d ⇔ z in hull(points) shrunk by ``margin`` (m).

    Andrew's monotone chain, counter-clockwise; each edge p → q gives the outward unit normal
    n = (q_y - p_y, p_x - q_x)/|q - p| and d = n·p - margin (the facets Qhull gives, without its
    ~0.1 ms set-up). Degenerate (collinear) point sets go to Qhull, which raises.
    """
    pts = sorted(map(tuple, np.asarray(points, dtype=float)))

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower: list = []
    upper: list = []
    for pt in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], pt) <= 0:
            lower.pop()
        lower.append(pt)
    for pt in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], pt) <= 0:
            upper.pop()
        upper.append(pt)
    ring = lower[:-1] + upper[:-1]
    if len(ring) < 3:
        eq = ConvexHull(np.asarray(points, dtype=float)).equations  # raises QhullError
        return eq[:, :2], -eq[:, 2] - margin
    rows = []
    for (px, py), (qx, qy) in zip(ring, ring[1:] + ring[:1], strict=True):
        nx, ny = qy - py, px - qx
        norm = math.hypot(nx, ny)
        nx, ny = nx / norm, ny / norm
        rows.append((nx, ny, nx * px + ny * py - margin))
    out = np.array(rows)
    return out[:, :2], out[:, 2]


def point_matrix(
    params: Params, maps: Maps, sets: np.ndarray, feet: np.ndarray, shift: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows (M, 4, 4, n) [knot, point, edge] and one-sided bounds of (12), structural layout.

    ``shift``: (M, 4, 2) the ZMP shift d the model ignores at each (knot, point) (m;
    ``zmp_model="swing_legs"``, :func:`~centauro_gait.planning.multibody.polygon_shift`): the
    rows keep z + d inside, N z ≤ d_e − N d (only the bounds change)."""
    M, n = params.M, maps.layout.n
    C = np.zeros((M, 4, 4, n))
    hi = np.full((M, 4, 4), np.inf)
    for mask in np.unique(sets[sets > 0]):
        N, d = polygon_halfplanes(np.asarray(feet)[mask_legs(int(mask))], params.zmp_margin)
        k, q = np.nonzero(sets == mask)
        C[k, q, : len(d)] = np.einsum("ea,ran->ren", N, maps.Zpoints[k, q])
        hi[k, q, : len(d)] = d if shift is None else d - shift[k, q] @ N.T
    return C, np.full(hi.shape, -np.inf), hi
