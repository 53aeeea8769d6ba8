"""The speed envelope: how fast the crawl can walk in each direction, and the stride time it uses.

**What limits the speed.** In a crawl every leg steps once per stride T, by the stride s = v T.
For a footspan pair (i, j) of (26) whose legs swing Δ slots apart (j first, then i, Δ ∈ {1, 2, 3}
in the swing order), the difference d = p_i - p_j jumps by +s when i lands and by -s when j
lands. The footstep cost (24) with its lead places every foothold at p̄_j + c(mid-stance), so d
is centred on its nominal n = p̄_i - p̄_j in time: it is n + s Δ/4 for (4 - Δ) slots and
n - s (4 - Δ)/4 for Δ slots. Both values must satisfy (26), per axis:

    lo ≤ n + s Δ/4 ≤ hi   and   lo ≤ n - s (4 - Δ)/4 ≤ hi.

:func:`stride_bound` is the longest stride |s| along a direction that keeps every pair and axis
inside: with Table 1 and the default stance, 0.40 m forward/backward (pair (2,3) and (1,4) along
x, Δ = 1), 0.267 m sideways (pairs (1,2) and (4,3) along y, Δ = 1). The footspan bounds serve
as the kinematic-reach proxy of the legs (Table 1 of D2.6; the whole-body IK checks the nominal
stance, ``wholebody.posture``). The reachable speed is that stride over the stride time,
``stride_bound / T``: 0.133 m/s forward at T = 3 s. Walking faster with a fixed T shortens the
steps against (26), the CoM falls behind (measured in docs/envelope.md).

**The stride time follows the speed** (``Params.stride_mode="speed"``, default): a slot of T/4 is
shortened by whole Δt (the four-stance phase (β - 3/4)T of Table 1 is kept, the swing gets
shorter, so the duty β = 3/4 + four-stance/T grows) until the commanded speed fits, down to
``Params.T_min`` and to what the planner supports (a swing ≥ Δt, at most ``M_P`` touchdowns of a leg
in the horizon). The Table 1 T is kept at every speed it already reaches, so plans there do not
change. ``"fixed"`` keeps T.

**The envelope** in a direction u is ``stride_bound / T_shortest``, capped by the per-axis box
``Params.v_max``: :func:`max_speed`. A faster command is scaled back onto it along its own
direction (:func:`clip_to_envelope`).
"""

from __future__ import annotations

import math
from functools import lru_cache

import numpy as np

from ..legs import FOOTSPAN_PAIRS
from .params import Params
from .swing_order import gait_sequence  # at import: a first command change must not load it

_TOL = 1e-12


def _unit(direction) -> np.ndarray:
    d = np.asarray(direction, dtype=float)
    n = float(np.hypot(d[0], d[1]))
    if not (n > 0 and math.isfinite(n)):
        raise ValueError(f"a direction needs a finite non-zero vector, got {d.tolist()}")
    return d / n


def stride_bound(params: Params, sequence, direction) -> float:
    """Longest stride |v T| (m) along ``direction`` that keeps (26) with the footholds centred
    as (24) places them, for the swing order ``sequence`` (module docstring)."""
    u = _unit(direction)
    pos = {leg: i for i, leg in enumerate(sequence)}
    nominal = params.nominal_offsets
    best = math.inf
    for idx, (i, j) in enumerate(FOOTSPAN_PAIRS):
        lo, hi = params.footspan_bounds(idx)
        n = nominal[i] - nominal[j]
        delta = (pos[i] - pos[j]) % 4
        for ax in range(2):
            for coef in (delta / 4.0, -(4 - delta) / 4.0):  # d = n + coef · s
                g = coef * u[ax]
                if g > _TOL:
                    best = min(best, (hi[ax] - n[ax]) / g)
                elif g < -_TOL:
                    best = min(best, (lo[ax] - n[ax]) / g)
    return max(best, 0.0)


def four_stance(params: Params) -> float:
    """The four-stance phase (β - 3/4)T (s) of Table 1, kept at every stride time."""
    return params.slot_time - params.swing_time


@lru_cache(maxsize=64)
def shortenings(params: Params) -> tuple[int, ...]:
    """The allowed shortenings k of a slot (in Δt; slot T/4 - kΔt), longest slot first.

    ``stride_mode="fixed"``: (0,). ``"speed"``: every k ≥ 0 with 4 (T/4 - kΔt) ≥ T_min, a swing
    T/4 - kΔt - (β - 3/4)T ≥ Δt and at most ``M_P`` touchdowns of a leg in the horizon
    (``param_rules._check_predicted_footholds`` at the shorter slot). Memoised per parameters.
    """
    if params.stride_mode == "fixed":
        return (0,)
    out = [0]
    t4, dt = four_stance(params), params.dt
    k = 1
    while True:
        slot = params.slot_time - k * dt
        if 4 * slot < params.T_min - 1e-9 or slot - t4 < dt - 1e-9:
            break
        if math.floor(params.horizon / (2 * slot)) + 1 > params.M_P:
            break
        out.append(k)
        k += 1
    return tuple(out)


def stride_time(params: Params, k: int) -> float:
    """Stride time (s) of a slot shortened by k Δt: 4 (T/4 - k Δt)."""
    return 4.0 * (params.slot_time - k * params.dt)


def sequence_for(params: Params, direction) -> tuple[int, int, int, int]:
    """The swing order the gait uses along ``direction`` (:func:`.swing_order.gait_sequence`)."""
    return gait_sequence(params, _unit(direction))


def shortening_for(params: Params, v: np.ndarray) -> int:
    """The shortening k (Δt) the gait uses for the reference ``v``: the smallest k whose stride
    time walks |v| within :func:`stride_bound` (the shortest allowed if none does; memoised)."""
    return _shortening(params, float(v[0]), float(v[1]))


@lru_cache(maxsize=1024)
def _shortening(params: Params, vx: float, vy: float) -> int:
    ks = shortenings(params)
    v = np.array([vx, vy])
    speed = float(np.hypot(vx, vy))
    if len(ks) == 1 or speed == 0.0:
        return 0
    bound = stride_bound(params, sequence_for(params, v), v)
    for k in ks:
        if speed * stride_time(params, k) <= bound + 1e-9:
            return k
    return ks[-1]


def turn_bound(params: Params) -> float:
    """Heading change (rad) one stride may turn under the feet: 2 asin(b / L), b the smallest
    lateral half-range of the front-rear footspan bounds (26) about its centre and L the nominal
    stance length — a pair of feet standing still keeps its body-frame difference inside the
    bounds while the body turns by at most ±asin(b / L) about the heading it was placed for."""
    lo, hi = params.footspan_fb_min[1], params.footspan_fb_max[1]
    b = 0.5 * (hi - lo)
    return 2.0 * math.asin(min(1.0, b / params.stance_length))


def turn_shortening(params: Params, wz: float) -> int:
    """The shortening k (Δt) the gait uses for the yaw rate ``wz`` (rad/s): the smallest k whose
    stride time turns |wz| T within :func:`turn_bound` (the shortest allowed if none does)."""
    if wz == 0.0:
        return 0
    ks = shortenings(params)
    for k in ks:
        if abs(wz) * stride_time(params, k) <= turn_bound(params) + 1e-9:
            return k
    return ks[-1]


def max_speed(params: Params, direction) -> float:
    """The envelope (m/s) along ``direction``: the stride bound over the shortest stride time
    allowed, capped by the box ``v_max`` per axis (memoised per unit direction)."""
    u = _unit(direction)
    return _max_speed(params, float(u[0]), float(u[1]))


@lru_cache(maxsize=1024)
def _max_speed(params: Params, ux: float, uy: float) -> float:
    u = np.array([ux, uy])
    gait = stride_bound(params, sequence_for(params, u), u) / stride_time(
        params, shortenings(params)[-1]
    )
    box = min(params.v_max[ax] / abs(u[ax]) if abs(u[ax]) > _TOL else math.inf for ax in range(2))
    return float(min(gait, box))


def clip_to_envelope(params: Params, v: np.ndarray) -> np.ndarray:
    """``v`` if inside the envelope, else ``v`` scaled down along its direction onto it."""
    v = np.asarray(v, dtype=float)
    speed = float(np.hypot(v[0], v[1]))
    if speed == 0.0:
        return v.copy()
    limit = max_speed(params, v)
    if speed <= limit * (1 + 1e-12):
        return v.copy()
    return v * (limit / speed)
