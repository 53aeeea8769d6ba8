"""Static stability margin of the crawl and the swing sequence that maximises it (Ma et al. 2005).

The static stability margin of a statically walking robot is the distance from the ground
projection of its CoM to the boundary of the support polygon of its standing feet (positive
inside). The report computes the gait "as a function of the velocity reference according to
[Ma et al. 2005], in order to maximize the static stability margin" (Section 5); this module does
that over one stride of a steady crawl:

* the stride model: the CoM moves at constant velocity v, c(t) = v t; slot i of T/4 holds the
  swing of ``sequence[i]`` over its last (1-β)T; every foothold is placed where (24) with its lead
  puts it, p̄_j + c(mid-stance), the mid-stance lying βT/2 after the touchdown;
* :func:`static_margins`: the margin at evenly spaced instants of the stride (standing feet:
  all but the swinging one);
* :func:`best_sequence`: of the six cyclic orders of four legs (:data:`CANDIDATES`), the one whose
  smallest margin over the stride is largest, evaluated at the stride length the envelope allows in
  that direction for the lateral-sequence crawl (:func:`centauro_gait.planning.gait.leg_sequence`),
  the longest stride the gait walks there (margins shrink as the stride grows). Its smallest
  margins come from the first and last instant of each phase of fixed standing feet (the margin
  is concave along the CoM's straight path: :func:`_phase_end_minima`), every instant where that
  argument does not apply; a new direction costs ~0.27 ms of CPU instead of ~4 ms (issue 20);
* :func:`_records`: the records of :func:`best_sequence` (with what the proofs of
  :mod:`.swing_order` need) at many directions in one batch, for its order table.

The gait (:mod:`.gait`) swings legs in the order of :func:`.swing_order.gait_sequence`, which is
:func:`best_sequence` for the walking direction (memoised, reused or taken from a table where
that is proven the same); the swing that follows is the one after the last swung leg in it, so a
change of direction keeps the cyclic progression.
"""

from __future__ import annotations

import itertools
import math
from functools import lru_cache

import numpy as np

from .params import Params

#: The cyclic swing orders of four legs (array indices), each written from leg 0: 3! = 6.
CANDIDATES: tuple[tuple[int, int, int, int], ...] = tuple(
    (0, *rest) for rest in itertools.permutations((1, 2, 3))
)
#: Instants per stride at which :func:`static_margins` evaluates the margin.
SAMPLES = 240


def _unit(direction) -> np.ndarray:
    d = np.asarray(direction, dtype=float)
    n = float(np.hypot(d[0], d[1]))
    if not n > 0:
        raise ValueError("a direction needs a non-zero vector")
    return d / n


def polygon_distance(point: np.ndarray, vertices: np.ndarray) -> float:
    """Signed distance (m) from ``point`` to the boundary of the convex polygon ``vertices``
    (n ≥ 3, any order): > 0 inside, minus the Euclidean distance outside."""
    c = vertices.mean(axis=0)
    order = np.argsort(np.arctan2(vertices[:, 1] - c[1], vertices[:, 0] - c[0]))
    a = vertices[order]
    b = np.roll(a, -1, axis=0)
    ab, ap = b - a, point[None, :] - a
    r = np.clip(np.einsum("ij,ij->i", ap, ab) / np.einsum("ij,ij->i", ab, ab), 0.0, 1.0)
    dist = float(np.min(np.linalg.norm(ap - r[:, None] * ab, axis=1)))
    inside = np.all(ab[:, 0] * ap[:, 1] - ab[:, 1] * ap[:, 0] >= 0.0)
    return dist if inside else -dist


def stride_footholds(
    params: Params, sequence, stride: np.ndarray, T: float | None = None, turn: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(times (SAMPLES,), CoM (SAMPLES, 2), feet (SAMPLES, 4, 2) with NaN for the swinging leg)
    over one stride of the model in the module docstring; ``stride`` = v T (m). ``turn`` (rad):
    the heading turned over the stride at a constant yaw rate; a foothold's nominal offset is then
    the one of the heading at its mid-stance, R(ψ(mid)) p̄_j, as (24) in the heading frame puts it
    (the CoM path stays straight: the model of a turn in place or of a slight curve)."""
    T = params.T if T is None else T
    slot = T / 4.0
    swing = slot - (params.slot_time - params.swing_time)  # four-stance phase kept
    v = np.asarray(stride, dtype=float) / T
    beta = 1.0 - swing / T
    t = (np.arange(SAMPLES) + 0.5) * T / SAMPLES
    pos = {leg: i for i, leg in enumerate(sequence)}
    feet = np.empty((SAMPLES, 4, 2))
    for j in range(4):
        td = (pos[j] + 1) * slot  # touchdown of leg j in this stride
        last_td = np.where(t >= td, td, td - T)  # the foothold standing (or just left) at t
        mid = last_td + 0.5 * beta * T
        psi = turn * mid / T
        c, sn = np.cos(psi), np.sin(psi)
        pj = params.nominal_offsets[j]
        offset = np.stack([c * pj[0] - sn * pj[1], sn * pj[0] + c * pj[1]], axis=1)
        feet[:, j] = offset + mid[:, None] * v
        lift = pos[j] * slot + (slot - swing)
        feet[(t >= lift) & (t < td), j] = np.nan
    return t, t[:, None] * v[None, :], feet


def _ccw(vertices: np.ndarray) -> np.ndarray:
    """Polygons (S, k, 2) with their vertices sorted by angle about their centroid."""
    c = vertices.mean(axis=1)
    ang = np.arctan2(vertices[..., 1] - c[:, None, 1], vertices[..., 0] - c[:, None, 0])
    return np.take_along_axis(vertices, np.argsort(ang, axis=1)[..., None], axis=1)


def polygon_distances(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """:func:`polygon_distance` of points (S, 2) to convex polygons (S, k, 2), as arrays."""
    return _edge_distances(points, _ccw(vertices))[0]


def _edge_distances(points: np.ndarray, a: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Per polygon ``a`` (S, k, 2) in :func:`_ccw` order and its point: (S,) signed distances
    (:func:`polygon_distances`), (S,) smallest cross products of consecutive edges (m²; > 0 iff
    the polygon is strictly convex), (S,) squared longest edges (m²)."""
    b = np.roll(a, -1, axis=1)
    ab, ap = b - a, points[:, None, :] - a
    sq = np.einsum("sij,sij->si", ab, ab)
    r = np.clip(np.einsum("sij,sij->si", ap, ab) / sq, 0.0, 1.0)
    dist = np.min(np.linalg.norm(ap - r[..., None] * ab, axis=2), axis=1)
    inside = np.all(ab[..., 0] * ap[..., 1] - ab[..., 1] * ap[..., 0] >= 0.0, axis=1)
    nxt = np.roll(ab, -1, axis=1)
    turn = np.min(ab[..., 0] * nxt[..., 1] - ab[..., 1] * nxt[..., 0], axis=1)
    return np.where(inside, dist, -dist), turn, np.max(sq, axis=1)


def static_margins(
    params: Params, sequence, stride: np.ndarray, T: float | None = None, turn: float = 0.0
):
    """(SAMPLES,) static stability margin (m) of the CoM over one stride (module docstring)."""
    return candidate_margins(params, (tuple(sequence),), stride, T, turn)[0]


#: For a swinging leg j (or -1: none), the standing legs in ascending order.
_STANDING = {j: tuple(i for i in range(4) if i != j) for j in range(-1, 4)}


def candidate_margins(
    params: Params, sequences, stride: np.ndarray, T: float | None = None, turn: float = 0.0
) -> np.ndarray:
    """(len(sequences), SAMPLES) :func:`static_margins` of several swing orders in one batch.

    The same arithmetic as one order at a time (the feet of :func:`stride_footholds`, the
    polygons of the standing feet in ascending leg order, :func:`polygon_distances`), so each
    row equals that order's margins exactly; batched because :func:`best_sequence` meets a new
    walking direction inside an MPC step (issue 20)."""
    rows = [stride_footholds(params, seq, stride, T, turn) for seq in sequences]
    com = np.concatenate([r[1] for r in rows])  # (n S, 2)
    feet = np.concatenate([r[2] for r in rows])  # (n S, 4, 2)
    swinging = np.isnan(feet[:, :, 0])
    out = np.empty(len(com))
    four = ~swinging.any(axis=1)
    if four.any():
        out[four] = polygon_distances(com[four], feet[four])
    three = ~four
    if three.any():
        verts = np.take_along_axis(feet[three], _standing(swinging[three])[:, :, None], axis=1)
        out[three] = polygon_distances(com[three], verts)
    return out.reshape(len(sequences), -1)


def min_margin(
    params: Params, sequence, stride: np.ndarray, T: float | None = None, turn: float = 0.0
) -> float:
    """Smallest static stability margin (m) over one stride."""
    return float(static_margins(params, sequence, stride, T, turn).min())


def _phase_end_minima(
    params: Params, sequences, stride: np.ndarray, T: float | None = None, turn: float = 0.0
) -> tuple[np.ndarray, float, float] | None:
    """((len(sequences),) smallest margins of :func:`candidate_margins`, the smallest cross
    product of consecutive polygon edges met (m², > 0), the longest edge (m)), the margins
    evaluated only at the first and last sample of every phase (a run of samples with the same
    standing footholds).

    Within a phase the support polygon is fixed and the CoM moves on a line; the signed
    distance to a convex set (> 0 inside) is concave, so its smallest value over the phase's
    samples is at one of the two ends. A phase ends where a sample time crosses a lift-off or
    a touchdown (``searchsorted`` makes the comparisons ``t >= x`` of :func:`stride_footholds`);
    the samples evaluated are computed with the arithmetic of :func:`stride_footholds` and
    :func:`polygon_distances`, so the result equals the minimum over all samples up to the
    rounding of the samples skipped (~1e-16 m, where the margin is flat along the path).
    ``None`` where the argument does not hold (a polygon not strictly convex, two legs swinging
    at once): the caller then evaluates every sample."""
    got = _phase_end_minima_many(params, sequences, np.asarray(stride, dtype=float)[None], T, turn)
    if got is None or not got[1][0] > 0.0:
        return None
    return got[0][0], float(got[1][0]), float(got[2][0])


def _phase_end_minima_many(
    params: Params, sequences, strides: np.ndarray, T: float | None = None, turn: float = 0.0
) -> tuple[np.ndarray, np.ndarray, np.ndarray] | None:
    """:func:`_phase_end_minima` of K strides (K, 2) in one batch, element for element the same
    arithmetic: ((K, len(sequences)) minima, (K,) smallest cross products, (K,) longest edges);
    a stride whose cross product is not > 0 is one where the argument does not hold. ``None``
    where it holds for none (two legs swing at once)."""
    geo = _phase_geometry(params, tuple(map(tuple, sequences)), T, turn)
    if geo is None:
        return None
    T_, tk, mid, offset, groups = geo
    K = len(strides)
    v = (strides / T_)[:, None, None, :]  # (K, 1, 1, 2)
    feet = (offset + mid[..., None] * v[:, None]).reshape(K, -1, 2)  # (K, n e 4, 2)
    com = (tk * v).reshape(K, -1, 2)  # (K, n e, 2)
    out = np.empty(com.shape[:2])
    least, longest = np.full(K, math.inf), np.zeros(K)
    for rows, verts in groups:
        pts, polys = com[:, rows].reshape(-1, 2), feet[:, verts].reshape(-1, verts.shape[1], 2)
        dist, cross, sq = _edge_distances(pts, _ccw(polys))
        out[:, rows] = dist.reshape(K, -1)
        least = np.minimum(least, cross.reshape(K, -1).min(axis=1))
        longest = np.maximum(longest, np.sqrt(sq.reshape(K, -1).max(axis=1)))
    return out.reshape(K, *tk.shape[:2]).min(axis=2), least, longest


@lru_cache(maxsize=64)
def _phase_geometry(params: Params, sequences: tuple, T: float | None, turn: float):
    """What :func:`_phase_end_minima` needs that does not depend on the stride (memoised):
    (T, sample times (n, e, 1) of the phase ends, mid-stances (n, e, 4), nominal offsets
    turned to them (n, e, 4, 2), per polygon size (rows, vertex indices into the flattened
    feet)); ``None`` where two legs swing at once."""
    T = params.T if T is None else T
    slot = T / 4.0
    swing = slot - (params.slot_time - params.swing_time)
    beta = 1.0 - swing / T
    t = (np.arange(SAMPLES) + 0.5) * T / SAMPLES
    pos = np.array([[list(seq).index(j) for j in range(4)] for seq in sequences])  # (n, 4)
    td = (pos + 1) * slot
    lift = pos * slot + (slot - swing)
    first = np.searchsorted(t, np.concatenate([td, lift], axis=1))  # first sample past each
    k = np.concatenate([first, first - 1, np.zeros_like(first[:, :1])], axis=1)
    k = np.clip(k, 0, SAMPLES - 1)  # (n, e): the phase ends, with repeats
    tk = t[k][:, :, None]
    tdk, liftk = td[:, None, :], lift[:, None, :]
    last_td = np.where(tk >= tdk, tdk, tdk - T)  # (n, e, 4)
    swinging = (tk >= liftk) & (tk < tdk)
    nsw = swinging.sum(axis=2)
    if np.any(nsw > 1):
        return None
    mid = last_td + 0.5 * beta * T
    psi = turn * mid / T
    c, sn = np.cos(psi), np.sin(psi)
    pj = params.nominal_offsets
    offset = np.stack([c * pj[:, 0] - sn * pj[:, 1], sn * pj[:, 0] + c * pj[:, 1]], axis=3)
    flat = nsw.ravel()
    groups = []
    for swung in (0, 1):  # four feet stand, or three (ascending legs)
        rows = np.flatnonzero(flat == swung)
        if len(rows):
            legs = np.arange(4)[None, :] if swung == 0 else _standing(swinging.reshape(-1, 4)[rows])
            groups.append((rows, 4 * rows[:, None] + legs))
    out = (T, tk, mid, offset, tuple(groups))
    for arr in (tk, mid, offset, *(a for g in groups for a in g)):
        arr.flags.writeable = False
    return out


def _standing(swinging: np.ndarray) -> np.ndarray:
    """(m, 3) standing legs, ascending, of rows (m, 4) with exactly one swinging leg."""
    return np.array([_STANDING[j] for j in range(4)], dtype=int)[np.argmax(swinging, axis=1)]


def candidate_min_margins(
    params: Params, sequences, stride: np.ndarray, T: float | None = None, turn: float = 0.0
) -> np.ndarray:
    """(len(sequences),) smallest margin (m) over one stride of each order, rounded to 1e-9 m
    as :func:`best_sequence` compares them: from the phase ends (:func:`_phase_end_minima`),
    or from every sample where that does not apply or a value lies within 1e-12 m of a
    rounding boundary (so the rounded values are those of every sample)."""
    return _min_margins(params, sequences, stride, T, turn)[0]


def _min_margins(params, sequences, stride, T=None, turn=0.0) -> tuple:
    """(:func:`candidate_min_margins`, the smallest distance (m) of an unrounded minimum to a
    rounding boundary, the smallest polygon turn and the longest edge of
    :func:`_phase_end_minima`, the unrounded minima); 0, 0, 0, None where every sample was
    evaluated."""
    fast = _phase_end_minima(params, sequences, stride, T, turn)
    got = None if fast is None else _rounded(*fast)
    if got is not None:
        return got
    every = candidate_margins(params, sequences, stride, T, turn).min(axis=1)
    return np.round(every, 9), 0.0, 0.0, 0.0, None


def _rounded(m: np.ndarray, cross: float, edge: float) -> tuple | None:
    """:func:`_min_margins` from the phase-end minima ``m`` (with their polygons' smallest
    turn and longest edge), or None where a minimum lies within 1e-12 m of a rounding
    boundary (every sample must then be evaluated)."""
    x = m * 1e9
    slack = float(np.min(np.abs(x - np.floor(x) - 0.5))) * 1e-9
    if slack > 1e-12:
        return np.round(m, 9), slack, float(cross), float(edge), m
    return None


def best_sequence(params: Params, direction) -> tuple[int, int, int, int]:
    """The candidate order with the largest minimum margin walking along ``direction`` (the
    first of equal ones, 1e-9 m), at the envelope's stride for that direction (module
    docstring). Rotated to start with the lateral-sequence crawl's first leg."""
    return _best(params, _unit(direction))[0]


def _lateral_stride(params: Params, u: np.ndarray) -> tuple[tuple[int, ...], np.ndarray]:
    from .envelope import stride_bound
    from .gait import leg_sequence

    lateral = leg_sequence(u, params.nominal_offsets)
    return lateral, stride_bound(params, lateral, u) * u


def _best(params: Params, u: np.ndarray) -> tuple[tuple[int, int, int, int], tuple]:
    """(:func:`best_sequence` along the unit ``u``, the record :func:`.swing_order._reused`
    and :func:`.swing_order._proven` check: u, lateral order, stride, slack, turn, order, the
    gap (m) of the best unrounded minimum over the others' (0 where every sample was
    evaluated), the longest polygon edge (m))."""
    lateral, stride = _lateral_stride(params, u)
    return _record(u, lateral, stride, _min_margins(params, CANDIDATES, stride))


def _record(u: np.ndarray, lateral: tuple, stride: np.ndarray, mm: tuple) -> tuple:
    """:func:`_best`'s (order, record) from the :func:`_min_margins` ``mm`` of
    :data:`CANDIDATES` at the direction's stride."""
    margins, slack, cross, edge, raw = mm
    b = int(np.argmax(margins))
    best = CANDIDATES[b]
    i = best.index(lateral[0])
    seq = tuple(best[i:] + best[:i])
    gap = 0.0 if raw is None else max(0.0, float(raw[b] - np.delete(raw, b).max()))
    return seq, (u, lateral, stride, slack, cross, seq, gap, edge)  # type: ignore[return-value]


def _records(params: Params, us: np.ndarray) -> list[tuple]:
    """The records of :func:`_best` at the unit directions ``us`` (K, 2), their phase-end
    minima in one batch (:func:`_phase_end_minima_many`, the same arithmetic; ~25 times
    cheaper per direction than one at a time, issue 20); a direction where the batch's
    argument does not hold is evaluated by :func:`_best`."""
    lat = [_lateral_stride(params, u) for u in us]
    got = _phase_end_minima_many(params, CANDIDATES, np.array([s for _, s in lat]))
    out = []
    for i, u in enumerate(us):
        mm = None
        if got is not None and got[1][i] > 0.0:
            mm = _rounded(got[0][i], got[1][i], got[2][i])
        out.append(_best(params, u)[1] if mm is None else _record(u, *lat[i], mm)[1])
    return out


def best_turning_sequence(params: Params, wz: float) -> tuple[int, int, int, int]:
    """The candidate order with the largest minimum margin turning in place at the yaw rate
    ``wz`` (rad/s, sign only matters for the order; evaluated at the turn wz T of one stride)."""
    margins = candidate_min_margins(params, CANDIDATES, np.zeros(2), turn=wz * params.T)
    return CANDIDATES[int(np.argmax(margins))]
