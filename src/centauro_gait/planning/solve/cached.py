"""Fast MPC path: the QP of :mod:`centauro_gait.planning.qp.build`, cached per gait structure, solved by DAQP.

Same problem as :func:`centauro_gait.planning.qp.build.build_qp` (108 variables, same rows), arranged so that
almost nothing is rebuilt per iteration.

**What depends on what.** Write the QP as ``min ½vᵀHv + gᵀv, l ≤ Cv ≤ u, Av = b``.

* ``H`` depends on the gait *structure* only: which foothold each stance foot uses at each
  knot (footstep cost (24) rows ``p_{j,i} - c_k``), the designation weights and foothold
  indices of the auxiliary targets (centring cost). Velocity, acceleration, jerk, auxiliary
  jerk, terminal and foothold-regularisation terms are constant. ``x0`` enters ``b`` only;
  ``v_ref``, the walking flags, the lead times and the current feet enter ``g`` only.
* ``C`` is structural except the rows whose normals are computed from the current feet: the
  hexagon row ``n_⊥ z`` of a fixed pair and the point-contact half-planes. Those change at
  touchdowns only; the half-planes are cached per feet version and the rows are filled by one
  vectorised product per iteration.
* ``l, u`` are linear in the current feet (and constant offsets).

**Least-distance form.** Per structure, ``H = RᵀR`` (Cholesky) and ``R⁻¹`` are cached. With
``y = Rv + R⁻ᵀg`` the QP becomes ``min ½‖y‖²`` s.t. ``l + Mw ≤ My ≤ u + Mw`` with
``M = CR⁻¹`` and ``w = R⁻ᵀg``, and ``v = R⁻¹(y - w)``. ``M`` is cached per structure
(the feet-dependent rows are ``N (Z_k R⁻¹)``, ``Z_k R⁻¹`` cached). DAQP detects the diagonal
(identity) Hessian and skips its own O(n³) factorisation and O(mn²) transformation of the
rows, which dominated its time on the naive path.

**Warm start.** The multipliers of the previous solution, shifted by one knot (knot k now is
knot k + 1 then), give DAQP its initial working set (``sense`` bits active/lower). After a
touchdown the rows change meaning (a predicted foothold becomes data, the hull normals move)
and DAQP starts cold. A failed warm solve is retried cold before an error is raised.

**Checks.** Like :func:`centauro_gait.planning.solve.backends.solve`: DAQP's exit flag, finiteness, and the
largest violation of every constraint family at the returned ``v`` (``VIOLATION_TOL``) before
a plan is returned; otherwise :class:`InfeasibleQPError` with :class:`QPDiagnostics`.
"""

from __future__ import annotations

import math
import time
from collections import OrderedDict
from dataclasses import dataclass

import daqp
import numpy as np
from scipy.linalg import lapack, solve_triangular

from ...exceptions import InfeasibleQPError, QPDiagnostics
from ...legs import FOOTSPAN_PAIRS
from ..gait import GaitPhase
from ..params import Params
from ..qp.layout import Layout, Maps
from ..qp.point_polygon import polygon_halfplanes
from ..qp.problem import QP
from .backends import VIOLATION_TOL

#: What DAQP reads as an infinite bound.
DAQP_INF = 1e30
_ACTIVE, _LOWER, _EQUALITY = 1, 2, 5
#: DAQP settings of the fast path (its defaults; iter_limit bounds a runaway warm start).
DAQP_SETTINGS = {"primal_tol": 1e-9, "dual_tol": 1e-12, "iter_limit": 2000}


@dataclass
class Structure:
    """Everything of one gait structure that does not change between iterations.

    The QP is solved in the reduced least-distance variables z (n - 6 of them, see the module
    docstring): v = K (z - w_z) + V_b b. Rows handed to DAQP, in this order (compact: rows
    that carry no constraint are left out): the e_x, e_y rows of the auxiliary supports in
    use, the footspan rows in use, the hexagon rows n_⊥ of the fixed pairs, the half-planes of
    each point-contact polygon in use (edge-major over its points). ``row_id`` gives each its index
    in the structural layout of :func:`centauro_gait.planning.qp.build.build_qp`, for warm starts and
    inspection.

    Attributes:
        S: (n, n) ``[K | V_b]``: K (n, n-6) with Kᵀ H K = I and A K = 0, V_b (n, 6) with
            A V_b = I and Kᵀ H V_b = 0 (A the consistency rows (22)).
        Hb: (6, 6) V_bᵀ H V_b (for the objective).
        G_feet: (n, 8) map of the current feet to g (centring, footstep, regularisation);
            g_nom: constant part of g (nominal offsets p̄ of (24)).
        fs_mask: (M, 4) footstep (24) rows present at knots 1..M.
        fs_cols, fs_src: scatter of the footstep residuals onto predicted-foothold columns.
        pairs: (2, 2) legs of the auxiliary pairs (partition in use).
        sup_s, sup_fixed, sup_cdat: system, "both feet fixed" (hexagon box) and weight of each
            current foothold in the designated point, per support (s, k) in use.
        Mz, Mb: (m_r, n-6), (m_r, 6) rows C K and C V_b; the static rows (supports, footspan)
            are filled once, the feet-dependent ones (hexagon, points) per iteration.
        lo, hi: (m_r,) bound buffers.
        fsp_lo, fsp_hi, fsp_F: bounds of the footspan rows in use before the offset F·feet.
        hex_s, hex_Z, hex_B: system and the rows (Ls_k K, Ls_k V_b) of each hexagon row.
        pt_groups: per polygon: (first row, leg bitmask, edges ne, points P, its points'
            Z K rows (2, P (n-6)) and Z V_b rows (2, P 6)); rows ordered (edge, point).
        pt_uniq: polygons (leg bitmasks) in use.
        row_id, family, warm_src: structural row index, constraint family code and the
            structural index one knot later (for the shifted warm start) of every row.
    """

    S: np.ndarray
    Hb: np.ndarray
    G_feet: np.ndarray
    g_nom: np.ndarray
    fs_mask: np.ndarray
    fs_cols: np.ndarray
    fs_src: np.ndarray
    pairs: np.ndarray
    sup_s: np.ndarray
    sup_fixed: np.ndarray
    sup_cdat: np.ndarray
    Mz: np.ndarray
    Mb: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    fsp_rows: slice
    fsp_lo: np.ndarray
    fsp_hi: np.ndarray
    fsp_F: np.ndarray
    hex_rows: slice
    hex_s: np.ndarray
    hex_Z: np.ndarray
    hex_B: np.ndarray
    pt_groups: tuple
    pt_uniq: tuple[int, ...]
    row_id: np.ndarray
    family: np.ndarray
    warm_src: np.ndarray


@dataclass
class FastResult:
    """Outcome of one fast iteration."""

    x: np.ndarray
    status: str
    iterations: int
    setup_time: float
    solve_time: float
    objective: float
    cache_hit: bool
    warm: bool


def _cholesky_inverse(H: np.ndarray) -> np.ndarray:
    """``R⁻¹`` (upper triangular) with ``H = RᵀR``; raises on a non positive-definite H."""
    R, info = lapack.dpotrf(np.array(H, order="F"), lower=0, clean=1, overwrite_a=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"Hessian not positive definite (dpotrf info {info})")
    Rinv, info = lapack.dtrtri(R, lower=0, overwrite_c=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular Cholesky factor (dtrtri info {info})")
    return np.ascontiguousarray(Rinv)


class FastQPSolver:
    """Builds and solves the MPC QP of one iteration from cached structure data.

    Args:
        params: Planner parameters.
        maps: Constant prediction maps (:func:`centauro_gait.planning.qp.build.build_maps`).
        cache_size: Gait structures kept (least recently used dropped; ~0.3 MB each; a stride
            of steady walking uses T/Δt = 60).
        warm_start: Start DAQP from the previous working set shifted by one knot.
    """

    def __init__(self, params: Params, maps: Maps, cache_size: int = 128, warm_start: bool = True):
        self.params, self.maps = params, maps
        self.cache_size, self.warm_start = cache_size, warm_start
        p, lay = params, maps.layout
        self.lay: Layout = lay
        M, M_P, n = p.M, p.M_P, lay.n
        self.M, self.n = M, n
        self._cache: OrderedDict[tuple, Structure] = OrderedDict()
        self.hits = self.misses = 0

        # ---------------------------------------------------------- constant cost terms
        H = np.zeros((n, n))

        def lsq_h(L: np.ndarray, w) -> np.ndarray:
            L = L.reshape(-1, n)
            WL = L * np.broadcast_to(np.asarray(w, dtype=float), (L.shape[0],))[:, None]
            H[:] += L.T @ WL
            return WL

        Wv = lsq_h(maps.X[1:, 2:4], np.tile(np.asarray(p.w_vel), M))
        self.G_vel = -Wv.T  # g += G_vel @ v_knots[1:].ravel()
        lsq_h(maps.X[1:, 4:6], p.w_acc)
        lsq_h(maps.U, p.w_jerk)
        lsq_h(np.eye(n)[lay.UA.start : lay.UB.stop], p.w_aux_jerk)
        self.G_term = -lsq_h(maps.dcm, p.w_terminal).T  # g += G_term @ v_knots[M]
        # foothold regularisation: p_{j,i} - p_{j,i-1} - v_ref T
        G_reg_feet = np.zeros((n, 8))
        self.G_reg_v = np.zeros((n, 2))
        for j in range(4):
            for i in range(1, M_P + 1):
                L = np.zeros((2, n))
                col = lay.foothold(j, i)
                L[[0, 1], [col, col + 1]] = 1.0
                if i > 1:
                    L[[0, 1], [col - 2, col - 1]] = -1.0
                WL = lsq_h(L, p.w_foot_reg)
                if i == 1:
                    G_reg_feet[:, 2 * j : 2 * j + 2] -= WL.T
                self.G_reg_v -= p.T * WL.T
        self.H_const = 0.5 * (H + H.T)
        self.G_reg_feet = G_reg_feet

        # ------------------------------------------------------------ constant maps
        self.Xc = np.ascontiguousarray(maps.X[1:, 0:2])  # (M, 2, n) CoM positions k = 1..M
        self.Xc_k = self.Xc.reshape(M, 2 * n)
        self.G_vel_k = np.ascontiguousarray(self.G_vel.reshape(n, M, 2).transpose(2, 0, 1))
        self.ZS = np.stack([maps.ZA[1:], maps.ZB[1:]])  # (2, M, 2, n)
        self.Zpt = np.stack(
            [maps.Z[1:], maps.Zbez[:, 0], maps.Zbez[:, 1], maps.Zbez[:, 2]], axis=1
        )  # (M, 4, 2, n): knot k and the Bézier points of interval [k-1, k]
        self.nominal = p.nominal_offsets
        self.half = 0.5 * np.asarray(p.delta_p)
        self.legs_ab = np.array(p.partition_legs)  # (2, 2), of the partition in use
        self.point = p.support in ("point", "hybrid")
        self.hybrid = p.support == "hybrid"
        self.n_fs = len(FOOTSPAN_PAIRS) * 2 * M_P * 2
        fs_lo, fs_hi = [], []
        for pidx in range(len(FOOTSPAN_PAIRS)):
            lo, hi = p.footspan_bounds(pidx)
            fs_lo.append(np.tile(lo, 2 * M_P))
            fs_hi.append(np.tile(hi, 2 * M_P))
        self.fsp_lo0, self.fsp_hi0 = np.concatenate(fs_lo), np.concatenate(fs_hi)

        # ------------------------------------------------------------ row layout
        self.n_sup = 3 * M
        self.n_pt = 16 * M if self.point else 0
        fam, r = {}, 0
        for name, size in (("zmp_A", self.n_sup), ("zmp_B", self.n_sup)):
            fam[name] = slice(r, r + size)
            r += size
        if self.point:
            fam["zmp_point"] = slice(r, r + self.n_pt)
            r += self.n_pt
        fam["footspan"] = slice(r, r + self.n_fs)
        r += self.n_fs
        self.families = fam
        self.m = r
        self.A = np.zeros((6, n))
        self.A[:, lay.xA0] = p.alpha * np.eye(6)
        self.A[:, lay.xB0] = (1 - p.alpha) * np.eye(6)
        self.eye = np.eye(n - 6)  # the reduced least-distance Hessian
        self.zero_f = np.zeros(n - 6)
        # structural row index one knot later (warm start): support and point rows move by
        # one knot (the last knot keeps its own), footspan rows stay
        shift = np.arange(r)
        ks = np.minimum(np.arange(M) + 1, M - 1)
        for name, per in (("zmp_A", 3), ("zmp_B", 3), ("zmp_point", 16)):
            if name in fam:
                blk = shift[fam[name]].reshape(M, per)
                blk[:] = fam[name].start + per * ks[:, None] + np.arange(per)[None, :]
        self._shift_src = shift
        self._tpl: OrderedDict = OrderedDict()
        self._lam: np.ndarray | None = None
        self._geom: dict = {}
        self._fsp_cache: dict[tuple, tuple[np.ndarray, np.ndarray, np.ndarray]] = {}
        self._feet_key: bytes | None = None
        self._solved_feet: bytes | None = None
        self.last: dict | None = None

    # ================================================================ structure
    def _rows(self, phase: GaitPhase):
        """Structural pieces in the original space (vectorised; also used by assemble_qp)."""
        p, lay, M, n = self.params, self.lay, self.M, self.n
        self.legs_ab = np.array(phase.pairs)
        st, fh = phase.stance[1:], phase.foothold[1:]  # (M, 4), knots 1..M
        base = lay.P.start + 2 * (np.arange(4)[None, :] * p.M_P + fh - 1)  # column of x
        # footstep (24): rows p_{j,i} - c_k for stance feet
        fs_mask = st & ((fh > 0) | p.footstep_cost_on_fixed)
        var = fs_mask & (fh > 0)
        mk, mj = np.nonzero(fs_mask)
        Lf = -self.Xc[mk]  # (rows, 2, n): p_{j,i} - c_k for the masked (k, j), k-major
        sel = np.flatnonzero(var[mk, mj])
        cols = base[mk[sel], mj[sel]]
        for ax in range(2):
            Lf[sel, ax, cols + ax] += 1.0
        # auxiliary targets (1 - w) p_a + w p_b
        coef = np.zeros((2, M, 4))
        Lt = np.zeros((2, M, 2, n))
        for s in range(2):
            a, b = self.legs_ab[s]
            w = phase.weight[1:, s]
            coef[s, :, a] += 1.0 - w
            coef[s, :, b] += w
        vs, vk, vj = np.nonzero((coef != 0.0) & (fh[None] > 0))
        for ax in range(2):
            Lt[vs, vk, ax, base[vk, vj] + ax] += coef[vs, vk, vj]
        cdat = np.where(fh[None] == 0, coef, 0.0)
        Ls = self.ZS - Lt
        fixed = np.zeros((2, M), dtype=bool)
        for s in range(2):
            a, b = self.legs_ab[s]
            fixed[s] = st[:, a] & st[:, b] & (fh[:, a] == 0) & (fh[:, b] == 0)
        # support="hybrid": no auxiliary support rows where every stance foot is known
        skip = np.zeros(M, dtype=bool)
        if self.hybrid:
            known = phase.stance & (phase.foothold == 0)
            skip = np.all(known == phase.stance, axis=1)[1:]
            fixed &= ~skip[None, :]
        # point-contact polygons (leg bitmask) per (knot, point)
        sets = np.zeros((M, 4), dtype=np.int64)
        if self.point:
            bits = np.array([1, 2, 4, 8])
            fixk = phase.stance & (phase.foothold == 0)
            all_fixed = np.all(fixk == phase.stance, axis=1)
            nfix = fixk[1:].sum(axis=1)
            use0 = (nfix >= 3) & (all_fixed[1:] | (np.arange(1, M + 1) == 1))
            sets[:, 0] = np.where(use0, fixk[1:] @ bits, 0)
            if p.zmp_between_knots:
                use1 = all_fixed[:-1] & (phase.stance[:-1].sum(axis=1) >= 3)
                sets[:, 1:] = np.where(use1, phase.stance[:-1] @ bits, 0)[:, None]
        Cf, F, active = self._footspan(phase.footspan_combos)
        return dict(
            fs_mask=fs_mask,
            Lf=Lf,
            var=var,
            base=base,
            Ls=Ls,
            cdat=cdat,
            fixed=fixed,
            sets=sets,
            Cf=Cf,
            F=F,
            active=active,
            skip=skip,
        )

    def _footspan(self, all_combos: tuple) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(C (n_fs, n), F (n_fs, 8), active) of (26): C v + F·feet within the bounds."""
        hit = self._fsp_cache.get(all_combos)
        if hit is not None:
            return hit
        p, lay, n = self.params, self.lay, self.n
        Cf = np.zeros((self.n_fs, n))
        F = np.zeros((self.n_fs, 8))
        active = np.zeros(self.n_fs, dtype=bool)
        for pidx, (i, j) in enumerate(FOOTSPAN_PAIRS):
            combos = all_combos[pidx]
            if len(combos) > 2 * p.M_P:
                raise RuntimeError("internal: more footspan combinations than the structure holds")
            for slot, (ci, cj) in enumerate(combos):
                r = 4 * p.M_P * pidx + 2 * slot
                for ax in range(2):
                    if ci > 0:
                        Cf[r + ax, lay.foothold(i, ci) + ax] += 1.0
                    else:
                        F[r + ax, 2 * i + ax] += 1.0
                    if cj > 0:
                        Cf[r + ax, lay.foothold(j, cj) + ax] -= 1.0
                    else:
                        F[r + ax, 2 * j + ax] -= 1.0
                active[r : r + 2] = True
        self._fsp_cache[all_combos] = (Cf, F, active)
        return Cf, F, active

    def _hessian(self, rw: dict) -> np.ndarray:
        """H of the structure: constant terms + footstep (24) and centring (25) rows."""
        p, n = self.params, self.n
        Lz = rw["Ls"].reshape(-1, n)
        Lw = np.concatenate(
            [np.sqrt(p.w_footstep) * rw["Lf"].reshape(-1, n), np.sqrt(p.w_zmp_aux) * Lz]
        )
        H = Lw.T @ Lw  # numpy uses a symmetric rank-k update for aᵀa: exactly symmetric
        H += self.H_const  # symmetrised in __init__
        return H

    def _build_structure(self, phase: GaitPhase) -> Structure:
        p, M, n = self.params, self.M, self.n
        rw = self._rows(phase)
        fs_mask, Ls = rw["fs_mask"], rw["Ls"]
        H = self._hessian(rw)
        S, Hb = self._reduction(H)
        # centring: g += -w Σ Lsᵀ ct, ct = cdat · feet; as a map of the feet (n, 8)
        Gc = rw["cdat"].reshape(2 * M, 4).T @ Ls.reshape(2 * M, 2 * n)  # (4, 2n) [j, (a, n)]
        G_cent = -p.w_zmp_aux * Gc.reshape(4, 2, n).transpose(2, 0, 1).reshape(n, 8)
        # scatter of footstep residuals r (M, 4, 2) onto the predicted-foothold columns
        kk, jj = np.nonzero(rw["var"])
        base = rw["base"][kk, jj]
        src0 = (kk * 4 + jj) * 2
        # footstep residual r = feet·[i = 0] - p̄ - τ v_ref: feet and p̄ parts are structural
        wf, Xc2 = p.w_footstep, self.Xc.reshape(2 * M, n)
        mask0 = fs_mask & (phase.foothold[1:] == 0)
        Gf = mask0.T.astype(float) @ self.Xc.reshape(M, 2 * n)  # (4, 2n)
        G_fs = -wf * Gf.reshape(4, 2, n).transpose(2, 0, 1).reshape(n, 8)
        r_nom = np.where(fs_mask[..., None], -self.nominal[None], 0.0)  # (M, 4, 2)
        g_nom = -wf * (r_nom.sum(axis=1).reshape(-1) @ Xc2)
        fs_cols = np.concatenate([base, base + 1])
        fs_src = np.concatenate([src0, src0 + 1])
        if fs_cols.size:
            g_nom += wf * np.bincount(fs_cols, weights=r_nom.reshape(-1)[fs_src], minlength=n)

        # ------------------------------------------------ rows in use and their order
        fam = self.families
        sup_s, sup_k = np.nonzero(~rw["skip"][None, :].repeat(2, axis=0))  # (s, k) in use
        act = np.flatnonzero(rw["active"])
        hs, hk = np.nonzero(rw["fixed"])
        pt_idx = np.flatnonzero(rw["sets"].ravel()) if self.point else np.zeros(0, dtype=int)
        masks = rw["sets"].ravel()[pt_idx]
        uniq = sorted(set(masks.tolist()))
        groups_idx = [pt_idx[masks == u] for u in uniq]  # points per polygon
        # every row, transformed by S in one product: [supports; footspan; hexagon; points]
        Ls_rows = Ls[sup_s, sup_k].reshape(-1, n)  # (2 per support, n)
        Zp = self.Zpt.reshape(4 * M, 2, n)
        src = np.concatenate(
            [Ls_rows, rw["Cf"][act], Ls[hs, hk].reshape(-1, n)]
            + [Zp[g].reshape(-1, n) for g in groups_idx]
        )
        T = src @ S
        nz = n - 6
        n_sup, n_fsp, n_hex = 2 * len(sup_s), len(act), len(hs)
        n_static = n_sup + n_fsp
        r = n_static
        hex_T = T[r : r + 2 * n_hex].reshape(n_hex, 2, n)
        r += 2 * n_hex
        # per polygon, its rows ordered (edge, point): N (ne, 2) @ [Z K of its points]
        # (2, P (n-6)) is one product per polygon and iteration
        pt_groups, pt_ids, rows_out = [], [], n_static + n_hex
        for g, u in zip(groups_idx, uniq, strict=True):
            ne = bin(int(u)).count("1")
            if ne < 3:
                raise RuntimeError("internal: a point-contact polygon of fewer than 3 feet")
            P = len(g)
            Tg = T[r : r + 2 * P].reshape(P, 2, n).transpose(1, 0, 2)  # (2, P, n)
            r += 2 * P
            pt_groups.append(
                (
                    rows_out,
                    int(u),
                    ne,
                    P,
                    np.ascontiguousarray(Tg[..., :nz]).reshape(2, P * nz),
                    np.ascontiguousarray(Tg[..., nz:]).reshape(2, P * 6),
                )
            )
            rows_out += ne * P
            pt_ids.append(
                (fam["zmp_point"].start + 4 * g[None, :] + np.arange(ne)[:, None]).ravel()
            )
        m_r = rows_out
        Mz = np.empty((m_r, nz))  # the feet-dependent rows are written every iteration
        Mb = np.empty((m_r, 6))
        Mz[:n_static] = T[:n_static, :nz]
        Mb[:n_static] = T[:n_static, nz:]
        lo = np.full(m_r, -np.inf)
        hi = np.full(m_r, np.inf)
        # structural ids: support rows s*3M + 3k + r, points base + 4 (4k + q) + e
        sup_id = (sup_s[:, None] * 3 * M + 3 * sup_k[:, None] + np.arange(2)[None, :]).ravel()
        hex_id = hs * 3 * M + 3 * hk + 2
        ids = [sup_id, fam["footspan"].start + act, hex_id] + pt_ids
        codes = [np.repeat(sup_s, 2), np.full(n_fsp, 3), hs.astype(np.int64)]
        codes += [np.full(len(i), 2) for i in pt_ids]
        row_id = np.concatenate(ids).astype(np.int64)
        return Structure(
            S=S,
            Hb=Hb,
            G_feet=G_cent + G_fs + self.G_reg_feet,
            g_nom=g_nom,
            fs_mask=fs_mask,
            fs_cols=fs_cols,
            fs_src=fs_src,
            pairs=np.array(phase.pairs),
            sup_s=sup_s,
            sup_fixed=rw["fixed"][sup_s, sup_k][:, None],
            sup_cdat=rw["cdat"][sup_s, sup_k],
            Mz=Mz,
            Mb=Mb,
            lo=lo,
            hi=hi,
            fsp_rows=slice(n_sup, n_static),
            fsp_lo=self.fsp_lo0[act],
            fsp_hi=self.fsp_hi0[act],
            fsp_F=rw["F"][act],
            hex_rows=slice(n_static, n_static + n_hex),
            hex_s=hs,
            hex_Z=np.ascontiguousarray(hex_T[..., :nz]),
            hex_B=np.ascontiguousarray(hex_T[..., nz:]),
            pt_groups=tuple(pt_groups),
            pt_uniq=tuple(int(u) for u in uniq),
            row_id=row_id,
            family=np.concatenate(codes).astype(np.int64),
            warm_src=self._shift_src[row_id],
        )

    def _reduction(self, H: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """S = [K | V_b] and V_bᵀ H V_b for the null-space form of the consistency (22).

        With H = RᵀR (Cholesky), E = A R⁻¹ (6, n) and Eᵀ = [Q₁ Q₂] [R₁; 0] (complete QR):
        K = R⁻¹Q₂ spans the null space of A and is H-orthonormal (KᵀHK = Q₂ᵀQ₂ = I);
        V_b = R⁻¹Q₁R₁⁻ᵀ gives A V_b = R₁ᵀQ₁ᵀQ₁R₁⁻ᵀ = I and KᵀHV_b = Q₂ᵀQ₁R₁⁻ᵀ = 0. Every v
        with A v = b is v = K ζ + V_b b, and ½vᵀHv + gᵀv = ½‖ζ + Kᵀg‖² + (terms in b): a
        least-distance problem in z = ζ + Kᵀg with n - 6 variables and no equality rows.
        """
        Rinv = _cholesky_inverse(H)
        n = self.n
        # Householder QR of Eᵀ (n, 6) and R⁻¹Q applied from the right without forming Q:
        # O(n² · 6) instead of the O(n³) product with an explicit Q
        qr, tau, _, info = lapack.dgeqrf(np.asarray((self.A @ Rinv).T, order="F"))
        if info != 0:
            raise np.linalg.LinAlgError(f"QR of the consistency rows failed (dgeqrf info {info})")
        RQ, _, info = lapack.dormqr("R", "N", qr, tau, np.asarray(Rinv, order="F"), 64 * n)
        if info != 0:
            raise np.linalg.LinAlgError(f"applying Q failed (dormqr info {info})")
        S = np.empty((n, n))
        S[:, : n - 6] = RQ[:, 6:]  # R⁻¹Q₂
        S[:, n - 6 :] = solve_triangular(np.triu(qr[:6, :6]), RQ[:, :6].T).T  # R⁻¹Q₁R₁⁻ᵀ
        Vb = S[:, n - 6 :]
        return S, Vb.T @ H @ Vb

    def structure(self, phase: GaitPhase, key: tuple) -> tuple[Structure, bool]:
        """Cached structure of ``phase`` (``key``: :func:`phase_cache.structure_key`)."""
        st = self._cache.get(key)
        if st is not None:
            self._cache.move_to_end(key)
            self.hits += 1
            return st, True
        self.misses += 1
        st = self._build_structure(phase)
        self._cache[key] = st
        if len(self._cache) > self.cache_size:
            self._cache.popitem(last=False)
        return st, False

    # ================================================================ per iteration
    @staticmethod
    def _lead_times(phase: GaitPhase, fh: np.ndarray) -> np.ndarray:
        """τ (M, 4) = walk_time(t_k, mid-stance of the foothold of leg j at knot k), 0 if none.

        walk_time(a, b) = W(b) - W(a) with W the walking time accumulated since the first
        considered slot (piecewise linear; beyond the last slot it goes on if that one walks).
        """
        vals = np.asarray(phase.slot_values)
        slot = phase.slot_time
        xs = (phase.slot0 + np.arange(len(vals) + 1)) * slot
        cum = np.zeros(len(vals) + 1)
        np.cumsum((vals >= 0) * slot, out=cum[1:])
        mid = phase.mid_stance[np.arange(4)[None, :], fh]  # (M, 4)
        ok = np.isfinite(mid)
        t = np.concatenate([np.where(ok, mid, 0.0).reshape(-1), phase.times[1:]])
        W = np.interp(t, xs, cum)
        if len(vals) and vals[-1] >= 0:
            W += np.maximum(0.0, t - xs[-1])
        n = mid.size
        return np.where(ok, W[:n].reshape(mid.shape) - W[n:, None], 0.0)

    def _gradient_map(self, st: Structure, phase: GaitPhase) -> np.ndarray:
        """G (n, 11) with g = G [v_ref; feet; 1] for this phase and structure.

        The velocity terms (tracking at the walking knots, terminal DCM, foothold
        regularisation, lead τ of (24)) depend on the phase only through its walking flags and
        lead times, which are the same for every phase of one :class:`PhaseCache` template;
        the feet and constant terms are the structure's.
        """
        p, n = self.params, self.n
        G = np.empty((n, 11))
        walk = phase.walking[1:].astype(float)
        Gv = (self.G_vel_k @ walk).T  # Σ_k walking_k G_vel[:, k, :]
        Gv += walk[-1] * self.G_term + self.G_reg_v
        if p.footstep_lead:  # lead part of the footstep residual: -τ v_ref
            T = np.where(st.fs_mask, self._lead_times(phase, phase.foothold[1:]), 0.0)
            wf = p.w_footstep
            Gv += wf * (T.sum(axis=1) @ self.Xc_k).reshape(2, n).T
            if st.fs_cols.size:
                # -wf Σ τ_{k,j} v_a at the column of axis a of the foothold used at (k, j)
                tw = T.reshape(-1)[st.fs_src // 2]
                Gv -= (
                    wf
                    * np.bincount(st.fs_cols + n * (st.fs_src % 2), weights=tw, minlength=2 * n)
                    .reshape(2, n)
                    .T
                )
        G[:, 0:2] = Gv
        G[:, 2:10] = st.G_feet
        G[:, 10] = st.g_nom
        return G

    def _template_maps(self, st: Structure, phase: GaitPhase, template) -> tuple:
        """(G, Sᵀ G) of the phase, memoised per phase-cache template (``None``: not)."""
        if template is not None:
            hit = self._tpl.get(template)
            if hit is not None and hit[0] is st:
                self._tpl.move_to_end(template)
                return hit[1], hit[2]
        G = self._gradient_map(st, phase)
        W = st.S.T @ G
        if template is not None:
            self._tpl[template] = (st, G, W)
            if len(self._tpl) > 4 * self.cache_size:
                self._tpl.popitem(last=False)
        return G, W

    def _feet_geometry(self, feet: np.ndarray) -> dict:
        """Everything computed from the current feet alone (recomputed at touchdowns only)."""
        fk = feet.tobytes() + self.legs_ab.tobytes()
        if fk == self._feet_key:
            return self._geom
        half = self.half
        pa, pb = feet[self.legs_ab[:, 0]], feet[self.legs_ab[:, 1]]  # (2, 2) per system
        m, d = 0.5 * (pa + pb), pb - pa
        nd = np.linalg.norm(d, axis=1)
        ok = nd > 1e-9
        nrm = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.where(ok, nd, 1.0)[:, None]
        h3 = np.abs(nrm) @ half
        c3 = (nrm * m).sum(axis=1)
        ext = 0.5 * np.abs(d) + half
        self._geom = dict(
            hex_lo=(m - ext)[:, None],
            hex_hi=(m + ext)[:, None],
            nrm=nrm,
            n_lo=np.where(ok, c3 - h3, -np.inf),
            n_hi=np.where(ok, c3 + h3, np.inf),
            N=np.zeros((16, 4, 2)),
            d=np.full((16, 4), np.inf),
            have=set(),
        )
        self._feet_key = fk
        return self._geom

    def _hulls_for(self, geom: dict, masks: tuple[int, ...], feet: np.ndarray) -> None:
        """Fill the half-planes (padded to 4) of the point-contact polygons ``masks``."""
        for mask in masks:
            if mask not in geom["have"]:
                legs = [j for j in range(4) if mask >> j & 1]
                Nm, dm = polygon_halfplanes(feet[legs], self.params.zmp_margin)
                geom["N"][mask, : len(dm)] = Nm
                geom["d"][mask, : len(dm)] = dm
                geom["have"].add(mask)

    def _rows_and_bounds(self, st: Structure, feet: np.ndarray) -> None:
        """Fill the feet-dependent rows and every bound of ``st``'s buffers."""
        self.legs_ab = st.pairs
        geom = self._feet_geometry(feet)
        half = self.half
        n_sup = len(st.sup_s)
        # auxiliary supports: hexagon box of a fixed pair, else square around the designated
        # point (1 - w) p_a + w p_b
        ct = st.sup_cdat @ feet  # (n_sup, 2)
        s = st.sup_s
        st.lo[: 2 * n_sup] = np.where(st.sup_fixed, geom["hex_lo"][s, 0], ct - half).reshape(-1)
        st.hi[: 2 * n_sup] = np.where(st.sup_fixed, geom["hex_hi"][s, 0], ct + half).reshape(-1)
        off = st.fsp_F @ feet.reshape(8)
        np.subtract(st.fsp_lo, off, out=st.lo[st.fsp_rows])
        np.subtract(st.fsp_hi, off, out=st.hi[st.fsp_rows])
        hs = st.hex_s
        if len(hs):
            nrm = geom["nrm"][hs]
            hr = st.hex_rows
            np.matmul(nrm[:, None, :], st.hex_Z, out=st.Mz[hr][:, None, :])
            np.matmul(nrm[:, None, :], st.hex_B, out=st.Mb[hr][:, None, :])
            st.lo[hr] = geom["n_lo"][hs]
            st.hi[hr] = geom["n_hi"][hs]
        if st.pt_uniq:
            self._hulls_for(geom, st.pt_uniq, feet)
            for r0, mask, ne, P, TZ, TB in st.pt_groups:
                r1 = r0 + ne * P
                N = geom["N"][mask, :ne]  # (ne, 2)
                np.matmul(N, TZ, out=st.Mz[r0:r1].reshape(ne, -1))
                np.matmul(N, TB, out=st.Mb[r0:r1].reshape(ne, -1))
                st.hi[r0:r1] = np.repeat(geom["d"][mask, :ne], P)

    def _warm_sense(self, st: Structure) -> np.ndarray | None:
        """DAQP ``sense`` from the previous multipliers moved one knot earlier (knot k now is
        knot k + 1 then); ``None`` when there is nothing to start from."""
        if self._lam is None:
            return None
        lam = self._lam[st.warm_src]
        sense = ((lam > 0) & (st.hi < DAQP_INF)).astype(np.int32)
        sense[(lam < 0) & (st.lo > -DAQP_INF)] = _ACTIVE | _LOWER
        return sense

    def _daqp(self, Mr, dl, du, sense):
        return daqp.solve(self.eye, self.zero_f, Mr, du, dl, sense, **DAQP_SETTINGS)

    def solve(
        self,
        phase: GaitPhase,
        key: tuple,
        x0: np.ndarray,
        v_ref: np.ndarray,
        feet: np.ndarray,
        iteration: int | None = None,
        t_start: float | None = None,
        template=None,
    ) -> FastResult:
        """Set up and solve the QP of this iteration; raise InfeasibleQPError on failure.

        ``template``: the :class:`PhaseCache` template of ``phase`` (memoises the gradient
        maps across iterations with the same relative phase), or ``None``.
        """
        t_start = time.perf_counter() if t_start is None else t_start
        feet = np.ascontiguousarray(feet, dtype=float)
        v_ref = np.asarray(v_ref, dtype=float)
        b = np.array(x0, dtype=float)
        st, hit = self.structure(phase, key)
        G, W = self._template_maps(st, phase, template)
        zv = np.empty(11)
        zv[0:2] = v_ref
        zv[2:10] = feet.reshape(8)
        zv[10] = 1.0
        sw = W @ zv  # [Kᵀ g; V_bᵀ g]
        nz = self.n - 6
        wz = sw[:nz]
        self._rows_and_bounds(st, feet)
        Mz, Mb = st.Mz, st.Mb
        # C v = Mz (z - w_z) + Mb b: bounds on Mz z
        shift = Mz @ wz - Mb @ b
        dl = np.maximum(st.lo + shift, -DAQP_INF)
        du = np.minimum(st.hi + shift, DAQP_INF)
        # a touchdown changes what rows mean (a predicted foothold becomes data, hull normals
        # change): the shifted working set is then worse than none (81 against 32 iterations)
        landed = self._solved_feet is not None and self._solved_feet != self._feet_key
        sense = self._warm_sense(st) if self.warm_start and not landed else None
        warm = sense is not None
        if not warm:
            sense = np.zeros(len(dl), dtype=np.int32)
        t_solve = time.perf_counter()
        setup = t_solve - t_start
        z, _, flag, info = self._daqp(Mz, dl, du, sense)
        if warm and flag < 1:  # a bad working set: retry from scratch
            sense[:] = 0
            z, _, flag, info = self._daqp(Mz, dl, du, sense)
        elapsed = time.perf_counter() - t_solve
        self.last = dict(st=st, phase=phase, G=G, zv=zv, b=b, feet=feet)
        zz = float(z @ z)
        ok = flag >= 1 and math.isfinite(zz)
        if ok:
            zeta = z - wz
            Cv = Mz @ zeta + Mb @ b  # C v in original units
            worst = max(
                float((st.lo - Cv).max(initial=-np.inf)), float((Cv - st.hi).max(initial=-np.inf))
            )
            x = st.S[:, :nz] @ zeta + st.S[:, nz:] @ b
            eq = float(np.abs(self.A @ x - b).max())
            ok = worst <= VIOLATION_TOL and eq <= VIOLATION_TOL
        if not ok:
            self._lam = None
            viol = self._violations(st, Cv, x, b) if flag >= 1 and math.isfinite(zz) else {}
            diag = QPDiagnostics(
                "daqp-fast",
                f"exitflag {flag}",
                iteration,
                elapsed,
                self.n,
                2 * self.m - self.n_pt,
                6,
                {k: v for k, v in viol.items() if v > 0},
            )
            raise InfeasibleQPError("MPC QP infeasible or not solved", diag)
        lam = np.zeros(self.m)
        lam[st.row_id] = info["lam"]
        self._lam = lam
        self._solved_feet = self._feet_key
        # ½vᵀHv + gᵀv = ½‖z‖² - ½‖w_z‖² + ½bᵀ(V_bᵀHV_b)b + (V_bᵀg)ᵀb
        obj = 0.5 * (zz - float(wz @ wz)) + 0.5 * float(b @ st.Hb @ b) + float(sw[nz:] @ b)
        return FastResult(
            x=x,
            status=f"exitflag {flag}",
            iterations=int(info["iterations"]),
            setup_time=setup,
            solve_time=elapsed,
            objective=obj,
            cache_hit=hit,
            warm=warm,
        )

    def _violations(self, st, Cv, x, b) -> dict[str, float]:
        """Largest violation per constraint family (0 when satisfied)."""
        with np.errstate(invalid="ignore"):
            exc = np.maximum(np.nan_to_num(st.lo - Cv, nan=np.inf), np.nan_to_num(Cv - st.hi))
        exc = np.maximum(exc, 0.0)
        out = {}
        for code, name in enumerate(("zmp_A", "zmp_B", "zmp_point", "footspan")):
            sel = st.family == code
            if name in self.families:
                out[name] = float(exc[sel].max(initial=0.0))
        out["consistency"] = float(np.abs(self.A @ x - b).max())
        return out

    # ================================================================ inspection
    def assemble_qp(self) -> QP:
        """The last iteration's QP in the original form and layout of ``build_qp``.

        Built back from what DAQP was given: ``C = [C K | C V_b] S⁻¹`` row by row at the
        structural row indices, so comparing it with ``build_qp`` checks the reduced data.
        The point-contact half-planes of one polygon may come in another order than in
        ``build_qp`` (the same set of rows).
        """
        if self.last is None:
            raise RuntimeError("no iteration solved yet")
        st = self.last["st"]
        phase = self.last["phase"]
        H = self._hessian(self._rows(phase))
        C = np.zeros((self.m, self.n))
        l = np.full(self.m, -np.inf)
        u = np.full(self.m, np.inf)
        ids = st.row_id
        CS = np.hstack([st.Mz, st.Mb])
        C[ids] = np.linalg.solve(st.S.T, CS.T).T
        l[ids], u[ids] = st.lo, st.hi
        # rows whose bounds are both infinite carry no constraint: zero them like build_qp
        C[~(np.isfinite(l) | np.isfinite(u))] = 0.0
        return QP(
            H=H,
            g=self.last["G"] @ self.last["zv"],
            C=C,
            l=l,
            u=u,
            A=self.A.copy(),
            b=self.last["b"].copy(),
            layout=self.lay,
            families=dict(self.families),
            one_sided=("zmp_point",) if self.point else (),
        )
