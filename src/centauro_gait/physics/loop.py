"""The simulation loop: play a planned motion in MuJoCo and record what happens.

At every reference sample t_i the state is measured (configuration, CoM, floor forces of
each wheel, the sliding velocity of each wheel's material point at its contact), a fall is
detected (base height / tilt off the plan, a non-wheel body on the floor), and the
controller of :class:`~centauro_gait.physics.params.SimParams` sets the actuators for
[t_i, t_{i+1}):

* ``"wbid"`` (default): the whole-body inverse-dynamics QP of
  :mod:`centauro_gait.physics.balance` on the measured state, its torques applied by the motor
  actuators;
* ``"pd"``: τ = K_p (q_ref - q) + K_d (v_ref - v) + τ_ff per joint with τ_ff of
  :mod:`centauro_gait.physics.feedforward`.

In both the wheels are locked by a stiff PD (q_ref = 0; the K_d v part is integrated
implicitly) and MuJoCo clamps at the URDF effort limits (``actuatorfrcrange``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ..exceptions import ParameterError, WbidError
from ..wholebody.robot import Robot, load_robot
from .balance import WbidInput, WholeBodyID
from .feedforward import FeedForward, feedforward
from .mjcf import SimModel, build_model, gains, import_mujoco, mj_to_pin, pin_to_mj
from .motion import PlannedMotion, load_weights, samples_in_stance
from .params import SimParams
from .reference import reference_from_plan


@dataclass
class SimResult:
    """Recorded simulation (one row per reference sample, N rows; fewer if it fell).

    Attributes:
        t: (N,) time (s).
        q: (N, nq) simulated configuration (Pinocchio layout, base quaternion x y z w).
        base_pos: (N, 3) pelvis position (m, world).
        base_quat: (N, 4) pelvis orientation (x, y, z, w).
        com: (N, 3) whole-body CoM (m, world).
        contact_forces: (N, 4, 3) floor force on each wheel (N, world, report leg order).
        contact_pos: (N, 4, 3) force-weighted contact point of each wheel (m; NaN if no
            contact).
        contact: (N, 4) bool, normal force above ``contact_threshold``.
        wheel_pos: (N, 4, 3) positions of the frames ``contact_i`` (wheel ground points, m).
        tau: (N, nv - 6) joint torques applied (N·m, after the effort limits).
        other_contact: (N,) True when a non-wheel body touches the floor.
        slide_vel: (N, 4, 3) velocity (m/s) of each wheel's material point at its
            (normal-force weighted) floor contact, world frame; 0 without contact. Its
            horizontal part is the sliding velocity (0 for rolling without slip).
        fall: ``None`` or ``{"t": time (s), "reason": text}``.
        plan: The planned motion that was played (full length).
        ff: Feed-forward used (None if disabled or with the ``"wbid"`` controller).
        params: The parameters.
        mass: MuJoCo model mass (kg).
        controller_forces: (N, 4, 3) wheel forces (N) chosen by the ``"wbid"`` QP (None with
            the ``"pd"`` controller).
        files: Files written from this result (name → path).
    """

    t: np.ndarray
    q: np.ndarray
    base_pos: np.ndarray
    base_quat: np.ndarray
    com: np.ndarray
    contact_forces: np.ndarray
    contact_pos: np.ndarray
    contact: np.ndarray
    wheel_pos: np.ndarray
    tau: np.ndarray
    other_contact: np.ndarray
    slide_vel: np.ndarray
    fall: dict | None
    plan: PlannedMotion
    ff: FeedForward | None
    params: SimParams
    mass: float
    controller_forces: np.ndarray | None = None
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def n(self) -> int:
        """Number of recorded samples."""
        return int(self.t.shape[0])


@dataclass
class ContactProbe:
    """What :meth:`Recording.record` needs to sort and measure the floor contacts.

    Attributes:
        mujoco: The ``mujoco`` module.
        wheel_of_geom: Wheel collision geom id → wheel index (report order).
        wheel_body: (4,) body ids of the wheels.
        wheel_index: (ngeom,) wheel index of every geom (−1: not a wheel).
        jacp: (3, nv) work array of ``mj_jac``.
        force6: (6,) work array of ``mj_contactForce``.
    """

    mujoco: object
    wheel_of_geom: dict[int, int]
    wheel_body: list[int]
    jacp: np.ndarray
    force6: np.ndarray
    wheel_index: np.ndarray | None = None

    @classmethod
    def of(cls, mujoco, sm: SimModel) -> ContactProbe:
        m = sm.model
        wheel_index = np.full(m.ngeom, -1)
        wheel_index[sm.wheel_geoms] = np.arange(4)
        return cls(
            mujoco=mujoco,
            wheel_of_geom={int(g): j for j, g in enumerate(sm.wheel_geoms)},
            wheel_body=[int(m.geom_bodyid[g]) for g in sm.wheel_geoms],
            jacp=np.zeros((3, m.nv)),
            force6=np.zeros(6),
            wheel_index=wheel_index,
        )


@dataclass
class Recording:
    """Preallocated record of :func:`simulate` (N rows; the first ``n`` are filled).

    Attributes are the arrays of :class:`SimResult` of the same names (same shapes and
    units); ``controller_forces`` is None with the ``"pd"`` controller.
    """

    q: np.ndarray
    com: np.ndarray
    contact_forces: np.ndarray
    contact_pos: np.ndarray
    wheel_pos: np.ndarray
    tau: np.ndarray
    other_contact: np.ndarray
    slide_vel: np.ndarray
    controller_forces: np.ndarray | None
    n: int = 0

    @classmethod
    def empty(cls, N: int, nq: int, nj: int, with_controller_forces: bool) -> Recording:
        return cls(
            q=np.zeros((N, nq)),
            com=np.zeros((N, 3)),
            contact_forces=np.zeros((N, 4, 3)),
            contact_pos=np.full((N, 4, 3), np.nan),
            wheel_pos=np.zeros((N, 4, 3)),
            tau=np.zeros((N, nj)),
            other_contact=np.zeros(N, dtype=bool),
            slide_vel=np.zeros((N, 4, 3)),
            controller_forces=np.zeros((N, 4, 3)) if with_controller_forces else None,
        )

    def record(self, i: int, sm: SimModel, d, probe: ContactProbe) -> tuple[np.ndarray, ...]:
        """Measure sample i from ``d`` (after ``mj_forward``); returns the Pinocchio (q, v)."""
        q, v = mj_to_pin(sm, d.qpos, d.qvel)
        self.q[i] = q
        self.com[i] = d.subtree_com[sm.root_body]
        self.wheel_pos[i] = d.xpos[sm.contact_bodies]
        f, sv = self.contact_forces[i], self.slide_vel[i]
        fz_pos = np.zeros((4, 3))
        ncon = d.ncon
        if ncon:  # all contacts at once (the arrays of MuJoCo's contact list)
            self._contacts(i, sm, d, probe, ncon, f, sv, fz_pos)
        fz = f[:, 2]
        ok = fz > 1e-9
        self.contact_pos[i, ok] = fz_pos[ok] / fz[ok, None]
        sv[ok] /= fz[ok, None]
        sv[~ok] = 0.0
        self.n = i + 1
        return q, v

    def _contacts(self, i: int, sm: SimModel, d, probe: ContactProbe, ncon, f, sv, fz_pos) -> None:
        """Floor contacts of tick i into the wheel forces ``f``, their normal-force weighted
        points ``fz_pos`` and sliding velocities ``sv`` (4, 3); ``other_contact``. A plain loop
        over MuJoCo's contact list: it holds a handful of contacts (6 at most on ``report``),
        where numpy's per-call cost made the vectorised form 1.5 times slower."""
        mujoco, m = probe.mujoco, sm.model
        con = d.contact
        floor, wheel_index, wheel_body = sm.floor_geom, probe.wheel_index, probe.wheel_body
        frames = pos = qvel = None
        for c, (g1, g2) in enumerate(con.geom.tolist()):
            if g1 == floor:
                other, wheel_is_geom1 = g2, False
            elif g2 == floor:
                other, wheel_is_geom1 = g1, True
            else:
                continue
            j = wheel_index[other]
            if j < 0:
                self.other_contact[i] = True
                continue
            if frames is None:
                frames, pos, qvel = con.frame, con.pos, d.qvel
            mujoco.mj_contactForce(m, d, c, probe.force6)
            # force of geom1 on geom2 (world): frameᵀ f (contact frame rows: normal, tangents)
            fw = probe.force6[:3] @ frames[c].reshape(3, 3)
            if wheel_is_geom1:  # the floor's force on the wheel
                fw = -fw
            p = pos[c]
            # velocity of the wheel's material point at the contact (sliding velocity)
            mujoco.mj_jac(m, d, probe.jacp, None, p, wheel_body[j])
            f[j] += fw
            fz_pos[j] += fw[2] * p
            sv[j] += fw[2] * (probe.jacp @ qvel)

    def result(self, plan, params: SimParams, sm: SimModel, fall, ff) -> SimResult:
        """The first ``n`` rows as a :class:`SimResult`."""
        n = self.n
        qs = self.q[:n]
        fc = self.controller_forces
        return SimResult(
            t=plan.t[:n].copy(),
            q=qs,
            base_pos=qs[:, :3].copy(),
            base_quat=qs[:, 3:7].copy(),
            com=self.com[:n],
            contact_forces=self.contact_forces[:n],
            contact_pos=self.contact_pos[:n],
            contact=self.contact_forces[:n, :, 2] > params.contact_threshold,
            wheel_pos=self.wheel_pos[:n],
            tau=self.tau[:n],
            other_contact=self.other_contact[:n],
            slide_vel=self.slide_vel[:n],
            fall=fall,
            plan=plan,
            ff=ff,
            params=params,
            mass=sm.mass,
            controller_forces=None if fc is None else fc[:n],
        )


class PdControl:
    """The ``"pd"`` controller: PD references and feed-forward for [t_i, t_{i+1})."""

    def __init__(self, robot: Robot, sm: SimModel, plan, params: SimParams, ff) -> None:
        wheel_v = set(int(i) for i in robot.wheel_v)
        self.sm, self.plan, self.ff = sm, plan, ff
        self.is_wheel = np.array([int(v) in wheel_v for v in sm.pin_v])
        self.kd = np.array([gains(n, params)[1] for n in sm.joint_names])

    def __call__(self, d, i: int, q, v, f_push, rec: Recording) -> None:
        sm, plan, is_wheel = self.sm, self.plan, self.is_wheel
        q_ref = np.where(is_wheel, 0.0, plan.q[i, sm.pin_q])
        v_ref = np.where(is_wheel, 0.0, plan.v[i, sm.pin_v])
        u_ff = self.kd * v_ref
        if self.ff is not None:
            u_ff = u_ff + np.where(is_wheel, 0.0, self.ff.tau[i, sm.pin_v - 6])
        d.ctrl[sm.pd_act] = q_ref
        d.ctrl[sm.ff_act] = u_ff


class WbidControl:
    """The ``"wbid"`` controller: the QP of :mod:`.balance` on the measured (q, v)."""

    def __init__(self, robot: Robot, sm: SimModel, plan, params: SimParams, N: int, z_offset):
        dt = plan.dt
        self.sm, self.plan, self.params = sm, plan, params
        self.wb = WholeBodyID(robot, params.wbid)
        self.ref = reference_from_plan(
            plan.t[:N], plan.q[:N], plan.v[:N], plan.com_ref[:N], plan.feet_ref[:N], z_offset
        )
        self.lam = load_weights(plan.stance[:N], dt, params.load_ramp)
        self.since = samples_in_stance(plan.stance[:N])
        self.grace = int(round(params.slip_grace / dt))
        self.steer_act, self.steer_q = sm.pd_act[sm.steer], sm.pin_q[sm.steer]

    def __call__(self, d, i: int, q, v, f_push, rec: Recording) -> None:
        sm, plan = self.sm, self.plan
        inp = WbidInput(
            q=q,
            v=v,
            ref=self.ref,
            i=i,
            stance=plan.stance[i],
            load=self.lam[i],
            anchor_on=self.since[i] >= self.grace,
            f_push=f_push if self.params.wbid.known_push else np.zeros(2),
        )
        tau_c, rec.controller_forces[i] = self.wb.control(inp)
        # the wheels' stiff PD lock (reference 0) and the steering PD (SimParams.kp_steer, to
        # the reference's angle) act on top of the QP's torque
        d.ctrl[sm.pd_act] = 0.0
        d.ctrl[self.steer_act] = plan.q[i, self.steer_q]
        d.ctrl[sm.ff_act] = tau_c[sm.pin_v - 6]


def tilt_angle(quat_xyzw: np.ndarray) -> np.ndarray:
    """(N,) angle (rad) between the body z axis and the world vertical."""
    x, y = quat_xyzw[..., 0], quat_xyzw[..., 1]
    zz = 1 - 2 * (x * x + y * y)
    return np.arccos(np.clip(zz, -1.0, 1.0))


def simulate(
    plan: PlannedMotion,
    params: SimParams | None = None,
    robot: Robot | None = None,
    progress: bool = False,
) -> SimResult:
    """Play ``plan`` in MuJoCo with the controller of ``params`` and record what happens."""
    mujoco = import_mujoco()
    params = params or SimParams()
    robot = robot or load_robot()
    sm = build_model(robot, params)
    m = sm.model
    d = mujoco.MjData(m)
    n_sub = _substeps(plan.dt, params.timestep)
    N = len(plan.t)
    if params.duration is not None:
        N = min(N, int(np.floor(params.duration / plan.dt + 1e-9)) + 1)
    use_wbid = params.controller == "wbid"
    ff = feedforward(robot, plan, params, N) if params.feedforward and not use_wbid else None
    z_offset = place_on_floor(mujoco, robot, sm, d, plan.q[0], plan.v[0])
    if use_wbid:
        control = WbidControl(robot, sm, plan, params, N, z_offset)
    else:
        control = PdControl(robot, sm, plan, params, ff)
    rec = Recording.empty(N, robot.nq, len(sm.joint_names), use_wbid)
    probe = ContactProbe.of(mujoco, sm)
    fall = None
    for i in _progress(range(N), progress):
        # ---- measure at t_i: mj_step leaves kinematics and contacts of the PREVIOUS state in
        # d, so recompute them (forces with the controls held since t_{i-1})
        mujoco.mj_forward(m, d)
        q, v = rec.record(i, sm, d, probe)
        reason = fall_reason(q, plan.q[i], z_offset, rec.other_contact[i], params)
        if reason is not None and fall is None:
            fall = {"t": float(plan.t[i]), "reason": reason}
            if params.stop_on_fall:
                break
        # ---- control for [t_i, t_{i+1})
        fp = plan.push_force(float(plan.t[i])) if params.apply_pushes else np.zeros(2)
        try:
            control(d, i, q, v, fp, rec)
        except WbidError as exc:
            fall = {"t": float(plan.t[i]), "reason": f"controller failed: {exc}"}
            break
        apply_push(sm, d, fp)
        for _ in range(n_sub):
            mujoco.mj_step(m, d)
        rec.tau[i] = d.qfrc_actuator[sm.mj_v]
        if not np.all(np.isfinite(d.qpos)):
            fall = {"t": float(plan.t[i]), "reason": "simulation diverged (NaN state)"}
            break
    return rec.result(plan, params, sm, fall, ff)


def _substeps(dt: float, timestep: float) -> int:
    """MuJoCo steps per reference period (ParameterError unless an integer)."""
    n_sub = int(round(dt / timestep))
    if n_sub < 1 or abs(n_sub * timestep - dt) > 1e-9:
        raise ParameterError(
            f"timestep must divide the reference period {dt!r} s, got {timestep!r}"
        )
    return n_sub


def place_on_floor(mujoco, robot: Robot, sm: SimModel, d, q: np.ndarray, v: np.ndarray) -> float:
    """Set ``d`` to the state (q, v) (Pinocchio layout) with the lowest wheel ground point on
    the floor; returns the height offset (m) of the simulated base to ``q``."""
    import pinocchio as pin

    q0 = np.array(q, dtype=float)
    pdata = robot.create_data()
    pin.framesForwardKinematics(robot.model, pdata, q0)
    q0[2] -= min(pdata.oMf[f].translation[2] for f in robot.contact_frames)
    d.qpos[:], d.qvel[:] = pin_to_mj(sm, q0, v)
    mujoco.mj_forward(sm.model, d)
    dist = [d.contact[c].dist for c in range(d.ncon)]
    if dist:  # the wheel cylinders may reach below the ground point (wheel tilt): no overlap
        q0[2] -= min(0.0, min(dist))
        d.qpos[2] = q0[2]
        mujoco.mj_forward(sm.model, d)
    return float(q0[2] - q[2])


def apply_push(sm: SimModel, d, fp: np.ndarray) -> None:
    """The planar push force fp (N) at the whole-body CoM, as a wrench on the pelvis."""
    d.xfrc_applied[:] = 0.0
    if np.any(fp):
        F = np.array([fp[0], fp[1], 0.0])
        d.xfrc_applied[sm.root_body, :3] = F
        d.xfrc_applied[sm.root_body, 3:] = np.cross(
            d.subtree_com[sm.root_body] - d.xipos[sm.root_body], F
        )


def _progress(it, progress: bool):
    if not progress:
        return it
    from tqdm import tqdm

    return tqdm(it, desc="MuJoCo", unit="step", mininterval=0.5, leave=False)


def tilt_error(quat_sim: np.ndarray, quat_plan: np.ndarray) -> np.ndarray:
    """(N,) angle (rad) between the simulated and the planned base z axes (quaternions xyzw)."""
    zs = _z_axis(quat_sim)
    zp = _z_axis(quat_plan)
    return np.arccos(np.clip(np.sum(zs * zp, axis=-1), -1.0, 1.0))


def _z_axis(quat_xyzw: np.ndarray) -> np.ndarray:
    q = np.asarray(quat_xyzw, dtype=float)
    q = q / np.linalg.norm(q, axis=-1, keepdims=True)
    x, y, z, w = q[..., 0], q[..., 1], q[..., 2], q[..., 3]
    return np.stack([2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)], axis=-1)


def fall_reason(
    q: np.ndarray, q_plan: np.ndarray, z_offset: float, other: bool, params: SimParams
) -> str | None:
    zs, zp = _z_axis_1(q[3:7]), _z_axis_1(q_plan[3:7])
    tilt = math.acos(min(max(zs[0] * zp[0] + zs[1] * zp[1] + zs[2] * zp[2], -1.0), 1.0))
    if tilt > params.max_tilt:
        return (
            f"base tilted {np.degrees(tilt):.1f} deg off the plan "
            f"(bound {np.degrees(params.max_tilt):.1f} deg)"
        )
    dz = float(q[2] - q_plan[2] - z_offset)
    if abs(dz) > params.max_height_error:
        return (
            f"base height {q[2]:.3f} m is {dz:+.3f} m off the plan "
            f"(bound ±{params.max_height_error} m)"
        )
    if other:
        return "a body other than the wheels touches the floor"
    return None


def _z_axis_1(quat_xyzw) -> tuple[float, float, float]:
    """:func:`_z_axis` of one quaternion, in floats (the 1 kHz fall check)."""
    x, y, z, w = (float(c) for c in quat_xyzw)
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return 2 * (x * z + y * w), 2 * (y * z - x * w), 1 - 2 * (x * x + y * y)
