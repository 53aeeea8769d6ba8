"""Auxiliary supports of the equivalent bipeds (Section 3.2, eqs. 14-21): rows and centring cost.

Each auxiliary ZMP z_s,k (s ∈ {A, B}, k = 1..M) lies in its equivalent-biped support:

* both legs of the pair stand on their current (fixed) footholds p_a, p_b: the hull of their two
  δp-squares, the centrally symmetric hexagon segment[p_a, p_b] ⊕ square(δp), whose facet
  normals are ±e_x, ±e_y and ±n_⊥ (normal to p_b - p_a): the box rows (e_x, e_y) and one
  hexagon row n_⊥. Linear because p_a, p_b are data;
* otherwise (a predicted foothold, or one leg swinging): the δp-square around the designated
  point t_s,k = (1 - w) p_a + w p_b of the pair (``GaitPhase.weight``), linear in the footholds
  whether they are data or variables (Herdt 2010); the hexagon row is inactive.

Three two-sided rows per (s, k); rows of knots that ``support="hybrid"`` bounds with the exact
point polygon instead (every stance foot known) stay in the structure, inactive. The centring
cost w_zmp_aux Σ ‖z_s,k - t_s,k‖² keeps each auxiliary ZMP near its designated point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..params import Params
from ..phase import GaitPhase
from .footsteps import foothold_columns
from .layout import Maps
from .problem import LsqTerm, lsq_term


@dataclass(frozen=True)
class SupportStructure:
    """The structural part of the auxiliary-support rows of one gait phase.

    Attributes:
        Ls: (2, M, 2, n) maps of z_s,k - (variable part of t_s,k).
        cdat: (2, M, 4) weight of each current foothold in t_s,k (its data part).
        fixed: (2, M) bool, both legs of the pair stand on current footholds (hexagon rows).
        skip: (M,) bool, knot bounded by the point polygon instead (``support="hybrid"``).
    """

    Ls: np.ndarray
    cdat: np.ndarray
    fixed: np.ndarray
    skip: np.ndarray


@dataclass(frozen=True)
class SupportGeometry:
    """What the hexagon rows take from the current feet, per auxiliary system s (m).

    Attributes:
        box_lo, box_hi: (2, 2) corners of the box rows of a fixed pair.
        normal: (2, 2) unit n_⊥ of p_b - p_a (any vector when p_a = p_b).
        n_lo, n_hi: (2,) bounds of the hexagon row (±inf when p_a = p_b).
        half: (2,) δp/2, the half-sides of a foot square.
    """

    half: np.ndarray
    box_lo: np.ndarray
    box_hi: np.ndarray
    normal: np.ndarray
    n_lo: np.ndarray
    n_hi: np.ndarray


def support_structure(params: Params, maps: Maps, phase: GaitPhase) -> SupportStructure:
    """Designated points and row kinds of both auxiliary systems at knots 1..M."""
    M = params.M
    st, fh = phase.stance[1:], phase.foothold[1:]
    col = foothold_columns(maps.layout, fh)
    coef = np.zeros((2, M, 4))
    fixed = np.zeros((2, M), dtype=bool)
    for s, (a, b) in enumerate(phase.pairs):
        w = phase.weight[1:, s]  # 1 while a swings, 0 while b swings (gait.py)
        coef[s, :, a] += 1.0 - w
        coef[s, :, b] += w
        fixed[s] = st[:, a] & st[:, b] & (fh[:, a] == 0) & (fh[:, b] == 0)
    Lt = np.zeros(maps.Zaux.shape)
    vs, vk, vj = np.nonzero((coef != 0.0) & (fh[None] > 0))
    for ax in range(2):
        Lt[vs, vk, ax, col[vk, vj] + ax] += coef[vs, vk, vj]
    skip = np.zeros(M, dtype=bool)
    if params.support == "hybrid":  # the exact polygon where all stance feet are known
        known = phase.stance & (phase.foothold == 0)
        skip = np.all(known == phase.stance, axis=1)[1:]
        fixed &= ~skip[None, :]
    return SupportStructure(
        Ls=maps.Zaux - Lt, cdat=np.where(fh[None] == 0, coef, 0.0), fixed=fixed, skip=skip
    )


def support_geometry(params: Params, pairs, feet: np.ndarray) -> SupportGeometry:
    """Hexagon geometry of each pair's two current footholds (changes at touchdowns only)."""
    half = 0.5 * np.asarray(params.delta_p)
    pairs = np.asarray(pairs)
    pa, pb = feet[pairs[:, 0]], feet[pairs[:, 1]]
    m, d = 0.5 * (pa + pb), pb - pa
    nd = np.linalg.norm(d, axis=1)
    ok = nd > 1e-9
    normal = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.where(ok, nd, 1.0)[:, None]
    h3 = np.abs(normal) @ half
    c3 = (normal * m).sum(axis=1)
    ext = 0.5 * np.abs(d) + half
    return SupportGeometry(
        half=half,
        box_lo=m - ext,
        box_hi=m + ext,
        normal=normal,
        n_lo=np.where(ok, c3 - h3, -np.inf),
        n_hi=np.where(ok, c3 + h3, np.inf),
    )


def box_bounds(
    params: Params,
    system: np.ndarray,
    fixed: np.ndarray,
    cdat: np.ndarray,
    geom: SupportGeometry,
    feet: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """(lo, hi) (r, 2) of the box rows of the supports (system s, fixed flag (r,) or (r, 1),
    cdat (r, 4))."""
    ct = cdat @ feet  # data part of the designated point
    fixed = fixed if np.ndim(fixed) == 2 else np.asarray(fixed)[:, None]
    lo = np.where(fixed, geom.box_lo[system], ct - geom.half)
    hi = np.where(fixed, geom.box_hi[system], ct + geom.half)
    return lo, hi


def centring_term(params: Params, sup: SupportStructure) -> LsqTerm:
    """w_zmp_aux Σ_{s,k} ‖z_s,k - t_s,k‖²: rows Ls, residual -(data part of t_s,k)."""
    M = params.M
    Rf = -np.einsum("skj,ab->skajb", sup.cdat, np.eye(2)).reshape(2 * M * 2, 8)
    return lsq_term("auxiliary centring", sup.Ls, params.w_zmp_aux, Rf=Rf)


def support_matrix(
    params: Params, phase: GaitPhase, sup: SupportStructure, feet: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows (2, M, 3, n) and bounds (2, M, 3) of both systems in the structural layout."""
    M, n = params.M, sup.Ls.shape[-1]
    geom = support_geometry(params, phase.pairs, feet)
    C = np.zeros((2, M, 3, n))
    lo = np.full((2, M, 3), -np.inf)
    hi = np.full((2, M, 3), np.inf)
    use = ~sup.skip
    s, k = np.nonzero(np.broadcast_to(use, (2, M)))
    C[s, k, :2] = sup.Ls[s, k]
    lo[s, k, :2], hi[s, k, :2] = box_bounds(params, s, sup.fixed[s, k], sup.cdat[s, k], geom, feet)
    hs, hk = np.nonzero(sup.fixed & np.isfinite(geom.n_lo)[:, None])
    C[hs, hk, 2] = np.einsum("ra,ran->rn", geom.normal[hs], sup.Ls[hs, hk])
    lo[hs, hk, 2], hi[hs, hk, 2] = geom.n_lo[hs], geom.n_hi[hs]
    return C, lo, hi
