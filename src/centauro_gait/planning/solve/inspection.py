"""Inspection of the cached strategy, off its fast path: the last iteration's QP built back in
``build_qp``'s form (tests and the lockstep benchmark compare it with
:func:`~centauro_gait.planning.qp.build.build_qp`, which checks the reduced data of
:mod:`.cached`: rows, bounds, gradient, turning terms), and the violations per constraint
family of a rejected solution (its :class:`~centauro_gait.exceptions.QPDiagnostics`).
"""

from __future__ import annotations

import numpy as np

from ..qp.problem import QP
from .structure import FAMILY_CODES
from .turning import turn_rows


def assemble_qp(solver) -> QP:
    """The last iteration's QP of ``solver`` (a :class:`.cached.CachedQPSolver`) in the
    original form and layout of ``build_qp``.

    Built back from what DAQP was given: ``C = (C N) Nᵀ + (C V₀) A`` with
    ``C N = (C N R⁻¹) R`` row by row at the structural row indices, so comparing it with
    ``build_qp`` checks the reduced data.
    The point-contact half-planes of one polygon may come in another order than in
    ``build_qp`` (the same set of rows).
    """
    if solver.last is None:
        raise RuntimeError("no iteration solved yet")
    st, phase, last = solver.last["st"], solver.last["phase"], solver.last
    H = solver.structures.hessian_of(phase)
    turning = last["q"] is not None
    m = solver.structures.m_turn if turning else solver.m
    C = np.zeros((m, solver.n))
    l = np.full(m, -np.inf)
    u = np.full(m, np.inf)
    ids = st.row_id[: last["m"]]
    R = np.linalg.inv(st.Rinv)
    C[ids] = solver.structures.ns.rows_back(last["Mz"] @ R, last["Mb"], solver.A)
    l[ids], u[ids] = last["lo"], last["hi"]
    # rows whose bounds are both infinite carry no constraint: zero them like build_qp
    C[~(np.isfinite(l) | np.isfinite(u))] = 0.0
    families = dict(solver.families)
    G = solver.structures.gradient_map(st, phase)
    g = G @ last["zv"]
    if turning:  # the unreduced turning rows: comparing with build_qp checks the map too
        g = G[:, 2:10] @ last["zv"][2:10] + turn_rows(solver.structures, st, phase) @ last["q"]
    if turning:
        fsp = families["footspan"]
        families["footspan"] = slice(fsp.start, fsp.stop + solver.structures.n_fs)
    return QP(
        H=H,
        g=g,
        C=C,
        l=l,
        u=u,
        A=solver.A.copy(),
        b=solver.last["b"].copy(),
        layout=solver.maps.layout,
        families=families,
        one_sided=("zmp_point",) if solver.n_pt else (),
    )


def violations(solver, st, Cv, x, b, lo, hi) -> dict[str, float]:
    """Largest violation per constraint family of ``solver``'s rows (0 when satisfied): ``Cv``
    the rows' values at the solution ``x``, ``lo``/``hi`` their bounds, ``b`` the state."""
    with np.errstate(invalid="ignore"):
        exc = np.maximum(np.nan_to_num(lo - Cv, nan=np.inf), np.nan_to_num(Cv - hi))
    exc = np.maximum(exc, 0.0)
    out = {}
    family = st.family[: len(lo)]
    for code, name in enumerate(FAMILY_CODES):
        sel = family == code
        if name in solver.families:
            out[name] = float(exc[sel].max(initial=0.0))
    out["consistency"] = float(np.abs(solver.A @ x - b).max())
    return out
