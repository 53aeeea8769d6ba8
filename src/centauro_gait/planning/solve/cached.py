"""The cached strategy: the QP of :mod:`centauro_gait.planning.qp` per gait structure, by DAQP.

Same problem as :func:`centauro_gait.planning.qp.build.build_qp` (108 variables, same rows, from
the same family functions), arranged so that almost nothing is rebuilt per iteration: the
structure (:mod:`.structure`) is cached, its rows reduced once to the least-distance form of
:mod:`.reduction`; per iteration only the feet-dependent rows and every bound are refreshed
from the families' data functions.

**Turning.** With a turning heading plan the structure stays (the Hessian does not depend on
the headings): the turned residuals enter the gradient through one product with the
structure's reduced turning map, and the footspan rows (26) are written at the two headings of
each co-stance from the structure's reduced rows (:mod:`.turning`); the second copy of the
footspan rows follows the point-contact rows.

**Warm start.** The multipliers of the previous solution, shifted by one knot (knot k now is
knot k + 1 then), give DAQP its initial working set (``sense`` bits active/lower). After a
touchdown the rows change meaning (a predicted foothold becomes data, the hull normals move)
and DAQP starts cold (a landing is told by the distances between the feet, which the turning
frame of a turning walk leaves unchanged). A failed warm solve is retried cold before an error
is raised.

**Working set ahead.** With prefetch's solve ahead, the step first solves on that solve's
working set, factored in idle time, and keeps the result only if it is the QP's optimum
(:mod:`.working_set`); otherwise DAQP solves as above.

**Checks.** Like :func:`centauro_gait.planning.solve.backends.solve`: DAQP's exit flag,
finiteness, and the largest violation of every constraint family at the returned ``v``
(``VIOLATION_TOL``) before a plan is returned; otherwise :class:`InfeasibleQPError` with
:class:`QPDiagnostics`.
"""

# Over the ~450-line guide (~595 lines): one solver's state (the three warm starts: shifted,
# predicted and by structural id, the buffers, the geometry, the solve ahead's affine maps) is
# shared by its setup, prefetch and solve; what needs no state lives in working_set.py,
# turning.py and inspection.py.

from __future__ import annotations

import math
import time

import daqp
import numpy as np
from scipy.linalg import blas

from ...exceptions import InfeasibleQPError, QPDiagnostics
from ..global_cost import cost_map
from ..multibody import polygon_shift
from ..params import Params
from ..phase import GaitPhase
from ..qp.layout import Maps
from ..qp.point_polygon import mask_legs, polygon_halfplanes
from ..qp.problem import QP
from ..qp.support import box_bounds, support_geometry
from .backends import VIOLATION_TOL
from .inspection import assemble_qp, violations
from .prepared import CachedResult, Prepared
from .reduction import left_mul_t
from .structure import Structure, StructureCache
from .turning import TurnTimes, turn_footspan, turn_map, turn_times, turned_residuals
from .working_set import (
    ACTIVE,
    INF,
    LOWER,
    affine_solution,
    sense_by_id,
    sense_of,
    solve_affine,
    solve_on,
    working_set,
)  # fmt: skip

#: A foot moved by more than this (m, change of a distance between feet) since the last solve:
#: it landed (rotations of the frame change the distances by ~1e-16 m).
LANDED_TOL = 1e-9
#: DAQP settings of the cached path (its defaults; iter_limit bounds a runaway warm start).
DAQP_SETTINGS = {"primal_tol": 1e-9, "dual_tol": 1e-12, "iter_limit": 2000}
#: Gradient maps memoised per structure (phase-cache templates sharing it; 2 in a steady walk).
TEMPLATES_PER_STRUCTURE = 8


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
        self._solved_feet: tuple | None = None  # (pairs, feet distances) of the last solve
        self._straight_turn: Structure | None = None  # the last held_turn_data structure
        # two sets of (Mz, Mb, lo, hi) handed to DAQP (grown on demand): the last solve's and
        # the one the next iteration (or prefetch) writes into
        self._bufs: list[tuple | None] = [None, None]
        self._last_buf = 1
        self._ahead: Prepared | None = None  # made by prefetch for the next solve
        #: (pairs, feet distances, DAQP sense per structural row id) of prefetch's solve ahead:
        #: the warm start of a next solve whose inputs differ (:meth:`_ahead_sense`)
        self._pred: tuple | None = None
        #: Iterations whose setup :meth:`prefetch` made (all but the state and the solve).
        self.prepared = 0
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
            _keep(st.templates, template, W)
        return W

    def turn_data(self, st: Structure, phase: GaitPhase, template) -> TurnTimes:
        """What a turning iteration of ``phase`` needs of ``st`` besides the heading plan: the
        structure's reduced turning map (:func:`.turning.turn_map`, made at its first turning
        iteration) and the times of the phase's turning terms (:func:`.turning.turn_times`),
        memoised in ``st`` per phase-cache template like the gradient maps (``None``: not).
        Returns the times. Also called in idle time for speculated command classes."""
        if st.turn_map is None:
            st.turn_map = turn_map(self.structures, st, phase)
        times = st.turns.get(template) if template is not None else None
        if times is None:
            times = turn_times(self.structures, st, phase)
            if template is not None:
                _keep(st.turns, template, times)
        return times

    def held_turn_data(self, st: Structure, phase: GaitPhase, template) -> None:
        """Idle time of a straight walk not told its next command: the turning data of
        ``st``, the held command's next structure, which a turn started at the next step with
        the same slots meets (:meth:`turn_data`). Those given so to the structure of an
        earlier call are dropped: a straight walk would otherwise leave a turn map (0.16 MB
        with Table 1) on every structure of its cache, 15 MB at the default limit (issue 20's
        memory bound, ``benchmarks/bench_memory.py``). A step that meets a dropped one makes
        it again (same data)."""
        old = self._straight_turn
        if old is not None and old is not st:
            old.turn_map = None
            old.turns.clear()
        self.turn_data(st, phase, template)
        self._straight_turn = st

    def _geometry(self, st: Structure, feet: np.ndarray, current: tuple | None) -> tuple:
        """``current`` if it holds ``feet`` (else the prefetched or a new entry), with the
        polygons of ``st`` added: (feet key, SupportGeometry, polygons {mask: (N, d)})."""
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

    def prefetch(
        self,
        phase: GaitPhase,
        key: tuple,
        template=None,
        feet=None,
        v_ref=None,
        heading=None,
        x0=None,
    ) -> bool:
        """Idle-time work for a coming iteration with ``phase``: its structure and gradient
        maps; with the feet ``feet`` (in the QP's frame) also their support geometry and
        polygons; with the reference ``v_ref`` too, everything :meth:`solve` would set up
        before DAQP (:class:`Prepared`, with the turning heading plan ``heading`` or None),
        which the next :meth:`solve` uses if its inputs are the same; with the predicted state
        ``x0`` too (the last plan's knot 1), that QP is solved ahead and its working set is
        the next solve's warm start (:meth:`_predicted_sense`). Changes no solver state a plan
        depends on (last solution; the warm start only decides where DAQP starts, not the
        optimum it converges to). True: a structure was built."""
        if feet is None or v_ref is None:
            st, hit = self.structures.get(phase, key, prefetch=True)
            self._template_maps(st, phase, template)
            if feet is not None:
                feet = np.ascontiguousarray(feet, dtype=float)
                cur = self._geom if self._geom is not None else self._geom_next
                self._geom_next = self._geometry(st, feet, cur)
            return not hit
        feet = np.array(feet, dtype=float)  # a copy: the caller's array may change
        v_ref = np.array(v_ref, dtype=float)
        try:
            self._ahead = self._prepare(phase, key, template, feet, v_ref, heading, True)
        except np.linalg.LinAlgError:
            raise
        except ValueError:  # mispredicted feet (e.g. a degenerate polygon): left to the step
            self._ahead = None
            return False
        self._pred = None
        if x0 is not None:
            S = self._ahead
            S.sense = self._predicted_sense(S, np.array(x0, dtype=float))
            if S.sense is not None:
                ids = np.zeros(self.structures.m_turn, dtype=np.int32)
                ids[S.st.row_id[: S.m]] = S.sense
                self._pred = (S.st.pairs.tobytes(), S.dist, ids)
        return not self._ahead.hit

    def _predicted_sense(self, S: Prepared, b: np.ndarray) -> np.ndarray | None:
        """The working set of the QP of ``S`` at the predicted state ``b``, solved now (idle
        time) from ``S``'s own warm start: the active rows of its solution as DAQP ``sense``.
        The step's state differs from ``b`` by the tracking error (a push, a measurement), so
        this is a warm start like the shifted one, only closer: after a touchdown, where the
        shifted set is dropped (cold, 80-190 iterations), and when the active set moves. The
        step's solve converges to the same optimum from any start (a strictly convex QP),
        retrying cold if the start fails. ``S.sense`` when this solve fails. Also keeps that
        working set with the factor of its rows in ``S.ws`` (:mod:`.working_set`), which the
        step tries first."""
        wz, dl, du = self._shifted(S, b)
        sense = np.zeros(len(dl), dtype=np.int32) if S.sense is None else S.sense.copy()
        _, _, flag, info = self._daqp(S.Mz, dl, du, sense)
        if flag < 1:
            return S.sense
        out = sense_of(info["lam"], dl, du)
        S.ws = working_set(S.Mz, out, ACTIVE, LOWER)
        p = self.params
        if S.ws is not None and p.zmp_model == "cart_table":  # bounds fixed in b
            nz = self.n - 6
            S.aff = affine_solution(S.ws, S.Mz, S.Mb, S.st.Wb, S.sw[:nz], S.lo, S.hi, b)
            if S.aff is not None and p.partition == "adaptive" and p.adaptive_rule == "cost":
                S.cost = cost_map(self.maps, self._v_map(S), S.inputs[0].walking, S.zv[0:2], p)
        return out

    def _v_map(self, S: Prepared) -> np.ndarray:
        """(n, 7) V with v = V[:, 0] + V[:, 1:] δb, the decision vector of the solution on the
        working set at the state b = b₀ + δb (``S.aff``): v = N R⁻¹ (z - w_z) + V₀ b, as
        :meth:`_checked` makes it from z."""
        nz, aff, ns = self.n - 6, S.aff, self.structures.ns
        zeta = np.empty((nz, 7), order="F")
        zeta[:, 0] = aff.z0 - S.sw[:nz] - S.st.Wb @ aff.b0
        zeta[:, 1:] = aff.z_b - S.st.Wb
        Y = blas.dtrmm(1.0, S.st.Rinv, zeta)  # R⁻¹ upper triangular
        E = np.zeros((6, 7))
        E[:, 0] = aff.b0
        E[:, 1:] = np.eye(6)
        return np.column_stack([ns.to_v(Y[:, c], E[:, c]) for c in range(7)])

    def cost_ahead(self, phase, key, template, x0, v_ref, feet, heading=None) -> float | None:
        """The global cost J of this iteration's plan (:mod:`~centauro_gait.planning.
        global_cost`) without solving: from the solve ahead's maps when prefetch prepared this
        very iteration (the inputs of :meth:`solve`) and its working set is the optimum at the
        state ``x0`` (:func:`.working_set.solve_affine`), else None. Changes no state."""
        feet = np.ascontiguousarray(feet, dtype=float)
        S = self._ahead_for(phase, key, template, feet, np.asarray(v_ref, dtype=float), heading)
        if S is None or S.cost is None:
            return None
        b = np.asarray(x0, dtype=float)
        if solve_affine(S.aff, b, DAQP_SETTINGS["dual_tol"]) is None:
            return None
        r = S.cost[0] + S.cost[1] @ (b - S.aff.b0)
        return float(r @ r)

    def _shifted(self, S: Prepared, b: np.ndarray, hi: np.ndarray | None = None) -> tuple:
        """(w_z, bounds on M_z z) of ``S`` at the state ``b``: C v = M_z (z - w_z) + M_b b.
        ``hi``: the upper bounds at ``b`` if already made (:meth:`_model_hi`)."""
        nz = self.n - 6
        wz = S.sw[:nz] + S.st.Wb @ b
        shift = S.Mz @ wz - S.Mb @ b
        dl = np.maximum(S.lo + shift, -INF)
        du = np.minimum((self._model_hi(S, b) if hi is None else hi) + shift, INF)
        return wz, dl, du

    def _model_hi(self, S: Prepared, b: np.ndarray) -> np.ndarray:
        """Upper bounds of ``S`` at the state ``b``: ``S.hi``, with ``zmp_model="swing_legs"``
        the polygon rows (12) moved by -N d (the swinging legs' ZMP shift d of
        :func:`~centauro_gait.planning.multibody.polygon_shift`, which depends on the state, so
        it is applied here and not in the prepared bounds): the reference path's rows."""
        if self.params.zmp_model == "cart_table":
            return S.hi
        phase, v_ref, feet = S.inputs[0], S.zv[0:2], S.zv[2:10].reshape(4, 2)
        d = polygon_shift(self.params, phase, b, v_ref, feet).reshape(-1, 2)
        hi = S.hi.copy()
        polys = S.geom[2]
        for (r0, mask, ne, P, _, _), g in zip(S.st.pt_groups, S.st.pt_points, strict=True):
            N = polys[mask][0]  # (ne, 2)
            hi[r0 : r0 + ne * P] -= (N @ d[g].T).reshape(-1)
        return hi

    def _inputs(self, phase, key, template, feet, v_ref, heading) -> tuple:
        """What a :class:`Prepared` depends on besides the structure cache (which only grows
        or drops entries, never changes one): compared by identity or bytes."""
        hk = None if heading is None else heading.psi.tobytes() + heading.rate.tobytes()
        return (
            phase, key, template, feet.tobytes(), v_ref.tobytes(), hk, self._lam,
            self._solved_feet,
        )  # fmt: skip

    def _ahead_for(self, phase, key, template, feet, v_ref, heading) -> Prepared | None:
        """The :class:`Prepared` of prefetch if it was made for exactly these inputs (``feet``
        and ``v_ref`` as float arrays), else None."""
        S = self._ahead
        if S is None or not self._same(
            S.inputs, self._inputs(phase, key, template, feet, v_ref, heading)
        ):
            return None
        return S

    def _same(self, a: tuple, b: tuple) -> bool:
        return a[0] is b[0] and a[6] is b[6] and a[7] is b[7] and a[1:6] == b[1:6]

    def _buffers(self, st: Structure, m: int) -> tuple:
        """(index, Mz, Mb, lo, hi) (m rows): the buffer set the last solve does not use, the
        static rows of ``st`` (``m``: its rows, ``st.n_rows`` or ``st.n_turn``) copied in."""
        i = 1 - self._last_buf
        bufs = self._bufs[i]
        if bufs is None or bufs[0].shape[0] < m:
            r = m + 64
            bufs = (np.empty((r, self.n - 6)), np.empty((r, 6)), np.empty(r), np.empty(r))
            self._bufs[i] = bufs
        Mz, Mb, lo, hi = (a[:m] for a in bufs)
        ms = st.Mz_static.shape[0]
        Mz[:ms] = st.Mz_static
        Mb[:ms] = st.Mb_static
        return i, Mz, Mb, lo, hi

    def _rows_and_bounds(self, st: Structure, feet: np.ndarray, m: int, turn, geom) -> tuple:
        """(buffer index, Mz, Mb, lo, hi) of ``st`` (``m`` rows) with the feet-dependent rows
        (support geometry and polygons ``geom``), the footspan rows at the headings ``turn``
        ((2, n_fs/2) angles of :func:`.turning.turn_footspan`, or None: straight) and every
        bound."""
        i, Mz, Mb, lo, hi = self._buffers(st, m)
        _, geom, polys = geom
        n_sup = len(st.sup_s)
        blo, bhi = box_bounds(self.params, st.sup_s, st.sup_fixed, st.sup_cdat, geom, feet)
        lo[: 2 * n_sup] = blo.reshape(-1)
        hi[: 2 * n_sup] = bhi.reshape(-1)
        if turn is None:
            lo[st.fsp_rows], hi[st.fsp_rows] = st.footspan.bounds(feet)
        else:
            turn_footspan(st, turn, feet, Mz, Mb, lo, hi)
        hs = st.hex_s
        if len(hs):
            nrm = geom.normal[hs]
            hr = st.hex_rows
            np.matmul(nrm[:, None, :], st.hex_Z, out=Mz[hr][:, None, :])
            np.matmul(nrm[:, None, :], st.hex_B, out=Mb[hr][:, None, :])
            lo[hr] = geom.n_lo[hs]
            hi[hr] = geom.n_hi[hs]
        for r0, mask, ne, P, TZ, TB in st.pt_groups:
            r1 = r0 + ne * P
            N, d = polys[mask]  # (ne, 2), (ne,)
            np.matmul(N, TZ, out=Mz[r0:r1].reshape(ne, -1))
            np.matmul(N, TB, out=Mb[r0:r1].reshape(ne, -1))
            lo[r0:r1] = -np.inf  # one-sided
            hi[r0:r1] = np.repeat(d, P)
        return i, Mz, Mb, lo, hi

    def _landed(self, st: Structure, dist: np.ndarray) -> bool:
        """A foot landed since the last solve (or the pairs changed): a touchdown changes what
        rows mean (a predicted foothold becomes data, hull normals change) and the shifted
        working set is then worse than none (81 against 32 iterations). Told by the distances
        between the feet ``dist``, which a turn of the QP's frame (a turning walk) leaves
        alone."""
        last = self._solved_feet
        if last is None:
            return False
        return last[0] != st.pairs.tobytes() or bool(np.abs(last[1] - dist).max() > LANDED_TOL)

    def _prepare(self, phase, key, template, feet, v_ref, heading, prefetch=False) -> Prepared:
        """The :class:`Prepared` of an iteration (``prefetch``: in idle time, counted apart)."""
        inputs = self._inputs(phase, key, template, feet, v_ref, heading)
        st, hit = self.structures.get(phase, key, prefetch=prefetch)
        m = st.n_rows if heading is None else st.n_turn
        sw, zv, q, turn = self._gradient(st, phase, template, v_ref, feet, heading)
        if prefetch:
            cur = self._geom if self._geom is not None else self._geom_next
            geom = self._geom_next = self._geometry(st, feet, cur)
        else:
            geom = self._geom = self._geometry(st, feet, self._geom)
        i, Mz, Mb, lo, hi = self._rows_and_bounds(st, feet, m, turn, geom)
        dist = _distances(feet)
        sense = None if prefetch else self._ahead_sense(st, dist, lo, hi)
        if sense is None and self.warm_start and not self._landed(st, dist):
            sense = self._warm_sense(st, lo, hi)
        return Prepared(st, hit, m, sw, zv, q, Mz, Mb, lo, hi, i, sense, dist, geom, inputs)

    def _ahead_sense(self, st: Structure, dist, lo, hi) -> np.ndarray | None:
        """The working set of prefetch's solve ahead (same time and predicted state, the
        command it was told or held) on the rows of ``st`` (:func:`.working_set.sense_by_id`),
        for a step whose inputs differ from the prepared ones (a command not told: its class's
        structure has other rows): closer than the last solve's set shifted by a knot, and
        there where a touchdown drops that set (the prediction saw the landing). None: nothing
        predicted, or the feet or pairs are not the predicted ones."""
        pred = self._pred
        if not self.warm_start or pred is None or pred[0] != st.pairs.tobytes():
            return None
        if np.abs(pred[1] - dist).max() > LANDED_TOL:
            return None
        return sense_by_id(pred[2], st.row_id[: len(lo)], lo, hi)

    def _warm_sense(self, st: Structure, lo, hi) -> np.ndarray | None:
        """DAQP ``sense`` from the previous multipliers moved one knot earlier (knot k now is
        knot k + 1 then); ``None`` when there is nothing to start from."""
        if self._lam is None:
            return None
        return sense_of(self._lam[st.warm_src[: len(lo)]], lo, hi)

    def _daqp(self, Mr, dl, du, sense):
        return daqp.solve(self.eye, self.zero_f, Mr, du, dl, sense, **DAQP_SETTINGS)

    def _gradient(self, st, phase, template, v_ref, feet, heading) -> tuple:
        """([R⁻ᵀ Nᵀ g; V₀ᵀ g] (n,), zv, turned residuals q or None, footspan angles or None)
        of this iteration: the gradient map of the phase (straight), or its feet columns and
        the turning map of :mod:`.turning` (turning; the times memoised like the maps)."""
        W = self._template_maps(st, phase, template)
        zv = np.empty(11)
        zv[0:2] = v_ref
        zv[2:10] = feet.reshape(8)
        zv[10] = 1.0
        if heading is None:
            return W @ zv, zv, None, None
        times = self.turn_data(st, phase, template)
        q, angles = turned_residuals(self.structures, phase, heading, v_ref, times)
        sw = W[:, 2:10] @ zv[2:10]
        sw += st.turn_map @ q
        return sw, zv, q, angles

    def _solve_prepared(self, S: Prepared, b: np.ndarray, hi: np.ndarray) -> tuple:
        """(w_z, z, exit flag, info, perf_counter at the solve's start) of the QP of ``S`` at
        the state ``b`` (upper bounds ``hi`` there): on the solve ahead's working set when it is
        the optimum (its affine maps, or the set itself), else by DAQP from ``S.sense``
        (cold when None), retried cold if that start fails."""
        tol_d = DAQP_SETTINGS["dual_tol"]
        if S.aff is not None:  # the solve ahead's working set, affine in the state
            wz, dl, du = S.sw[: self.n - 6] + S.st.Wb @ b, None, None
            t_solve = time.perf_counter()
            got = solve_affine(S.aff, b, tol_d)
        else:
            wz, dl, du = self._shifted(S, b, hi)
            t_solve = time.perf_counter()
            got = None if S.ws is None else solve_on(S.ws, S.Mz, dl, du, tol_d)
        if got is not None:
            return (wz, *got, t_solve)
        if dl is None:  # the working set is not the optimum at this state
            wz, dl, du = self._shifted(S, b, hi)
        warm = S.sense is not None
        sense = S.sense if warm else np.zeros(len(dl), dtype=np.int32)
        z, _, flag, info = self._daqp(S.Mz, dl, du, sense)
        if warm and flag < 1:  # a bad working set: retry from scratch
            sense[:] = 0
            z, _, flag, info = self._daqp(S.Mz, dl, du, sense)
        return wz, z, flag, info, t_solve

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
        heading=None,
    ) -> CachedResult:
        """Set up and solve the QP of this iteration; raise InfeasibleQPError on failure.

        ``template``: the :class:`PhaseCache` template of ``phase`` (memoises the gradient
        maps across iterations with the same relative phase), or ``None``. ``heading``: a
        turning heading plan (the QP of ``build_qp`` with it; module docstring of
        :mod:`.structure`), or ``None``.
        """
        t_start = time.perf_counter() if t_start is None else t_start
        feet = np.ascontiguousarray(feet, dtype=float)
        v_ref = np.asarray(v_ref, dtype=float)
        b = np.array(x0, dtype=float)
        S, self._ahead = self._ahead_for(phase, key, template, feet, v_ref, heading), None
        if S is not None:
            self.structures.hits += 1  # made by prefetch: a cached structure for the step
            self._geom, S.hit = S.geom, True
            self.prepared += 1
        else:
            S = self._prepare(phase, key, template, feet, v_ref, heading)
        self._pred = None  # prefetch's working set is of this iteration only
        st, m, Mz, Mb, lo = S.st, S.m, S.Mz, S.Mb, S.lo
        nz = self.n - 6
        hi = self._model_hi(S, b)  # once: the swing-leg shift depends on the state
        warm = S.sense is not None
        wz, z, flag, info, t_solve = self._solve_prepared(S, b, hi)
        elapsed = time.perf_counter() - t_solve
        self._last_buf = S.buf
        self.last = dict(
            st=st, phase=phase, zv=S.zv, q=S.q, b=b, feet=feet, Mz=Mz, Mb=Mb, m=m, lo=lo, hi=hi
        )
        x, zz = self._checked(st, z, flag, wz, b, lo, hi, iteration, elapsed)
        lam = np.zeros(self.structures.m_turn)
        lam[st.row_id[:m]] = info["lam"]
        self._lam = lam
        self._solved_feet = (st.pairs.tobytes(), S.dist)
        # ½vᵀHv + gᵀv = ½‖z‖² - ½‖w‖² + ½bᵀ(V₀ᵀHV₀)b + (V₀ᵀg)ᵀb
        obj = 0.5 * (zz - float(wz @ wz)) + 0.5 * float(b @ st.Hb @ b) + float(S.sw[nz:] @ b)
        return CachedResult(
            x=x,
            status=f"exitflag {flag}",
            iterations=int(info["iterations"]),
            setup_time=t_solve - t_start,
            solve_time=elapsed,
            objective=obj,
            cache_hit=S.hit,
            warm=warm,
        )

    def _checked(self, st, z, flag, wz, b, lo, hi, iteration, elapsed) -> tuple:
        """(v, ‖z‖²) of DAQP's answer ``z`` after the checks of the module docstring, or
        InfeasibleQPError (with the largest violation per family)."""
        zz = float(z @ z)
        ok = flag >= 1 and math.isfinite(zz)
        if ok:
            zeta = z - wz
            Cv = self.last["Mz"] @ zeta + self.last["Mb"] @ b  # C v in original units
            worst = max(
                float((lo - Cv).max(initial=-np.inf)), float((Cv - hi).max(initial=-np.inf))
            )
            x = self.structures.ns.to_v(blas.dtrmv(st.Rinv, zeta), b)
            eq = float(np.abs(self.A @ x - b).max())
            ok = worst <= VIOLATION_TOL and eq <= VIOLATION_TOL
        if ok:
            return x, zz
        self._lam = None
        viol = {}
        if flag >= 1 and math.isfinite(zz):
            viol = violations(self, st, Cv, x, b, lo, hi)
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

    # ================================================================ inspection
    def assemble_qp(self) -> QP:
        """The last iteration's QP in the original form and layout of ``build_qp``
        (:func:`.inspection.assemble_qp`)."""
        return assemble_qp(self)


_PAIR_I, _PAIR_J = np.triu_indices(4, 1)


def _distances(feet: np.ndarray) -> np.ndarray:
    """(6,) distances between the four feet (m)."""
    d = feet[_PAIR_I] - feet[_PAIR_J]
    return np.hypot(d[:, 0], d[:, 1])


def _keep(memo: dict, template, value) -> None:
    """``memo[template] = value``, the oldest entry dropped beyond
    :data:`TEMPLATES_PER_STRUCTURE` (a structure's per-template memos)."""
    if len(memo) >= TEMPLATES_PER_STRUCTURE:
        memo.pop(next(iter(memo)))
    memo[template] = value
