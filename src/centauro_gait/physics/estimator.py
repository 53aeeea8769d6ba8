"""CoM state from joint encoders and a base IMU: the leg-odometry estimator of the closed loop.

On the robot nothing measures the floating base's position or linear velocity: the closed loop
then gets them from the legs. With the base orientation R and angular velocity ω from the IMU
(an attitude filter's quaternion and the gyro), the joint positions q_J and velocities q̇_J
from the encoders, and a set of stance wheels S whose contact points do not move:

* **position**: every stance wheel j has an *anchor* a_j, the world position of its contact
  point estimated once it has settled after its touchdown (on a flat floor, at the floor's
  height). Its forward kinematics in the base frame, r_j(q_J),
  gives one estimate of the base position, a_j − R r_j(q_J); the estimate is their mean over S
  (the anchors of the legs standing at the start are the true contact points there);
* **velocity**: a contact point that does not slide has zero velocity,
  0 = J_j,lin(q̂) [v_b; ω; q̇_J] with J_j the contact frame's Jacobian in the world-aligned
  frame, whose base-linear block is R: v_b = −Rᵀ J_j,rest [ω; q̇_J] for each j, averaged over S
  (v_b the free-flyer's linear velocity in the base frame, Pinocchio's convention);
* **CoM**: c and ċ of the estimated configuration and velocity (``pin.centerOfMass``).

The CoM acceleration is not estimated here: the closed loop takes it from the measured wheel
forces (``SimParams.com_acc``), the way force sensors give it. A leg that lifts off loses its
anchor; one that touches down gets the position its kinematics gives at that instant, so the
estimate drifts only by what the stance wheels slide and by the kinematic error at touchdowns.
"""

from __future__ import annotations

import numpy as np

from ..exceptions import ParameterError
from ..wholebody.robot import Robot

#: A wheel's contact flag (its force sensor): normal force above this (N). Well above the
#: 1 N of MuJoCo's contact detection, so that a touching-down wheel's first bounces do not
#: anchor it.
CONTACT_FORCE = 20.0


class LegOdometry:
    """The estimator above, one :meth:`update` per control tick.

    Args:
        robot: The Pinocchio model (:func:`centauro_gait.wholebody.robot.load_robot`).
        q0: (nq,) configuration at the start (the base position of the start is known: the
            robot is placed there); the anchors of ``stance0`` are its contact points.
        stance0: (4,) bool, the legs standing at the start (report order).
        settle: A wheel that touches down is used (and anchored) once it has been in contact
            for this many updates (a landing wheel still moves: its first contacts would carry
            its landing velocity into the estimate); while no standing wheel has settled, the
            unsettled ones are used.
        flat: The floor is flat at the height of the start's contact points: anchors get that
            height (leg odometry does not observe the height; without this, every touchdown's
            vertical error would add up into a drifting base height).
        tau_vel: Time constant (s) of the complementary filter of the base velocity: the IMU's
            acceleration integrated, pulled towards the legs' velocity (their velocity jumps at
            touchdowns are filtered, the acceleration's bias is not integrated); 0: the legs'
            velocity alone.
    """

    def __init__(
        self,
        robot: Robot,
        q0: np.ndarray,
        stance0: np.ndarray,
        settle: int = 20,
        flat: bool = True,
        tau_vel: float = 0.0,
    ):
        import pinocchio as pin

        self._pin = pin
        self.robot = robot
        self.data = robot.create_data()
        q0 = np.asarray(q0, dtype=float)
        if q0.shape != (robot.nq,) or not np.isfinite(q0).all():
            raise ParameterError(f"q0 must be a finite ({robot.nq},) configuration")
        self.stance = _stance(stance0, "stance0")
        if not self.stance.any():
            raise ParameterError("stance0 must have at least one standing leg")
        if not (isinstance(settle, int) and settle >= 0):
            raise ParameterError(f"settle must be an int >= 0 (updates), got {settle!r}")
        if not (np.isfinite(tau_vel) and tau_vel >= 0):
            raise ParameterError(f"tau_vel must be >= 0 (s), got {tau_vel!r}")
        self.settle, self.flat, self.tau_vel = settle, bool(flat), float(tau_vel)
        self.v_world: np.ndarray | None = None  # filtered base velocity (world, m/s)
        self.base = q0[:3].copy()
        self.anchors = np.full((4, 3), np.nan)
        self.since = np.where(self.stance, settle, -1)  # updates in contact (-1: in the air)
        pin.framesForwardKinematics(robot.model, self.data, q0)
        for j in np.flatnonzero(self.stance):
            self.anchors[j] = self.data.oMf[robot.contact_frames[j]].translation
        self.floor = float(np.mean(self.anchors[self.stance, 2]))

    def update(
        self,
        quat: np.ndarray,
        gyro: np.ndarray,
        q_joints: np.ndarray,
        v_joints: np.ndarray,
        stance: np.ndarray,
        acc: np.ndarray | None = None,
        dt: float = 0.001,
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Estimate at this tick.

        Args:
            quat: (4,) base orientation (x, y, z, w; Pinocchio's order), from the IMU.
            gyro: (3,) base angular velocity in the base frame (rad/s).
            q_joints, v_joints: (nq − 7,), (nv − 6,) joint positions (rad) and velocities
                (rad/s) from the encoders.
            stance: (4,) bool, the legs in contact now (contact sensing).
            acc: (3,) the IMU's linear acceleration of the base, gravity removed (m/s², world
                frame), for ``tau_vel`` > 0.
            dt: Time (s) since the last update, for ``tau_vel`` > 0.

        Returns:
            (q, v, c, ċ): the estimated configuration (nq,) and velocity (nv,) in Pinocchio's
            convention, the CoM (3,) (m, world) and its velocity (3,) (m/s).
        """
        pin, robot, data = self._pin, self.robot, self.data
        stance = _stance(stance, "stance")
        quat = np.asarray(quat, dtype=float)
        q = np.concatenate([self.base, quat / np.linalg.norm(quat), q_joints])
        # one kinematics pass at the last base position: the contact points relative to the
        # base and the contact Jacobians (world-aligned) do not depend on the base position
        pin.computeJointJacobians(robot.model, data, q)
        pin.updateFramePlacements(robot.model, data)
        R = _rotation(pin, quat)
        frames = robot.contact_frames
        self.since = np.where(stance, self.since + 1, -1)
        for j in np.flatnonzero(self.since == self.settle):  # settled: anchor where it is now
            self.anchors[j] = data.oMf[frames[j]].translation
            if self.flat:
                self.anchors[j, 2] = self.floor
        self.anchors[~stance] = np.nan
        self.stance = stance
        used = self.since >= self.settle
        if not used.any():
            used = stance
        v = np.concatenate([np.zeros(3), np.asarray(gyro, float), v_joints])
        if used.any():  # base position from the anchors (module docstring)
            legs = np.flatnonzero(used & np.isfinite(self.anchors[:, 0]))
            if len(legs):
                r = np.array([data.oMf[frames[j]].translation - q[:3] for j in legs])
                self.base = np.mean(self.anchors[legs] - r, axis=0)
                q[:3] = self.base
            world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
            ub = [
                -R.T @ (pin.getFrameJacobian(robot.model, data, frames[j], world)[:3, 3:] @ v[3:])
                for j in np.flatnonzero(used)
            ]
            v[:3] = np.mean(ub, axis=0)
            if self.tau_vel > 0 and acc is not None:  # complementary filter (tau_vel)
                legs_w = R @ v[:3]
                if self.v_world is None:
                    self.v_world = legs_w
                pred = self.v_world + dt * np.asarray(acc, float)
                self.v_world = pred + min(1.0, dt / self.tau_vel) * (legs_w - pred)
                v[:3] = R.T @ self.v_world
        c = np.array(pin.centerOfMass(robot.model, data, q, v))
        return q, v, c, np.array(data.vcom[0])


def _rotation(pin, quat: np.ndarray) -> np.ndarray:
    x, y, z, w = quat / np.linalg.norm(quat)
    return pin.Quaternion(w, x, y, z).toRotationMatrix()


def _stance(value, name: str) -> np.ndarray:
    arr = np.asarray(value)
    if arr.shape != (4,):
        raise ParameterError(f"{name} must be 4 booleans (report leg order), got shape {arr.shape}")
    return arr.astype(bool)
