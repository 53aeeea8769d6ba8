"""Dynamics and kinematics of the balance controller's QP at the measured state
(:mod:`centauro_gait.physics.balance`, one Pinocchio pass per control step).

The terms of the module doc of :mod:`.balance`: M, h, the CoM Jacobian and drift, the base
orientation, the ground points ``contact_i`` (swing-wheel tasks) and the wheel bodies' material
points at them (J_j = J_w,lin − [p_j − o_w]× J_w,ang: the stance wheels' rolling rows). The
arrays whose shape does not change are allocated once (:class:`WbidKinematics`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..wholebody.robot import Robot


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise cross product of two (n, 3) arrays (np.cross's axis handling costs more than
    the product itself at this size)."""
    out = np.empty_like(a)
    out[:, 0] = a[:, 1] * b[:, 2] - a[:, 2] * b[:, 1]
    out[:, 1] = a[:, 2] * b[:, 0] - a[:, 0] * b[:, 2]
    out[:, 2] = a[:, 0] * b[:, 1] - a[:, 1] * b[:, 0]
    return out


@dataclass
class Kinematics:
    """Dynamics and kinematics at the measured state (world frame, LOCAL_WORLD_ALIGNED).

    Attributes:
        M, h: (nv, nv) mass matrix, (nv,) nonlinear effects C v + g.
        Jcom: (3, nv) CoM Jacobian; com, vcom, com_drift: CoM position, velocity, J̇_c v.
        R: (3, 3) base orientation.
        J: (4, 3, nv) Jacobians of the ground points ``contact_i``; pos, vel, drift: (4, 3)
            their positions, velocities and J̇ v (J, vel, drift: swing wheels' rows only).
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


class WbidKinematics:
    """:class:`Kinematics` of one robot at (q, v) (its own Pinocchio data and work arrays)."""

    def __init__(self, robot: Robot) -> None:
        import pinocchio as pin

        from ..legs import URDF_LEG

        self.pin = pin
        self.model = robot.model
        self.data = self.model.createData()
        self.frames = robot.contact_frames
        self.wheel_joints = [self.model.getJointId(f"j_wheel_{u}") for u in URDF_LEG]
        nv = self.model.nv
        self._lower = np.tri(nv, k=-1, dtype=bool)
        self._lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        self._J, self._Jr = np.zeros((4, 3, nv)), np.zeros((4, 3, nv))
        self._Jw = np.zeros((4, 6, nv))

    def __call__(self, q: np.ndarray, v: np.ndarray, stance: np.ndarray) -> Kinematics:
        """Pinocchio terms at (q, v); drifts J̇ v from second-order kinematics at v̇ = 0. The
        ground points' Jacobians, velocities and drifts only of the swing wheels (``stance``
        False: their tasks; a stance wheel's rows are those of its rim point).

        ``computeAllTerms`` leaves in ``data.a`` the joint accelerations at v̇ = 0, so the CoM
        drift and the frames' classical accelerations are read from that one pass (a second
        forward pass at v̇ = 0 gave the same values bit for bit)."""
        pin, model, data = self.pin, self.model, self.data
        pin.computeAllTerms(model, data, q, v)
        M = data.M.copy()  # CRBA fills the upper triangle
        np.copyto(M, M.T, where=self._lower)
        h = data.nle.copy()
        Jcom = data.Jcom.copy()
        lwa, oMf, oMi = self._lwa, data.oMf, data.oMi
        pin.updateFramePlacements(model, data)
        J, pos = self._J, np.empty((4, 3))
        vel, drift = np.empty((4, 3)), np.empty((4, 3))
        flags = np.asarray(stance, dtype=bool).tolist()
        for j, (fr, st) in enumerate(zip(self.frames, flags, strict=True)):
            pos[j] = oMf[fr].translation
            if st:
                continue
            J[j] = pin.getFrameJacobian(model, data, fr, lwa)[:3]
            vel[j] = pin.getFrameVelocity(model, data, fr, lwa).linear
            drift[j] = pin.getFrameClassicalAcceleration(model, data, fr, lwa).linear
        R = oMi[1].rotation.copy()
        com = data.com[0].copy()
        vcom = data.vcom[0].copy()
        pin.centerOfMass(model, data, pin.KinematicLevel.ACCELERATION, True)
        com_drift = data.acom[0].copy()
        # stance wheels: the rim point at the ground (a point of the wheel body), so that the
        # constraint is rolling-aware; swing wheels: the ground point contact_i (ankle). The
        # point p_j = o_w + r_j of the wheel body w: J = J_w,lin − [r]× J_w,ang, velocity
        # v_o + ω × r, classical acceleration a_o + α × r + ω × (ω × r) (o_w's velocity and
        # classical acceleration, world-aligned, from Pinocchio)
        Jw, r = self._Jw, np.empty((4, 3))
        vo, om, ao, al = (np.empty((4, 3)) for _ in range(4))
        jac, vel_of, acc_of = pin.getJointJacobian, pin.getVelocity, pin.getClassicalAcceleration
        for j, jid in enumerate(self.wheel_joints):
            r[j] = pos[j] - oMi[jid].translation
            Jw[j] = jac(model, data, jid, lwa)
            vw = vel_of(model, data, jid, lwa)
            aw = acc_of(model, data, jid, lwa)
            vo[j], om[j], ao[j], al[j] = vw.linear, vw.angular, aw.linear, aw.angular
        Jr = self._Jr  # the four wheels at once: [r]× J_ang = r × (each column of J_ang)
        r0, r1, r2 = (r[:, k, None] for k in range(3))
        Ja = Jw[:, 3:]
        Jr[:, 0] = Jw[:, 0] - (r1 * Ja[:, 2] - r2 * Ja[:, 1])
        Jr[:, 1] = Jw[:, 1] - (r2 * Ja[:, 0] - r0 * Ja[:, 2])
        Jr[:, 2] = Jw[:, 2] - (r0 * Ja[:, 1] - r1 * Ja[:, 0])
        wr = _cross(np.concatenate((om, al)), np.concatenate((r, r)))  # ω × r, α × r
        vr = vo + wr[:4]
        dr = ao + wr[4:] + _cross(om, wr[:4])
        return Kinematics(M, h, Jcom, com, vcom, com_drift, R, J, pos, vel, drift, Jr, vr, dr)
