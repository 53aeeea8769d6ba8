"""The MPC quadratic program of D2.6 (eqs. 14-26), built from scratch: the reference path.

``min ½ vᵀHv + gᵀv  s.t.  l ≤ C v ≤ u,  A v = b`` over the decision vector of
:mod:`~centauro_gait.planning.qp.layout`, assembled from one function per family:

* costs: velocity tracking (23) and the terminal cost (:mod:`.tracking`), acceleration, jerk (25)
  and auxiliary jerk (:mod:`.smoothness`), footsteps (24) and foothold regularisation
  (:mod:`.footsteps`), auxiliary centring (:mod:`.support`); the weights are documented in
  ``docs/method.md``;
* rows: the auxiliary supports of Section 3.2 (:mod:`.support`), the point-contact polygon (12)
  (:mod:`.point_polygon`, ``support="point"``/``"hybrid"``), the footspan (26) (:mod:`.footspan`);
* the initial-state consistency (22) as equalities (:mod:`.consistency`).

Rows inactive at a given phase stay in the structure with infinite bounds, so the row count is
the structural size (see ``docs/method.md`` for the accounting against Table 1). The cached
strategy (:mod:`centauro_gait.planning.solve.cached`) uses the same family functions.
"""

from __future__ import annotations

import numpy as np

from ..heading import HeadingPlan
from ..multibody import polygon_shift
from ..params import Params
from ..phase import GaitPhase
from .consistency import consistency
from .footspan import footspan_rows, turned_footspan_rows
from .footsteps import foothold_regularisation, footstep_term
from .layout import Maps, build_maps
from .point_polygon import point_matrix, point_sets
from .problem import QP, LsqTerm
from .smoothness import acceleration, auxiliary_jerk, jerk
from .support import centring_term, support_matrix, support_structure
from .tracking import terminal_capturability, velocity_tracking


def constant_terms(params: Params, maps: Maps) -> list[LsqTerm]:
    """Cost families whose rows depend on the parameters only."""
    return [acceleration(params, maps), jerk(params, maps), auxiliary_jerk(params, maps)]


def cost_terms(
    params: Params, maps: Maps, phase: GaitPhase, sup=None, heading=None
) -> list[LsqTerm]:
    """Every cost family of the QP for ``phase``, in the order they are summed (``heading``: a
    turning heading plan, the frame-dependent terms in the predicted headings)."""
    sup = support_structure(params, maps, phase) if sup is None else sup
    return [
        velocity_tracking(params, maps, phase.walking, heading),
        *constant_terms(params, maps),
        terminal_capturability(params, maps, phase.walking, heading),
        footstep_term(params, maps, phase, heading=heading),
        foothold_regularisation(params, maps, phase, heading),
        centring_term(params, sup),
    ]


def build_qp(
    params: Params,
    phase: GaitPhase,
    x0: np.ndarray,
    v_ref: np.ndarray,
    feet: np.ndarray,
    maps: Maps | None = None,
    heading: HeadingPlan | None = None,
) -> QP:
    """Build the whole QP from scratch (the reference implementation).

    Args:
        params: Planner parameters.
        phase: Gait phase over the horizon (stance, foothold indices, designation).
        x0: Measured CoM state (6,) at knot 0 (m, m/s, m/s²).
        v_ref: Velocity reference (2,) (m/s), held over the horizon.
        feet: (4, 2) current footholds (m, report order); for a swinging leg, its lift-off point.
        maps: Prediction maps; rebuilt when not given.
        heading: A turning :class:`~centauro_gait.planning.heading.HeadingPlan` (the QP is in the
            frame of its knot-0 heading): the reference of (23), the nominal offsets and lead of
            (24), the strides of the regularisation and the footspan bounds (26) follow the
            predicted headings (:func:`.footspan.turned_footspan_rows`). None: no turn.
    """
    maps = build_maps(params) if maps is None else maps
    lay = maps.layout
    n = lay.n
    v_ref = np.asarray(v_ref, dtype=float)
    feet = np.asarray(feet, dtype=float)
    sup = support_structure(params, maps, phase)
    H, g = np.zeros((n, n)), np.zeros(n)
    for term in cost_terms(params, maps, phase, sup, heading):
        H += term.hessian()
        g += term.gradient(v_ref, feet)

    blocks: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]] = []
    Cs, ls, us = support_matrix(params, phase, sup, feet)
    for s, name in enumerate(("zmp_A", "zmp_B")):
        blocks.append((name, Cs[s].reshape(-1, n), ls[s].reshape(-1), us[s].reshape(-1)))
    if params.support in ("point", "hybrid"):
        shift = polygon_shift(params, phase, x0, v_ref, feet)  # None: the cart-table model
        Cp, lp, up = point_matrix(params, maps, point_sets(params, phase), feet, shift)
        blocks.append(("zmp_point", Cp.reshape(-1, n), lp.reshape(-1), up.reshape(-1)))
    fs = footspan_rows(params, lay, phase.footspan_combos)
    if heading is not None:
        fs = turned_footspan_rows(fs, phase.footspan_combos, phase, heading, params)
    blocks.append(("footspan", fs.C, *fs.bounds(feet)))
    families, row = {}, 0
    for name, C, _, _ in blocks:
        families[name] = slice(row, row + C.shape[0])
        row += C.shape[0]
    A, b = consistency(params, lay, x0)
    return QP(
        H=0.5 * (H + H.T),
        g=g,
        C=np.vstack([blk[1] for blk in blocks]),
        l=np.concatenate([blk[2] for blk in blocks]),
        u=np.concatenate([blk[3] for blk in blocks]),
        A=A,
        b=b,
        layout=lay,
        families=families,
        one_sided=("zmp_point",) if "zmp_point" in families else (),
    )
