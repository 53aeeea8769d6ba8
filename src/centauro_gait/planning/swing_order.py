"""The swing order the gait uses for a command: :func:`..stability.best_sequence`, memoised,
reused or taken from a table where a bound proves it the same (issue 20).

A new walking direction met in an MPC step would otherwise cost the order's evaluation
(:func:`..stability._best`, ~0.3-1 ms of CPU):

* :func:`gait_sequence`: memoised per direction (:func:`_cached_sequence`) and per yaw rate;
* :func:`_reused`: one direction normalised in other bits (the envelope's, the shortening's and
  the gait's unit vectors) takes the order of the recent record it provably shares;
* :func:`sample_table` (idle time): the records of :func:`..stability.best_sequence` at 720
  directions, in batches (:func:`..stability._records`), from which :func:`_proven` takes a new
  direction's order where a Lipschitz bound proves it the same (~0.1 ms in the step; ~93 % of
  the directions with Table 1, the rest evaluated).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from . import stability
from .params import Params
from .stability import _lateral_stride, _records, _unit

#: Per parameters, the records of the last directions :func:`_cached_sequence` computed.
_RECENT: dict[Params, list[tuple]] = {}


def _reused(params: Params, u: np.ndarray) -> tuple[int, int, int, int] | None:
    """The order of a recent direction within 1e-9 of ``u`` when it is provably the order of
    ``u`` too, else ``None``. The callers normalise one direction in different ways (the
    envelope's, the shortening's and the gait's unit vectors differ in the last bits), so a
    new direction would be evaluated three times in one MPC step (issue 20).

    The proof: same lateral-sequence crawl, strides s, s' (:func:`..stability._lateral_stride`) with
    d = |s' - s|. The CoM (v t, t < T) moves by at most d and every foothold (p̄_j + v mid,
    |mid| < 1.5 T) by 1.5 d; the signed distance to a convex polygon is 1-Lipschitz in the
    point and moves by at most the vertices' displacement (Hausdorff), so every candidate's
    minimum moves by ≤ 2.5 d: with every minimum farther than 3 d + 1e-13 m from a rounding
    boundary, the rounded minima and so the order are the same. The polygons stay strictly
    convex (edges ≤ 3 m move by ≤ 3 d: their cross products by < 100 d) where the smallest
    turn exceeds 100 d + 1e-12 m²."""
    for rec in reversed(_RECENT.get(params, ())):
        u0, lateral0, stride0, slack, cross, seq = rec[:6]
        if abs(u[0] - u0[0]) > 1e-9 or abs(u[1] - u0[1]) > 1e-9:
            continue
        lateral, stride = _lateral_stride(params, u)
        if lateral != lateral0:
            continue
        d = float(np.hypot(*(stride - stride0)))
        if slack > 3.0 * d + 1e-13 and cross > 100.0 * d + 1e-12:
            return seq
    return None


#: Directions (evenly spaced, 0.5°) of the order table :func:`sample_table` fills in idle time.
TABLE_SAMPLES = 720
#: The table's directions in the order sampled: every 6th (3°), then every 3rd, then the rest.
_TABLE_ORDER = tuple(sorted(range(TABLE_SAMPLES), key=lambda k: (k % 6 > 0, k % 3 > 0, k)))
#: Per parameters (the oldest dropped beyond 16): the records of :func:`..stability._best` at
#: the table's directions sampled so far, by index, and the position in :data:`_TABLE_ORDER`
#: to go on from.
_TABLE: dict[Params, tuple[dict[int, tuple], list[int]]] = {}


#: Directions :func:`sample_table` records in one batch (:func:`..stability._records`).
TABLE_BATCH = 24


def table_order(params: Params, k: int) -> tuple[int, int, int, int]:
    """:func:`..stability.best_sequence` at the table's direction k (angle
    2πk / :data:`TABLE_SAMPLES`): its record (made now if :func:`sample_table` has not), kept
    for :func:`_proven`."""
    got = _table(params)[0]
    rec = got.get(k)
    if rec is None:
        rec = got[k] = _records(params, _table_units([k]))[0]
    return rec[5]


def _table(params: Params) -> tuple[dict[int, tuple], list[int]]:
    tab = _TABLE.setdefault(params, ({}, [0]))
    if len(_TABLE) > 16:
        _TABLE.pop(next(iter(_TABLE)))
    return tab


def _table_units(ks) -> np.ndarray:
    """(len(ks), 2) unit directions of the table's indices ``ks``."""
    return np.array(
        [_unit((math.cos(a), math.sin(a))) for a in (2.0 * math.pi * k / TABLE_SAMPLES for k in ks)]
    )


def sample_table(
    params: Params, until: float, upto: int = TABLE_SAMPLES, at_least_one: bool = True
) -> bool:
    """Record the table's directions left for ``params`` among the first ``upto`` of
    :data:`_TABLE_ORDER`, in batches of :data:`TABLE_BATCH` (:func:`..stability._records`,
    ~0.1-0.2 ms a direction): one batch at least when some are left (``at_least_one``; else
    none once the time is up), more until the thread CPU time ``until`` (``time.thread_time``,
    idle time). True: all ``upto`` recorded."""
    import time

    got, pos = _table(params)
    first = pos[0] if at_least_one else -1
    while pos[0] < upto and (pos[0] == first or time.thread_time() < until):
        ks = [k for k in _TABLE_ORDER[pos[0] : min(pos[0] + TABLE_BATCH, upto)] if k not in got]
        if ks:
            got.update(zip(ks, _records(params, _table_units(ks)), strict=True))
        pos[0] = min(pos[0] + TABLE_BATCH, upto)
    return pos[0] >= upto


def _proven(params: Params, u: np.ndarray) -> tuple[int, int, int, int] | None:
    """The order of ``u`` taken from the nearest recorded table direction on either side when
    that is provably the order of ``u`` too, else ``None`` (a new walking direction in an MPC
    step costs ~0.03 ms instead of :func:`..stability._best`'s ~0.3 ms, issue 20).

    The proof, as :func:`_reused`'s (d = |s' - s| of the strides, every candidate's minimum
    moves by ≤ 2.5 d): the best unrounded minimum exceeds every other by more than
    5 d + 1e-9 + 1e-12 m, so at ``u`` it still exceeds them by more than one rounding step
    (1e-9 m) and its rounded minimum is the only largest one; the same lateral crawl rotates it
    alike. Convexity holds along the way: each edge vector moves by ≤ 3 d, so a cross product
    of two edges (≤ L, the longest recorded) by ≤ 6 d L + 9 d², less than the smallest one."""
    tab = _TABLE.get(params)
    if not tab or not tab[0]:
        return None
    got = tab[0]
    x = math.atan2(u[1], u[0]) / (2.0 * math.pi) * TABLE_SAMPLES
    k0 = math.floor(x)
    lateral, stride = _lateral_stride(params, u)
    for first, step in ((k0, -1), (k0 + 1, 1)):
        for j in range(6):  # the nearest recorded on this side (every 6th is sampled first)
            rec = got.get((first + step * j) % TABLE_SAMPLES)
            if rec is None:
                continue
            lateral0, stride0, cross, seq, gap, edge = rec[1], rec[2], rec[4], *rec[5:]
            d = float(np.hypot(*(stride - stride0)))
            ok = gap > 5.0 * d + 1e-9 + 1e-12 and cross > 6.0 * d * edge + 9.0 * d * d + 1e-12
            if ok and lateral == lateral0:
                return seq
            break
    return None


@lru_cache(maxsize=512)
def _cached_sequence(params: Params, ux: float, uy: float) -> tuple[int, int, int, int]:
    u = _unit((ux, uy))
    seq = _reused(params, u)
    if seq is None:
        seq = _proven(params, u)
    if seq is None:
        seq, rec = stability._best(params, u)  # by the module: benchmarks and tests count calls
        recent = _RECENT.setdefault(params, [])
        recent.append(rec)
        del recent[:-8]
        if len(_RECENT) > 16:
            _RECENT.pop(next(iter(_RECENT)))
    return seq


@lru_cache(maxsize=64)
def _cached_turning(params: Params, wz: float) -> tuple[int, int, int, int]:
    return stability.best_turning_sequence(params, wz)  # by the module, as _best


def gait_sequence(params: Params, v: np.ndarray | None, wz: float = 0.0) -> tuple[int, ...]:
    """The swing order the gait uses for the velocity reference ``v``
    (:func:`..stability.best_sequence`, memoised per direction), or, for ``v=None`` (a turn in
    place), for the yaw rate ``wz`` (:func:`..stability.best_turning_sequence`, memoised per
    rate)."""
    if v is None:
        return _cached_turning(params, float(wz))
    n = math.hypot(float(v[0]), float(v[1]))
    return _cached_sequence(params, float(v[0]) / n, float(v[1]) / n)
