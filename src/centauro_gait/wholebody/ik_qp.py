"""The dense QPs of the whole-body IK (:mod:`.ik`), solved at every 1 kHz step."""

from __future__ import annotations

import numpy as np
import qpsolvers


def solve_qp(P, g, G, h, A, b, lb, ub, solver: str) -> np.ndarray | None:
    """argmin ½xᵀPx + gᵀx s.t. G x ≤ h, A x = b (optional), lb ≤ x ≤ ub with the qpsolvers
    backend ``solver``; None: no solution.

    With ``"daqp"``, daqp itself on the arrays qpsolvers' daqp interface builds (the bounds,
    then G, then A as equality rows; daqp's bounds ``blower``, ``bupper`` with −1e30 where
    there is none): the same solution without qpsolvers' per-call problem checks and wrappers,
    which cost more than the solve at this size (41 variables).
    """
    if solver != "daqp":
        return qpsolvers.solve_qp(P, g, G, h, A, b, lb, ub, solver=solver)
    import daqp

    n, mi = lb.size, G.shape[0]
    m = n + mi + (0 if A is None else A.shape[0])
    bu = np.empty(m)
    bl = np.full(m, -1e30)
    bu[:n], bl[:n], bu[n : n + mi] = ub, lb, h
    sense = np.zeros(m, dtype=np.intc)
    if A is not None:
        bu[n + mi :] = b
        sense[n + mi :] = 5
        G = np.concatenate((G, A))
    x, _, flag, _ = daqp.solve(P, g, G, bu, bl, sense)
    return x if flag > 0 else None


def step_constants(p, eye_n: np.ndarray) -> dict[str, np.ndarray]:
    """The arrays of an IK step that depend on the :class:`~.ik.IKParams` ``p`` only: the
    weights of the waist (3,), heading (1,) and knee (4,) rows, the knee clearances (4,) (m),
    ε₁ I and ε₂ I of the two levels' Hessians (``eye_n``: the identity of the variables)."""
    clearance = p.knee_clearances()
    c = {"w_waist": np.full(3, p.w_waist), "w_yaw": np.array([p.w_yaw])}
    c |= {"w_knee": np.full(clearance.size, p.w_knee), "clearance": clearance}
    return c | {"eps1": p.eps1 * eye_n, "eps2": p.eps2 * eye_n}
