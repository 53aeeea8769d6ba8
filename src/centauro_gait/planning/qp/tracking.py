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


def _knot_rotations(heading, M: int) -> np.ndarray:
    """(M+1, 2, 2) R(ψ_k - ψ_0) of a heading plan, or identities without one."""
    if heading is None:
        return np.broadcast_to(np.eye(2), (M + 1, 2, 2))
    return heading.rotations @ heading.rotations[0].T


def velocity_tracking(params: Params, maps: Maps, walking: np.ndarray, heading=None) -> LsqTerm:
    """(23) over knots 1..M: rows ċ_k, residual -s_k v_ref, weights W_v per axis.

    ``walking``: (M+1,) the flags s_k of the phase (``GaitPhase.walking``). With a turning
    ``heading`` (the QP in the frame of knot 0) the reference of knot k is the command turned to
    that knot's heading, R(ψ_k - ψ_0) v_ref.
    """
    M = params.M
    walk = np.asarray(walking[1:], dtype=float)
    R = _knot_rotations(heading, M)[1:]
    Rv = -(walk[:, None, None] * R).reshape(2 * M, 2)
    return lsq_term("velocity (23)", maps.X[1:, 2:4], np.tile(np.asarray(params.w_vel), M), Rv=Rv)


def terminal_capturability(
    params: Params, maps: Maps, walking: np.ndarray, heading=None
) -> LsqTerm:
    """Terminal DCM cost: rows ċ_M + c̈_M/ω, residual -s_M v_ref (``walking``, ``heading`` as
    above: the reference of the last knot)."""
    s = float(walking[-1])
    R = _knot_rotations(heading, params.M)[-1]
    return lsq_term("terminal", maps.dcm, params.w_terminal, Rv=-s * R)
