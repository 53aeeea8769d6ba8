"""The cached strategy: the QP of :mod:`centauro_gait.planning.qp` per gait structure, by DAQP.

Same problem as :func:`centauro_gait.planning.qp.build.build_qp` (108 variables, same rows, from
the same family functions), arranged so that almost nothing is rebuilt per iteration: the
structure (:mod:`.structure`) is cached, its rows reduced once to the least-distance form of
:mod:`.reduction`; per iteration only the feet-dependent rows and every bound are refreshed
from the families' data functions.

**Warm start.** The multipliers of the previous solution, shifted by one knot (knot k now is
knot k + 1 then), give DAQP its initial working set (``sense`` bits active/lower). After a
touchdown the rows change meaning (a predicted foothold becomes data, the hull normals move)
and DAQP starts cold. A failed warm solve is retried cold before an error is raised.

**Checks.** Like :func:`centauro_gait.planning.solve.backends.solve`: DAQP's exit flag,
finiteness, and the largest violation of every constraint family at the returned ``v``
(``VIOLATION_TOL``) before a plan is returned; otherwise :class:`InfeasibleQPError` with
:class:`QPDiagnostics`.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

import daqp
import numpy as np
from scipy.linalg import blas

from ...exceptions import InfeasibleQPError, QPDiagnostics
from ..params import Params
from ..phase import GaitPhase
from ..qp.layout import Maps
from ..qp.point_polygon import mask_legs, polygon_halfplanes
from ..qp.problem import QP
from ..qp.support import SupportGeometry, box_bounds, support_geometry
from .backends import VIOLATION_TOL
from .reduction import left_mul_t
from .structure import FAMILY_CODES, Structure, StructureCache

#: What DAQP reads as an infinite bound.
DAQP_INF = 1e30
_ACTIVE, _LOWER = 1, 2
#: DAQP settings of the cached path (its defaults; iter_limit bounds a runaway warm start).
DAQP_SETTINGS = {"primal_tol": 1e-9, "dual_tol": 1e-12, "iter_limit": 2000}
#: Gradient maps memoised per structure (phase-cache templates sharing it; 2 in a steady walk).
TEMPLATES_PER_STRUCTURE = 8


@dataclass
class CachedResult:
    """Outcome of one cached iteration (times in s)."""

    x: np.ndarray
    status: str
    iterations: int
    setup_time: float
    solve_time: float
    objective: float
    cache_hit: bool
    warm: bool


class CachedQPSolver:
    """Builds and solves the MPC QP of one iteration from cached structure data.

    Args:
        params: Planner parameters.
        maps: Constant prediction maps (:func:`centauro_gait.planning.qp.layout.build_maps`).
        cache_size: Gait structures kept (least recently used dropped;
            :func:`.structure.default_cache_size` when ``None``).
        warm_start: Start DAQP from the previous working set shifted by one knot.
    """

    def __init__(
        self, params: Params, maps: Maps, cache_size: int | None = None, warm_start: bool = True
    ):
        self.params, self.maps, self.warm_start = params, maps, warm_start
        self.structures = StructureCache(params, maps, cache_size)
        sc = self.structures
        self.n, self.m, self.n_pt, self.families = sc.n, sc.m, sc.n_pt, sc.families
        self.A = sc.A
        self.eye = np.eye(self.n - 6)  # the reduced least-distance Hessian
        self.zero_f = np.zeros(self.n - 6)
        self._lam: np.ndarray | None = None
        self._geom: tuple | None = None  # (feet key, SupportGeometry, polygons {mask: (N, d)})
        self._geom_next: tuple | None = None  # the same for the feet ``prefetch`` predicted
        self._solved_feet: bytes | None = None
        self._Mz = np.empty((0, self.n - 6))  # rows handed to DAQP (grown on demand)
        self._Mb = np.empty((0, 6))
        self.last: dict | None = None

    @property
    def hits(self) -> int:
        return self.structures.hits

    @property
    def misses(self) -> int:
        return self.structures.misses

    def _template_maps(self, st: Structure, phase: GaitPhase, template) -> np.ndarray:
        """W = [R⁻ᵀ Nᵀ G; V₀ᵀ G] (n, 11) of the phase, memoised in ``st`` per phase-cache
        template (``None``: not); the memo goes with the structure when the LRU drops it."""
        if template is not None:
            W = st.templates.get(template)
            if W is not None:
                return W
        G = self.structures.gradient_map(st, phase)
        ns = self.structures.ns
        W = np.empty((self.n, G.shape[1]))
        Gt = G.T
        W[: self.n - 6] = left_mul_t(st.Rinv, ns.rows_n(Gt).T)
        W[self.n - 6 :] = ns.rows_v0(Gt).T
        if template is not None:
            if len(st.templates) >= TEMPLATES_PER_STRUCTURE:
                st.templates.pop(next(iter(st.templates)))
            st.templates[template] = W
        return W

    def _feet_data(self, st: Structure, feet: np.ndarray) -> tuple[bytes, SupportGeometry, dict]:
        """Support geometry and point polygons of the current feet (new at touchdowns only)."""
        self._geom = self._geometry(st, feet, self._geom)
        return self._geom

    def _geometry(self, st: Structure, feet: np.ndarray, current: tuple | None) -> tuple:
        """``current`` if it holds ``feet`` (else the prefetched or a new entry), with the
        polygons of ``st`` added."""
        pairs = st.pairs
        key = feet.tobytes() + pairs.tobytes()
        if current is None or current[0] != key:
            nxt = self._geom_next
            if nxt is not None and nxt[0] == key:
                current = nxt
            else:
                current = (key, support_geometry(self.params, pairs, feet), {})
        polys = current[2]
        for mask in st.pt_uniq:
            if mask not in polys:
                polys[mask] = polygon_halfplanes(feet[mask_legs(mask)], self.params.zmp_margin)
        return current

    def prefetch(self, phase: GaitPhase, key: tuple, template=None, feet=None) -> bool:
        """Idle-time work for a coming iteration with ``phase`` (and the current feet
        ``feet``, when given): its structure, its gradient maps and the feet's support
        geometry and polygons, built now so that :meth:`solve` finds them. Changes no
        solver state a plan depends on (warm start, last solution). True: a structure was
        built."""
        st, hit = self.structures.get(phase, key, prefetch=True)
        self._template_maps(st, phase, template)
        if feet is not None:
            feet = np.ascontiguousarray(feet, dtype=float)
            cur = self._geom if self._geom is not None else self._geom_next
            self._geom_next = self._geometry(st, feet, cur)
        return not hit

    def _buffers(self, st: Structure) -> tuple[np.ndarray, np.ndarray]:
        """(Mz, Mb) (m_r, n-6), (m_r, 6): the solver's row buffers for ``st``, static rows
        copied in (one buffer per solver, not per structure: the feet rows are rewritten every
        iteration anyway)."""
        m = st.n_rows
        if self._Mz.shape[0] < m:
            self._Mz = np.empty((m + 64, self.n - 6))
            self._Mb = np.empty((m + 64, 6))
        Mz, Mb = self._Mz[:m], self._Mb[:m]
        ms = st.Mz_static.shape[0]
        Mz[:ms] = st.Mz_static
        Mb[:ms] = st.Mb_static
        return Mz, Mb

    def _rows_and_bounds(self, st: Structure, feet: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(Mz, Mb) of ``st`` with the feet-dependent rows, and every bound of ``st``."""
        Mz, Mb = self._buffers(st)
        _, geom, polys = self._feet_data(st, feet)
        n_sup = len(st.sup_s)
        lo, hi = box_bounds(self.params, st.sup_s, st.sup_fixed, st.sup_cdat, geom, feet)
        st.lo[: 2 * n_sup] = lo.reshape(-1)
        st.hi[: 2 * n_sup] = hi.reshape(-1)
        st.lo[st.fsp_rows], st.hi[st.fsp_rows] = st.footspan.bounds(feet)
        hs = st.hex_s
        if len(hs):
            nrm = geom.normal[hs]
            hr = st.hex_rows
            np.matmul(nrm[:, None, :], st.hex_Z, out=Mz[hr][:, None, :])
            np.matmul(nrm[:, None, :], st.hex_B, out=Mb[hr][:, None, :])
            st.lo[hr] = geom.n_lo[hs]
            st.hi[hr] = geom.n_hi[hs]
        for r0, mask, ne, P, TZ, TB in st.pt_groups:
            r1 = r0 + ne * P
            N, d = polys[mask]  # (ne, 2), (ne,)
            np.matmul(N, TZ, out=Mz[r0:r1].reshape(ne, -1))
            np.matmul(N, TB, out=Mb[r0:r1].reshape(ne, -1))
            st.hi[r0:r1] = np.repeat(d, P)
        return Mz, Mb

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
    ) -> CachedResult:
        """Set up and solve the QP of this iteration; raise InfeasibleQPError on failure.

        ``template``: the :class:`PhaseCache` template of ``phase`` (memoises the gradient
        maps across iterations with the same relative phase), or ``None``.
        """
        t_start = time.perf_counter() if t_start is None else t_start
        feet = np.ascontiguousarray(feet, dtype=float)
        v_ref = np.asarray(v_ref, dtype=float)
        b = np.array(x0, dtype=float)
        st, hit = self.structures.get(phase, key)
        W = self._template_maps(st, phase, template)
        zv = np.empty(11)
        zv[0:2] = v_ref
        zv[2:10] = feet.reshape(8)
        zv[10] = 1.0
        sw = W @ zv  # [R⁻ᵀ Nᵀ g; V₀ᵀ g]
        nz = self.n - 6
        wz = sw[:nz] + st.Wb @ b
        Mz, Mb = self._rows_and_bounds(st, feet)
        # C v = Mz (z - w_z) + Mb b: bounds on Mz z
        shift = Mz @ wz - Mb @ b
        dl = np.maximum(st.lo + shift, -DAQP_INF)
        du = np.minimum(st.hi + shift, DAQP_INF)
        # a touchdown changes what rows mean (a predicted foothold becomes data, hull normals
        # change): the shifted working set is then worse than none (81 against 32 iterations)
        landed = self._solved_feet is not None and self._solved_feet != self._geom[0]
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
        self.last = dict(st=st, phase=phase, zv=zv, b=b, feet=feet, Mz=Mz, Mb=Mb)
        zz = float(z @ z)
        ok = flag >= 1 and math.isfinite(zz)
        if ok:
            zeta = z - wz
            Cv = Mz @ zeta + Mb @ b  # C v in original units
            worst = max(
                float((st.lo - Cv).max(initial=-np.inf)), float((Cv - st.hi).max(initial=-np.inf))
            )
            x = self.structures.ns.to_v(blas.dtrmv(st.Rinv, zeta), b)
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
        self._solved_feet = self._geom[0]
        # ½vᵀHv + gᵀv = ½‖z‖² - ½‖w‖² + ½bᵀ(V₀ᵀHV₀)b + (V₀ᵀg)ᵀb
        obj = 0.5 * (zz - float(wz @ wz)) + 0.5 * float(b @ st.Hb @ b) + float(sw[nz:] @ b)
        return CachedResult(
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
        for code, name in enumerate(FAMILY_CODES):
            sel = st.family == code
            if name in self.families:
                out[name] = float(exc[sel].max(initial=0.0))
        out["consistency"] = float(np.abs(self.A @ x - b).max())
        return out

    # ================================================================ inspection
    def assemble_qp(self) -> QP:
        """The last iteration's QP in the original form and layout of ``build_qp``.

        Built back from what DAQP was given: ``C = (C N) Nᵀ + (C V₀) A`` with
        ``C N = (C N R⁻¹) R`` row by row at the structural row indices, so comparing it with
        ``build_qp`` checks the reduced data.
        The point-contact half-planes of one polygon may come in another order than in
        ``build_qp`` (the same set of rows).
        """
        if self.last is None:
            raise RuntimeError("no iteration solved yet")
        st = self.last["st"]
        phase = self.last["phase"]
        H = self.structures.hessian_of(phase)
        C = np.zeros((self.m, self.n))
        l = np.full(self.m, -np.inf)
        u = np.full(self.m, np.inf)
        ids = st.row_id
        R = np.linalg.inv(st.Rinv)
        C[ids] = self.structures.ns.rows_back(self.last["Mz"] @ R, self.last["Mb"], self.A)
        l[ids], u[ids] = st.lo, st.hi
        # rows whose bounds are both infinite carry no constraint: zero them like build_qp
        C[~(np.isfinite(l) | np.isfinite(u))] = 0.0
        return QP(
            H=H,
            g=self.structures.gradient_map(st, phase) @ self.last["zv"],
            C=C,
            l=l,
            u=u,
            A=self.A.copy(),
            b=self.last["b"].copy(),
            layout=self.maps.layout,
            families=dict(self.families),
            one_sided=("zmp_point",) if self.n_pt else (),
        )
