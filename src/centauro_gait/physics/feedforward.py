"""Feed-forward of the ``"pd"`` controller: inverse dynamics of the planned motion.

Pinocchio inverse dynamics of the planned q, v, a (a from finite differences of the IK's v)
with the contact forces of the planned stance wheels chosen as the weighted least-norm
solution of the six floating-base Newton-Euler equations (the base rows of ``rnea`` minus the
planned push); a wheel's weight fades to 0 over ``load_ramp`` s before its lift-off and after
its touchdown (:func:`~centauro_gait.physics.motion.load_weights`), so its load goes
continuously to and from 0. τ_ff = rnea(q, v, a)[6:] - Σ J_jᵀ f_j (joint rows).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..wholebody.robot import Robot
from .motion import PlannedMotion, load_weights
from .params import SimParams


@dataclass
class FeedForward:
    """Inverse dynamics of the plan: joint torques and the contact forces assumed.

    Attributes:
        tau: (N, nv - 6) joint torques (Pinocchio velocity order of the joints).
        forces: (N, 4, 3) planned contact forces (world, report order).
        residual: (N,) norm of the base-wrench residual of the force distribution (N, N·m).
    """

    tau: np.ndarray
    forces: np.ndarray
    residual: np.ndarray


def feedforward(
    robot: Robot, plan: PlannedMotion, params: SimParams, n: int | None = None
) -> FeedForward:
    """τ_ff and planned contact forces for the first ``n`` samples of ``plan``.

    For sample i: v̄_i = (v_{i-1} + v_i)/2 and a_i = (v_i - v_{i-1})/δt (v_i is the velocity
    from q_i to q_{i+1}); b = rnea(q_i, v̄_i, a_i) - J_comᵀ f_push. The wheel forces f minimise
    Σ_j f_jᵀ W f_j / λ_j (W = diag(w_t, w_t, 1)) subject to Σ_j J_j,baseᵀ f_j = b_base
    (closed form, regularised by 1e-9), then τ_ff = b_joints - Σ_j J_j,jointsᵀ f_j.
    """
    import pinocchio as pin

    model = robot.model
    data = model.createData()
    N = len(plan.t) if n is None else min(n, len(plan.t))
    dt = plan.dt
    lam = load_weights(plan.stance[:N], dt, params.load_ramp)
    w_inv = 1.0 / np.array([params.tangential_weight, params.tangential_weight, 1.0])
    tau = np.zeros((N, model.nv - 6))
    forces = np.zeros((N, 4, 3))
    resid = np.zeros(N)
    frames = robot.contact_frames
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for i in range(N):
        q = plan.q[i]
        vp = plan.v[i - 1] if i > 0 else plan.v[0]
        vbar = 0.5 * (vp + plan.v[i])
        a = (plan.v[i] - vp) / dt
        b = pin.rnea(model, data, q, vbar, a).copy()
        fp = plan.push_force(float(plan.t[i])) if params.apply_pushes else np.zeros(2)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        if np.any(fp):
            Jc = pin.jacobianCenterOfMass(model, data, q)
            b -= Jc[:2].T @ fp
        J = [pin.getFrameJacobian(model, data, f, lwa)[:3] for f in frames]
        active = [j for j in range(4) if lam[i, j] > 1e-6]
        if active:
            A = np.hstack([J[j][:, :6].T for j in active])  # 6 x 3k
            dinv = np.concatenate([lam[i, j] * w_inv for j in active])
            f = _distribute(A, b[:6], dinv, params)
            for k, j in enumerate(active):
                forces[i, j] = f[3 * k : 3 * k + 3]
                b -= J[j].T @ forces[i, j]
        resid[i] = np.linalg.norm(b[:6])
        tau[i] = b[6:]
    return FeedForward(tau=tau, forces=forces, residual=resid)


def _distribute(A: np.ndarray, b: np.ndarray, dinv: np.ndarray, params: SimParams) -> np.ndarray:
    """Wheel forces f (3k,) for the base wrench ``A f = b`` with weights 1/``dinv``."""
    M = (A * dinv) @ A.T + 1e-9 * np.eye(6)
    f = dinv * (A.T @ np.linalg.solve(M, b))
    if params.distribution == "lsq":
        return f
    fz = f[2::3]
    ft = np.hypot(f[0::3], f[1::3])
    mu = params.friction_ff
    if np.all(fz >= 0) and np.all(ft <= mu * fz + 1e-9):
        return f
    # QP: min ½ fᵀ D⁻¹ f + ½ρ‖A f - b‖²  s.t.  f_z ≥ 0, |f_x|, |f_y| ≤ μ f_z
    from qpsolvers import solve_qp

    n = A.shape[1]
    rho = 1e3
    P = np.diag(1.0 / dinv) + rho * A.T @ A
    qv = -rho * A.T @ b
    G = []
    for k in range(n // 3):
        for axis in (0, 1):
            for sgn in (1.0, -1.0):
                row = np.zeros(n)
                row[3 * k + axis] = sgn
                row[3 * k + 2] = -mu
                G.append(row)
        row = np.zeros(n)
        row[3 * k + 2] = -1.0
        G.append(row)
    x = solve_qp(P, qv, np.array(G), np.zeros(len(G)), solver="daqp")
    return f if x is None else x
