"""Whole-body inverse-dynamics balance controller (a TSID-like QP at every control step).

Used by :mod:`centauro_gait.physics.loop` when ``SimParams.controller == "wbid"``: unlike the
joint PD playback, it closes the loop on the *measured* CoM, base orientation and stance-wheel
motion and chooses the floor forces itself, inside friction pyramids and with a minimum
load on every stance wheel.

Variables x = (v̇ ∈ R^nv, f ∈ R^12) (generalised acceleration, world-frame force of the
floor on each wheel at its ground point p_j = ``contact_i``). With M(q), h(q, v) = C v + g,
the Jacobians J_j (LOCAL_WORLD_ALIGNED, 3 × nv) and the known external generalised force
τ_ext (the planned push), the joint torques are an affine function of x,

    τ = M_a v̇ + h_a − Σ_j J_j,aᵀ f_j − τ_ext,a             (actuated rows a = 6..nv−1),

so they are not variables. For a stance wheel J_j is the Jacobian of the *wheel body's*
material point at p_j (J_j = J_w,lin − [p_j − o_w]× J_w,ang of the wheel joint w), so that
the constraint means rolling without sliding and the force acts on the wheel (its moment
about the axle loads the wheel joint); for a swing wheel it is the ankle-fixed ``contact_i``.
The QP is

    min  Σ_t w_t ‖A_t v̇ − b_t‖² + w_f ‖f‖² + ε ‖v̇‖²
    s.t. M_b v̇ + h_b − Σ_j J_j,bᵀ f_j − τ_ext,b = 0          (floating base, 6 rows)
         J_j v̇ + J̇_j v = −K_d,c ṗ_j − K_p,c (p_j − p̄_j)_xy    (each planned stance wheel)
         λ_j f_min ≤ f_z,j ≤ λ_j f_max,   |f_x,j|, |f_y,j| ≤ μ f_z,j   (stance; 0 in swing)
         −τ̄ ≤ τ(x) ≤ τ̄                                        (URDF effort limits)

(J̇_j v: the classical acceleration of the point at v̇ = 0), with λ_j the planned load share
(ramped over ``load_ramp`` s around touchdown and lift-off,
:func:`centauro_gait.physics.motion.load_weights`) and p̄_j the wheel's anchor (its
measured ground point shortly after touchdown). The tasks (desired accelerations from the
reference r and the measured state) are

* CoM:  J_c v̇ + J̇_c v = c̈_ref + K_p,com (c_ref − c) + K_d,com (ċ_ref − ċ);
* base orientation: ω̇ = α_ref + K_p,b log₃(R_ref Rᵀ) + K_d,b (ω_ref − ω) (world frame);
* swing wheels: J_j v̇ + J̇_j v = p̈_ref + K_p,sw (p_ref − p) + K_d,sw (ṗ_ref − ṗ);
* posture (every non-wheel joint): q̈ = q̈_ref + K_p,p (q_ref − q) + K_d,p (q̇_ref − q̇);
* wheel lock, a hard bound (else the QP drives the wheels to move the robot):
  q̈_w = −K_p,w q_w − K_d,w q̇_w; the simulator's stiff wheel PD acts on top of the QP torque.

**Relaxed fallback.** When the measured state is off the reference the hard rows can conflict
(measured on ``report`` in closed loop: a three-wheel stance tipping about its diagonal, the
rolling rows, the friction pyramids and the torque limits of a hip pitch together had no
solution; daqp exit flag −1). A controller on a robot must still command something, so that
step is solved again with the rolling rows and the wheel lock as tasks of weight ``w_relax``
and the minimum load dropped; hard stay the floating-base equations, the torque limits,
f_z ≥ 0, the friction pyramids and f = 0 in swing (always feasible: free fall satisfies them).
Every such step is recorded (:attr:`WholeBodyID.fallbacks`, ``sim_summary.json``
``closed_loop.balance_relaxed_steps``); the fall detector of the loop still decides whether the
robot fell, and a relaxed QP without solution raises :class:`WbidError` (a fall).

The f_min > 0 bound keeps every planned stance wheel loaded, which puts the centre of
pressure strictly inside the support polygon; when the reference asks for a ZMP outside
it, the QP trades CoM tracking (a soft task) for feasibility and the CoM feedback brings
it back. Solved with daqp (dense, ≈57 variables, ≈75 rows). Pinocchio is imported lazily.
"""

# Over the ~450-line guide (~480 lines): the QP's assembly and its relaxed fallback work on
# the same rows and bounds; split, the fallback would rebuild or pass them all.

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..exceptions import ParameterError, WbidError
from ..wholebody.robot import Robot
from .reference import WbidReference, reference_from_plan

__all__ = ["WbidInput", "WbidParams", "WbidReference", "WholeBodyID", "reference_from_plan"]


@dataclass(frozen=True)
class WbidParams:
    """Gains (1/s², 1/s), weights and limits of :class:`WholeBodyID` (validated).

    Attributes:
        kp_com, kd_com: CoM feedback.
        kp_base, kd_base: Base-orientation feedback.
        kp_swing, kd_swing: Swing-wheel feedback.
        kp_posture, kd_posture: Joint posture feedback toward the IK's trajectory.
        kp_wheel, kd_wheel: Wheel-joint lock (a hard constraint on q̈_w).
        kd_contact: Velocity damping of the stance-wheel constraint (1/s).
        kp_contact: Horizontal position feedback to the wheel's anchor (1/s²).
        w_com, w_base, w_swing, w_posture: Task weights.
        w_force: Weight of ‖f‖² (regularises the force distribution).
        eps: Weight of ‖v̇‖².
        mu: Friction coefficient of the pyramid (below the floor's, as a margin).
        f_min: Minimum normal force (N) of a fully loaded stance wheel (× λ).
        f_max_ratio: Maximum normal force of a stance wheel, as a multiple of m g (× λ).
        feedforward_acc: Use the reference accelerations (else the tasks are pure feedback
            on position and velocity errors).
        known_push: The scenario's push is known to the controller (in τ_ext, as in the
            ``"pd"`` feed-forward); else it is an unmeasured disturbance.
        w_relax: Weight of the rolling rows and the wheel lock as tasks in the relaxed QP
            that replaces an infeasible one (:meth:`WholeBodyID.control`).
    """

    kp_com: float = 100.0
    kd_com: float = 20.0
    kp_base: float = 100.0
    kd_base: float = 20.0
    kp_swing: float = 900.0
    kd_swing: float = 60.0
    kp_posture: float = 400.0
    kd_posture: float = 40.0
    kp_wheel: float = 100.0
    kd_wheel: float = 20.0
    kd_contact: float = 10.0
    kp_contact: float = 100.0
    w_com: float = 100.0
    w_base: float = 10.0
    w_swing: float = 100.0
    w_posture: float = 1.0
    w_force: float = 1e-6
    eps: float = 1e-6
    mu: float = 0.3
    f_min: float = 30.0
    f_max_ratio: float = 2.0
    feedforward_acc: bool = True
    known_push: bool = True
    w_relax: float = 1e5

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name in ("feedforward_acc", "known_push"):
                if not isinstance(v, bool):
                    raise ParameterError(f"wbid.{f.name} must be a bool, got {v!r}")
            elif not (isinstance(v, (int, float)) and np.isfinite(v) and v >= 0):
                raise ParameterError(f"wbid.{f.name} must be a finite number >= 0, got {v!r}")
        if not 0 < self.mu < 2:
            raise ParameterError(f"wbid.mu must be in (0, 2), got {self.mu!r}")
        if self.f_max_ratio <= 0:
            raise ParameterError(f"wbid.f_max_ratio must be > 0, got {self.f_max_ratio!r}")


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of two (n, 3) arrays (np.cross's axis handling costs more than
    the product itself at this size)."""
    return np.stack(
        (
            a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1],
            a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2],
            a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0],
        ),
        axis=1,
    )


@dataclass
class WbidInput:
    """What :meth:`WholeBodyID.control` needs at one control step: measured state + reference.

    Attributes:
        q: (nq,) measured configuration (Pinocchio layout, base quaternion x y z w; m, rad).
        v: (nv,) measured velocity (m/s, rad/s; free-flyer part in the base frame).
        ref: The reference of the whole motion.
        i: Sample index of this step in ``ref``.
        stance: (4,) planned stance flags (report leg order).
        load: (4,) planned load shares λ ∈ [0, 1] (0 in swing).
        anchor_on: (4,) wheels whose horizontal position is pulled back to their anchor (set
            at the first call with the flag).
        f_push: (2,) planar external force (N, world) at the CoM known to the controller.
    """

    q: np.ndarray
    v: np.ndarray
    ref: WbidReference
    i: int
    stance: np.ndarray
    load: np.ndarray
    anchor_on: np.ndarray
    f_push: np.ndarray


@dataclass
class _Kinematics:
    """Dynamics and kinematics at the measured state (world frame, LOCAL_WORLD_ALIGNED).

    Attributes:
        M, h: (nv, nv) mass matrix, (nv,) nonlinear effects C v + g.
        Jcom: (3, nv) CoM Jacobian; com, vcom, com_drift: CoM position, velocity, J̇_c v.
        R: (3, 3) base orientation.
        J: (4, 3, nv) Jacobians of the ground points ``contact_i``; pos, vel, drift: (4, 3)
            their positions, velocities and J̇ v.
        Jr: (4, 3, nv) Jacobians of the wheel bodies' material points at the ground points;
            vr, dr: (4, 3) their velocities and J̇ v.
    """

    M: np.ndarray
    h: np.ndarray
    Jcom: np.ndarray
    com: np.ndarray
    vcom: np.ndarray
    com_drift: np.ndarray
    R: np.ndarray
    J: list[np.ndarray]
    pos: np.ndarray
    vel: np.ndarray
    drift: np.ndarray
    Jr: list[np.ndarray]
    vr: np.ndarray
    dr: np.ndarray


@dataclass
class _Constraints:
    """Rows of the QP's constraints ``lo ≤ A x ≤ up`` (daqp ``sense`` 5 = equality)."""

    rows: list[np.ndarray]
    lo: list[np.ndarray]
    up: list[np.ndarray]
    sense: list[int]

    def add(self, A: np.ndarray, lo: np.ndarray, up: np.ndarray, sense: int) -> None:
        self.rows.append(A)
        self.lo.append(lo)
        self.up.append(up)
        self.sense += [sense] * A.shape[0]


class WholeBodyID:
    """The QP of the module doc for one robot; :meth:`control` is called at every step."""

    def __init__(self, robot: Robot, params: WbidParams | None = None) -> None:
        import pinocchio as pin

        self.pin = pin
        self.robot = robot
        self.p = params or WbidParams()
        self.model = robot.model
        self.data = self.model.createData()
        nv = self.model.nv
        self.nv = nv
        self.tau_max = np.asarray(self.model.effortLimit[6:], dtype=float)
        wheel = np.zeros(nv, dtype=bool)
        wheel[robot.wheel_v] = True
        self.wheel = wheel
        self.joint_nonwheel = np.flatnonzero(~wheel[6:]) + 6
        self.mass = float(robot.mass)
        from ..legs import URDF_LEG

        self.wheel_joints = [self.model.getJointId(f"j_wheel_{u}") for u in URDF_LEG]
        self.anchor = np.full((4, 2), np.nan)
        self.a0 = np.zeros(nv)
        self.last_acc = np.zeros(nv)  # v̇ of the last solve (for checks)
        self.relaxed = False  # the last control step used the relaxed QP
        #: (sample, daqp exit flag) of every step solved by the relaxed QP
        self.fallbacks: list[tuple[int, int]] = []

    def reset_anchor(self, j: int) -> None:
        self.anchor[j] = np.nan

    def control(self, inp: WbidInput) -> tuple[np.ndarray, np.ndarray]:
        """Joint torques (nv − 6,) (N·m) and planned wheel forces (4, 3) (N, world) at the
        measured state of ``inp``: the QP of the module doc."""
        nv = self.nv
        kin = self._kinematics(inp.q, inp.v)
        H, g = self._task_cost(inp, kin)
        nx = nv + 12
        Hx = np.zeros((nx, nx))
        Hx[:nv, :nv] = H
        Hx[nv:, nv:] = self.p.w_force * np.eye(12)
        gx = np.r_[g, np.zeros(12)]
        Jall = np.vstack([kin.Jr[j] if inp.stance[j] else kin.J[j] for j in range(4)])  # 12 × nv
        cons = self._dynamics_rows(inp, kin, Jall)
        lb, ub = self._bounds(inp)
        contact = self._contact_rows(inp, kin, cons)
        x = self._solve_or_relax(Hx, gx, cons, contact, lb, ub, inp)
        a = x[:nv]
        f = x[nv:].reshape(4, 3)
        self.last_acc = a
        tau = kin.M[6:] @ a + kin.h[6:] - Jall[:, 6:].T @ f.ravel()
        return np.clip(tau, -self.tau_max, self.tau_max), f

    def _kinematics(self, q: np.ndarray, v: np.ndarray) -> _Kinematics:
        """Pinocchio terms at (q, v); drifts J̇ v from second-order kinematics at v̇ = 0."""
        pin, model, data = self.pin, self.model, self.data
        pin.computeAllTerms(model, data, q, v)
        M = np.triu(data.M) + np.triu(data.M, 1).T
        h = data.nle.copy()
        Jcom = data.Jcom.copy()
        lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        frames = self.robot.contact_frames
        pin.updateFramePlacements(model, data)
        J = [pin.getFrameJacobian(model, data, fr, lwa)[:3].copy() for fr in frames]
        pos = np.array([data.oMf[fr].translation for fr in frames])
        R = data.oMi[1].rotation.copy()
        com = data.com[0].copy()
        vcom = data.vcom[0].copy()
        pin.centerOfMass(model, data, q, v, self.a0)
        com_drift = data.acom[0].copy()
        pin.updateFramePlacements(model, data)
        vel = np.array([pin.getFrameVelocity(model, data, fr, lwa).linear for fr in frames])
        drift = np.array(
            [pin.getFrameClassicalAcceleration(model, data, fr, lwa).linear for fr in frames]
        )
        # stance wheels: the rim point at the ground (a point of the wheel body), so that the
        # constraint is rolling-aware; swing wheels: the ground point contact_i (ankle)
        Jr = []
        Rw = np.empty((4, 3, 3))
        r = np.empty((4, 3))
        vl, wl, a_l, a_w = (np.empty((4, 3)) for _ in range(4))
        for j, jid in enumerate(self.wheel_joints):
            Rw[j] = data.oMi[jid].rotation
            r[j] = pos[j] - data.oMi[jid].translation
            Jw = pin.getJointJacobian(model, data, jid, lwa)
            Jr.append(Jw[:3] - pin.skew(r[j]) @ Jw[3:])
            vl[j], wl[j] = data.v[jid].linear, data.v[jid].angular
            a_l[j], a_w[j] = data.a[jid].linear, data.a[jid].angular
        # the four wheels at once (np.cross on 3-vectors one by one was a third of the tick)
        om = np.einsum("jab,jb->ja", Rw, wl)
        a_c = np.einsum("jab,jb->ja", Rw, a_l + _cross(wl, vl))
        al = np.einsum("jab,jb->ja", Rw, a_w)
        vr = np.einsum("jab,jb->ja", Rw, vl) + _cross(om, r)
        dr = a_c + _cross(al, r) + _cross(om, _cross(om, r))
        return _Kinematics(M, h, Jcom, com, vcom, com_drift, R, J, pos, vel, drift, Jr, vr, dr)

    def _task_cost(self, inp: WbidInput, kin: _Kinematics) -> tuple[np.ndarray, np.ndarray]:
        """(H, g) of Σ_t w_t ‖A_t v̇ − b_t‖² + ε ‖v̇‖² (CoM, base, swing wheels, posture)."""
        p, nv, ref, i, q, v = self.p, self.nv, inp.ref, inp.i, inp.q, inp.v
        ff = 1.0 if p.feedforward_acc else 0.0
        H = p.eps * np.eye(nv)
        g = np.zeros(nv)

        def task(A: np.ndarray, b: np.ndarray, w: float) -> None:
            nonlocal H, g
            H += w * A.T @ A
            g -= w * A.T @ b

        c_acc = (
            ff * ref.ddcom[i]
            + p.kp_com * (ref.com[i] - kin.com)
            + p.kd_com * (ref.dcom[i] - kin.vcom)
        )
        task(kin.Jcom, c_acc - kin.com_drift, p.w_com)
        R = kin.R
        w_base = R @ v[3:6]
        e_rot = self.pin.log3(ref.rot[i] @ R.T)
        a_rot = ff * ref.domega[i] + p.kp_base * e_rot + p.kd_base * (ref.omega[i] - w_base)
        Sb = np.zeros((3, nv))
        Sb[:, 3:6] = R  # world angular acceleration = R ω̇_local
        task(Sb, a_rot, p.w_base)
        for j in range(4):
            if inp.stance[j]:
                continue
            a = (
                ff * ref.ddfeet[i, j]
                + p.kp_swing * (ref.feet[i, j] - kin.pos[j])
                + p.kd_swing * (ref.dfeet[i, j] - kin.vel[j])
            )
            task(kin.J[j], a - kin.drift[j], p.w_swing)
        jn = self.joint_nonwheel
        qn = q[jn + 1]  # 1-dof joints: idx_q = idx_v + 1 with a free flyer
        a_post = (
            ff * ref.aj[i, jn - 6]
            + p.kp_posture * (ref.qj[i, jn - 6] - qn)
            + p.kd_posture * (ref.vj[i, jn - 6] - v[jn])
        )
        H[jn, jn] += p.w_posture
        g[jn] -= p.w_posture * a_post
        return H, g

    def _dynamics_rows(self, inp: WbidInput, kin: _Kinematics, Jall: np.ndarray) -> _Constraints:
        """Floating-base equations (6 equality rows) and the torque limits of the actuated rows:
        M v̇ + h − Σ J_jᵀ f_j − τ_ext."""
        nv = self.nv
        tau_ext = np.zeros(nv)
        if np.any(inp.f_push):
            tau_ext[:6] = kin.Jcom[:2, :6].T @ inp.f_push
        Adyn = np.hstack([kin.M, -Jall.T])
        bdyn = -kin.h + tau_ext
        cons = _Constraints([], [], [], [])
        cons.add(Adyn[:6], bdyn[:6], bdyn[:6], 5)
        cons.add(Adyn[6:], bdyn[6:] - self.tau_max, bdyn[6:] + self.tau_max, 0)
        return cons

    def _bounds(self, inp: WbidInput) -> tuple[np.ndarray, np.ndarray]:
        """Bounds on x = (v̇, f): wheel lock q̈_w = −K_p q_w − K_d q̇_w (hard), the normal-force
        range λ_j [f_min, f_max] of a stance wheel and f_j = 0 in swing."""
        p, nv = self.p, self.nv
        nx = nv + 12
        wv = self.robot.wheel_v
        lb = np.full(nx, -1e30)
        ub = np.full(nx, 1e30)
        lb[wv] = ub[wv] = -p.kp_wheel * inp.q[wv + 1] - p.kd_wheel * inp.v[wv]
        fmax = p.f_max_ratio * self.mass * 9.81
        for j in range(4):
            k = nv + 3 * j
            lam = inp.load[j]
            if not inp.stance[j] or lam <= 0:
                lb[k : k + 3] = ub[k : k + 3] = 0.0
                continue
            lb[k + 2] = lam * p.f_min
            ub[k + 2] = max(lam * fmax, lam * p.f_min)
        return lb, ub

    def _contact_rows(
        self, inp: WbidInput, kin: _Kinematics, cons: _Constraints
    ) -> list[tuple[np.ndarray, np.ndarray]]:
        """The friction pyramid of every loaded stance wheel (into ``cons``) and its rolling
        constraint J_j v̇ + J̇_j v = −K_d,c ṗ_j − K_p,c (p_j − p̄_j)_xy (p̄_j its anchor),
        returned as (A, b) pairs (hard rows of the QP, a task of its relaxed fallback);
        updates the anchors."""
        p, nv = self.p, self.nv
        nx = nv + 12
        rolling = []
        for j in range(4):
            k = nv + 3 * j
            if not inp.stance[j] or inp.load[j] <= 0:
                self.anchor[j] = np.nan
                continue
            if inp.anchor_on[j] and np.isnan(self.anchor[j, 0]):
                self.anchor[j] = kin.pos[j, :2]
            ac = -p.kd_contact * kin.vr[j]
            if inp.anchor_on[j]:
                ac[:2] -= p.kp_contact * (kin.pos[j, :2] - self.anchor[j])
            A = np.zeros((3, nx))
            A[:, :nv] = kin.Jr[j]
            rolling.append((A, ac - kin.dr[j]))
            for axis in (0, 1):  # f_t − μ f_z ≤ 0 and f_t + μ f_z ≥ 0
                A = np.zeros((2, nx))
                A[0, k + axis], A[0, k + 2] = 1.0, -p.mu
                A[1, k + axis], A[1, k + 2] = 1.0, p.mu
                cons.add(A, np.array([-1e30, 0.0]), np.array([0.0, 1e30]), 0)
        return rolling

    def _solve_or_relax(self, Hx, gx, cons: _Constraints, rolling, lb, ub, inp) -> np.ndarray:
        """The QP of the module doc; if it has no solution (daqp exit flag < 1: the measured
        state is off the reference so that the hard rows conflict), the relaxed fallback of
        :meth:`_relaxed`, counted in :attr:`fallbacks`. A relaxed QP that fails too raises
        :class:`WbidError` (the loop reports it as a fall)."""
        hard = _Constraints(list(cons.rows), list(cons.lo), list(cons.up), list(cons.sense))
        for A, b in rolling:
            hard.add(A, b, b, 5)
        x, flag = self._solve(Hx, gx, hard, lb, ub)
        self.relaxed = flag < 1
        if not self.relaxed:
            return x
        x, flag2 = self._solve(*self._relaxed(Hx, gx, cons, rolling, lb, ub))
        if flag2 < 1:
            raise WbidError(
                f"whole-body ID QP failed (daqp exit flag {flag}; relaxed QP {flag2}) at "
                f"sample {inp.i}"
            )
        self.fallbacks.append((inp.i, int(flag)))
        return x

    def _relaxed(self, Hx, gx, cons, rolling, lb, ub):
        """The fallback QP: the rolling rows and the wheel lock become tasks of weight
        ``w_relax`` and the stance wheels' minimum load λ_j f_min drops to 0; hard stay the
        floating-base equations, the torque limits, f_z ≥ 0, the friction pyramids and f = 0
        in swing, i.e. what physics and the motors impose. Always feasible: f = 0, τ = 0,
        v̇ = −M⁻¹h (free fall) satisfies every remaining row."""
        w, nv = self.p.w_relax, self.nv
        H, g = Hx.copy(), gx.copy()
        for A, b in rolling:
            H += w * A.T @ A
            g -= w * A.T @ b
        lb, ub = lb.copy(), ub.copy()
        wv = self.robot.wheel_v
        H[wv, wv] += w
        g[wv] -= w * lb[wv]
        lb[wv], ub[wv] = -1e30, 1e30
        fz = nv + 3 * np.arange(4) + 2
        lb[fz] = np.minimum(lb[fz], 0.0)
        return H, g, cons, lb, ub

    def _solve(self, Hx, gx, cons: _Constraints, lb, ub) -> tuple[np.ndarray, int]:
        """daqp on the assembled QP (bounds with lb = ub become equalities): (x, exit flag)."""
        import daqp

        nx = len(lb)
        A = np.vstack(cons.rows)
        bl = np.r_[lb, np.concatenate(cons.lo)]
        bu = np.r_[ub, np.concatenate(cons.up)]
        sns = np.r_[np.zeros(nx, dtype=np.int32), np.array(cons.sense, dtype=np.int32)]
        sns[:nx][lb == ub] = 5
        x, _, flag, _ = daqp.solve(Hx, gx, A, bu, bl, sns.astype(np.int32))
        return x, int(flag)
