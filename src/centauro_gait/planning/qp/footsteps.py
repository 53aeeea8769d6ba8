"""Footstep cost (24) with lead, and the regularisation of every predicted foothold.

(24) J_footstep = w_footstep Σ_{k=1..M} Σ_{j stance at k} ‖p_{j,i(k)} - c_k - p̄_j - τ_{k,j} v_ref‖²,
with i(k) the foothold leg j stands on at knot k (0: its current foothold, data; i ≥ 1: the i-th
predicted foothold, a variable), p̄_j the nominal offset of leg j and τ_{k,j} the walking time
from t_k to the mid-stance of that foothold (the lead: a foothold is placed where the CoM will be
at its mid-stance, not where it is now; ``footstep_lead``). The current footholds enter only
when ``footstep_cost_on_fixed`` (DESIGN.md: weighted over fixed feet the cost ties the CoM to
them like a stiff spring).

Foothold regularisation (beyond the report): w_foot_reg ‖p_{j,i} - p_{j,i-1} - T v_ref‖² for every
predicted foothold, one stride ahead of the previous one; with T = 3 s and a 1 s horizon the second
predicted foothold of a leg is usually unused and needs it (DESIGN.md).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import Params
from ..phase import GaitPhase
from .layout import Layout, Maps
from .problem import LsqTerm, lsq_term


@dataclass(frozen=True)
class FootstepRows:
    """Rows of (24) for one gait structure, knot-major over the stance pairs (k, j).

    Attributes:
        mask: (M, 4) bool, a row pair (x, y) for leg j at knot k = 1..M.
        L: (r, 2, n) maps of p_{j,i(k)} - c_k (the foothold part only for predicted footholds).
        col: (M, 4) column of the x coordinate of the foothold used at (k, j), where predicted.
        predicted: (M, 4) bool, that foothold is a variable.
    """

    mask: np.ndarray
    L: np.ndarray
    col: np.ndarray
    predicted: np.ndarray


def foothold_columns(lay: Layout, foothold: np.ndarray) -> np.ndarray:
    """Column of the x coordinate of foothold index ``foothold[..., j]`` of leg j (valid ≥ 1)."""
    return lay.P.start + 2 * (np.arange(4) * lay.M_P + foothold - 1)


def footstep_rows(params: Params, maps: Maps, phase: GaitPhase) -> FootstepRows:
    """The structural rows of (24): which (k, j) carry a row, and their maps."""
    st, fh = phase.stance[1:], phase.foothold[1:]  # (M, 4), knots 1..M
    col = foothold_columns(maps.layout, fh)
    mask = st & ((fh > 0) | params.footstep_cost_on_fixed)
    predicted = mask & (fh > 0)
    mk, mj = np.nonzero(mask)
    L = -maps.X[1:, 0:2][mk]  # (r, 2, n): -c_k
    sel = np.flatnonzero(predicted[mk, mj])
    cols = col[mk[sel], mj[sel]]
    for ax in range(2):
        L[sel, ax, cols + ax] += 1.0
    return FootstepRows(mask=mask, L=L, col=col, predicted=predicted)


def lead_times(phase: GaitPhase) -> np.ndarray:
    """τ (M, 4): walking time from t_k to the mid-stance of leg j's foothold at knot k (0: none)."""
    fh = phase.foothold[1:]
    mid = phase.mid_stance[np.arange(4)[None, :], fh]
    ok = np.isfinite(mid)
    tau = phase.walk_time(phase.times[1:, None], np.where(ok, mid, 0.0))
    return np.where(ok, tau, 0.0)


def footstep_term(
    params: Params,
    maps: Maps,
    phase: GaitPhase,
    rows: FootstepRows | None = None,
    lead: bool = True,
    heading=None,
) -> LsqTerm:
    """(24) as a least-squares term: residual vec(feet)·[i = 0] - p̄_j - τ_{k,j} v_ref.

    ``lead=False`` leaves the velocity part out (R_v = None): the cached strategy adds it per
    phase from :func:`lead_of_rows`. ``heading`` (a turning
    :class:`~centauro_gait.planning.heading.HeadingPlan`, the QP in the frame of knot 0): the
    nominal offset is the one of the heading at the foothold's mid-stance, R(δψ(mid)) p̄_j, and
    the lead walks the reference turned to the mean heading on the way there, R(δψ(t_k + τ/2)).
    """
    rows = footstep_rows(params, maps, phase) if rows is None else rows
    mk, mj = np.nonzero(rows.mask)
    Rf = np.zeros((len(mk), 2, 8))
    fixed = ~rows.predicted[mk, mj]
    for ax in range(2):
        Rf[fixed, ax, 2 * mj[fixed] + ax] = 1.0
    Rv = footstep_lead(params, phase, rows) if lead else None
    r0 = -params.nominal_offsets[mj]
    if heading is not None:
        t0, fh = float(phase.times[0]), phase.foothold[1:]
        mid = phase.mid_stance[mj, fh[mk, mj]]
        r0 = -_turn(params.nominal_offsets[mj], heading.relative(mid - t0, params.dt))
        if Rv is not None:
            tau = lead_of_rows(params, phase, rows)
            th = heading.relative(phase.times[1:][mk] + 0.5 * tau - t0, params.dt)
            Rv = (-tau[:, None, None] * _rotations(th)).reshape(-1, 2)
    return lsq_term("footstep (24)", rows.L, params.w_footstep, Rv=Rv, Rf=Rf, r0=r0)


def _rotations(th: np.ndarray) -> np.ndarray:
    """(n, 2, 2) R(θ) of the angles ``th`` (n,) (rad)."""
    c, s = np.cos(th), np.sin(th)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def _turn(vectors: np.ndarray, th: np.ndarray) -> np.ndarray:
    """(n, 2) R(θ_i) v_i."""
    return np.einsum("nab,nb->na", _rotations(th), vectors)


def lead_of_rows(params: Params, phase: GaitPhase, rows: FootstepRows) -> np.ndarray:
    """τ (r,) of each row pair of (24) (zero without ``footstep_lead``)."""
    mk, mj = np.nonzero(rows.mask)
    return lead_times(phase)[mk, mj] if params.footstep_lead else np.zeros(len(mk))


def footstep_lead(params: Params, phase: GaitPhase, rows: FootstepRows) -> np.ndarray:
    """(2r, 2) velocity part -τ_{k,j} I of the (24) residual."""
    tau = lead_of_rows(params, phase, rows)
    return (-tau[:, None, None] * np.eye(2)[None]).reshape(-1, 2)


def foothold_regularisation(
    params: Params, maps: Maps, phase: GaitPhase | None = None, heading=None
) -> LsqTerm:
    """‖p_{j,i} - p_{j,i-1} - T v_ref‖² for every predicted foothold i = 1..M_P (constant rows).

    With a turning ``heading`` (and its ``phase``) the stride is turned to the heading at the
    foothold's touchdown, T R(δψ(td)) v_ref.
    """
    lay = maps.layout
    M_P, n = lay.M_P, lay.n
    L = np.zeros((4, M_P, 2, n))
    Rf = np.zeros((4, M_P, 2, 8))
    for j in range(4):
        for i in range(1, M_P + 1):
            col = lay.foothold(j, i)
            L[j, i - 1, [0, 1], [col, col + 1]] = 1.0
            if i > 1:
                L[j, i - 1, [0, 1], [col - 2, col - 1]] = -1.0
            else:  # p_{j,0} is the current foothold: data
                Rf[j, 0, [0, 1], [2 * j, 2 * j + 1]] = -1.0
    Rv = np.broadcast_to(-params.T * np.eye(2), (4, M_P, 2, 2))
    if heading is not None and phase is not None:
        td = phase.touchdown - float(phase.times[0])
        Rv = -params.T * _rotations(heading.relative(td.reshape(-1), params.dt)).reshape(
            4, M_P, 2, 2
        )
    return lsq_term("foothold regularisation", L, params.w_foot_reg, Rv=Rv, Rf=Rf)
