"""The turning terms of the cached strategy: what a heading plan changes in a cached structure.

With a turning :class:`~centauro_gait.planning.heading.HeadingPlan` the reference build
(:func:`~centauro_gait.planning.qp.build.build_qp` with ``heading``) keeps every row of ``H``
and turns only data:

* the residuals of the tracking (23) and terminal terms, R(ψ_k - ψ_0) v_ref
  (:func:`~centauro_gait.planning.qp.tracking.velocity_tracking`);
* the footstep term (24): nominal offsets R(δψ(mid)) p̄_j and lead τ R(δψ(t_k + τ/2)) v_ref, and
  the strides T R(δψ(td)) v_ref of the regularisation
  (:mod:`~centauro_gait.planning.qp.footsteps`);
* the footspan rows (26), written at the headings δψ(a), δψ(b) at both ends of each co-stance
  (:func:`~centauro_gait.planning.qp.footspan.turned_footspan_rows`).

Everything but δψ is a function of the phase's *relative* times, the same for every phase of one
phase-cache template, so :func:`turn_times` gathers those times once per (structure, template)
and an iteration evaluates the heading plan at all of them in one interpolation. The gradient
is then one product of the turned residual data with the structure's reduced weighted rows
(:func:`turn_map`, made once per structure, :func:`turned_residuals`), and the
footspan rows rotations of the structure's reduced x and y rows (:func:`turn_footspan`: a
rotation combines rows, the reduction of :mod:`.reduction` acts on columns, so the two commute).
Same QP as the reference (``tests/planning/test_turning_mpc.py``).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ...legs import FOOTSPAN_PAIRS
from ..params import Params
from ..phase import GaitPhase
from ..qp.footspan import foothold_intervals
from ..qp.footsteps import footstep_rows, footstep_term, lead_times
from .reduction import left_mul_t
from .structure import Structure, StructureCache


@dataclass(frozen=True)
class TurnTimes:
    """Relative times (s after knot 0) where the turning terms of one phase template read the
    heading, concatenated in ``tau`` and split by ``parts``.

    Attributes:
        tau: [touchdowns of the predicted footholds (4 M_P), mid-stances of the (24) rows (r),
            lead midpoints t_k + τ/2 of those rows (r), footspan co-stance starts a and ends b
            (2 × n_fs/2)]; nan where the reference keeps the heading of knot 0.
        parts: the split indices of ``tau``.
        lead: (r,) τ of the (24) rows (s).
        nominal: (r, 2) p̄_j of the (24) rows (m).
    """

    tau: np.ndarray
    parts: tuple[int, ...]
    lead: np.ndarray
    nominal: np.ndarray


def footspan_times(params: Params, phase: GaitPhase, n_pairs: int) -> np.ndarray:
    """(2, n_pairs) a - t0, b - t0 of every footspan row pair: the co-stance [a, b] of the
    pair's footholds from now on, as ``turned_footspan_rows`` reads them (nan for a pair of two
    current footholds, data only, and unused combinations: the heading of knot 0)."""
    M_P, t0 = params.M_P, float(phase.times[0])
    start, end = foothold_intervals(phase, params.beta * params.T)
    out = np.full((2, n_pairs), np.nan)
    for pidx, (i, j) in enumerate(FOOTSPAN_PAIRS):
        for slot, (ci, cj) in enumerate(phase.footspan_combos[pidx]):
            if ci == 0 and cj == 0:
                continue
            a = max(start[i, ci], start[j, cj], t0)
            out[:, 2 * M_P * pidx + slot] = (a - t0, max(min(end[i, ci], end[j, cj]), a) - t0)
    return out


def turn_times(sc: StructureCache, st: Structure, phase: GaitPhase) -> TurnTimes:
    """The :class:`TurnTimes` of ``phase`` on structure ``st``."""
    p, t0 = sc.params, float(phase.times[0])
    mk, mj = np.nonzero(st.fs_mask)
    mid = phase.mid_stance[mj, phase.foothold[1:][mk, mj]] - t0
    lead = lead_times(phase)[mk, mj] if p.footstep_lead else np.zeros(len(mk))
    parts = [
        (phase.touchdown - t0).reshape(-1),
        mid,
        phase.times[1:][mk] + 0.5 * lead - t0,
        *footspan_times(p, phase, sc.n_fs // 2),
    ]
    split = tuple(np.cumsum([len(a) for a in parts])[:-1].tolist())
    return TurnTimes(np.concatenate(parts), split, lead, p.nominal_offsets[mj])


def turn_rows(sc: StructureCache, st: Structure, phase: GaitPhase) -> np.ndarray:
    """B (n, Q): the velocity and constant part of g with a heading is g_t = B q, with q the
    turned residual data of :func:`turned_residuals` — [s_k R(ψ_k - ψ_0) v_ref, k = 1..M (2M);
    s_M R(ψ_M - ψ_0) v_ref (2); R(δψ(td)) v_ref per predicted foothold (8 M_P); the footstep
    residual -R(δψ(mid)) p̄_j - τ R(δψ(t_k + τ/2)) v_ref per (24) row pair (2r)] — and the
    weighted rows -W L of tracking (23), terminal, -T W L of the regularisation, W L of (24)."""
    fs = footstep_term(sc.params, sc.maps, phase, footstep_rows(sc.params, sc.maps, phase), False)
    return np.concatenate([-sc.WL_track, -sc.WL_term, -sc.params.T * sc.WL_reg, fs.WL], axis=0).T


def turn_map(sc: StructureCache, st: Structure, phase: GaitPhase) -> np.ndarray:
    """(n, Q) [R⁻ᵀ Nᵀ B; V₀ᵀ B] of :func:`turn_rows` (the least-distance form of
    :mod:`.reduction`): the reduced gradient of a turning iteration is one product with q."""
    B, ns, nz = turn_rows(sc, st, phase), sc.ns, sc.n - 6
    out = np.empty_like(B)
    out[:nz] = left_mul_t(st.Rinv, ns.rows_n(B.T).T)
    out[nz:] = ns.rows_v0(B.T).T
    return out


def turned_residuals(
    sc: StructureCache, phase: GaitPhase, heading, v_ref, times: TurnTimes
) -> tuple[np.ndarray, np.ndarray]:
    """(q (Q,) of :func:`turn_rows`, footspan angles (2, n_fs/2)) of a turning ``heading``."""
    th = heading.relative(times.tau, sc.params.dt)
    n_td, n_mid, n_lead = times.parts[0], times.parts[1], times.parts[2]
    M = sc.M
    ang = np.concatenate([heading.psi[1:] - heading.psi[0], th[:n_lead]])
    c, s = np.cos(ang), np.sin(ang)
    rv = np.empty((len(ang), 2))
    rv[:, 0] = c * v_ref[0] - s * v_ref[1]
    rv[:, 1] = s * v_ref[0] + c * v_ref[1]
    walk = phase.walking[1:].astype(float)
    r = len(times.lead)
    q = np.empty(2 * M + 2 + 2 * n_td + 2 * r)
    q[: 2 * M] = (walk[:, None] * rv[:M]).reshape(-1)
    q[2 * M : 2 * M + 2] = walk[-1] * rv[M - 1]
    o = 2 * M + 2
    q[o : o + 2 * n_td] = rv[M : M + n_td].reshape(-1)
    o += 2 * n_td
    cm, sm = c[M + n_td : M + n_mid][:, None], s[M + n_td : M + n_mid][:, None]
    p = times.nominal
    e = np.empty((r, 2))
    e[:, 0] = -(cm[:, 0] * p[:, 0] - sm[:, 0] * p[:, 1])
    e[:, 1] = -(sm[:, 0] * p[:, 0] + cm[:, 0] * p[:, 1])
    e -= times.lead[:, None] * rv[M + n_mid :]
    q[o:] = e.reshape(-1)
    return q, th[n_lead:].reshape(2, -1)


def turn_footspan(st: Structure, angles: np.ndarray, feet: np.ndarray, Mz, Mb, lo, hi) -> None:
    """The footspan rows (26) of ``st`` at the two headings ``angles`` (2, n_fs/2) of
    ``turned_footspan_rows`` — x' = c x + s y, y' = -s x + c y of each row pair, i.e.
    R(δψ)ᵀ (p_i - p_j) — written into the solver's buffers: the first copy over the straight
    rows (from the structure's static reduced rows), the second after the point-contact rows;
    their bounds lo - R(δψ)ᵀ F feet, hi - R(δψ)ᵀ F feet."""
    fs, rows = st.footspan, st.fsp_rows
    src = st.turns.get("footspan")
    if src is None:  # [Mz | Mb] of each row pair (P, 2, columns) and each pair's angle index
        Z = np.concatenate([st.Mz_static[rows], st.Mb_static[rows]], axis=1)
        src = st.turns["footspan"] = (Z.reshape(-1, 2, Z.shape[1]), st.fsp_act[0::2] // 2)
    Z, pair = src
    P, nz = len(pair), Mz.shape[1]
    c, s = np.cos(angles[:, pair]), np.sin(angles[:, pair])  # (copy, pair)
    Rt = np.empty((2, P, 2, 2))  # R(δψ)ᵀ per copy and pair
    Rt[..., 0, 0], Rt[..., 0, 1], Rt[..., 1, 0], Rt[..., 1, 1] = c, s, -s, c
    # rows in the footspan block's order (no -1: P = 0, a turn without footspan rows)
    T = np.matmul(Rt, Z).reshape(2, 2 * P, Z.shape[-1])
    off = (fs.F @ np.reshape(feet, 8)).reshape(P, 2, 1)
    turned = np.matmul(Rt, off).reshape(2, 2 * P)
    for copy, r in enumerate((rows, slice(st.n_rows, st.n_turn))):
        Mz[r], Mb[r] = T[copy, :, :nz], T[copy, :, nz:]
        lo[r], hi[r] = fs.lo - turned[copy], fs.hi - turned[copy]
