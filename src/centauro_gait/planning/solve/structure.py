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

**Turning.** A turning heading plan (:mod:`..heading`) changes no row of ``H``: it enters the
residuals of the tracking (23), terminal, footstep (24) and regularisation terms (the gradient,
:func:`.turning.turned_gradient`, from the structure's rows and the rotations) and the
footspan rows (26), which are written at two headings (``turned_footspan_rows``): those are
row combinations of the x and y rows of (26), so the solver turns their reduced form (the
structure's static rows) per iteration; the second copy of the footspan rows goes after the
point-contact rows (structural ids after the straight layout's, as in ``build_qp``).
"""

# Over the ~450-line guide (~525 lines): a gait structure and its cache (LRU, the speculated
# store and what it drops, the footspan memo) share the build; splitting them would pass the
# build's buffers between modules.

from __future__ import annotations

import dataclasses
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from ...exceptions import ParameterError
from ..params import Params
from ..phase import GaitPhase
from ..qp.build import constant_terms
from ..qp.consistency import consistency
from ..qp.footspan import FootspanRows, footspan_rows, n_footspan_rows
from ..qp.footsteps import (
    foothold_regularisation,
    footstep_rows,
    footstep_term,
    lead_times,
)
from ..qp.layout import Maps
from ..qp.point_polygon import point_sets
from ..qp.problem import N_DATA, LsqTerm
from ..qp.support import centring_term, support_structure
from ..qp.tracking import terminal_capturability, velocity_tracking
from .reduction import Nullspace, cholesky_inverse, left_mul_t, right_mul

#: Structures kept for the command classes of the next step (:meth:`StructureCache.speculate`;
#: ``speculation.turn_classes`` lists more classes than this while turning, and the CPU budget
#: of the speculation, not this bound, limits how many one period builds: 4-7 at 15 ms).
SPECULATED_KEPT = 52
#: Constraint family codes of the rows handed to DAQP.
FAMILY_CODES = ("zmp_A", "zmp_B", "zmp_point", "footspan")


@dataclass
class Structure:
    """Everything of one gait structure that does not change between iterations.

    The QP is solved in the reduced variables z (n - 6) of :mod:`.reduction`:
    v = N R⁻¹ (z - w) + V₀ b with w = W_g [v_ref; feet; 1] + W_b b. Rows handed to DAQP, in
    this order (rows that carry no constraint are left out): the box rows (e_x, e_y) of the
    auxiliary supports in use, the footspan rows in use, the hexagon rows n_⊥ of the fixed
    pairs, the half-planes of each point-contact polygon in use (edge-major over its points).
    ``row_id`` gives each its index in the structural layout of ``build_qp``.

    Attributes:
        Rinv: (n-6, n-6) inverse of the upper Cholesky factor R of Nᵀ H N (Fortran order).
        Hb, Wb: V₀ᵀ H V₀ (6, 6) and R⁻ᵀ Nᵀ H V₀ (n-6, 6), the b-parts of the objective and of w.
        pairs: (2, 2) legs of the auxiliary pairs (partition in use).
        fs_mask, fs_k, fs_pred, fs_col: the (24) rows the lead part of G comes from (mask
            (M, 4), knot index of each row pair, the pairs on a predicted foothold and its x
            column); footspan: the rows of (26) in use.
        G_feet, g_nom: (n, 8), (n,) the feet and constant columns of G.
        sup_s, sup_fixed, sup_cdat: system, fixed flag and current-feet weights of the supports
            in use (box rows).
        rows_z, rows_b: (m_t, n-6), (m_t, 6) every reduced source row C N R⁻¹, C V₀ (boxes,
            footspan, then per polygon the x and the y rows of its points): the arrays that
            the following views share.
        Mz_static, Mb_static: (m_s, n-6), (m_s, 6) rows C N R⁻¹ and C V₀ of the static rows
            (boxes, footspan); the feet-dependent rows after them are written per iteration
            into the solver's buffers (:class:`.cached.CachedQPSolver`, with every bound);
            n_rows: m_r, all rows.
        fsp_rows: rows of the footspan block.
        hex_rows, hex_s, hex_Z, hex_B: hexagon rows, their system and (Ls N R⁻¹, Ls V₀) maps
            (views of the first box rows: the boxes of fixed pairs come first).
        pt_groups: per polygon (first row, leg bitmask, edges, points, (Z N R⁻¹) (2, P(n-6)),
            (Z V₀) (2, P 6)); pt_uniq: the bitmasks; pt_points: per polygon the flat indices
            4 (k - 1) + q of its points in the (M, 4) layout of (12) (where the ZMP model's
            shift, :func:`~centauro_gait.planning.multibody.polygon_shift`, is read).
        row_id, family, warm_src: structural index, family code and the structural index one
            knot later (shifted warm start) of every row, the turning copy of the footspan rows
            at the end (n_turn rows).
        fsp_act: the structural rows of (26) in use (x, y pairs); n_turn: m_r plus the
            turning copy of the footspan rows.
        templates: the solver's memo of the reduced gradient map per phase-cache template;
            turns: the same for the times of the turning terms (:class:`.turning.TurnTimes`);
            turn_map: the reduced map of the turning residuals (:func:`.turning.turn_map`),
            made at the structure's first turning iteration.
    """

    Rinv: np.ndarray
    Hb: np.ndarray
    Wb: np.ndarray
    pairs: np.ndarray
    fs_mask: np.ndarray
    fs_k: np.ndarray
    fs_pred: np.ndarray
    fs_col: np.ndarray
    footspan: FootspanRows
    G_feet: np.ndarray
    g_nom: np.ndarray
    sup_s: np.ndarray
    sup_fixed: np.ndarray
    sup_cdat: np.ndarray
    rows_z: np.ndarray
    rows_b: np.ndarray
    Mz_static: np.ndarray
    Mb_static: np.ndarray
    n_rows: int
    fsp_rows: slice
    hex_rows: slice
    hex_s: np.ndarray
    hex_Z: np.ndarray
    hex_B: np.ndarray
    pt_groups: tuple
    pt_uniq: tuple[int, ...]
    pt_points: tuple
    row_id: np.ndarray
    family: np.ndarray
    warm_src: np.ndarray
    fsp_act: np.ndarray
    n_turn: int
    templates: dict = field(default_factory=dict)
    turns: dict = field(default_factory=dict)
    turn_map: np.ndarray | None = None


def default_cache_size(params: Params) -> int:
    """Structures kept per solver by default: 1.6 strides of steady walking, at least 64.

    A steady stride meets T/Δt structures (60 with Table 1), once each, in a cycle: an LRU
    smaller than the cycle would miss on every iteration, so the limit leaves room for one
    stride and the transitions around it (96 with Table 1, ~0.26 MB each at M = 20).
    """
    return max(64, round(1.6 * params.T / params.dt))


def array_bytes(objs: list) -> int:
    """Bytes of the distinct numpy arrays reachable from ``objs`` through dataclass fields,
    tuples, lists and dict values (a view counts as its base, which may be shared with other
    holders; ``walk.budget``'s probe counts owned arrays only, for its memory model)."""
    bases: dict[int, int] = {}
    seen: set[int] = set()
    stack = list(objs)
    while stack:
        o = stack.pop()
        if isinstance(o, np.ndarray):
            while isinstance(o.base, np.ndarray):
                o = o.base
            bases[id(o)] = o.nbytes
        elif id(o) not in seen:
            seen.add(id(o))
            if dataclasses.is_dataclass(o) and not isinstance(o, type):
                stack += [getattr(o, f.name) for f in dataclasses.fields(o)]
            elif isinstance(o, dict):
                stack += list(o.values())
            elif isinstance(o, (list, tuple)):
                stack += list(o)
    return sum(bases.values())


class StructureCache:
    """Structures of the gait phases met so far (least recently used dropped).

    Args:
        params: Planner parameters.
        maps: Constant prediction maps.
        cache_size: Structures kept (:func:`default_cache_size` when ``None``).
    """

    def __init__(self, params: Params, maps: Maps, cache_size: int | None = None):
        if cache_size is None:
            cache_size = default_cache_size(params)
        if (
            isinstance(cache_size, bool)
            or not isinstance(cache_size, (int, np.integer))
            or cache_size < 1
        ):
            raise ParameterError(f"cache_size must be an integer >= 1, got {cache_size!r}")
        self.params, self.maps, self.cache_size = params, maps, int(cache_size)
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
        self.WL_track, self.WL_reg = track.WL, reg.WL  # (2M, n), (8 M_P, n): turning rows
        self.A, _ = consistency(params, lay, np.zeros(6))
        self.ns = Nullspace.of(params.alpha)
        Zp = maps.Zpoints.reshape(4 * M, 2, n)  # point (k, q) of (12): x and y rows
        self.Zp_n = np.stack([self.ns.rows_n(Zp[:, ax]) for ax in range(2)])  # (2, 4M, n-6)
        self.Zp_v0 = np.stack([self.ns.rows_v0(Zp[:, ax]) for ax in range(2)])  # (2, 4M, 6)
        self.X_com = np.ascontiguousarray(maps.X[1:, 0:2].reshape(M, 2 * n))  # c_k, knots 1..M
        self.point = params.support in ("point", "hybrid")
        self.n_sup, self.n_pt = 3 * M, (16 * M if self.point else 0)
        fam, r = {}, 0
        for name, size in (("zmp_A", self.n_sup), ("zmp_B", self.n_sup)):
            fam[name] = slice(r, r + size)
            r += size
        if self.point:
            fam["zmp_point"] = slice(r, r + self.n_pt)
            r += self.n_pt
        self.n_fs = n_footspan_rows(params.M_P)
        fam["footspan"] = slice(r, r + self.n_fs)
        self.families, self.m = fam, r + self.n_fs
        self.m_turn = self.m + self.n_fs  # build_qp's rows with a turning heading
        # structural row index one knot later (warm start): support and point rows move by one
        # knot (the last knot keeps its own), footspan rows stay
        shift = np.arange(self.m)
        ks = np.minimum(np.arange(M) + 1, M - 1)
        for name, per in (("zmp_A", 3), ("zmp_B", 3), ("zmp_point", 16)):
            if name in fam:
                blk = shift[fam[name]].reshape(M, per)
                blk[:] = fam[name].start + per * ks[:, None] + np.arange(per)[None, :]
        self._shift_src = np.concatenate([shift, self.m + np.arange(self.n_fs)])
        self._cache: OrderedDict[tuple, Structure] = OrderedDict()
        #: structures built for command classes the next step may meet (:meth:`speculate`),
        #: apart from the LRU so that they never push out the walk's own; a step that meets
        #: one moves it into the LRU
        self._spec: OrderedDict[tuple, Structure] = OrderedDict()
        self.spec_size = SPECULATED_KEPT
        #: (key, template) of the gradient maps :meth:`speculate`'s caller memoised on
        #: structures of the LRU (:meth:`note_speculated_template`), and those a step or the
        #: held command's prefetch used since the last :meth:`drop_speculated` (:meth:`meet`):
        #: the unused ones are dropped with the store
        self._spec_tpl: list[tuple] = []
        self._met: set = set()
        #: per footspan combination, its rows of (26) in use and those rows (read-only, shared
        #: by every structure of that combination: :meth:`footspan`)
        self._fsp: dict[tuple, tuple[np.ndarray, FootspanRows]] = {}
        self.hits = self.misses = 0
        self.prefetched = 0  # structures built by prefetch (idle time), not counted as misses
        self.speculated = 0  # structures built by speculate (idle time)

    def get(self, phase: GaitPhase, key: tuple, prefetch: bool = False) -> tuple[Structure, bool]:
        """(structure of ``phase``, cache hit); ``key``: :func:`..phase_cache.structure_key`.

        ``prefetch``: a look-up in idle time (``CachedStrategy.prefetch``): a structure it
        builds counts in ``prefetched``, not in ``misses``, and a hit is not counted."""
        st = self._cache.get(key)
        if st is None and key in self._spec:  # a speculated class met: now the walk's own
            st = self._cache[key] = self._spec.pop(key)
            if len(self._cache) > self.cache_size:
                self._cache.popitem(last=False)
        if st is not None:
            self._cache.move_to_end(key)
            self.hits += not prefetch
            return st, True
        if prefetch:
            self.prefetched += 1
        else:
            self.misses += 1
        st = self.build(phase)
        self._cache[key] = st
        if len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        return st, False

    def drop_speculated(self) -> None:
        """Forget the speculated store (its classes were of an earlier step), and the gradient
        maps speculation memoised on structures of the LRU (:meth:`note_speculated_template`)
        that neither a step nor the held command's prefetch used since (:meth:`meet`).

        Those maps (W (n, 11), 9.5 kB with Table 1, one per class's phase-cache template:
        the shortenings and lead times of the classes share the walk's structures) stayed on
        the walk's structures otherwise, up to :data:`.cached.TEMPLATES_PER_STRUCTURE` each:
        on issue 20's held `report` walk 499 maps at most against the fast path's 234 (+2.3
        MiB of live arrays at ~800 steps), which raised the heap's high-water mark and so the
        peak RSS (``benchmarks/bench_memory.py``). A later step that meets a dropped one makes
        it again (the same map: plans do not change)."""
        self._spec.clear()
        for key, template in self._spec_tpl:
            st = self._cache.get(key)
            if (key, template) not in self._met and st is not None:
                st.templates.pop(template, None)
        self._spec_tpl.clear()
        self._met.clear()

    def meet(self, key: tuple, template) -> None:
        """A step (or the held command's prefetch) uses the gradient map of ``template`` on
        the structure of ``key``: :meth:`drop_speculated` keeps it. Recorded only while
        speculation has maps pending (else there is nothing to keep, and the plain fast path,
        which never drops, would collect an entry per structure and template it meets)."""
        if self._spec_tpl:
            self._met.add((key, template))

    def note_speculated_template(self, key: tuple, st: Structure, template) -> None:
        """Before speculation memoises the gradient map of ``template`` on ``st`` (the
        structure of ``key``): if ``st`` is the LRU's and lacks that map, the map is
        speculation's own, dropped by :meth:`drop_speculated` unless :meth:`meet` is told of
        it first (a speculated structure's maps go with it)."""
        if template is not None and self._cache.get(key) is st and template not in st.templates:
            self._spec_tpl.append((key, template))

    def speculate(self, phase: GaitPhase, key: tuple) -> tuple[Structure, bool]:
        """(structure of ``phase``, built): from the LRU or the speculated store, else built
        into the speculated store (the oldest dropped beyond :attr:`spec_size`); nothing is
        counted as a hit or a miss, nothing of the LRU moves."""
        st = self._cache.get(key)
        if st is None:
            st = self._spec.get(key)
        if st is not None:
            return st, False
        self.speculated += 1
        st = self._spec[key] = self.build(phase)
        if len(self._spec) > self.spec_size:
            self._spec.popitem(last=False)
        return st, True

    def nbytes(self, speculated: bool = True) -> int:
        """Bytes of the numpy arrays the cached structures hold (every array reachable from
        their fields, through tuples, lists, dicts and dataclasses: the footspan rows, point
        groups, gradient maps and turning data too; an array and its views counted once, and
        so the rows that structures of one footspan combination share; ``speculated``: with
        the speculated store)."""
        held = list(self._cache.values()) + (list(self._spec.values()) if speculated else [])
        return array_bytes(held)

    def footspan(self, combos: tuple) -> tuple[np.ndarray, FootspanRows]:
        """(indices of the active rows of (26), those rows) of the standing combinations
        ``combos``, memoised; the arrays are read-only, shared by every structure of
        ``combos``. Only the active rows are kept: a structure holds no other, and the
        full rows (n_fs = 32 of n, 28 kB with Table 1) of the 54 combinations the held
        `report` walk's speculation met were 1.5 MiB at the issue-20 prefetch path's heap
        peak (7 combinations without speculation, ``benchmarks/bench_memory.py``), and the
        copies of the active rows (0, 4 or all 32) on the 96 structures of the plain fast
        walk 2.1 MiB (9 combinations)."""
        got = self._fsp.get(combos)
        if got is None:
            fs = footspan_rows(self.params, self.maps.layout, combos)
            act = np.flatnonzero(fs.active)
            sub = fs.subset(act)
            for a in (act, sub.C, sub.F, sub.active, sub.lo, sub.hi):
                a.flags.writeable = False
            got = self._fsp[combos] = (act, sub)
        return got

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
        if self.params.footstep_lead and len(st.fs_k):  # R_v = -τ I of (24)
            Gv -= self.lead_columns(st, lead_times(phase)[st.fs_mask])
        G[:, 0:2] = Gv
        G[:, 2:10] = st.G_feet
        G[:, 10] = st.g_nom
        return G

    def lead_columns(self, st: Structure, tau: np.ndarray) -> np.ndarray:
        """(n, 2) Σ_r τ_r (W L)_r of the footstep rows (24) of ``st``, per axis.

        A row pair of (24) is L = p_{j,i(k)} - c_k (the foothold part only on a predicted
        foothold, :func:`~centauro_gait.planning.qp.footsteps.footstep_rows`), weighted by
        w_footstep: the sum is -w Σ_k τ̄_k X_k[0:2] (τ̄_k: τ summed over the legs of knot k)
        plus w τ_r at the columns of the predicted footholds, without storing the rows.
        """
        tb = np.bincount(st.fs_k, weights=tau, minlength=self.M)
        out = -(tb @ self.X_com).reshape(2, self.n)
        tp = tau[st.fs_pred]
        np.add.at(out[0], st.fs_col, tp)
        np.add.at(out[1], st.fs_col + 1, tp)
        return self.params.w_footstep * out.T

    def hessian_of(self, phase: GaitPhase) -> np.ndarray:
        """H of the structure of ``phase`` (for inspection)."""
        p, maps = self.params, self.maps
        sup = support_structure(p, maps, phase)
        return self.hessian(footstep_term(p, maps, phase), centring_term(p, sup))

    def build(self, phase: GaitPhase) -> Structure:
        """The structure of ``phase``: families, Hessian, its factor and the reduced rows."""
        p, maps, ns = self.params, self.maps, self.ns
        fs_rows = footstep_rows(p, maps, phase)
        sup = support_structure(p, maps, phase)
        fsp = self.footspan(phase.footspan_combos)  # (active rows, those rows)
        sets = point_sets(p, phase) if self.point else np.zeros((self.M, 4), dtype=np.int64)
        fs_term = footstep_term(p, maps, phase, fs_rows, lead=False)
        cen_term = centring_term(p, sup)
        H = self.hessian(fs_term, cen_term)
        R = cholesky_inverse(ns.hessian_y(H))  # R⁻¹
        HV0t = ns.rows_v0(H).T  # (H V₀)ᵀ = V₀ᵀ H (6, n)
        Hb = ns.rows_v0(HV0t)
        Wb = left_mul_t(R, ns.rows_n(HV0t).T)
        G_fs, G_cen = fs_term.gradient_map(), cen_term.gradient_map()
        return self._rows(phase, (R, Hb, Wb), fs_rows, sup, fsp, sets, G_fs, G_cen)

    def _sources(self, Ls: np.ndarray, Cf: np.ndarray, groups: list) -> tuple:
        """(C N, C V₀, spans) of the source rows: boxes ``Ls``, footspan ``Cf``, then per
        polygon the x rows and the y rows of its points (gathered from the pre-reduced
        constant maps); ``spans``: (first row, points) per polygon."""
        ns, B2, r = self.ns, Ls.shape[0], Ls.shape[0] + Cf.shape[0]
        CN = np.empty((r + 2 * sum(len(g) for g in groups), self.n - 6))
        CV = np.empty((CN.shape[0], 6))
        ns.rows_n(Ls, out=CN[:B2])
        CV[:B2] = ns.rows_v0(Ls)
        ns.rows_n(Cf, out=CN[B2:r])
        CV[B2:r] = ns.rows_v0(Cf)
        spans = []
        for g in groups:
            P = len(g)
            for ax in range(2):
                np.take(self.Zp_n[ax], g, axis=0, out=CN[r + ax * P : r + (ax + 1) * P])
                np.take(self.Zp_v0[ax], g, axis=0, out=CV[r + ax * P : r + (ax + 1) * P])
            spans.append((r, P))
            r += 2 * P
        return CN, CV, spans

    def _rows(self, phase, red, fs_rows, sup, fsp, sets, G_fs, G_cen) -> Structure:
        """The rows in use, in DAQP order, reduced by one triangular product."""
        M, n, nz, fam = self.M, self.n, self.n - 6, self.families
        R, Hb, Wb = red
        use = ~sup.skip[None, :].repeat(2, axis=0)
        # boxes in use, those of fixed pairs first: the hexagon rows' maps are then a view
        s_all, k_all = np.nonzero(use)
        order = np.argsort(~sup.fixed[s_all, k_all], kind="stable")
        sup_s, sup_k = s_all[order], k_all[order]
        act, fsp_rows = fsp
        h = int(np.count_nonzero(sup.fixed))
        pt_idx = np.flatnonzero(sets.ravel()) if self.point else np.zeros(0, dtype=int)
        masks = sets.ravel()[pt_idx]
        uniq = sorted(set(masks.tolist()))
        groups_idx = [pt_idx[masks == u] for u in uniq]  # points per polygon
        CN, CV, spans = self._sources(sup.Ls[sup_s, sup_k].reshape(-1, n), fsp_rows.C, groups_idx)
        TZ_all = right_mul(R, CN)
        n_static = 2 * len(sup_s) + len(act)
        hs, hk = sup_s[:h], sup_k[:h]  # the fixed boxes, in their row order
        pt_groups, pt_ids, rows_out = [], [], n_static + h
        for g, u, (r, P) in zip(groups_idx, uniq, spans, strict=True):
            ne = bin(int(u)).count("1")
            if ne < 3:
                raise RuntimeError("internal: a point-contact polygon of fewer than 3 feet")
            TZ, TB = TZ_all[r : r + 2 * P].reshape(2, -1), CV[r : r + 2 * P].reshape(2, -1)
            pt_groups.append((rows_out, int(u), ne, P, TZ, TB))
            rows_out += ne * P
            pt_ids.append(
                (fam["zmp_point"].start + 4 * g[None, :] + np.arange(ne)[:, None]).ravel()
            )
        Mz, Mb = TZ_all[:n_static], CV[:n_static]  # feet rows: per iteration
        mk, mj = np.nonzero(fs_rows.mask)
        pred = np.flatnonzero(fs_rows.predicted[mk, mj])
        # structural ids: support rows s*3M + 3k + r, points base + 4 (4k + q) + e
        sup_id = (sup_s[:, None] * 3 * M + 3 * sup_k[:, None] + np.arange(2)[None, :]).ravel()
        ids = [sup_id, fam["footspan"].start + act, hs * 3 * M + 3 * hk + 2] + pt_ids
        codes = [np.repeat(sup_s, 2), np.full(len(act), 3), hs.astype(np.int64)]
        codes += [np.full(len(i), 2) for i in pt_ids]
        ids.append(self.m + act)  # the turning copy of (26): after the straight layout
        codes.append(np.full(len(act), 3))
        row_id = np.concatenate(ids).astype(np.int64)
        n_turn = rows_out + len(act)
        return Structure(
            Rinv=R,
            Hb=Hb,
            Wb=Wb,
            pairs=np.array(phase.pairs),
            fs_mask=fs_rows.mask,
            fs_k=mk,
            fs_pred=pred,
            fs_col=fs_rows.col[mk[pred], mj[pred]],
            footspan=fsp_rows,
            G_feet=G_fs[:, 2:10] + G_cen[:, 2:10] + self.G_reg_feet,
            g_nom=G_fs[:, 10],
            sup_s=sup_s,
            sup_fixed=sup.fixed[sup_s, sup_k][:, None],
            sup_cdat=sup.cdat[sup_s, sup_k],
            rows_z=TZ_all,
            rows_b=CV,
            Mz_static=Mz,
            Mb_static=Mb,
            n_rows=rows_out,
            fsp_rows=slice(2 * len(sup_s), n_static),
            hex_rows=slice(n_static, n_static + len(hs)),
            hex_s=hs,
            hex_Z=Mz[: 2 * h].reshape(h, 2, nz),
            hex_B=Mb[: 2 * h].reshape(h, 2, 6),
            pt_groups=tuple(pt_groups),
            pt_uniq=tuple(int(u) for u in uniq),
            pt_points=tuple(groups_idx),
            row_id=row_id,
            family=np.concatenate(codes).astype(np.int64),
            warm_src=self._shift_src[row_id],
            fsp_act=act,
            n_turn=n_turn,
        )
