"""The MPC quadratic program of D2.6 (eqs. 14-26), built from plain data.

Decision vector (n_V = 12 + 4M + 8M_P = 108 with Table 1)::

    v = [x_A0 (6), x_B0 (6), U_A (2M), U_B (2M), P (8 M_P)]

where x̃_0 = [x_A0; x_B0] is the free initial auxiliary state of Section 3.3, U_A, U_B
the auxiliary jerks (15)-(16) and P the predicted footholds, leg-major then foothold
index then (x, y). Current footholds are data. The global state and input follow from
(14)-(15) and (19)-(20): x_k = α x_A,k + (1-α) x_B,k, u_k = α u_A,k + (1-α) u_B,k.

The QP is ``min ½ vᵀHv + gᵀv  s.t.  l ≤ C v ≤ u,  A v = b`` with

* costs (23) J_vel, (24) J_footstep, (25) J_acc and J_jerk (inputs u_0..u_{M-1}), plus
  the regularisations and the terminal cost documented in ``docs/method.md``;
* the auxiliary ZMP constraints of Section 3.2: each auxiliary ZMP z_s,k (s ∈ {A, B})
  lies in its equivalent-biped support: the hull of both δp-squares where both
  footholds are data, else the δp-square around a designated point ``(1 - w) p_a + w p_b``
  of the pair, which is linear in the footholds (data or variables);
* the footspan constraint (26) for every pair of Table 1 and every combination of
  footholds of the two legs that stand at the same time;
* the initial-state consistency (22) as equalities.

Rows that are inactive at a given phase stay in the structure with infinite bounds,
so the row count is the structural size: 8M one-sided ZMP rows (2 systems × M knots ×
6 half-planes, see :func:`support_rows`) and 4 pairs × 2M_P combinations × 4
half-planes footspan rows.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.spatial import ConvexHull

from ...legs import FOOTSPAN_PAIRS
from ..cart_table import Prediction, build_prediction, dcm_velocity_matrix, zmp_matrix
from ..gait import GaitPhase
from ..params import Params


@dataclass(frozen=True)
class Layout:
    """Where each block of the decision vector lives."""

    M: int
    M_P: int

    @property
    def n(self) -> int:
        return 12 + 4 * self.M + 8 * self.M_P

    @property
    def xA0(self) -> slice:
        return slice(0, 6)

    @property
    def xB0(self) -> slice:
        return slice(6, 12)

    @property
    def UA(self) -> slice:
        return slice(12, 12 + 2 * self.M)

    @property
    def UB(self) -> slice:
        return slice(12 + 2 * self.M, 12 + 4 * self.M)

    @property
    def P(self) -> slice:
        return slice(12 + 4 * self.M, self.n)

    def foothold(self, leg: int, index: int) -> int:
        """Column of the x coordinate of predicted foothold ``index`` (1..M_P) of ``leg``."""
        return 12 + 4 * self.M + 2 * (leg * self.M_P + index - 1)


@dataclass(frozen=True)
class Maps:
    """Linear maps from the decision vector to the predicted trajectories (constant).

    Attributes:
        X: (M+1, 6, n) global state x_k; the free part uses x̃_0 through (19)-(20).
        XA, XB: (M+1, 6, n) auxiliary states.
        U: (M, 2, n) global jerk u_k.
        ZA, ZB, Z: (M+1, 2, n) auxiliary and global ZMPs (eq. 4 with C_zmp corrected).
        dcm: (2, n) terminal DCM velocity map; Zbez: (M, 3, 2, n) Bézier ZMP control points.
        traj: (12(M+1) + 2M, n) rows of X, Z, ZA, ZB and U stacked, to evaluate a plan with
            one product (:func:`centauro_gait.planning.plan.make_plan`).
    """

    layout: Layout
    prediction: Prediction
    X: np.ndarray
    XA: np.ndarray
    XB: np.ndarray
    U: np.ndarray
    Z: np.ndarray
    ZA: np.ndarray
    ZB: np.ndarray
    dcm: np.ndarray
    Zbez: np.ndarray
    traj: np.ndarray


def build_maps(params: Params, prediction: Prediction | None = None) -> Maps:
    """Condensed maps of (10) and (14)-(21) for the given parameters."""
    M, a = params.M, params.alpha
    lay = Layout(M, params.M_P)
    pred = prediction if prediction is not None else build_prediction(M, params.dt)
    n = lay.n
    XA = np.zeros((M + 1, 6, n))
    XB = np.zeros((M + 1, 6, n))
    XA[:, :, lay.xA0] = pred.S
    XB[:, :, lay.xB0] = pred.S
    XA[:, :, lay.UA] = pred.T
    XB[:, :, lay.UB] = pred.T
    X = a * XA + (1 - a) * XB
    U = np.zeros((M, 2, n))
    idx = np.arange(M)
    for ax in range(2):
        U[idx, ax, lay.UA.start + 2 * idx + ax] = a
        U[idx, ax, lay.UB.start + 2 * idx + ax] = 1 - a
    Cz = zmp_matrix(params.omega)
    Z = np.einsum("ij,kjn->kin", Cz, X)
    ZA = np.einsum("ij,kjn->kin", Cz, XA)
    ZB = np.einsum("ij,kjn->kin", Cz, XB)
    return Maps(
        layout=lay,
        prediction=pred,
        X=X,
        XA=XA,
        XB=XB,
        U=U,
        Z=Z,
        ZA=ZA,
        ZB=ZB,
        dcm=dcm_velocity_matrix(params.omega) @ X[M],
        Zbez=_bezier_zmp(params, X, U),
        traj=np.concatenate([A.reshape(-1, n) for A in (X, Z, ZA, ZB, U)]),
    )


def _bezier_zmp(params: Params, X: np.ndarray, U: np.ndarray) -> np.ndarray:
    """(M, 3, 2, n): Bézier control points P1, P2, P3 of the global ZMP on each interval.

    Under constant jerk u_k the ZMP on [t_k, t_k + Δt] is the cubic
    z(τ) = z_k + (ċ_k - u_k/ω²) τ + c̈_k τ²/2 + u_k τ³/6 (from eq. 4 and (5)), whose Bézier
    control points over s = τ/Δt are linear in (x_k, u_k):
    P0 = z_k, P1 = P0 + a1Δt/3, P2 = P0 + 2a1Δt/3 + a2Δt²/3, P3 = z_{k+1}.
    The curve lies in the convex hull of its control points, so P0..P3 inside a convex
    polygon keep the whole interval inside it.
    """
    dt, w2 = params.dt, params.omega**2
    Z0 = np.einsum("ij,kjn->kin", zmp_matrix(params.omega), X[:-1])
    a1 = X[:-1, 2:4] - U / w2
    a2 = 0.5 * X[:-1, 4:6]
    a3 = U / 6.0
    P1 = Z0 + a1 * dt / 3
    P2 = Z0 + 2 * a1 * dt / 3 + a2 * dt**2 / 3
    P3 = Z0 + a1 * dt + a2 * dt**2 + a3 * dt**3
    return np.stack([P1, P2, P3], axis=1)


@dataclass
class QP:
    """A built MPC QP: min ½vᵀHv + gᵀv s.t. l ≤ Cv ≤ u, Av = b.

    Attributes:
        families: row slices of C per constraint family ("zmp_A", "zmp_B", "footspan").
    """

    H: np.ndarray
    g: np.ndarray
    C: np.ndarray
    l: np.ndarray
    u: np.ndarray
    A: np.ndarray
    b: np.ndarray
    layout: Layout
    families: dict[str, slice]

    @property
    def n_variables(self) -> int:
        return self.H.shape[0]

    one_sided: tuple[str, ...] = ()

    @property
    def n_inequalities(self) -> int:
        """Structural number of one-sided inequality rows (two per two-sided row)."""
        one = sum(self.families[f].stop - self.families[f].start for f in self.one_sided)
        return 2 * self.C.shape[0] - one

    @property
    def n_active_inequalities(self) -> int:
        """One-sided rows with a finite bound at this phase."""
        return int(np.isfinite(self.l).sum() + np.isfinite(self.u).sum())

    @property
    def n_equalities(self) -> int:
        return self.A.shape[0]

    def violations(self, v: np.ndarray) -> dict[str, float]:
        """Largest violation of each constraint family at ``v`` (0 when satisfied)."""
        Cv = self.C @ v
        out = {}
        for name, sl in self.families.items():
            lo = np.where(np.isfinite(self.l[sl]), self.l[sl] - Cv[sl], 0.0)
            hi = np.where(np.isfinite(self.u[sl]), Cv[sl] - self.u[sl], 0.0)
            out[name] = float(max(0.0, lo.max(initial=0.0), hi.max(initial=0.0)))
        out["consistency"] = float(np.abs(self.A @ v - self.b).max(initial=0.0))
        return out

    def objective(self, v: np.ndarray) -> float:
        return float(0.5 * v @ self.H @ v + self.g @ v)


def _foothold_expr(
    lay: Layout, leg: int, index: int, feet: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """(L (2, n), c (2,)) with p_{leg,index} = L v + c."""
    L = np.zeros((2, lay.n))
    if index == 0:
        return L, np.asarray(feet[leg], dtype=float).copy()
    col = lay.foothold(leg, index)
    L[0, col] = 1.0
    L[1, col + 1] = 1.0
    return L, np.zeros(2)


def support_targets(
    params: Params, lay: Layout, phase: GaitPhase, feet: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Designated support point of each auxiliary system at knots 1..M.

    Returns (L (2, M, 2, n), c (2, M, 2)): target_s,k = L[s, k-1] v + c[s, k-1].
    """
    M = params.M
    L = np.zeros((2, M, 2, lay.n))
    c = np.zeros((2, M, 2))
    for s, (a, b) in enumerate(phase.pairs):
        for k in range(1, M + 1):
            w = float(phase.weight[k, s])  # 1 while a swings, 0 while b swings (gait.py)
            for leg, coef in ((a, 1.0 - w), (b, w)):
                if coef == 0.0:
                    continue
                Lj, cj = _foothold_expr(lay, leg, int(phase.foothold[k, leg]), feet)
                L[s, k - 1] += coef * Lj
                c[s, k - 1] += coef * cj
    return L, c


def _halfplanes(points: np.ndarray, margin: float) -> tuple[np.ndarray, np.ndarray]:
    """(N (m, 2), d (m,)) with N z ≤ d ⇔ z in hull(points) shrunk by ``margin``."""
    hull = ConvexHull(points)
    eq = hull.equations  # a·z + c ≤ 0 inside, ‖a‖ = 1
    return eq[:, :2], -eq[:, 2] - margin


def point_support_rows(
    params: Params, phase: GaitPhase, maps: Maps, feet: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows keeping the global ZMP inside the point-contact polygon, ``zmp_margin`` inside.

    Half-planes (12) of the hull of the stance feet are linear in the ZMP when the feet are
    data. They are imposed

    * at knot k when every stance foot stands on its current (fixed) foothold, and at knot 1
      (the next executed knot) always, with the stance feet that are fixed (a foot landing
      at t_1 is left out: the triangle of the other three lies inside the polygon);
    * between knots, on every interval [t_k, t_k+1] whose stance feet (those of t_k) are all
      fixed, through the Bézier control points P1, P2, P3 of the cubic ZMP (see
      :func:`_bezier_zmp`): the whole executed interval then stays inside, not just samples.

    Structure: 4 rows per knot and 3 × 4 rows per interval (one-sided).
    """
    M, n = params.M, maps.layout.n
    C = np.zeros((M, 4, 4, n))  # [interval/knot, point (knot, P1, P2, P3), edge, n]
    hi = np.full((M, 4, 4), np.inf)
    cache: dict[tuple[int, ...], tuple[np.ndarray, np.ndarray]] = {}

    def planes(legs: tuple[int, ...]):
        if legs not in cache:
            cache[legs] = _halfplanes(np.asarray(feet)[list(legs)], params.zmp_margin)
        return cache[legs]

    fixed = phase.stance & (phase.foothold == 0)
    all_fixed = np.all(fixed == phase.stance, axis=1)
    for k in range(1, M + 1):
        legs = tuple(int(j) for j in np.flatnonzero(fixed[k]))
        if len(legs) >= 3 and (all_fixed[k] or k == 1):
            N, d = planes(legs)
            C[k - 1, 0, : len(d)] = N @ maps.Z[k]
            hi[k - 1, 0, : len(d)] = d
        if params.zmp_between_knots and all_fixed[k - 1]:
            legs0 = tuple(int(j) for j in np.flatnonzero(phase.stance[k - 1]))
            if len(legs0) >= 3:
                N, d = planes(legs0)
                C[k - 1, 1:, : len(d)] = np.einsum("ej,pjn->pen", N, maps.Zbez[k - 1])
                hi[k - 1, 1:, : len(d)] = d
    return C.reshape(-1, n), np.full(hi.size, -np.inf), hi.reshape(-1)


def support_rows(
    params: Params,
    phase: GaitPhase,
    s: int,
    Zs: np.ndarray,
    Lt: np.ndarray,
    ct: np.ndarray,
    feet: np.ndarray,
    skip: np.ndarray | None = None,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rows l ≤ C v ≤ u keeping auxiliary ZMP z_s,k in its equivalent-biped support, k = 1..M.

    Knots where ``skip[k-1]`` is true keep inactive rows (``support="hybrid"``: there the
    global ZMP is bounded by the exact polygon of the known feet instead).

    Three two-sided rows per knot (normals e_x, e_y and n_⊥):

    * both legs of the pair stand on their current (fixed) footholds p_a, p_b: z_s,k lies in
      the hull of their two δp-squares, the centrally symmetric hexagon
      segment[p_a, p_b] ⊕ square(δp), whose facet normals are ±e_x, ±e_y and ±n_⊥ (normal
      to p_b - p_a). Linear because p_a, p_b are data;
    * otherwise (a variable foothold, or one leg swinging): z_s,k lies in the δp-square
      around the designated point (1 - w) p_a + w p_b (linear in the footholds); the n_⊥
      row is inactive (infinite bounds).
    """
    M, n = params.M, Zs.shape[-1]
    a, b = phase.pairs[s]
    half = 0.5 * np.asarray(params.delta_p)
    C = np.zeros((M, 3, n))
    lo = np.full((M, 3), -np.inf)
    hi = np.full((M, 3), np.inf)
    for k in range(1, M + 1):
        if skip is not None and skip[k - 1]:
            continue
        z = Zs[k - 1]
        fixed = (
            phase.stance[k, a]
            and phase.stance[k, b]
            and phase.foothold[k, a] == 0
            and phase.foothold[k, b] == 0
        )
        if fixed:
            pa, pb = np.asarray(feet[a], float), np.asarray(feet[b], float)
            m, d = 0.5 * (pa + pb), pb - pa
            C[k - 1, :2] = z
            lo[k - 1, :2] = m - 0.5 * np.abs(d) - half
            hi[k - 1, :2] = m + 0.5 * np.abs(d) + half
            nd = np.linalg.norm(d)
            if nd > 1e-9:
                nrm = np.array([-d[1], d[0]]) / nd
                h3 = float(np.abs(nrm) @ half)
                C[k - 1, 2] = nrm @ z
                lo[k - 1, 2] = nrm @ m - h3
                hi[k - 1, 2] = nrm @ m + h3
        else:
            C[k - 1, :2] = z - Lt[k - 1]
            lo[k - 1, :2] = ct[k - 1] - half
            hi[k - 1, :2] = ct[k - 1] + half
    return C.reshape(3 * M, n), lo.reshape(3 * M), hi.reshape(3 * M)


def build_qp(
    params: Params,
    phase: GaitPhase,
    x0: np.ndarray,
    v_ref: np.ndarray,
    feet: np.ndarray,
    maps: Maps | None = None,
) -> QP:
    """Build the whole QP from scratch (the reference implementation).

    Args:
        params: Planner parameters.
        phase: Gait phase over the horizon (stance, foothold indices, designation).
        x0: Measured CoM state (6,) at knot 0.
        v_ref: Velocity reference (2,), held over the horizon.
        feet: (4, 2) current footholds (report order); for a swinging leg, its lift-off point.
        maps: Prediction maps; rebuilt when not given.
    """
    maps = build_maps(params) if maps is None else maps
    lay = maps.layout
    M, M_P, n = params.M, params.M_P, lay.n
    v_ref = np.asarray(v_ref, dtype=float)
    nominal = params.nominal_offsets
    H = np.zeros((n, n))
    g = np.zeros(n)

    def lsq(L: np.ndarray, res0: np.ndarray, w: float | np.ndarray) -> None:
        """Add ½ Σ w ‖L v + res0‖² (rows of L, weights per row)."""
        nonlocal g
        L = L.reshape(-1, n)
        res0 = np.asarray(res0, dtype=float).reshape(-1)
        w = np.broadcast_to(
            np.asarray(w, dtype=float).reshape(-1) if np.ndim(w) else np.asarray(w), res0.shape
        )
        WL = L * w[:, None]
        H[:] += L.T @ WL
        g += WL.T @ res0

    # the reference is tracked only where the gait walks (not in rest/preparation slots)
    v_knots = np.where(phase.walking[:, None], v_ref[None, :], 0.0)
    w_vel = np.tile(np.asarray(params.w_vel), M)
    # (23) velocity tracking, k = 1..M
    lsq(maps.X[1:, 2:4], -v_knots[1:].reshape(-1), w_vel)
    # (25) acceleration, k = 1..M, and jerk, k = 0..M-1 (the report's index typo fixed)
    lsq(maps.X[1:, 4:6], np.zeros(2 * M), params.w_acc)
    lsq(maps.U, np.zeros(2 * M), params.w_jerk)
    # auxiliary jerk regularisation (fixes the split of Section 3.3)
    lsq(np.eye(n)[lay.UA.start : lay.UB.stop], np.zeros(4 * M), params.w_aux_jerk)
    # terminal capturability: ċ_M + c̈_M/ω = v_ref (ξ_M - z_M = v_ref/ω)
    lsq(maps.dcm, -v_knots[M], params.w_terminal)

    # (24) footstep regularisation with lead: p_{j,k} - c_k - p̄_j - v_ref (t_mid - t_k)
    rows, res = [], []
    for j in range(4):
        for k in range(1, M + 1):
            i = int(phase.foothold[k, j])
            if not phase.stance[k, j] or (i == 0 and not params.footstep_cost_on_fixed):
                continue
            Lp, cp = _foothold_expr(lay, j, i, feet)
            lead = np.zeros(2)
            if params.footstep_lead and np.isfinite(phase.mid_stance[j, i]):
                lead = v_ref * phase.walk_time(phase.times[k], phase.mid_stance[j, i])
            rows.append(Lp - maps.X[k, 0:2])
            res.append(cp - nominal[j] - lead)
    if rows:
        lsq(np.array(rows), np.array(res), params.w_footstep)
    # every predicted foothold: weakly one stride ahead of the previous one
    for j in range(4):
        for i in range(1, M_P + 1):
            L1, c1 = _foothold_expr(lay, j, i, feet)
            L0, c0 = _foothold_expr(lay, j, i - 1, feet)
            lsq(L1 - L0, c1 - c0 - v_ref * params.T, params.w_foot_reg)

    # auxiliary ZMPs: centring cost and support constraints (Section 3.2)
    Lt, ct = support_targets(params, lay, phase, feet)
    ZS = (maps.ZA[1:], maps.ZB[1:])
    C_rows, lo_rows, hi_rows, families = [], [], [], {}
    row = 0
    skip = None
    if params.support == "hybrid":  # exact polygon where all stance feet are known
        known = phase.stance & (phase.foothold == 0)
        skip = np.all(known == phase.stance, axis=1)[1:]
    for s, name in enumerate(("zmp_A", "zmp_B")):
        Ls = (ZS[s] - Lt[s]).reshape(2 * M, n)
        cs = -ct[s].reshape(2 * M)
        lsq(Ls, cs, params.w_zmp_aux)
        Cs, ls, us = support_rows(params, phase, s, ZS[s], Lt[s], ct[s], feet, skip)
        C_rows.append(Cs)
        lo_rows.append(ls)
        hi_rows.append(us)
        families[name] = slice(row, row + Cs.shape[0])
        row += Cs.shape[0]

    # point-contact safety (beyond the report): the global ZMP in the wheels' polygon
    if params.support in ("point", "hybrid"):
        Cp, lp, up = point_support_rows(params, phase, maps, feet)
        C_rows.append(Cp)
        lo_rows.append(lp)
        hi_rows.append(up)
        families["zmp_point"] = slice(row, row + Cp.shape[0])
        row += Cp.shape[0]

    # (26) footspan over simultaneous stance combinations
    n_fs = len(FOOTSPAN_PAIRS) * 2 * M_P * 2
    Cf = np.zeros((n_fs, n))
    lf = np.full(n_fs, -np.inf)
    uf = np.full(n_fs, np.inf)
    r = 0
    for pidx, (i, j) in enumerate(FOOTSPAN_PAIRS):
        lo, hi = params.footspan_bounds(pidx)
        combos = phase.footspan_combos[pidx]
        if len(combos) > 2 * M_P:
            raise RuntimeError("internal: more footspan combinations than the structure holds")
        for slot in range(2 * M_P):
            if slot < len(combos):
                ci, cj = combos[slot]
                Li, c_i = _foothold_expr(lay, i, ci, feet)
                Lj, c_j = _foothold_expr(lay, j, cj, feet)
                Cf[r : r + 2] = Li - Lj
                lf[r : r + 2] = lo - (c_i - c_j)
                uf[r : r + 2] = hi - (c_i - c_j)
            r += 2
    C_rows.append(Cf)
    lo_rows.append(lf)
    hi_rows.append(uf)
    families["footspan"] = slice(row, row + n_fs)

    # (22) initial-state consistency
    A = np.zeros((6, n))
    A[:, lay.xA0] = params.alpha * np.eye(6)
    A[:, lay.xB0] = (1 - params.alpha) * np.eye(6)
    return QP(
        H=0.5 * (H + H.T),
        g=g,
        C=np.vstack(C_rows),
        l=np.concatenate(lo_rows),
        u=np.concatenate(hi_rows),
        A=A,
        b=np.asarray(x0, dtype=float).copy(),
        layout=lay,
        families=families,
        one_sided=("zmp_point",) if "zmp_point" in families else (),
    )
