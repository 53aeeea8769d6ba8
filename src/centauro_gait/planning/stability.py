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
  the longest stride the gait walks there (margins shrink as the stride grows).

The gait (:mod:`.gait`) swings legs in the order of :func:`gait_sequence`, which is
:func:`best_sequence` for the walking direction; the swing that follows is the one after the last
swung leg in it, so a change of direction keeps the cyclic progression.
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


def polygon_distances(points: np.ndarray, vertices: np.ndarray) -> np.ndarray:
    """:func:`polygon_distance` of points (S, 2) to convex polygons (S, k, 2), as arrays."""
    c = vertices.mean(axis=1)
    ang = np.arctan2(vertices[..., 1] - c[:, None, 1], vertices[..., 0] - c[:, None, 0])
    a = np.take_along_axis(vertices, np.argsort(ang, axis=1)[..., None], axis=1)
    b = np.roll(a, -1, axis=1)
    ab, ap = b - a, points[:, None, :] - a
    r = np.clip(np.einsum("sij,sij->si", ap, ab) / np.einsum("sij,sij->si", ab, ab), 0.0, 1.0)
    dist = np.min(np.linalg.norm(ap - r[..., None] * ab, axis=2), axis=1)
    inside = np.all(ab[..., 0] * ap[..., 1] - ab[..., 1] * ap[..., 0] >= 0.0, axis=1)
    return np.where(inside, dist, -dist)


def static_margins(
    params: Params, sequence, stride: np.ndarray, T: float | None = None, turn: float = 0.0
):
    """(SAMPLES,) static stability margin (m) of the CoM over one stride (module docstring)."""
    _, com, feet = stride_footholds(params, sequence, stride, T, turn)
    out = np.empty(len(com))
    swinging = np.isnan(feet[:, :, 0])
    for j in range(-1, 4):  # -1: all four feet stand; j: leg j swings
        sel = ~swinging.any(axis=1) if j < 0 else swinging[:, j]
        if sel.any():
            legs = [i for i in range(4) if i != j]
            out[sel] = polygon_distances(com[sel], feet[sel][:, legs])
    return out


def min_margin(
    params: Params, sequence, stride: np.ndarray, T: float | None = None, turn: float = 0.0
) -> float:
    """Smallest static stability margin (m) over one stride."""
    return float(static_margins(params, sequence, stride, T, turn).min())


def best_sequence(params: Params, direction) -> tuple[int, int, int, int]:
    """The candidate order with the largest minimum margin walking along ``direction`` (the
    first of equal ones, 1e-9 m), at the envelope's stride for that direction (module
    docstring). Rotated to start with the lateral-sequence crawl's first leg."""
    from .envelope import stride_bound
    from .gait import leg_sequence

    u = _unit(direction)
    lateral = leg_sequence(u, params.nominal_offsets)
    stride = stride_bound(params, lateral, u) * u
    margins = [min_margin(params, c, stride) for c in CANDIDATES]
    best = CANDIDATES[int(np.argmax(np.round(np.asarray(margins), 9)))]
    i = best.index(lateral[0])
    return tuple(best[i:] + best[:i])  # type: ignore[return-value]


@lru_cache(maxsize=512)
def _cached_sequence(params: Params, ux: float, uy: float) -> tuple[int, int, int, int]:
    return best_sequence(params, (ux, uy))


def best_turning_sequence(params: Params, wz: float) -> tuple[int, int, int, int]:
    """The candidate order with the largest minimum margin turning in place at the yaw rate
    ``wz`` (rad/s, sign only matters for the order; evaluated at the turn wz T of one stride)."""
    margins = [min_margin(params, c, np.zeros(2), turn=wz * params.T) for c in CANDIDATES]
    return CANDIDATES[int(np.argmax(np.round(np.asarray(margins), 9)))]


@lru_cache(maxsize=64)
def _cached_turning(params: Params, wz: float) -> tuple[int, int, int, int]:
    return best_turning_sequence(params, wz)


def gait_sequence(params: Params, v: np.ndarray | None, wz: float = 0.0) -> tuple[int, ...]:
    """The swing order the gait uses for the velocity reference ``v`` (:func:`best_sequence`,
    memoised per direction), or, for ``v=None`` (a turn in place), for the yaw rate ``wz``
    (:func:`best_turning_sequence`, memoised per rate)."""
    if v is None:
        return _cached_turning(params, float(wz))
    n = math.hypot(float(v[0]), float(v[1]))
    return _cached_sequence(params, float(v[0]) / n, float(v[1]) / n)
