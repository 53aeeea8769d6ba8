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

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from ..exceptions import ParameterError, WbidError
from ..wholebody.robot import Robot
from .reference import WbidReference, reference_from_plan
from .wbid_kinematics import Kinematics, WbidKinematics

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
class _Rows:
    """The constraint rows ``lo ≤ A x ≤ up`` of one step in the QP's order (floating base,
    torque limits, friction pyramids, then the rolling rows), views of preallocated buffers;
    daqp ``sense`` 5 = equality. ``n_fixed``: rows without the rolling ones (those of the
    relaxed QP); ``rolling``: (wheel, first row) of each rolling block (3 rows)."""

    A: np.ndarray
    lo: np.ndarray
    up: np.ndarray
    sense: np.ndarray
    n_fixed: int
    rolling: list[tuple[int, int]]


class WholeBodyID:
    """The QP of the module doc for one robot; :meth:`control` is called at every step.

    Every array of a step whose shape does not change is allocated once here (the step only
    fills it): the 1 kHz loop spent more in numpy's array building than in the QP itself."""

    def __init__(self, robot: Robot, params: WbidParams | None = None) -> None:
        import pinocchio as pin

        self.pin = pin
        self.robot = robot
        self.p = params or WbidParams()
        self.model = robot.model
        self.kinematics = WbidKinematics(robot)  # the Pinocchio terms of a step
        self.data = self.kinematics.data
        nv = self.model.nv
        self.nv = nv
        self.tau_max = np.asarray(self.model.effortLimit[6:], dtype=float)
        wheel = np.zeros(nv, dtype=bool)
        wheel[robot.wheel_v] = True
        self.wheel = wheel
        self.joint_nonwheel = np.flatnonzero(~wheel[6:]) + 6
        self.mass = float(robot.mass)
        self.anchor = np.full((4, 2), np.nan)
        self.last_acc = np.zeros(nv)  # v̇ of the last solve (for checks)
        self.relaxed = False  # the last control step used the relaxed QP
        #: (sample, daqp exit flag) of every step solved by the relaxed QP
        self.fallbacks: list[tuple[int, int]] = []
        # constant index arrays and work buffers of a step
        nx = nv + 12
        self._eye_nv, self._eye_f = np.eye(nv), np.eye(12)
        self._jn_q = self.joint_nonwheel + 1  # 1-dof joints: idx_q = idx_v + 1 (free flyer)
        self._jn_r = self.joint_nonwheel - 6
        self._fz = nv + 3 * np.arange(4) + 2
        self._Jall = np.zeros((12, nv))
        m_max = nv + 4 * 4 + 4 * 3  # dynamics, friction pyramids, rolling rows
        self._A = np.zeros((m_max, nx))
        self._lo, self._up = np.zeros(m_max), np.zeros(m_max)
        self._sense = np.zeros(m_max, dtype=np.int32)
        self._sense[:6] = 5
        self._fric: tuple = (None, None)  # (μ, rows) of :meth:`_friction`
        self._fric_lo, self._fric_up = np.array([-1e30, 0.0] * 2), np.array([0.0, 1e30] * 2)
        self._big = np.full(nx, 1e30)
        self._const: tuple = (None, None)  # (params, arrays of them): _constants

    def _constants(self) -> dict:
        """ε I (nv, nv) and w_f I (12, 12) of the QP's cost (built once per ``p``)."""
        if self._const[0] is not self.p:
            c = {"eps": self.p.eps * self._eye_nv, "w_force": self.p.w_force * self._eye_f}
            self._const = (self.p, c)
        return self._const[1]

    def reset_anchor(self, j: int) -> None:
        self.anchor[j] = np.nan

    def control(self, inp: WbidInput) -> tuple[np.ndarray, np.ndarray]:
        """Joint torques (nv − 6,) (N·m) and planned wheel forces (4, 3) (N, world) at the
        measured state of ``inp``: the QP of the module doc."""
        nv = self.nv
        kin = self.kinematics(inp.q, inp.v, inp.stance)
        H, g = self._task_cost(inp, kin)
        nx = nv + 12
        Hx = np.zeros((nx, nx))
        Hx[:nv, :nv] = H
        Hx[nv:, nv:] = self._constants()["w_force"]
        gx = np.zeros(nx)
        gx[:nv] = g
        Jall = self._Jall  # 12 × nv
        for j in range(4):
            Jall[3 * j : 3 * j + 3] = kin.Jr[j] if inp.stance[j] else kin.J[j]
        lb, ub = self._bounds(inp)
        rows = self._rows(inp, kin, Jall)
        x = self._solve_or_relax(Hx, gx, rows, lb, ub, inp)
        a = x[:nv]
        f = x[nv:].reshape(4, 3)
        self.last_acc = a
        tau = kin.M[6:] @ a + kin.h[6:] - Jall[:, 6:].T @ f.ravel()
        return np.clip(tau, -self.tau_max, self.tau_max), f

    def _task_cost(self, inp: WbidInput, kin: Kinematics) -> tuple[np.ndarray, np.ndarray]:
        """(H, g) of Σ_t w_t ‖A_t v̇ − b_t‖² + ε ‖v̇‖² (CoM, base, swing wheels, posture)."""
        p, nv, ref, i, q, v = self.p, self.nv, inp.ref, inp.i, inp.q, inp.v
        ff = 1.0 if p.feedforward_acc else 0.0
        H = self._constants()["eps"].copy()
        g = np.zeros(nv)

        def task(A: np.ndarray, b: np.ndarray, w: float) -> None:
            nonlocal H, g
            wAt = w * A.T  # (w Aᵀ) A and (w Aᵀ) b, as w * A.T @ A and w * A.T @ b evaluate
            H += wAt @ A
            g -= wAt @ b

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
        # the base task's rows are R in columns 3:6 (world angular acceleration = R ω̇_local)
        wRt = p.w_base * R.T
        H[3:6, 3:6] += wRt @ R
        g[3:6] -= wRt @ a_rot
        for j in range(4):
            if inp.stance[j]:
                continue
            a = (
                ff * ref.ddfeet[i, j]
                + p.kp_swing * (ref.feet[i, j] - kin.pos[j])
                + p.kd_swing * (ref.dfeet[i, j] - kin.vel[j])
            )
            task(kin.J[j], a - kin.drift[j], p.w_swing)
        jn, jr = self.joint_nonwheel, self._jn_r
        a_post = (
            ff * ref.aj[i, jr]
            + p.kp_posture * (ref.qj[i, jr] - q[self._jn_q])
            + p.kd_posture * (ref.vj[i, jr] - v[jn])
        )
        H[jn, jn] += p.w_posture
        g[jn] -= p.w_posture * a_post
        return H, g

    def _bounds(self, inp: WbidInput) -> tuple[np.ndarray, np.ndarray]:
        """Bounds on x = (v̇, f): wheel lock q̈_w = −K_p q_w − K_d q̇_w (hard), the normal-force
        range λ_j [f_min, f_max] of a stance wheel and f_j = 0 in swing."""
        p, nv = self.p, self.nv
        nx = nv + 12
        wv = self.robot.wheel_v
        lb, ub = -self._big[:nx], self._big[:nx].copy()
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

    def _rows(self, inp: WbidInput, kin: Kinematics, Jall: np.ndarray) -> _Rows:
        """All constraint rows, in this order: the floating-base equations (6 equality rows)
        and the torque limits of the actuated rows, M v̇ + h − Σ J_jᵀ f_j − τ_ext; the friction
        pyramid of every loaded stance wheel; its rolling constraint J_j v̇ + J̇_j v =
        −K_d,c ṗ_j − K_p,c (p_j − p̄_j)_xy (p̄_j its anchor; hard rows of the QP, a task of its
        relaxed fallback). Updates the anchors."""
        p, nv = self.p, self.nv
        A, lo, up, sense = self._A, self._lo, self._up, self._sense
        tau_ext = np.zeros(nv)
        if np.any(inp.f_push):
            tau_ext[:6] = kin.Jcom[:2, :6].T @ inp.f_push
        A[:nv, :nv] = kin.M
        A[:nv, nv:] = -Jall.T
        bdyn = -kin.h + tau_ext
        lo[:6] = up[:6] = bdyn[:6]
        lo[6:nv] = bdyn[6:] - self.tau_max
        up[6:nv] = bdyn[6:] + self.tau_max
        sense[6:] = 0
        n = nv
        loaded = []
        fric = self._friction()
        for j in range(4):
            if not inp.stance[j] or inp.load[j] <= 0:
                self.anchor[j] = np.nan
                continue
            loaded.append(j)
            A[n : n + 4] = fric[j]
            lo[n : n + 4] = self._fric_lo
            up[n : n + 4] = self._fric_up
            n += 4
        n_fixed, m = n, 3 * len(loaded)
        for j in loaded:
            if inp.anchor_on[j] and np.isnan(self.anchor[j, 0]):
                self.anchor[j] = kin.pos[j, :2]
        ac = -p.kd_contact * kin.vr[loaded]  # (k, 3), the loaded wheels at once
        on = inp.anchor_on[loaded]
        ac[on, :2] -= p.kp_contact * (kin.pos[loaded][on, :2] - self.anchor[loaded][on])
        A[n : n + m, :nv] = kin.Jr[loaded].reshape(m, nv)
        A[n : n + m, nv:] = 0.0
        lo[n : n + m] = up[n : n + m] = (ac - kin.dr[loaded]).ravel()
        sense[n : n + m] = 5
        rolling = [(j, n + 3 * k) for k, j in enumerate(loaded)]
        n += m
        return _Rows(A[:n], lo[:n], up[:n], sense[:n], n_fixed, rolling)

    def _friction(self) -> np.ndarray:
        """(4, 4, nv + 12) rows of each wheel's friction pyramid, f_t − μ f_z ≤ 0 and
        f_t + μ f_z ≥ 0 for the tangential axes x then y (built once per μ)."""
        mu = self.p.mu
        if self._fric[0] != mu:
            rows = np.zeros((4, 4, self.nv + 12))
            for j in range(4):
                k = self.nv + 3 * j
                for axis in (0, 1):
                    r = rows[j, 2 * axis : 2 * axis + 2]
                    r[0, k + axis], r[0, k + 2] = 1.0, -mu
                    r[1, k + axis], r[1, k + 2] = 1.0, mu
            self._fric = (mu, rows)
        return self._fric[1]

    def _solve_or_relax(self, Hx, gx, rows: _Rows, lb, ub, inp) -> np.ndarray:
        """The QP of the module doc; if it has no solution (daqp exit flag < 1: the measured
        state is off the reference so that the hard rows conflict), the relaxed fallback of
        :meth:`_relaxed`, counted in :attr:`fallbacks`. A relaxed QP that fails too raises
        :class:`WbidError` (the loop reports it as a fall)."""
        x, flag = self._solve(Hx, gx, rows.A, rows.lo, rows.up, rows.sense, lb, ub)
        self.relaxed = flag < 1
        if not self.relaxed:
            return x
        x, flag2 = self._solve(*self._relaxed(Hx, gx, rows, lb, ub))
        if flag2 < 1:
            raise WbidError(
                f"whole-body ID QP failed (daqp exit flag {flag}; relaxed QP {flag2}) at "
                f"sample {inp.i}"
            )
        self.fallbacks.append((inp.i, int(flag)))
        return x

    def _relaxed(self, Hx, gx, rows: _Rows, lb, ub):
        """The fallback QP: the rolling rows and the wheel lock become tasks of weight
        ``w_relax`` and the stance wheels' minimum load λ_j f_min drops to 0; hard stay the
        floating-base equations, the torque limits, f_z ≥ 0, the friction pyramids and f = 0
        in swing, i.e. what physics and the motors impose. Always feasible: f = 0, τ = 0,
        v̇ = −M⁻¹h (free fall) satisfies every remaining row."""
        w = self.p.w_relax
        H, g = Hx.copy(), gx.copy()
        for _, r in rows.rolling:
            A, b = rows.A[r : r + 3], rows.lo[r : r + 3]
            H += w * A.T @ A
            g -= w * A.T @ b
        lb, ub = lb.copy(), ub.copy()
        wv = self.robot.wheel_v
        H[wv, wv] += w
        g[wv] -= w * lb[wv]
        lb[wv], ub[wv] = -1e30, 1e30
        fz = self._fz
        lb[fz] = np.minimum(lb[fz], 0.0)
        n = rows.n_fixed
        return H, g, rows.A[:n], rows.lo[:n], rows.up[:n], rows.sense[:n], lb, ub

    def _solve(self, Hx, gx, A, lo, up, sense, lb, ub) -> tuple[np.ndarray, int]:
        """daqp on the assembled QP (bounds with lb = ub become equalities): (x, exit flag)."""
        import daqp

        nx = len(lb)
        bl = np.concatenate((lb, lo))
        bu = np.concatenate((ub, up))
        sns = np.zeros(nx + len(sense), dtype=np.int32)
        sns[nx:] = sense
        sns[:nx][lb == ub] = 5
        x, _, flag, _ = daqp.solve(Hx, gx, A, bu, bl, sns)
        return x, int(flag)
