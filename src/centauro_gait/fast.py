"""Fast MPC path: the QP of :mod:`centauro_gait.qp`, cached per gait structure, solved by DAQP.

Same problem as :func:`centauro_gait.qp.build_qp` (108 variables, same rows), arranged so that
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
knot k + 1 then), give DAQP its initial working set (``sense`` bits active/lower). A failed
warm solve is retried cold before an error is raised.

**Checks.** Like :func:`centauro_gait.solver.solve`: DAQP's exit flag, finiteness, and the
largest violation of every constraint family at the returned ``v`` (``VIOLATION_TOL``) before
a plan is returned; otherwise :class:`InfeasibleQPError` with :class:`QPDiagnostics`.
"""

from __future__ import annotations

import time
from collections import OrderedDict
from dataclasses import dataclass

import daqp
import numpy as np
from scipy.linalg import lapack

from .exceptions import InfeasibleQPError, QPDiagnostics
from .gait import GaitPhase
from .legs import FOOTSPAN_PAIRS
from .params import Params
from .qp import QP, Layout, Maps, _halfplanes
from .solver import VIOLATION_TOL

#: What DAQP reads as an infinite bound.
DAQP_INF = 1e30
_ACTIVE, _LOWER, _EQUALITY = 1, 2, 5
#: DAQP settings of the fast path (its defaults; iter_limit bounds a runaway warm start).
DAQP_SETTINGS = {"primal_tol": 1e-9, "dual_tol": 1e-12, "iter_limit": 2000}


@dataclass
class Structure:
    """Everything of one gait structure that does not change between iterations.

    Attributes:
        H: (n, n) Hessian.  Rinv: (n, n) ``R⁻¹`` with ``H = RᵀR``.
        G_feet: (n, 8) map of the current feet (flattened) to g (centring + regularisation).
        fs_mask: (M, 4) footstep (24) rows present at knots 1..M.
        fs_cols, fs_src: scatter of the footstep residuals onto predicted-foothold columns.
        sup_fixed: (2, M) both feet of the pair fixed (hexagon rows), else designated square.
        sup_cdat: (2, M, 4) weight of each current foothold in the designated point.
        M_sup: (2, M, 2, n) transformed rows e_x, e_y of the auxiliary supports.
        pt_sets: (M, 4) leg bitmask of the point-contact polygon per (knot, Bézier point), 0: none.
        pt_idx: flat indices of the entries of ``pt_sets`` in use; pt_MR: (len, 2, n) ``Z R⁻¹``.
        fsp_active, fsp_F, fsp_M: footspan rows in use, feet offset map, transformed rows.
        AR: (6, n) transformed consistency rows.
    """

    H: np.ndarray
    Rinv: np.ndarray
    G_feet: np.ndarray
    fs_mask: np.ndarray
    fs_cols: np.ndarray
    fs_src: np.ndarray
    sup_fixed: np.ndarray
    sup_cdat: np.ndarray
    M_sup: np.ndarray
    pt_sets: np.ndarray
    pt_idx: np.ndarray
    pt_MR: np.ndarray
    fsp_active: np.ndarray
    fsp_F: np.ndarray
    fsp_M: np.ndarray
    AR: np.ndarray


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
    R, info = lapack.dpotrf(H, lower=0, clean=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"Hessian not positive definite (dpotrf info {info})")
    Rinv, info = lapack.dtrtri(R, lower=0)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular Cholesky factor (dtrtri info {info})")
    return np.triu(Rinv)


class FastQPSolver:
    """Builds and solves the MPC QP of one iteration from cached structure data.

    Args:
        params: Planner parameters.
        maps: Constant prediction maps (:func:`centauro_gait.qp.build_maps`).
        cache_size: Gait structures kept (least recently used dropped; ~0.4 MB each).
        warm_start: Start DAQP from the previous working set shifted by one knot.
    """

    def __init__(
        self, params: Params, maps: Maps, cache_size: int = 256, warm_start: bool = True
    ):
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
        self.H_const = H
        self.G_reg_feet = G_reg_feet

        # ------------------------------------------------------------ constant maps
        self.Xc = np.ascontiguousarray(maps.X[1:, 0:2])  # (M, 2, n) CoM positions k = 1..M
        self.ZS = np.stack([maps.ZA[1:], maps.ZB[1:]])  # (2, M, 2, n)
        self.Zpt = np.stack(
            [maps.Z[1:], maps.Zbez[:, 0], maps.Zbez[:, 1], maps.Zbez[:, 2]], axis=1
        )  # (M, 4, 2, n): knot k and the Bézier points of interval [k-1, k]
        self.nominal = p.nominal_offsets
        self.half = 0.5 * np.asarray(p.delta_p)
        self.legs_ab = np.array(p.partition_legs)  # (2, 2)
        self.point = p.support == "point"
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
        # work arrays: equalities first (DAQP sense 5), then the inequality rows
        self.Mw = np.zeros((6 + self.m, n))
        self.lo = np.full(self.m, -np.inf)
        self.hi = np.full(self.m, np.inf)
        self.sense = np.zeros(6 + self.m, dtype=np.int32)
        self.eye = np.eye(n)
        self.zero_f = np.zeros(n)
        self._lam: np.ndarray | None = None
        self._hulls: dict[int, tuple[np.ndarray, np.ndarray]] = {}
        self._feet_key: bytes | None = None
        self.last: dict | None = None

    # ================================================================ structure
    def _rows(self, phase: GaitPhase):
        """Structural pieces in the original space (vectorised; also used by assemble_qp)."""
        p, lay, M, n = self.params, self.lay, self.M, self.n
        st, fh = phase.stance[1:], phase.foothold[1:]  # (M, 4), knots 1..M
        base = lay.P.start + 2 * (np.arange(4)[None, :] * p.M_P + fh - 1)  # column of x
        # footstep (24): rows p_{j,i} - c_k for stance feet
        fs_mask = st & ((fh > 0) | p.footstep_cost_on_fixed)
        Lf = np.broadcast_to(-self.Xc[:, None], (M, 4, 2, n)).copy()
        var = fs_mask & (fh > 0)
        kk, jj = np.nonzero(var)
        for ax in range(2):
            Lf[kk, jj, ax, base[kk, jj] + ax] += 1.0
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
        # footspan (26)
        Cf = np.zeros((self.n_fs, n))
        F = np.zeros((self.n_fs, 8))
        active = np.zeros(self.n_fs, dtype=bool)
        for pidx, (i, j) in enumerate(FOOTSPAN_PAIRS):
            combos = phase.footspan_combos[pidx]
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
        return dict(
            fs_mask=fs_mask, Lf=Lf, var=var, base=base, Ls=Ls, cdat=cdat, fixed=fixed,
            sets=sets, Cf=Cf, F=F, active=active,
        )

    def _build_structure(self, phase: GaitPhase) -> Structure:
        p, M, n = self.params, self.M, self.n
        rw = self._rows(phase)
        fs_mask, Lf, Ls = rw["fs_mask"], rw["Lf"], rw["Ls"]
        Lsel = Lf[fs_mask].reshape(-1, n)
        Lz = Ls.reshape(-1, n)
        H = self.H_const + p.w_footstep * (Lsel.T @ Lsel) + p.w_zmp_aux * (Lz.T @ Lz)
        H = 0.5 * (H + H.T)
        Rinv = _cholesky_inverse(H)
        # centring: g += -w Σ Lsᵀ ct, ct = cdat · feet
        G_cent = -p.w_zmp_aux * np.einsum("skan,skj->nja", Ls, rw["cdat"]).reshape(n, 8)
        # scatter of footstep residuals r (M, 4, 2) onto the predicted-foothold columns
        kk, jj = np.nonzero(rw["var"])
        base = rw["base"][kk, jj]
        src0 = (kk * 4 + jj) * 2
        fs_cols = np.concatenate([base, base + 1])
        fs_src = np.concatenate([src0, src0 + 1])
        pt_idx = np.flatnonzero(rw["sets"].ravel())
        pt_MR = self.Zpt.reshape(4 * M, 2, n)[pt_idx] @ Rinv
        return Structure(
            H=H,
            Rinv=Rinv,
            G_feet=self.G_reg_feet + G_cent,
            fs_mask=fs_mask,
            fs_cols=fs_cols,
            fs_src=fs_src,
            sup_fixed=rw["fixed"],
            sup_cdat=rw["cdat"],
            M_sup=(Lz @ Rinv).reshape(2, M, 2, n),
            pt_sets=rw["sets"],
            pt_idx=pt_idx,
            pt_MR=pt_MR,
            fsp_active=rw["active"],
            fsp_F=rw["F"],
            fsp_M=rw["Cf"] @ Rinv,
            AR=self.A @ Rinv,
        )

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
    def _walk_time_fn(self, phase: GaitPhase):
        """W(t): walking time accumulated since the first considered slot; walk_time = ΔW."""
        vals = np.asarray(phase.slot_values)
        slot = phase.slot_time
        xs = (phase.slot0 + np.arange(len(vals) + 1)) * slot
        cum = np.concatenate([[0.0], np.cumsum(np.where(vals >= 0, slot, 0.0))])
        go_on = len(vals) > 0 and vals[-1] >= 0

        def W(t: np.ndarray) -> np.ndarray:
            out = np.interp(t, xs, cum)
            if go_on:
                out = out + np.maximum(0.0, t - xs[-1])
            return out

        return W

    def _gradient(self, st: Structure, phase: GaitPhase, v_ref, feet) -> np.ndarray:
        p, M = self.params, self.M
        fflat = feet.reshape(8)
        vk = np.where(phase.walking[:, None], v_ref[None, :], 0.0)
        g = self.G_vel @ vk[1:].reshape(-1) + self.G_term @ vk[M]
        g += st.G_feet @ fflat + self.G_reg_v @ v_ref
        # footstep (24) residuals p - c - p̄ - lead, r (M, 4, 2)
        fh = phase.foothold[1:]
        r = np.where((fh == 0)[..., None], feet[None], 0.0) - self.nominal[None]
        if p.footstep_lead:
            mid = phase.mid_stance[np.arange(4)[None, :], fh]  # (M, 4)
            ok = np.isfinite(mid)
            W = self._walk_time_fn(phase)
            tau = np.where(ok, W(np.where(ok, mid, 0.0)) - W(phase.times[1:])[:, None], 0.0)
            r = r - tau[..., None] * v_ref
        r = np.where(st.fs_mask[..., None], r, 0.0)
        wf = p.w_footstep
        g -= wf * (r.sum(axis=1).reshape(-1) @ self.Xc.reshape(2 * M, -1))
        if st.fs_cols.size:
            g += wf * np.bincount(st.fs_cols, weights=r.reshape(-1)[st.fs_src], minlength=self.n)
        return g

    def _hull(self, mask: int, feet: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        h = self._hulls.get(mask)
        if h is None:
            legs = [j for j in range(4) if mask >> j & 1]
            h = _halfplanes(feet[legs], self.params.zmp_margin)
            self._hulls[mask] = h
        return h

    def _fill(self, st: Structure, feet: np.ndarray) -> None:
        """Rows and bounds of this iteration in Mw (transformed) and lo/hi (original)."""
        M, n = self.M, self.n
        fk = feet.tobytes()
        if fk != self._feet_key:
            self._hulls.clear()
            self._feet_key = fk
        Mw, lo, hi = self.Mw, self.lo, self.hi
        half = self.half
        Mw[:6] = st.AR
        # ---------------------------------------------------------- auxiliary supports
        pa, pb = feet[self.legs_ab[:, 0]], feet[self.legs_ab[:, 1]]  # (2, 2) per system
        m, d = 0.5 * (pa + pb), pb - pa
        nd = np.linalg.norm(d, axis=1)
        ok = nd > 1e-9
        nrm = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.where(ok, nd, 1.0)[:, None]
        h3 = np.abs(nrm) @ half
        c3 = np.einsum("sa,sa->s", nrm, m)
        ct = np.einsum("skj,ja->ska", st.sup_cdat, feet)  # (2, M, 2)
        fx = st.sup_fixed[..., None]
        sl = np.empty((2, M, 3))
        sh = np.empty((2, M, 3))
        sl[..., :2] = np.where(fx, (m - 0.5 * np.abs(d) - half)[:, None], ct - half)
        sh[..., :2] = np.where(fx, (m + 0.5 * np.abs(d) + half)[:, None], ct + half)
        f3 = st.sup_fixed & ok[:, None]
        sl[..., 2] = np.where(f3, (c3 - h3)[:, None], -np.inf)
        sh[..., 2] = np.where(f3, (c3 + h3)[:, None], np.inf)
        Ms = Mw[6 : 6 + 2 * self.n_sup].reshape(2, M, 3, n)
        Ms[:, :, :2] = st.M_sup
        Ms[:, :, 2] = np.einsum("sa,skan->skn", nrm, st.M_sup)
        r0 = 2 * self.n_sup
        lo[:r0], hi[:r0] = sl.reshape(-1), sh.reshape(-1)
        # ---------------------------------------------------------- point contacts
        if self.point:
            sets = st.pt_sets.reshape(-1)[st.pt_idx]
            N = np.zeros((len(sets), 4, 2))
            dd = np.full((len(sets), 4), np.inf)
            for mask in np.unique(sets):
                Nm, dm = self._hull(int(mask), feet)
                sel = sets == mask
                N[sel, : len(dm)] = Nm
                dd[sel, : len(dm)] = dm
            Mp = Mw[6 + r0 : 6 + r0 + self.n_pt].reshape(4 * M, 4, n)
            Mp[st.pt_idx] = np.matmul(N, st.pt_MR)
            hp = hi[r0 : r0 + self.n_pt].reshape(4 * M, 4)
            hp[:] = np.inf
            hp[st.pt_idx] = dd
            lo[r0 : r0 + self.n_pt] = -np.inf
            r0 += self.n_pt
        # ---------------------------------------------------------- footspan
        off = st.fsp_F @ feet.reshape(8)
        Mw[6 + r0 :] = st.fsp_M
        lo[r0:] = np.where(st.fsp_active, self.fsp_lo0 - off, -np.inf)
        hi[r0:] = np.where(st.fsp_active, self.fsp_hi0 - off, np.inf)

    def _shifted_lam(self) -> np.ndarray | None:
        """Previous multipliers moved one knot earlier (knot k now = knot k + 1 then)."""
        if self._lam is None:
            return None
        M = self.M
        lam = self._lam[6:]
        out = lam.copy()
        ns = self.n_sup
        for s in range(2):
            blk = lam[s * ns : (s + 1) * ns].reshape(M, 3)
            o = out[s * ns : (s + 1) * ns].reshape(M, 3)
            o[:-1] = blk[1:]
        if self.point:
            r0 = 2 * ns
            blk = lam[r0 : r0 + self.n_pt].reshape(M, 16)
            o = out[r0 : r0 + self.n_pt].reshape(M, 16)
            o[:-1] = blk[1:]
        return out

    def _daqp(self, dl, du, sense):
        return daqp.solve(self.eye, self.zero_f, self.Mw, du, dl, sense, **DAQP_SETTINGS)

    def solve(
        self,
        phase: GaitPhase,
        key: tuple,
        x0: np.ndarray,
        v_ref: np.ndarray,
        feet: np.ndarray,
        iteration: int | None = None,
        t_start: float | None = None,
    ) -> FastResult:
        """Set up and solve the QP of this iteration; raise InfeasibleQPError on failure."""
        t_start = time.perf_counter() if t_start is None else t_start
        feet = np.ascontiguousarray(feet, dtype=float)
        v_ref = np.asarray(v_ref, dtype=float)
        st, hit = self.structure(phase, key)
        g = self._gradient(st, phase, v_ref, feet)
        self._fill(st, feet)
        w = st.Rinv.T @ g
        shift = self.Mw @ w
        b = np.asarray(x0, dtype=float)
        dl = np.empty(6 + self.m)
        du = np.empty(6 + self.m)
        dl[:6] = du[:6] = b + shift[:6]
        dl[6:] = np.maximum(self.lo + shift[6:], -DAQP_INF)
        du[6:] = np.minimum(self.hi + shift[6:], DAQP_INF)
        sense = self.sense
        sense[:] = 0
        sense[:6] = _EQUALITY
        lam0 = self._shifted_lam() if self.warm_start else None
        warm = lam0 is not None
        if warm:
            up = (lam0 > 0) & np.isfinite(self.hi)
            low = (lam0 < 0) & np.isfinite(self.lo)
            sense[6:][up] = _ACTIVE
            sense[6:][low] = _ACTIVE | _LOWER
        t_solve = time.perf_counter()
        setup = t_solve - t_start
        y, _, flag, info = self._daqp(dl, du, sense)
        if warm and flag < 1:  # a bad working set: retry from scratch
            sense[6:] = 0
            y, _, flag, info = self._daqp(dl, du, sense)
        elapsed = time.perf_counter() - t_solve
        self.last = dict(st=st, phase=phase, g=g, b=b.copy(), feet=feet.copy())
        ok = flag >= 1 and np.all(np.isfinite(y))
        x = st.Rinv @ (y - w) if ok else None
        viol = self._violations(y - w, b) if ok else {}
        if not ok or max(viol.values()) > VIOLATION_TOL:
            self._lam = None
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
        self._lam = np.array(info["lam"])
        obj = float(0.5 * x @ st.H @ x + g @ x)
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

    def _violations(self, yw: np.ndarray, b: np.ndarray) -> dict[str, float]:
        """Largest violation per family at v = R⁻¹(y - w): C v = M (y - w) (original units)."""
        Cv = self.Mw @ yw
        r = Cv[6:]
        lo = np.where(np.isfinite(self.lo), self.lo - r, 0.0)
        hi = np.where(np.isfinite(self.hi), r - self.hi, 0.0)
        out = {
            name: float(max(0.0, lo[sl].max(initial=0.0), hi[sl].max(initial=0.0)))
            for name, sl in self.families.items()
        }
        out["consistency"] = float(np.abs(Cv[:6] - b).max())
        return out

    # ================================================================ inspection
    def assemble_qp(self) -> QP:
        """The last iteration's QP in the original form (same rows as ``build_qp``).

        The point-contact half-planes of a polygon may come in another order than in
        ``build_qp`` (same set of rows); everything else is row by row the same.
        """
        if self.last is None:
            raise RuntimeError("no iteration solved yet")
        st, phase, feet = self.last["st"], self.last["phase"], self.last["feet"]
        rw = self._rows(phase)
        M, n = self.M, self.n
        self._fill(st, feet)
        C = np.zeros((self.m, n))
        Cs = C[: 2 * self.n_sup].reshape(2, M, 3, n)
        Cs[:, :, :2] = rw["Ls"]
        pa, pb = feet[self.legs_ab[:, 0]], feet[self.legs_ab[:, 1]]
        d = pb - pa
        nd = np.linalg.norm(d, axis=1)
        nrm = np.stack([-d[:, 1], d[:, 0]], axis=1) / np.where(nd > 1e-9, nd, 1.0)[:, None]
        f3 = (rw["fixed"] & (nd > 1e-9)[:, None])[..., None]
        Cs[:, :, 2] = np.where(f3, np.einsum("sa,skan->skn", nrm, self.ZS), 0.0)
        r0 = 2 * self.n_sup
        if self.point:
            Cp = C[r0 : r0 + self.n_pt].reshape(4 * M, 4, n)
            sets = st.pt_sets.reshape(-1)[st.pt_idx]
            Z = self.Zpt.reshape(4 * M, 2, n)[st.pt_idx]
            for q, mask in enumerate(sets):
                Nm, _ = self._hull(int(mask), feet)
                Cp[st.pt_idx[q], : len(Nm)] = Nm @ Z[q]
            r0 += self.n_pt
        C[r0:] = rw["Cf"]
        return QP(
            H=st.H.copy(),
            g=self.last["g"].copy(),
            C=C,
            l=self.lo.copy(),
            u=self.hi.copy(),
            A=self.A.copy(),
            b=self.last["b"].copy(),
            layout=self.lay,
            families=dict(self.families),
            one_sided=("zmp_point",) if self.point else (),
        )
