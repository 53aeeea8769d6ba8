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
    acceleration reference, is an integral action on that per-period velocity error; the bound
    keeps a push, which the planner must answer with its footsteps, from being absorbed by it.

    Args:
        drift: (2,) current estimate (m/s²).
        dc, dc_planned: (2,) measured planar CoM velocity and the one the previous plan
            predicted for this instant (m/s).
        tau: Time constant (s) of ``SimParams.drift_observer`` (> 0).
        bound: ``SimParams.drift_max`` (m/s²).
    """
    return np.clip(drift + (dc_planned - dc) / tau, -bound, bound)
