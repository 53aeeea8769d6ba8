"""Acceleration and jerk costs (25) and the auxiliary-jerk regularisation of the MPC QP.

(25) J_acc = w_acc Σ_{k=1..M} ‖c̈_k‖² and J_jerk = w_jerk Σ_{k=0..M-1} ‖u_k‖² (the report sums
u_1..u_M: the inputs are u_0..u_{M-1}, DESIGN.md). The global jerk leaves the split between the
auxiliary systems free (Section 3.3): w_aux_jerk Σ_k (‖u_A,k‖² + ‖u_B,k‖²) fixes it, otherwise the
Hessian is singular. All three are constant: zero residual, rows fixed by the parameters.
"""

from __future__ import annotations

import numpy as np

from ..params import Params
from .layout import Maps
from .problem import LsqTerm, lsq_term


def acceleration(params: Params, maps: Maps) -> LsqTerm:
    """(25), acceleration part: rows c̈_k, k = 1..M."""
    return lsq_term("acceleration (25)", maps.X[1:, 4:6], params.w_acc)


def jerk(params: Params, maps: Maps) -> LsqTerm:
    """(25), jerk part: rows u_k, k = 0..M-1."""
    return lsq_term("jerk (25)", maps.U, params.w_jerk)


def auxiliary_jerk(params: Params, maps: Maps) -> LsqTerm:
    """Regularisation of the auxiliary jerks u_A, u_B (Section 3.3)."""
    lay = maps.layout
    return lsq_term("auxiliary jerk", np.eye(lay.n)[lay.UA.start : lay.UB.stop], params.w_aux_jerk)
