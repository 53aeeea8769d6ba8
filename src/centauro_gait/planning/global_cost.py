"""The global cost of a plan: what ``adaptive_rule="cost"`` compares the partitions by.

    J = Σ_{k=1..M} [‖W_v (ċ_k - s_k v_ref)‖² + w_acc ‖c̈_k‖²] + w_jerk Σ_k ‖u_k‖²
        + w_terminal ‖ċ_M + c̈_M/ω - s_M v_ref‖²

(the tracking (23), acceleration and jerk (25) and terminal terms of the objective, with s_k the
walking flag of knot k) without the auxiliary and footstep terms, whose meaning depends on the
partition: the same for every partition. J = ‖r‖² of the residuals r of :func:`cost_residuals`,
which are affine in the trajectories; so the cost of a QP solution that is affine in the state,
v = v₀ + V_b b, is ‖r₀ + R_b b‖² (:func:`cost_map`), which the cached strategy evaluates
from the solve ahead without solving (:meth:`.solve.cached.CachedQPSolver.cost_ahead`).
"""

from __future__ import annotations

import math

import numpy as np

from .params import Params
from .plan import Plan
from .qp.layout import Maps


def cost_residuals(vel, acc, jerk, walking, v_ref, params: Params) -> np.ndarray:
    """r (6M + 2,) with J = ‖r‖²: √W_v (ċ_k - s_k v_ref) and √w_acc c̈_k (k = 1..M),
    √w_jerk u_k (k = 0..M-1), √w_terminal (ċ_M + c̈_M/ω - s_M v_ref).

    Args:
        vel, acc: (M+1, 2) CoM velocity (m/s) and acceleration (m/s²) at the knots.
        jerk: (M, 2) CoM jerk (m/s³) of the intervals.
        walking: (M+1,) bool, the walking flags s_k of the phase.
        v_ref: (2,) velocity reference (m/s).
        params: Planner parameters (weights, ω).
    """
    p = params
    M = len(jerk)
    r = np.empty(6 * M + 2)
    r[: 2 * M] = ((vel[1:] - walking[1:, None] * v_ref) * np.sqrt(p.w_vel)).ravel()
    r[2 * M : 4 * M] = math.sqrt(p.w_acc) * acc[1:].ravel()
    r[4 * M : 6 * M] = math.sqrt(p.w_jerk) * jerk.ravel()
    dcm = vel[-1] + acc[-1] / p.omega - (v_ref if walking[-1] else 0.0)
    r[6 * M :] = math.sqrt(p.w_terminal) * dcm
    return r


def global_cost(plan: Plan, params: Params) -> float:
    """J of ``plan`` (module docstring), unitless."""
    r = cost_residuals(
        plan.com_vel, plan.com_acc, plan.jerk, plan.phase.walking, plan.v_ref, params
    )
    return float(r @ r)


def cost_map(maps: Maps, V: np.ndarray, walking, v_ref, params: Params) -> tuple:
    """(r₀ (6M + 2,), R_b (6M + 2, k)) with the residuals of :func:`cost_residuals`
    r = r₀ + R_b b for the decision vectors v = V[:, 0] + V[:, 1:] b (``V`` (n, 1 + k)) of a
    phase with the walking flags ``walking`` and the reference ``v_ref`` (m/s): the constant
    column with the reference, the others (linear in b) without."""
    n, cols = V.shape
    XV = (maps.X[:, 2:6].reshape(-1, n) @ V).reshape(-1, 4, cols)  # [ċ, c̈] per knot
    UV = (maps.U.reshape(-1, n) @ V).reshape(-1, 2, cols)
    zero = np.zeros(2)
    r = [
        cost_residuals(XV[:, 0:2, c], XV[:, 2:4, c], UV[:, :, c], walking,
                       v_ref if c == 0 else zero, params)
        for c in range(cols)
    ]  # fmt: skip
    return r[0], np.column_stack(r[1:])
