"""Velocity tracking (23) and the terminal capturability cost of the MPC QP.

(23) J_vel = Σ_{k=1..M} ‖W_v (ċ_k - s_k v_ref)‖², with s_k = 1 at knots of walking slots and 0
in rest and preparation slots (the reference is tracked only where the gait walks).

Terminal cost (beyond the report, ``docs/method.md``): w_terminal ‖ċ_M + c̈_M/ω - s_M v_ref‖²,
i.e. the divergent component of motion ξ_M = c_M + ċ_M/ω ahead of the ZMP by v_ref/ω
(a capturability condition at the end of the 1 s horizon).
"""

from __future__ import annotations

import numpy as np

from ..params import Params
from .layout import Maps
from .problem import LsqTerm, lsq_term


def velocity_tracking(params: Params, maps: Maps, walking: np.ndarray) -> LsqTerm:
    """(23) over knots 1..M: rows ċ_k, residual -s_k v_ref, weights W_v per axis.

    ``walking``: (M+1,) the flags s_k of the phase (``GaitPhase.walking``).
    """
    M = params.M
    walk = np.asarray(walking[1:], dtype=float)
    Rv = -(walk[:, None, None] * np.eye(2)[None]).reshape(2 * M, 2)
    return lsq_term("velocity (23)", maps.X[1:, 2:4], np.tile(np.asarray(params.w_vel), M), Rv=Rv)


def terminal_capturability(params: Params, maps: Maps, walking: np.ndarray) -> LsqTerm:
    """Terminal DCM cost: rows ċ_M + c̈_M/ω, residual -s_M v_ref (``walking`` as above)."""
    s = float(walking[-1])
    return lsq_term("terminal", maps.dcm, params.w_terminal, Rv=-s * np.eye(2))
