"""Per gait structure, the reduced rows and cost maps of the cached strategy.

Everything here comes from the family functions of :mod:`centauro_gait.planning.qp` (the same
ones :func:`~centauro_gait.planning.qp.build.build_qp` assembles): this module only arranges
their rows for DAQP and transforms them once per structure into the least-distance variables of
:mod:`.reduction`.

**What depends on what.** ``H`` depends on the gait *structure* only: which foothold each stance
foot uses at each knot (footstep rows (24)), the designation weights and foothold indices of the
auxiliary targets (centring); the other cost rows are constant. ``x0`` enters ``b`` only;
``v_ref``, the walking flags, the lead times and the current feet enter ``g`` only, through the
gradient map G (g = G [v_ref; feet; 1]). ``C`` is structural except the rows whose normals come
from the current feet (hexagon rows n_⊥ and point-contact half-planes).
"""

from __future__ import annotations

from collections import OrderedDict
from dataclasses import dataclass

import numpy as np

from ..params import Params
from ..phase import GaitPhase
from ..qp.build import constant_terms
from ..qp.consistency import consistency
from ..qp.footspan import FootspanRows, footspan_rows, n_footspan_rows
from ..qp.footsteps import (
    FootstepRows,
    foothold_regularisation,
    footstep_rows,
    footstep_term,
    lead_of_rows,
)
from ..qp.layout import Maps
from ..qp.point_polygon import point_sets
from ..qp.problem import N_DATA, LsqTerm
from ..qp.support import centring_term, support_structure
from ..qp.tracking import terminal_capturability, velocity_tracking
from .reduction import nullspace_reduction

#: Constraint family codes of the rows handed to DAQP.
FAMILY_CODES = ("zmp_A", "zmp_B", "zmp_point", "footspan")


@dataclass
class Structure:
    """Everything of one gait structure that does not change between iterations.

    The QP is solved in the reduced variables z (n - 6): v = K (z - w_z) + V_b b. Rows handed to
    DAQP, in this order (rows that carry no constraint are left out): the box rows (e_x, e_y)
    of the auxiliary supports in use, the footspan rows in use, the hexagon rows n_⊥ of the
    fixed pairs, the half-planes of each point-contact polygon in use (edge-major over its
    points). ``row_id`` gives each its index in the structural layout of ``build_qp``.

    Attributes:
        S, Hb: ``[K | V_b]`` and V_bᵀ H V_b (:func:`.reduction.nullspace_reduction`).
        pairs: (2, 2) legs of the auxiliary pairs (partition in use).
        footsteps: the (24) rows the lead part of G comes from; footspan: the rows of (26)
            in use.
        WL_fs: (2, n, r) weighted footstep rows per axis (for the lead part of G, per phase).
        G_feet, g_nom: (n, 8), (n,) the feet and constant columns of G.
        sup_s, sup_fixed, sup_cdat: system, fixed flag and current-feet weights of the supports
            in use (box rows).
        Mz, Mb: (m_r, n-6), (m_r, 6) rows C K and C V_b (static ones filled here, the
            feet-dependent ones per iteration); lo, hi: (m_r,) bound buffers.
        fsp_rows: rows of the footspan block.
        hex_rows, hex_s, hex_Z, hex_B: hexagon rows, their system and (Ls K, Ls V_b) maps.
        pt_groups: per polygon (first row, leg bitmask, edges, points, Z K (2, P(n-6)),
            Z V_b (2, P 6)); pt_uniq: the bitmasks.
        row_id, family, warm_src: structural index, family code and the structural index one
            knot later (shifted warm start) of every row.
    """

    S: np.ndarray
    Hb: np.ndarray
    pairs: np.ndarray
    footsteps: FootstepRows
    footspan: FootspanRows
    WL_fs: np.ndarray
    G_feet: np.ndarray
    g_nom: np.ndarray
    sup_s: np.ndarray
    sup_fixed: np.ndarray
    sup_cdat: np.ndarray
    Mz: np.ndarray
    Mb: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    fsp_rows: slice
    hex_rows: slice
    hex_s: np.ndarray
    hex_Z: np.ndarray
    hex_B: np.ndarray
    pt_groups: tuple
    pt_uniq: tuple[int, ...]
    row_id: np.ndarray
    family: np.ndarray
    warm_src: np.ndarray


class StructureCache:
    """Structures of the gait phases met so far (least recently used dropped).

    Args:
        params: Planner parameters.
        maps: Constant prediction maps.
        cache_size: Structures kept (~0.3 MB each; a stride of steady walking uses T/Δt = 60).
    """

    def __init__(self, params: Params, maps: Maps, cache_size: int = 128):
        self.params, self.maps, self.cache_size = params, maps, cache_size
        lay = maps.layout
        M, n = params.M, lay.n
        self.M, self.n = M, n
        ones = np.ones(M + 1)
        track = velocity_tracking(params, maps, ones)
        term = terminal_capturability(params, maps, ones)
        reg = foothold_regularisation(params, maps)
        H = np.zeros((n, n))
        for t in (track, *constant_terms(params, maps), term, reg):
            H += t.hessian()
        self.H_const = 0.5 * (H + H.T)
        # velocity columns of G: -Σ_k s_k (W L)_k per axis, as one product (2, n, M) @ (M,)
        self.WL_vel = np.ascontiguousarray(track.WL.reshape(M, 2, n).transpose(1, 2, 0))
        self.WL_term = term.WL
        G_reg = reg.gradient_map()
        self.G_reg_v, self.G_reg_feet = G_reg[:, 0:2], G_reg[:, 2:10]
        self.A, _ = consistency(params, lay, np.zeros(6))
        self.point = params.support in ("point", "hybrid")
        self.n_sup, self.n_pt = 3 * M, (16 * M if self.point else 0)
        fam, r = {}, 0
        for name, size in (("zmp_A", self.n_sup), ("zmp_B", self.n_sup)):
            fam[name] = slice(r, r + size)
            r += size
        if self.point:
            fam["zmp_point"] = slice(r, r + self.n_pt)
            r += self.n_pt
        fam["footspan"] = slice(r, r + n_footspan_rows(params.M_P))
        self.families, self.m = fam, r + n_footspan_rows(params.M_P)
        # structural row index one knot later (warm start): support and point rows move by one
        # knot (the last knot keeps its own), footspan rows stay
        shift = np.arange(self.m)
        ks = np.minimum(np.arange(M) + 1, M - 1)
        for name, per in (("zmp_A", 3), ("zmp_B", 3), ("zmp_point", 16)):
            if name in fam:
                blk = shift[fam[name]].reshape(M, per)
                blk[:] = fam[name].start + per * ks[:, None] + np.arange(per)[None, :]
        self._shift_src = shift
        self._cache: OrderedDict[tuple, Structure] = OrderedDict()
        self._fsp: dict[tuple, FootspanRows] = {}
        self.hits = self.misses = 0

    def get(self, phase: GaitPhase, key: tuple) -> tuple[Structure, bool]:
        """(structure of ``phase``, cache hit); ``key``: :func:`..phase_cache.structure_key`."""
        st = self._cache.get(key)
        if st is not None:
            self._cache.move_to_end(key)
            self.hits += 1
            return st, True
        self.misses += 1
        st = self.build(phase)
        self._cache[key] = st
        if len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        return st, False

    def footspan(self, combos: tuple) -> FootspanRows:
        fs = self._fsp.get(combos)
        if fs is None:
            fs = self._fsp[combos] = footspan_rows(self.params, self.maps.layout, combos)
        return fs

    def hessian(self, fs_term: LsqTerm, cen_term: LsqTerm) -> np.ndarray:
        """H of a structure: the constant terms + the footstep (24) and centring rows."""
        Lw = np.concatenate(
            [np.sqrt(t.w)[:, None] * t.L for t in (fs_term, cen_term)]
        )  # numpy uses a symmetric rank-k update for aᵀa: exactly symmetric
        return Lw.T @ Lw + self.H_const

    def gradient_map(self, st: Structure, phase: GaitPhase) -> np.ndarray:
        """G (n, 11) with g = G [v_ref; vec(feet); 1] for this phase and structure.

        The velocity columns depend on the phase only through its walking flags and lead times
        (the same for every phase of one phase-cache template); the others are the structure's.
        """
        G = np.empty((self.n, N_DATA))
        walk = phase.walking[1:].astype(float)
        Gv = -(self.WL_vel @ walk).T
        Gv -= float(phase.walking[-1]) * self.WL_term.T
        Gv += self.G_reg_v
        if self.params.footstep_lead and st.WL_fs.shape[-1]:  # R_v = -τ I of (24)
            Gv -= (st.WL_fs @ lead_of_rows(self.params, phase, st.footsteps)).T
        G[:, 0:2] = Gv
        G[:, 2:10] = st.G_feet
        G[:, 10] = st.g_nom
        return G

    def hessian_of(self, phase: GaitPhase) -> np.ndarray:
        """H of the structure of ``phase`` (for inspection)."""
        p, maps = self.params, self.maps
        sup = support_structure(p, maps, phase)
        return self.hessian(footstep_term(p, maps, phase), centring_term(p, sup))

    def build(self, phase: GaitPhase) -> Structure:
        """The structure of ``phase``: families, Hessian, reduction and the reduced rows."""
        p, maps = self.params, self.maps
        fs_rows = footstep_rows(p, maps, phase)
        sup = support_structure(p, maps, phase)
        fsp = self.footspan(phase.footspan_combos)
        sets = point_sets(p, phase) if self.point else np.zeros((self.M, 4), dtype=np.int64)
        fs_term = footstep_term(p, maps, phase, fs_rows, lead=False)
        cen_term = centring_term(p, sup)
        S, Hb = nullspace_reduction(self.hessian(fs_term, cen_term), self.A)
        G_fs, G_cen = fs_term.gradient_map(), cen_term.gradient_map()
        return self._rows(phase, S, Hb, fs_rows, sup, fsp, sets, fs_term, G_fs, G_cen)

    def _rows(self, phase, S, Hb, fs_rows, sup, fsp, sets, fs_term, G_fs, G_cen) -> Structure:
        """The rows in use, in DAQP order, transformed by S in one product."""
        M, n, nz, fam = self.M, self.n, self.n - 6, self.families
        sup_s, sup_k = np.nonzero(~sup.skip[None, :].repeat(2, axis=0))
        act = np.flatnonzero(fsp.active)
        hs, hk = np.nonzero(sup.fixed)
        pt_idx = np.flatnonzero(sets.ravel()) if self.point else np.zeros(0, dtype=int)
        masks = sets.ravel()[pt_idx]
        uniq = sorted(set(masks.tolist()))
        groups_idx = [pt_idx[masks == u] for u in uniq]  # points per polygon
        Zp = self.maps.Zpoints.reshape(4 * M, 2, n)
        src = np.concatenate(
            [sup.Ls[sup_s, sup_k].reshape(-1, n), fsp.C[act], sup.Ls[hs, hk].reshape(-1, n)]
            + [Zp[g].reshape(-1, n) for g in groups_idx]
        )
        T = src @ S
        n_static = 2 * len(sup_s) + len(act)
        r = n_static + 2 * len(hs)
        hex_T = T[n_static:r].reshape(len(hs), 2, n)
        pt_groups, pt_ids, rows_out = [], [], r - len(hs)
        for g, u in zip(groups_idx, uniq, strict=True):
            ne = bin(int(u)).count("1")
            if ne < 3:
                raise RuntimeError("internal: a point-contact polygon of fewer than 3 feet")
            P = len(g)
            Tg = T[r : r + 2 * P].reshape(P, 2, n).transpose(1, 0, 2)  # (2, P, n)
            r += 2 * P
            TZ = np.ascontiguousarray(Tg[..., :nz]).reshape(2, P * nz)
            TB = np.ascontiguousarray(Tg[..., nz:]).reshape(2, P * 6)
            pt_groups.append((rows_out, int(u), ne, P, TZ, TB))
            rows_out += ne * P
            pt_ids.append(
                (fam["zmp_point"].start + 4 * g[None, :] + np.arange(ne)[:, None]).ravel()
            )
        Mz, Mb = np.empty((rows_out, nz)), np.empty((rows_out, 6))  # feet rows: per iteration
        Mz[:n_static], Mb[:n_static] = T[:n_static, :nz], T[:n_static, nz:]
        # structural ids: support rows s*3M + 3k + r, points base + 4 (4k + q) + e
        sup_id = (sup_s[:, None] * 3 * M + 3 * sup_k[:, None] + np.arange(2)[None, :]).ravel()
        ids = [sup_id, fam["footspan"].start + act, hs * 3 * M + 3 * hk + 2] + pt_ids
        codes = [np.repeat(sup_s, 2), np.full(len(act), 3), hs.astype(np.int64)]
        codes += [np.full(len(i), 2) for i in pt_ids]
        row_id = np.concatenate(ids).astype(np.int64)
        return Structure(
            S=S,
            Hb=Hb,
            pairs=np.array(phase.pairs),
            footsteps=fs_rows,
            footspan=fsp.subset(act),
            WL_fs=np.ascontiguousarray(fs_term.WL.reshape(-1, 2, self.n).transpose(1, 2, 0)),
            G_feet=G_fs[:, 2:10] + G_cen[:, 2:10] + self.G_reg_feet,
            g_nom=G_fs[:, 10],
            sup_s=sup_s,
            sup_fixed=sup.fixed[sup_s, sup_k][:, None],
            sup_cdat=sup.cdat[sup_s, sup_k],
            Mz=Mz,
            Mb=Mb,
            lo=np.full(rows_out, -np.inf),
            hi=np.full(rows_out, np.inf),
            fsp_rows=slice(2 * len(sup_s), n_static),
            hex_rows=slice(n_static, n_static + len(hs)),
            hex_s=hs,
            hex_Z=np.ascontiguousarray(hex_T[..., :nz]),
            hex_B=np.ascontiguousarray(hex_T[..., nz:]),
            pt_groups=tuple(pt_groups),
            pt_uniq=tuple(int(u) for u in uniq),
            row_id=row_id,
            family=np.concatenate(codes).astype(np.int64),
            warm_src=self._shift_src[row_id],
        )
