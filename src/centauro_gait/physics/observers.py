"""Observers of the closed loop (:mod:`centauro_gait.physics.closed_loop`): estimates of what
the planner's cart-table model and the balance controller miss, from measured signals only."""

from __future__ import annotations

import numpy as np


def drift_update(
    drift: np.ndarray, dc: np.ndarray, dc_planned: np.ndarray, tau: float, bound: float
) -> np.ndarray:
    """One step of the drift observer: drift + (ċ_planned − ċ)/τ, clipped to ±bound (m/s²).

    Each re-plan starts from the measured state, so a CoM velocity the balance controller loses
    in every MPC period (the plan's cart-table model ignores the swing legs, the base rotation
    and the controller's compromise between its tasks) is never caught up: it becomes a slow
    walk (measured on ``report`` with the 4 cm margin: −1.8 mm/s per 50 ms in the forward
    segment, the walk at 39 % of its reference). The estimate, added to the controller's CoM
    acceleration reference, is an integral action on that per-period velocity error.

    It also absorbs an unknown push, and its bound does not prevent that. Measured (debug run,
    first 11 s of ``report``, 1 cm margin, the report's push 60 N x 0.3 s in −y at the
    four-stance instant 8.3 s, against the undisturbed walk): the estimate's y part rose from
    0.03 to 0.18 m/s² during the push and decayed over ~1.5 s; its difference to the undisturbed
    walk's, integrated to 10 s, is 162 mm/s, the push's whole impulse over m (154 mm/s). The
    contact-mismatch observer (``acc_offset``) moved 0.13 m/s² the other way during the push
    (the wheels' reaction to the push is in the measured wheel forces): the two together gave
    132 mm/s back to the CoM by 10 s. The simulated CoM, 7.4 mm off the undisturbed walk's at
    the push's end (8.6 s), was 2 mm off the other way from 9.5 s, and the first foothold
    placed after the push moved 0.8 mm toward it (3.2 mm with ``drift_observer`` 0; the
    cart-table walk with the push in its own model: 3.9 mm).

    Args:
        drift: (2,) current estimate (m/s²).
        dc, dc_planned: (2,) measured planar CoM velocity and the one the previous plan
            predicted for this instant (m/s).
        tau: Time constant (s) of ``SimParams.drift_observer`` (> 0).
        bound: ``SimParams.drift_max`` (m/s²).
    """
    return np.clip(drift + (dc_planned - dc) / tau, -bound, bound)
