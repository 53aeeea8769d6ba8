"""Recovery mode: the MPC QP with soft support constraints.

When the QP of an iteration is infeasible (a push too strong, a reference the gait cannot
follow), the MPC may solve instead the same QP with one slack s_r ≥ 0 per finite row r of the
support families (auxiliary and point-contact ZMP rows):

    l_r - s_r ≤ C_r v ≤ u_r + s_r,     cost += w_slack Σ s_r² + w_slack_l1 Σ s_r.

The L1 term makes the penalty exact (no slack is used when the hard QP is feasible and the
weight exceeds the multipliers); footspan (26) and consistency (22) stay hard. A plan made
this way is flagged (``Plan.recovered``, ``Plan.slack``) and so is the executed knot in
``trajectory.npz`` (``recovered``, ``slack``).
"""

from __future__ import annotations

import numpy as np

from .layout import Layout
from .problem import QP

SOFT_FAMILIES = ("zmp_A", "zmp_B", "zmp_point")


def soften(qp: QP, w_slack: float, w_slack_l1: float, families=SOFT_FAMILIES) -> QP:
    """A QP over [v; s] whose support rows are relaxed by slacks s ≥ 0 (see module doc)."""
    n = qp.n_variables
    soft = np.zeros(qp.C.shape[0], dtype=bool)
    for f in families:
        if f in qp.families:
            sl = qp.families[f]
            soft[sl] = np.isfinite(qp.l[sl]) | np.isfinite(qp.u[sl])
    idx = np.flatnonzero(soft)
    m = idx.size
    hard = ~soft
    # hard rows, softened upper sides, softened lower sides, slack bounds
    C = np.zeros((int(hard.sum()) + 3 * m, n + m))
    lo = np.empty(C.shape[0])
    hi = np.empty(C.shape[0])
    r = int(hard.sum())
    C[:r, :n] = qp.C[hard]
    lo[:r], hi[:r] = qp.l[hard], qp.u[hard]
    eye = np.eye(m)
    C[r : r + m, :n] = qp.C[idx]
    C[r : r + m, n:] = -eye
    lo[r : r + m], hi[r : r + m] = -np.inf, qp.u[idx]
    C[r + m : r + 2 * m, :n] = qp.C[idx]
    C[r + m : r + 2 * m, n:] = eye
    lo[r + m : r + 2 * m], hi[r + m : r + 2 * m] = qp.l[idx], np.inf
    C[r + 2 * m :, n:] = eye
    lo[r + 2 * m :], hi[r + 2 * m :] = 0.0, np.inf
    H = np.zeros((n + m, n + m))
    H[:n, :n] = qp.H
    H[n:, n:] = 2.0 * w_slack * eye
    g = np.concatenate([qp.g, np.full(m, w_slack_l1)])
    A = np.hstack([qp.A, np.zeros((qp.A.shape[0], m))])
    lay = qp.layout
    return QP(
        H=H,
        g=g,
        C=C,
        l=lo,
        u=hi,
        A=A,
        b=qp.b.copy(),
        layout=Layout(lay.M, lay.M_P),
        families={"hard": slice(0, r), "soft": slice(r, C.shape[0])},
        one_sided=(),
    )
