"""Strict two-level hierarchical differential IK of CENTAURO (Section 5 of D2.6).

Decision variable: the generalised velocity of the non-wheel DoF x = v_A ∈ R^41 (6 base,
35 joints; the four wheels are locked at 0). One IK step of length δt (1 ms):

Level 1 (CoM + feet, 15 rows A₁ x = b₁):
    J_com x = ċ_ref + K₁ (c_ref - c)
    J_foot,i x = ṗ_ref,i + K₁ (p_ref,i - p_i)          i = 1..4 (stance feet: ṗ_ref = 0)

    x₁* = argmin ½‖A₁x - b₁‖² + ½ε₁‖x‖²   s.t.  l ≤ x ≤ u,  G x ≤ g

Level 2 (knee, waist orientation, posture, stance-wheel axles):
    x* = argmin ½ Σ_t w_t ‖A_t x - b_t‖² + ½ε₂‖x‖²
         s.t.  A₁ x = A₁ x₁*   (level 1's optimum is kept exactly: strict priority)
               l ≤ x ≤ u,  G x ≤ g

Stance-wheel axle task (level 2, ``w_wheel_axle``): with a_i the axle of stance wheel i (world)
and a_i,ref its direction at touchdown, ȧ = ω_i × a_i = -[a_i]ₓ J_ω,i x, so the rows are
-[a_i]ₓ J_ω,i x = K_a (a_i,ref - a_i). The CoM and contact-point tasks leave the rotation of a
standing wheel free; without this task the IK steered stance wheels by 7-40° about the vertical
(docs/sim.md), which a wheel standing under load can only do by scrubbing on the floor.

Limits at both levels: l, u = max/min of the velocity limits ∓v̄ and the position margins
k_lim (q_min - q)/δt, k_lim (q_max - q)/δt (so q + δt x stays inside [q_min, q_max]), and of
the joints' acceleration bound x_prev ∓ q̈_max δt (``acc_max``; x_prev the previous step's
joint velocities): commands a motor can follow. The velocity and position limits win where the
acceleration bound conflicts with them (a joint heading into its range limit is stopped).
The knee clearance is the inequality G x ≤ g (velocity damper, see :class:`KneeGeometry`).

Heading task (level 2, ``w_yaw``; issue 18, only when the target has a ``yaw``): the base
follows the planned heading ψ_ref of ``trajectory.npz`` ``yaw``. The waist target turns with
it, R_ref(ψ) = R_z(ψ_ref) R_ref,0, its rows get the feed-forward body rate Rᵀ ψ̇_ref e_z, and
one world-yaw row, e_zᵀ R ω = ψ̇_ref + K_ψ e_zᵀ R log3(Rᵀ R_ref(ψ)) (ω the body angular
velocity, log3 Pinocchio's), holds the heading with a weight of its own (the waist task stays
low so that roll and pitch arise naturally). The feet follow their world references (the
footholds turn with the plan) and a wheel lands with the axle the swing gave it, which the
posture task turns with the base.

Then q ← pin.integrate(q, δt v) with the wheel velocities zero. The feedback terms
K (x_ref - x) close the loop on the task errors (CLIK), so errors do not drift.

The weighted single QP (:meth:`WholeBodyIK.step` with ``mode="weighted"``) solves
argmin ½ w₁‖A₁x - b₁‖² + ½ Σ_t w_t ‖A_t x - b_t‖² + ½ε₂‖x‖² under the same limits.
"""

# Over the ~450-line guide (~605 lines): one IK class whose two levels share the task rows,
# bounds and solver buffers; splitting the levels would pass that state between modules.

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Literal, NamedTuple

import numpy as np
import qpsolvers

from ..exceptions import IKSolverError, ParameterError
from .ik_qp import solve_qp, step_constants
from .robot import Robot

#: Adjacent leg pairs (report order, clockwise) and the base axis separating their knees:
#: (i, j, axis, sign) keeps sign · (knee_i - knee_j)[axis] ≥ clearance (base frame).
KNEE_PAIRS: tuple[tuple[int, int, int], ...] = (
    (0, 1, 1),  # FL - FR: lateral (y), left minus right
    (3, 2, 1),  # RL - RR: lateral (y), left minus right
    (0, 3, 0),  # FL - RL: longitudinal (x), front minus rear
    (1, 2, 0),  # FR - RR: longitudinal (x), front minus rear
)

#: Bound (rad/s²) on the joint accelerations |q̈| = |v_{i+1} - v_i| / δt of the joint velocities
#: the IK commands (joints.npz ``v``; docs/ik.md, tested on the written files).
JOINT_ACC_BOUND = 300.0

#: Weight ratio at which the faded axle task starts / ends (w_wheel_axle · _AXLE_FLOOR^(1 - s)).
_AXLE_FLOOR = 1e-4

_BIG = 1e3  # bound (m/s, rad/s) on the unbounded free-flyer velocities


@dataclass(frozen=True)
class IKParams:
    """Gains, weights and limits of the whole-body IK.

    Attributes:
        dt: IK step δt (s); 0.001 for the 1 kHz loop.
        gain_com, gain_feet: CLIK gains K₁ (1/s) of the level-1 tasks.
        gain_knee, gain_waist, gain_posture: CLIK gains (1/s) of the level-2 tasks.
        w_knee, w_waist, w_posture_legs, w_posture_upper: level-2 weights; the waist
            orientation is low so that natural base rotations arise (Section 5).
        w_posture_hip_yaw: level-2 posture weight of a swinging leg's hip yaw, faded in after
            the lift-off and out after the touchdown with the axle task, on the steps
            ``hip_yaw_walks`` names (None, or the other steps: the hip yaws keep
            ``w_posture_legs``; :meth:`WholeBodyIK._posture_weights`), also in the closed loop.
            On the 0.2 rad/s turn in place the base turns over the standing wheels, and the rear
            wheels stand only 0.12 m behind their hip-yaw axes: with the legs' 0.01 the rear hip
            yaws drifted by up to 0.42 rad from the posture over the turn, every rear swing
            whipped the base (its commanded tilt rising 12.7° within 0.3 s at up to 54 rad/s²)
            and the balance QP answered with internal wheel forces (closed-loop stance-wheel
            slip 11.6 mm). Closed-loop slip (mm) with 0.03 / 0.05 / 0.1 on the turning steps
            (debug runs of ``benchmarks/bench_closed_loop.py``, none before): that turn
            10.6 / 9.7 / 8.7 (11.6), the waypoint path of tests/physics/test_path_physics.py
            - / 4.3 / 3.9 (4.7), a lateral walk turning at -0.1 rad/s - / 7.4 / 8.4 (8.0): 0.05
            lowers all three. The commanded tilt transient stays (IK alone on the open-loop
            plan, ``benchmarks/turn_slip_mechanism.py --open-loop``: rise 12.3° within 0.3 s
            with 0.03, 11.7° with 0.1, 12.6° without).
        hip_yaw_walks: Where ``w_posture_hip_yaw`` acts: ``"heading"`` only on the steps whose
            target has a ``yaw`` (walks with a heading plan: a straight walk's IK is unchanged,
            its base does not turn under the swinging legs), ``"all"`` on every step.
        knee_clearance: Minimal distance (m) between the knee frames of adjacent legs, along
            the base axis separating them (lateral for left/right, longitudinal for front/rear).
        knee_clearance_front: The same for the two FRONT knees (lateral, FL - FR), whose
            collision meshes reach only 0.048 m inward of their knee frames (0.096 m for both;
            docs/ik.md): 0.14 m leaves 4 cm. The 0.20 m of the other pairs held on the 0.2 rad/s
            turn in place made the front knees' damper bind against the feet and the CoM at
            level 1; the IK then turned the whole body (base yaw 3 rad/s, 0.18 rad off the
            heading) and the joint velocities jumped between their limits (40000 rad/s²).
        knee_gain: Velocity-damper gain k ∈ (0, 1] of the clearance constraint (k/δt = 20 s⁻¹:
            with 0.1, i.e. 100 s⁻¹, the hip yaw of the swinging fore leg accelerated at up to
            613 rad/s² where the clearance became active in the lateral segment of ``report``).
        w_wheel_axle, gain_wheel_axle: level-2 weight and CLIK gain (1/s) of the stance-wheel
            axle task: a stance wheel keeps the axle direction it had at touchdown (no
            steering, no camber; rolling about the axle stays free). 0 disables it.
        axle_ramp: Time (s) over which the axle task of a wheel fades in after its touchdown
            and out after its lift-off (its weight geometric in time, from 1e-4 to 1 times
            ``w_wheel_axle``); 0 switches it on and off (joint velocity jumps at every lift-off,
            see :meth:`WholeBodyIK._axle_rows`).
        w_yaw, gain_yaw: level-2 weight and CLIK gain (1/s) of the heading task (used when the
            targets carry a ``yaw``, i.e. on walks with a heading plan). With weight 1 the base
            lagged the heading of a 1 m circle by up to 0.055 rad (the knee and axle tasks
            weigh 1 too); with 10, 0.008 rad.
        limit_gain: Fraction k_lim ∈ (0, 1] of the position margin allowed per step.
        acc_max: Bound q̈_max (rad/s²) on the joint accelerations |x - x_prev| / δt of the
            commanded joint velocities (hard limits of both levels; None: no bound). Below
            :data:`JOINT_ACC_BOUND`; in the tasks' usual motion it does not bind (the open-loop
            transfer of ``report`` reaches 174 rad/s², its closed loop with a 4 cm margin 251;
            docs/ik.md, docs/sim.md). It binds where a task reference
            asks for more, e.g. a swing re-aimed 0.25 m within 0.1 s after a push in closed loop
            (unbounded: 1433 rad/s² on the swinging knee, ``benchmarks/closed_loop_pushes.py``).
        eps1, eps2: Tikhonov regularisation of the level-1 and level-2 QPs.
        w_level1_weighted: Weight of the level-1 tasks in the weighted single QP.
        solver: qpsolvers backend (``"daqp"``, fast active set for these dense small QPs).
    """

    dt: float = 0.001
    gain_com: float = 100.0
    gain_feet: float = 100.0
    gain_knee: float = 10.0
    gain_waist: float = 10.0
    gain_posture: float = 10.0
    w_knee: float = 1.0
    w_waist: float = 0.05
    w_posture_legs: float = 0.01
    w_posture_upper: float = 1.0
    w_posture_hip_yaw: float | None = 0.05
    hip_yaw_walks: Literal["heading", "all"] = "heading"
    knee_clearance: float = 0.20
    knee_clearance_front: float = 0.14
    knee_gain: float = 0.02
    w_wheel_axle: float = 1.0
    gain_wheel_axle: float = 10.0
    axle_ramp: float = 0.2
    w_yaw: float = 10.0
    gain_yaw: float = 10.0
    limit_gain: float = 0.5
    acc_max: float | None = 280.0
    eps1: float = 1e-8
    eps2: float = 1e-6
    w_level1_weighted: float = 1000.0
    solver: str = "daqp"

    def __post_init__(self) -> None:
        if not (np.isfinite(self.dt) and 0 < self.dt <= 0.02):
            raise ParameterError(f"dt must be in (0, 0.02] s, got {self.dt!r}")
        for name in (
            "gain_com",
            "gain_feet",
            "gain_knee",
            "gain_waist",
            "gain_posture",
            "gain_wheel_axle",
            "gain_yaw",
        ):
            g = getattr(self, name)
            if not (np.isfinite(g) and 0 <= g * self.dt < 1):
                raise ParameterError(
                    f"{name} must be in [0, 1/dt) = [0, {1 / self.dt:g}) 1/s, got {g!r}"
                )
        for name in (
            "w_knee",
            "w_waist",
            "w_posture_legs",
            "w_posture_upper",
            "w_level1_weighted",
            "eps2",
            "w_wheel_axle",
            "axle_ramp",
            "w_yaw",
        ):
            if not getattr(self, name) >= 0:
                raise ParameterError(f"{name} must be >= 0, got {getattr(self, name)!r}")
        if not self.eps1 > 0 or not self.eps2 > 0:
            raise ParameterError("eps1 and eps2 must be > 0 (the QP Hessians must be definite)")
        for name in ("knee_gain", "limit_gain"):
            if not 0 < getattr(self, name) <= 1:
                raise ParameterError(f"{name} must be in (0, 1], got {getattr(self, name)!r}")
        for name in ("knee_clearance", "knee_clearance_front"):
            if not 0 <= getattr(self, name) < 1.0:
                raise ParameterError(f"{name} must be in [0, 1) m, got {getattr(self, name)!r}")
        if self.w_posture_hip_yaw is not None and not (
            np.isfinite(self.w_posture_hip_yaw) and self.w_posture_hip_yaw >= 0
        ):
            raise ParameterError(
                f"w_posture_hip_yaw must be >= 0 or None, got {self.w_posture_hip_yaw!r}"
            )
        if self.hip_yaw_walks not in ("heading", "all"):
            raise ParameterError(
                f"hip_yaw_walks must be 'heading' or 'all', got {self.hip_yaw_walks!r}"
            )
        if self.acc_max is not None and not (np.isfinite(self.acc_max) and self.acc_max > 0):
            raise ParameterError(f"acc_max must be > 0 rad/s² or None, got {self.acc_max!r}")
        if self.solver not in qpsolvers.available_solvers:
            raise ParameterError(
                f"solver must be one of {qpsolvers.available_solvers}, got {self.solver!r}"
            )

    def knee_clearances(self) -> np.ndarray:
        """(4,) clearance (m) of each pair of :data:`KNEE_PAIRS` (the front pair its own)."""
        c = np.full(len(KNEE_PAIRS), self.knee_clearance)
        c[0] = self.knee_clearance_front
        return c


@dataclass
class TaskTargets:
    """What the IK tracks at one step (world frame, report leg order).

    Attributes:
        com, com_vel: (3,) CoM position and feed-forward velocity.
        feet, feet_vel: (4, 3) contact-point positions and feed-forward velocities.
        stance: (4,) bool stance flags (the axle task), or None.
        yaw, yaw_rate: base heading (rad, world) and its feed-forward rate (rad/s) of the
            heading task, or None: no heading task (the waist keeps R_ref,0).
    """

    com: np.ndarray
    com_vel: np.ndarray
    feet: np.ndarray
    feet_vel: np.ndarray
    stance: np.ndarray | None = None
    yaw: float | None = None
    yaw_rate: float = 0.0


@dataclass
class StepInfo:
    """Diagnostics of one IK step (errors measured BEFORE the step, at the input q)."""

    com_error: np.ndarray
    feet_error: np.ndarray
    knee_distance: np.ndarray
    level1_residual: float
    solve_time: float
    status: str = "ok"


@dataclass
class PostureTargets:
    """Level-2 targets: joint posture (nq,), base orientation (3×3), knee distances (4,)."""

    q_posture: np.ndarray
    base_rotation: np.ndarray = field(default_factory=lambda: np.eye(3))
    knee_distance: np.ndarray | None = None


class Kinematics(NamedTuple):
    """What one step needs from the model at q (world frame, report leg order)."""

    com: np.ndarray
    J_com: np.ndarray
    feet: np.ndarray
    J_feet: np.ndarray  # (12, nv) linear Jacobians of the contact frames
    J_wheel_rot: np.ndarray  # (4, 3, n) angular Jacobians of the contact frames (active DoF)
    axles: np.ndarray  # (4, 3) wheel axle directions
    knees: np.ndarray
    J_knee: np.ndarray  # (4, 3, n) linear Jacobians of the knee frames (active DoF)
    R: np.ndarray


class WholeBodyIK:
    """Hierarchical (or weighted) differential IK with precomputed constant parts.

    Args:
        robot: Loaded model (:func:`centauro_gait.wholebody.robot.load_robot`).
        params: Gains, weights and limits.
        posture: Level-2 targets (posture, base orientation, nominal knee distances).
    """

    def __init__(
        self, robot: Robot, params: IKParams | None = None, posture: PostureTargets | None = None
    ):
        import pinocchio as pin

        self.pin = pin
        self.robot = robot
        self.p = params if params is not None else IKParams()
        self.model = robot.model
        self.data = robot.model.createData()
        self.act = robot.active_v
        self.n = int(self.act.size)
        # joint part of the active variables (all revolute: q index = v index + 1)
        self.jv = self.act[self.act >= 6]
        self.jq = self.jv + 1
        self.v_lim = np.where(np.isfinite(robot.v_limit[self.act]), robot.v_limit[self.act], _BIG)
        qlo = robot.q_lower[self.jq]
        qhi = robot.q_upper[self.jq]
        self.q_lo, self.q_hi = qlo, qhi
        self.frames1 = tuple(robot.contact_frames)
        self.knee_frames = tuple(robot.knee_frames)
        # constant selection matrices of the level-2 tasks
        n_j = self.jv.size
        self.S_post = np.zeros((n_j, self.n))
        self.S_post[np.arange(n_j), 6 + np.arange(n_j)] = 1.0
        upper = np.isin(self.jv, robot.upper_body_v)
        self.w_post = np.where(upper, self.p.w_posture_upper, self.p.w_posture_legs)
        # posture row of each leg's hip yaw (report order; its weight follows the swing)
        self.hy_row = np.array([int(np.flatnonzero(self.jv == c)[0]) for c in robot.leg_v[:, 0]])
        self.S_waist = np.zeros((3, self.n))
        self.S_waist[:, 3:6] = np.eye(3)
        self.eye_n = np.eye(self.n)
        self.x_prev: np.ndarray | None = None  # joint velocities of the last step (acc_max)
        self._pairs = tuple(np.array(c) for c in zip(*KNEE_PAIRS, strict=True))  # i, j, axis
        self._axle_local = self._wheel_axles(robot)
        axles = zip(self.frames1, self.knee_frames, self._axle_local, strict=True)
        self._frame_axles = tuple(axles)  # (contact frame, knee frame, local axle) per leg
        self._const: tuple = (None, None)  # (params, constant rows of a step): _constants
        self._axle_ref: list[np.ndarray | None] = [None] * 4  # touchdown axles (world)
        self.reset_wheel_axles()
        self.set_posture(posture if posture is not None else PostureTargets(robot.q_homing))
        self.timings: list[float] = []

    def _wheel_axles(self, robot: Robot) -> np.ndarray:
        """(4, 3) wheel axle direction in each contact frame (constant: wheels locked)."""
        pin = self.pin
        m, d = self.model, self.data
        q = robot.q_homing
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        out = np.zeros((4, 3))
        for i, f in enumerate(self.frames1):
            col = int(robot.wheel_v[i])
            jid = next(j for j in range(1, m.njoints) if m.idx_vs[j] == col)
            # angular part of the wheel joint's own column, world frame = its axle
            J = pin.getJointJacobian(m, d, jid, pin.LOCAL_WORLD_ALIGNED)
            axle = J[3:, col] / np.linalg.norm(J[3:, col])
            out[i] = d.oMf[f].rotation.T @ axle
        return out

    # ------------------------------------------------------------------ setup
    def set_posture(self, posture: PostureTargets) -> None:
        """Change the level-2 targets (posture, waist orientation, nominal knee distances)."""
        self.posture = posture
        self.q_post_j = np.asarray(posture.q_posture, dtype=float)[self.jq].copy()
        self.R_ref = np.asarray(posture.base_rotation, dtype=float)

    # ------------------------------------------------------------- kinematics
    def _kinematics(self, q: np.ndarray) -> Kinematics:
        pin = self.pin
        m, d = self.model, self.data
        pin.computeJointJacobians(m, d, q)
        pin.updateFramePlacements(m, d)
        jac, lwa, oMf = pin.getFrameJacobian, pin.LOCAL_WORLD_ALIGNED, d.oMf
        J6, Jk = np.empty((4, 6, m.nv)), np.empty((4, 3, m.nv))
        feet, knees, axles = np.empty((4, 3)), np.empty((4, 3)), np.empty((4, 3))
        for i, (f, k, a) in enumerate(self._frame_axles):
            J6[i] = jac(m, d, f, lwa)
            Jk[i] = jac(m, d, k, lwa)[:3]
            M = oMf[f]
            feet[i] = M.translation
            axles[i] = M.rotation @ a
            knees[i] = oMf[k].translation
        J_com = pin.jacobianCenterOfMass(m, d, False)  # also computes d.com[0]
        J_feet, J_rot, J_knee = J6[:, :3].reshape(12, m.nv), J6[:, 3:, self.act], Jk[:, :, self.act]
        R = d.oMi[1].rotation.copy()
        return Kinematics(d.com[0].copy(), J_com, feet, J_feet, J_rot, axles, knees, J_knee, R)

    def measure(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """CoM (3,), feet (4, 3), knees (4, 3) in world and base rotation at ``q``."""
        k = self._kinematics(q)
        return k.com, k.feet, k.knees, k.R

    def reset_wheel_axles(self) -> None:
        """Forget the touchdown axles and weights of the axle task (a new trajectory)."""
        self._axle_ref = [None] * 4
        self._axle_s: np.ndarray | None = None  # ramp state s_i of each wheel's axle task
        self._was_stance = np.zeros(4, dtype=bool)

    def _axle_rows(self, kin: Kinematics, stance: np.ndarray):
        """(rows, rhs, weights) of the stance-wheel axle task at this step, or None.

        ȧ = ω × a = -[a]ₓ ω → -[a]ₓ J_ω x = K (a_ref - a), a_ref the axle at touchdown. The
        task's weight of wheel i is w_wheel_axle · 10⁻⁴^(1 - s_i), with s_i ∈ [0, 1] moving
        toward 1 in stance and 0 in swing by δt / ``axle_ramp`` per step (off at s_i = 0): the
        task fades in after a touchdown and out after a lift-off instead of switching, so the
        level-2 optimum (and the joint velocities) change continuously. Geometric, because the
        optimum changes fastest where the weight passes those of the competing tasks (knee 1,
        leg posture 0.01): a smoothstep of the weight crossed 0.01 within a few ms at the end of
        its fade (up to 560 rad/s² on ``report``). Switching it
        (``axle_ramp = 0``) made the lifting leg's ankle, knee and hip pitch velocities jump
        by up to 8.4 rad/s within one 1 ms step at every lift-off (docs/ik.md).
        """
        p = self.p
        if self._axle_s is None:  # first step of a trajectory: standing wheels fully held
            self._axle_s = stance.astype(float)
        rate = 1.0 if p.axle_ramp <= 0 else p.dt / p.axle_ramp
        on, ramp, was, refs = [], self._axle_s.tolist(), self._was_stance.tolist(), self._axle_ref
        for i, st in enumerate(stance.tolist()):  # in Python floats (the same arithmetic)
            # touchdown (or standing from the first step): the axle to keep
            if st and (not was[i] or refs[i] is None):
                refs[i] = kin.axles[i].copy()
            self._was_stance[i] = st
            target = 1.0 if st else 0.0
            s = ramp[i]
            self._axle_s[i] = s = min(target, s + rate) if target > s else max(target, s - rate)
            if s <= 0.0 or refs[i] is None:
                if not st:
                    self._axle_ref[i] = None
                continue
            on.append(i)
        if not on:
            return None
        a, Jw = kin.axles[on], kin.J_wheel_rot[on]  # (k, 3), (k, 3, n)
        a0, a1, a2 = (a[:, c, None] for c in range(3))
        rows = np.empty_like(Jw)  # -[a]ₓ J_ω = -(a × each column of J_ω)
        rows[:, 0] = a2 * Jw[:, 1] - a1 * Jw[:, 2]
        rows[:, 1] = a0 * Jw[:, 2] - a2 * Jw[:, 0]
        rows[:, 2] = a1 * Jw[:, 0] - a0 * Jw[:, 1]
        ref = np.array([self._axle_ref[i] for i in on])
        w = p.w_wheel_axle * _AXLE_FLOOR ** (1.0 - self._axle_s[on])
        return rows.reshape(-1, self.n), (p.gain_wheel_axle * (ref - a)).ravel(), np.repeat(w, 3)

    def _orientation_rows(self, R: np.ndarray, target: TaskTargets) -> tuple[list, list, list]:
        """([rows], [rhs], [weights]) of the waist task, ω = K log3(Rᵀ R_ref) (body frame), and
        with a ``target.yaw`` the heading task of the module docstring (R_ref turned to it)."""
        p = self.p
        if target.yaw is None:
            e_waist = self.pin.log3(R.T @ self.R_ref)
            return [self.S_waist], [p.gain_waist * e_waist], [self._constants()["w_waist"]]
        c, s = np.cos(target.yaw), np.sin(target.yaw)
        R_ref = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ self.R_ref
        e_waist = self.pin.log3(R.T @ R_ref)
        waist_rhs = p.gain_waist * e_waist + target.yaw_rate * R[2]  # + Rᵀ ψ̇ e_z
        blocks, rhs, weights = [self.S_waist], [waist_rhs], [self._constants()["w_waist"]]
        if p.w_yaw > 0:  # heading: e_zᵀ R ω = ψ̇ + K e_zᵀ R log3(Rᵀ R_ref)
            A_yaw = np.zeros((1, self.n))
            A_yaw[0, 3:6] = R[2]
            blocks.append(A_yaw)
            rhs.append(np.array([target.yaw_rate + p.gain_yaw * float(R[2] @ e_waist)]))
            weights.append(self._constants()["w_yaw"])
        return blocks, rhs, weights

    def _posture_weights(self, stance: np.ndarray | None) -> np.ndarray:
        """Posture weights with each swinging leg's hip yaw at ``w_posture_hip_yaw``: the
        weight of leg i's hip yaw is w_legs + (w_hip_yaw - w_legs)(1 - s_i), s_i the ramp state
        of its axle task (1 standing, 0 in swing, :meth:`_axle_rows`; the stance flags if that
        task is off), so it fades in after a lift-off and out after a touchdown with the axle
        task. A standing leg's joints are fixed by its wheel (level 1) and axle: its hip-yaw
        posture could only act through the base (it made the base lag the heading on the
        circle)."""
        w = self.w_post.copy()
        if stance is None:
            return w
        s = self._axle_s if self._axle_s is not None else np.asarray(stance, dtype=float)
        w_legs = self.p.w_posture_legs
        w[self.hy_row] = w_legs + (self.p.w_posture_hip_yaw - w_legs) * (1.0 - s)
        return w

    def _constants(self) -> dict:
        """:func:`~.ik_qp.step_constants` of ``p`` (built once per ``p``)."""
        if self._const[0] is not self.p:
            self._const = (self.p, step_constants(self.p, self.eye_n))
        return self._const[1]

    def knee_separation(self, knees: np.ndarray, R: np.ndarray) -> np.ndarray:
        kb = knees @ R
        return np.array([kb[i, ax] - kb[j, ax] for i, j, ax in KNEE_PAIRS])

    # ------------------------------------------------------------------- step
    def build(self, q: np.ndarray, target: TaskTargets):
        """All matrices of one step: level 1 (A₁, b₁), level 2 (A₂, b₂, weights), limits."""
        p, const = self.p, self._constants()
        kin = self._kinematics(q)
        com, J_com, feet, J_feet = kin.com, kin.J_com, kin.feet, kin.J_feet
        knees, J_knee, R = kin.knees, kin.J_knee, kin.R
        act = self.act
        e_com = target.com - com
        e_feet = target.feet - feet
        A1 = np.empty((15, self.n))
        A1[:3] = J_com[:, act]
        A1[3:] = J_feet[:, act]
        b1 = np.empty(15)
        b1[:3] = target.com_vel + p.gain_com * e_com
        b1[3:] = (target.feet_vel + p.gain_feet * e_feet).reshape(-1)
        # knee separations in the base frame: d = a_axisᵀ Rᵀ (k_i - k_j); their rates depend on
        # the leg joints only (the base columns cancel): ḋ = a_axisᵀ Rᵀ (J_i - J_j)[:, joints]
        kb = knees @ R
        J_kb = R.T @ J_knee  # (4, 3, n)
        pi, pj, pax = self._pairs
        A_knee = J_kb[pi, pax] - J_kb[pj, pax]
        d_knee = kb[pi, pax] - kb[pj, pax]
        A_knee[:, :6] = 0.0
        d_nom = self.posture.knee_distance
        qj = q[self.jq]
        e_post = self.q_post_j - qj
        blocks, rhs, weights = self._orientation_rows(R, target)
        blocks.append(self.S_post)
        rhs.append(p.gain_posture * e_post)
        weights.append(self.w_post)
        i_post = len(weights) - 1
        if d_nom is not None:
            blocks.insert(0, A_knee)
            rhs.insert(0, p.gain_knee * (np.asarray(d_nom) - d_knee))
            weights.insert(0, const["w_knee"])
        if target.stance is None:  # no stance information: no touchdown to refer to
            self.reset_wheel_axles()
        elif p.w_wheel_axle > 0:
            axle = self._axle_rows(kin, np.asarray(target.stance, dtype=bool))
            if axle is not None:
                blocks.append(axle[0])
                rhs.append(axle[1])
                weights.append(axle[2])
        if p.w_posture_hip_yaw is not None and (target.yaw is not None or p.hip_yaw_walks == "all"):
            if d_nom is not None:
                i_post += 1  # the knee block went in front
            weights[i_post] = self._posture_weights(target.stance)
        A2 = np.vstack(blocks)
        b2 = np.concatenate(rhs)
        w2 = np.concatenate(weights)
        # limits
        kl = p.limit_gain / p.dt
        lb = -self.v_lim  # a new array
        ub = self.v_lim.copy()
        lb[6:] = np.maximum(lb[6:], kl * (self.q_lo - qj))
        ub[6:] = np.minimum(ub[6:], kl * (self.q_hi - qj))
        lb = np.minimum(lb, ub)  # a joint outside its range may only come back
        if p.acc_max is not None and self.x_prev is not None:
            da = p.acc_max * p.dt  # the range and velocity limits win (module doc)
            lb[6:] = np.minimum(np.maximum(lb[6:], self.x_prev[6:] - da), ub[6:])
            ub[6:] = np.maximum(np.minimum(ub[6:], self.x_prev[6:] + da), lb[6:])
        # knee clearance: ḋ ≥ k (c - d)/δt  ⇔  -A_knee x ≤ k (d - c)/δt
        G = -A_knee
        h = p.knee_gain / p.dt * (d_knee - const["clearance"])
        info = StepInfo(
            com_error=e_com,
            feet_error=e_feet,
            knee_distance=d_knee,
            level1_residual=0.0,
            solve_time=0.0,
        )
        return A1, b1, A2, b2, w2, lb, ub, G, h, info

    def _qp(self, P, g, G, h, A, b, lb, ub):
        """argmin ½xᵀPx + gᵀx s.t. G x ≤ h, A x = b, lb ≤ x ≤ ub (None: no solution)."""
        return solve_qp(P, g, G, h, A, b, lb, ub, self.p.solver)

    def solve(self, q: np.ndarray, target: TaskTargets, mode: str = "hierarchical"):
        """Velocity x (n,) of the active DoF for one step, and the diagnostics."""
        t0 = time.perf_counter()
        A1, b1, A2, b2, w2, lb, ub, G, h, info = self.build(q, target)
        p = self.p
        A2w = A2 * w2[:, None]
        if mode == "hierarchical":
            P1 = A1.T @ A1 + self._constants()["eps1"]
            x1 = self._qp(P1, -A1.T @ b1, G, h, None, None, lb, ub)
            if x1 is None:
                raise IKSolverError("level-1 QP failed (limits or knee clearance infeasible)")
            P2 = A2.T @ A2w + self._constants()["eps2"]
            x = self._qp(P2, -A2w.T @ b2, G, h, A1, A1 @ x1, lb, ub)
            if x is None:  # level 2 can only fail numerically: keep the level-1 optimum
                x, info.status = x1, "level2-failed"
        elif mode == "weighted":
            w1 = p.w_level1_weighted
            P = w1 * (A1.T @ A1) + A2.T @ A2w + p.eps2 * self.eye_n
            x = self._qp(P, -(w1 * A1.T @ b1 + A2w.T @ b2), G, h, None, None, lb, ub)
            if x is None:
                raise IKSolverError("weighted IK QP failed")
        else:
            raise ParameterError(f"mode must be 'hierarchical' or 'weighted', got {mode!r}")
        info.level1_residual = math.sqrt((r := A1 @ x - b1).dot(r))  # np.linalg.norm's value
        self.x_prev = x
        info.solve_time = time.perf_counter() - t0
        return x, info

    def integrate(self, q: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """q ⊕ δt v with v the full velocity (wheels 0); returns (q_next, v)."""
        v = np.zeros(self.robot.nv)
        v[self.act] = x
        return self.pin.integrate(self.model, q, v * self.p.dt), v

    def step(self, q: np.ndarray, target: TaskTargets, mode: str = "hierarchical"):
        """One IK step: (q_next, v, info)."""
        x, info = self.solve(q, target, mode)
        q_next, v = self.integrate(q, x)
        return q_next, v, info
