"""Physics check: play a planned walk (``joints.npz``) on CENTAURO in MuJoCo.

Pipeline of :func:`simulate_dir`:

1. **Model** (:func:`mjcf_string`, :func:`build_model`): the example-robot-data URDF is read by
   MuJoCo after replacing the ``package://`` mesh prefix and adding
   ``<mujoco><compiler fusestatic="false" discardvisual="false"/></mujoco>`` (without it the
   fixed-joint bodies are fused and the root loses 27 kg); the resulting MJCF (saved by
   ``mj_saveLastXML``) is edited in memory with ``xml.etree``: a free joint ``root_joint`` on
   the pelvis, a floor plane, gravity, the timestep, the ``implicitfast`` integrator and two
   actuators per joint (a PD "position" actuator and a torque "motor"). Only robot-vs-floor
   collisions are enabled (no self-collision). The wheels keep the URDF's collision cylinder
   (radius 0.124 m, width 0.03 m) or, with ``wheel_geom="sphere"``, a sphere of the same radius
   at the wheel centre (a point contact at the same ground point).
2. **Feed-forward** (:func:`feedforward`, ``"pd"`` controller only): Pinocchio inverse
   dynamics of the planned q, v, a (a from finite differences of the IK's v) with the
   contact forces of the planned stance wheels chosen as the weighted least-norm solution of
   the six floating-base Newton-Euler equations (the base rows of ``rnea`` minus the planned
   push); a wheel's weight fades to 0 over ``load_ramp`` s before its lift-off and after its
   touchdown, so its load goes continuously to and from 0.
   τ_ff = rnea(q, v, a)[6:] - Σ J_jᵀ f_j (joint rows).
3. **Control** at every reference sample, by ``SimParams.controller``:
   ``"wbid"`` (default): the whole-body inverse-dynamics QP of :mod:`centauro_gait.physics.balance` on
   the measured state (feedback on CoM, base orientation, swing wheels, posture; floor forces
   in friction pyramids with a minimum load), its torques applied by the motor actuators;
   ``"pd"``: τ = K_p (q_ref - q) + K_d (v_ref - v) + τ_ff per joint with τ_ff of step 2. In
   both the wheels are locked by a stiff PD (q_ref = 0; the K_d v part is integrated
   implicitly) and MuJoCo clamps at the URDF effort limits (``actuatorfrcrange``).
4. **Measures** (:func:`sim_figures`): fall (base height / tilt / a non-wheel body on the
   floor), wheel slip during planned stance (displacement of the ground point
   ``contact_i``, and sliding of the wheel's material point at the contact), CoM error to the
   plan, centre of pressure of the measured contact forces and its margin in the polygon of
   the wheels in contact.

Everything leg-indexed follows the report's order (index 0..3 = legs 1 FL, 2 FR, 3 RR,
4 RL, URDF suffix ``legs.URDF_LEG[i]``). Quaternions are stored as Pinocchio's
``(x, y, z, w)``. MuJoCo and Pinocchio are imported lazily (the ``sim`` and ``robot`` extras).
"""

from __future__ import annotations

import json
import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import ParameterError, SimError, WbidError
from ..legs import LEG_NAMES, URDF_LEG
from ..planning.params import GRAVITY
from ..wholebody.robot import Robot, find_centauro_description, load_robot
from .balance import WbidParams, WholeBodyID, reference_from_plan

#: Where the sim writes its results inside a run directory.
SIM_FILES = {
    "npz": "sim.npz",
    "summary": "sim_summary.json",
    "plot": "sim_com_zmp.png",
    "gif": "sim.gif",
}


@dataclass(frozen=True)
class SimParams:
    """Parameters of the MuJoCo check (validated on construction).

    Attributes:
        timestep: MuJoCo step (s); the reference rate must be an integer multiple of 1/timestep.
        kp_leg, kd_leg: PD gains of the 20 leg joints (N·m/rad, N·m·s/rad).
        kp_upper, kd_upper: PD gains of torso, arms and head.
        kp_wheel, kd_wheel: gains of the wheel lock (reference 0).
        feedforward: Add the inverse-dynamics torques τ_ff (else PD only).
        load_ramp: Time (s) over which a wheel's planned load fades in after touchdown and
            out before lift-off in the force distribution of the feed-forward.
        tangential_weight: Weight of the tangential components relative to the normal one in
            the least-norm force distribution (> 1 favours vertical forces).
        distribution: ``"qp"``: forces with f_z ≥ 0 inside the friction pyramid of
            ``friction_ff`` (the base wrench is then matched in the least-squares sense when
            the plan needs pulling or sliding forces); ``"lsq"``: plain least norm (exact base
            wrench, forces of any sign).
        friction_ff: Friction coefficient of the pyramid of the ``"qp"`` distribution.
        wheel_geom: ``"cylinder"`` (the URDF's collision cylinder) or ``"sphere"``.
        friction: Sliding friction coefficient of the floor and the wheels.
        cone, impratio: MuJoCo friction cone and ratio of frictional to normal constraint
            impedance (MuJoCo's defaults; the outcome on ``report`` depends on them, see
            docs/sim.md).
        noslip_iterations: MuJoCo's no-slip post-solver iterations (0: off).
        apply_pushes: Apply the scenario's pushes (summary.json) at the CoM.
        max_tilt: Fall if the base z axis is more than this (rad) off the PLANNED base z axis
            (the IK itself tilts the base by up to ≈11° on ``report``).
        max_height_error: Fall if the base height leaves plan ± this (m).
        stop_on_fall: End the simulation when a fall is detected.
        contact_threshold: A wheel is "in contact" above this normal force (N).
        slip_grace: Slip is measured from this time (s) after a planned touchdown on.
        duration: Only simulate the first ``duration`` seconds (None: whole file).
        controller: ``"wbid"``: the whole-body inverse-dynamics QP of
            :mod:`centauro_gait.physics.balance` (feedback on the measured CoM, base orientation and
            wheels; the PD actuators of all joints but the wheels get zero gains);
            ``"pd"``: joint PD + inverse-dynamics feed-forward of the plan (open loop on
            the base; the figures of docs/sim.md before the controller existed).
        wbid: Gains and weights of the ``"wbid"`` controller.
    """

    timestep: float = 0.001
    kp_leg: float = 5000.0
    kd_leg: float = 50.0
    kp_upper: float = 300.0
    kd_upper: float = 5.0
    kp_wheel: float = 2000.0
    kd_wheel: float = 10.0
    feedforward: bool = True
    load_ramp: float = 0.1
    tangential_weight: float = 10.0
    distribution: str = "qp"
    friction_ff: float = 0.5
    wheel_geom: str = "cylinder"
    friction: float = 0.8
    cone: str = "pyramidal"
    impratio: float = 1.0
    noslip_iterations: int = 0
    apply_pushes: bool = True
    max_tilt: float = 0.35
    max_height_error: float = 0.15
    stop_on_fall: bool = True
    contact_threshold: float = 1.0
    slip_grace: float = 0.05
    duration: float | None = None
    controller: str = "wbid"
    wbid: WbidParams = field(default_factory=WbidParams)

    def __post_init__(self) -> None:
        for f in fields(self):
            v = getattr(self, f.name)
            if f.name == "controller":
                if v not in ("pd", "wbid"):
                    raise ParameterError(f"controller must be 'pd' or 'wbid', got {v!r}")
            elif f.name == "wbid":
                if not isinstance(v, WbidParams):
                    raise ParameterError(f"wbid must be a WbidParams, got {type(v).__name__}")
            elif f.name in ("feedforward", "apply_pushes", "stop_on_fall"):
                if not isinstance(v, bool):
                    raise ParameterError(f"{f.name} must be a bool, got {v!r}")
            elif f.name == "distribution":
                if v not in ("qp", "lsq"):
                    raise ParameterError(f"distribution must be 'qp' or 'lsq', got {v!r}")
            elif f.name == "cone":
                if v not in ("elliptic", "pyramidal"):
                    raise ParameterError(f"cone must be 'elliptic' or 'pyramidal', got {v!r}")
            elif f.name == "noslip_iterations":
                if not (isinstance(v, int) and v >= 0):
                    raise ParameterError(f"noslip_iterations must be an int >= 0, got {v!r}")
            elif f.name == "wheel_geom":
                if v not in ("cylinder", "sphere"):
                    raise ParameterError(f"wheel_geom must be 'cylinder' or 'sphere', got {v!r}")
            elif f.name == "duration":
                if v is not None and not (np.isfinite(v) and v > 0):
                    raise ParameterError(f"duration must be > 0 s or None, got {v!r}")
            elif f.name in ("load_ramp", "slip_grace", "contact_threshold"):
                if not (np.isfinite(v) and v >= 0):
                    raise ParameterError(f"{f.name} must be a finite number >= 0, got {v!r}")
            elif not (np.isfinite(v) and v > 0):
                raise ParameterError(f"{f.name} must be a finite number > 0, got {v!r}")
        if self.timestep > 0.002:
            raise ParameterError(f"timestep must be in (0, 0.002] s, got {self.timestep!r}")


# --------------------------------------------------------------------------- model


def _import_mujoco():
    os.environ.setdefault("MUJOCO_GL", "egl")  # headless offscreen rendering (sim.gif)
    try:
        import mujoco
    except ImportError as exc:
        raise SimError(
            f"the simulation needs MuJoCo (pip install 'centauro-gait[sim]'): {exc}"
        ) from exc
    return mujoco


def urdf_for_mujoco(robot: Robot) -> str:
    """The URDF text with absolute mesh paths and the ``<mujoco><compiler .../>`` block."""
    text = Path(robot.urdf_path).read_text()
    share = find_centauro_description().parent.parent  # .../share/example-robot-data
    text = text.replace("package://example-robot-data/", f"{share.as_posix()}/")
    block = '<mujoco><compiler fusestatic="false" discardvisual="false"/></mujoco>'
    i = text.find("<robot")
    if i < 0:
        raise SimError(f"no <robot> element in {robot.urdf_path}")
    j = text.find(">", i)
    return text[: j + 1] + "\n  " + block + text[j + 1 :]


def mjcf_string(robot: Robot, params: SimParams) -> str:
    """MJCF of CENTAURO on a floor, with actuators, as an XML string (see the module doc)."""
    mujoco = _import_mujoco()
    try:
        urdf_model = mujoco.MjModel.from_xml_string(urdf_for_mujoco(robot))
    except ValueError as exc:
        raise SimError(f"MuJoCo cannot load the CENTAURO URDF: {exc}") from exc
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "centauro.xml"
        mujoco.mj_saveLastXML(str(path), urdf_model)
        root = ET.fromstring(path.read_text())
    world = root.find("worldbody")
    pelvis = world.find("body[@name='pelvis']") if world is not None else None
    if pelvis is None:
        raise SimError("the MJCF has no pelvis body under the worldbody")
    opt = ET.SubElement(
        root,
        "option",
        timestep=repr(params.timestep),
        integrator="implicitfast",
        gravity=f"0 0 {-GRAVITY}",
        cone=params.cone,
        impratio=repr(params.impratio),
    )
    if params.noslip_iterations:
        opt.set("noslip_iterations", str(params.noslip_iterations))
    vis = ET.SubElement(root, "visual")
    ET.SubElement(vis, "global", offwidth="640", offheight="480")
    pelvis.insert(0, ET.Element("freejoint", name="root_joint"))
    fr = f"{params.friction} 0.005 0.0001"
    # collision geoms (the URDF importer puts visuals in group 1 with contype 0)
    for body in root.iter("body"):
        for g in body.findall("geom"):
            if g.get("group") == "1":
                continue
            g.set("contype", "2")  # collide with the floor only (floor conaffinity 2)
            g.set("conaffinity", "0")
            if body.get("name", "").startswith("wheel_"):
                u = body.get("name").split("_")[1]
                g.set("name", f"wheel_geom_{u}")
                g.set("friction", fr)
                if params.wheel_geom == "sphere":
                    g.set("type", "sphere")
                    g.set("size", g.get("size").split()[0])
    ET.SubElement(world, "light", pos="0 0 4", dir="0 0 -1", directional="true")
    ET.SubElement(
        world,
        "geom",
        name="floor",
        type="plane",
        size="0 0 0.05",
        contype="1",
        conaffinity="2",
        friction=fr,
        rgba="0.8 0.8 0.75 1",
        group="2",
    )
    act = ET.SubElement(root, "actuator")
    for j in root.iter("joint"):
        name = j.get("name")
        kp, kd = _gains(name, params)
        ET.SubElement(
            act,
            "general",
            name=f"pd_{name}",
            joint=name,
            gainprm=f"{kp}",
            biastype="affine",
            biasprm=f"0 {-kp} {-kd}",
        )
        ET.SubElement(act, "motor", name=f"ff_{name}", joint=name)
    return ET.tostring(root, encoding="unicode")


def _gains(joint: str, params: SimParams) -> tuple[float, float]:
    if joint.startswith("j_wheel_"):
        return params.kp_wheel, params.kd_wheel
    if params.controller == "wbid":  # torque control (the wheels stay locked by their PD)
        return 0.0, 0.0
    if joint.startswith(("hip_", "knee_", "ankle_")):
        return params.kp_leg, params.kd_leg
    return params.kp_upper, params.kd_upper


@dataclass
class SimModel:
    """MuJoCo model of CENTAURO and its index maps to the Pinocchio model.

    Attributes:
        model: ``mujoco.MjModel``.
        xml: The MJCF it was compiled from.
        joint_names: 1-dof joint names in Pinocchio order.
        pin_q, mj_q: Matching configuration indices of the 1-dof joints (Pinocchio, MuJoCo).
        pin_v, mj_v: Matching velocity indices.
        pd_act, ff_act: (n,) actuator ids of each joint's PD and motor, Pinocchio joint order.
        wheel_geoms: Wheel collision geom ids, report leg order.
        contact_bodies: Body ids of ``contact_<URDF_LEG[i]>``, report leg order.
        floor_geom: Id of the floor plane.
        root_body: Body id of the pelvis.
        mass: Total mass (kg).
    """

    model: Any
    xml: str
    joint_names: tuple[str, ...]
    pin_q: np.ndarray
    mj_q: np.ndarray
    pin_v: np.ndarray
    mj_v: np.ndarray
    pd_act: np.ndarray
    ff_act: np.ndarray
    wheel_geoms: np.ndarray
    contact_bodies: np.ndarray
    floor_geom: int
    root_body: int
    mass: float


def build_model(robot: Robot, params: SimParams) -> SimModel:
    """Compile :func:`mjcf_string` and map its joints to the Pinocchio model by name."""
    mujoco = _import_mujoco()
    xml = mjcf_string(robot, params)
    model = mujoco.MjModel.from_xml_string(xml)

    def jid(name: str) -> int:
        i = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if i < 0:
            raise SimError(f"joint {name!r} of the Pinocchio model is not in the MuJoCo model")
        return i

    def oid(kind, name: str) -> int:
        i = mujoco.mj_name2id(model, kind, name)
        if i < 0:
            raise SimError(f"{name!r} not in the MuJoCo model")
        return i

    names = robot.joint_names
    ids = [jid(n) for n in names]
    act = mujoco.mjtObj.mjOBJ_ACTUATOR
    return SimModel(
        model=model,
        xml=xml,
        joint_names=names,
        pin_q=np.array([robot.joint_q_index(n) for n in names]),
        mj_q=np.array([model.jnt_qposadr[i] for i in ids]),
        pin_v=np.array([robot.joint_v_index(n) for n in names]),
        mj_v=np.array([model.jnt_dofadr[i] for i in ids]),
        pd_act=np.array([oid(act, f"pd_{n}") for n in names]),
        ff_act=np.array([oid(act, f"ff_{n}") for n in names]),
        wheel_geoms=np.array([oid(mujoco.mjtObj.mjOBJ_GEOM, f"wheel_geom_{u}") for u in URDF_LEG]),
        contact_bodies=np.array([oid(mujoco.mjtObj.mjOBJ_BODY, f"contact_{u}") for u in URDF_LEG]),
        floor_geom=oid(mujoco.mjtObj.mjOBJ_GEOM, "floor"),
        root_body=oid(mujoco.mjtObj.mjOBJ_BODY, "pelvis"),
        mass=float(np.sum(model.body_mass)),
    )


def pin_to_mj(sm: SimModel, q: np.ndarray, v: np.ndarray | None = None):
    """MuJoCo (qpos, qvel) of a Pinocchio (q, v) (free-flyer: quaternion and frames converted).

    Pinocchio's free-flyer velocity is (linear, angular) in the base frame; MuJoCo's free
    joint velocity is (linear in the world frame, angular in the body frame).
    """
    qpos = np.zeros(sm.model.nq)
    qpos[:3] = q[:3]
    qpos[3:7] = (q[6], q[3], q[4], q[5])
    qpos[sm.mj_q] = q[sm.pin_q]
    if v is None:
        return qpos
    qvel = np.zeros(sm.model.nv)
    qvel[:3] = _quat_matrix(q[3:7]) @ v[:3]
    qvel[3:6] = v[3:6]
    qvel[sm.mj_v] = v[sm.pin_v]
    return qpos, qvel


def mj_to_pin(sm: SimModel, qpos: np.ndarray, qvel: np.ndarray | None = None):
    """Inverse of :func:`pin_to_mj`; ``nq`` = ``nv`` + 1 of the Pinocchio model."""
    n = len(sm.joint_names)
    q = np.zeros(7 + n)
    q[:3] = qpos[:3]
    q[3:7] = (qpos[4], qpos[5], qpos[6], qpos[3])
    q[sm.pin_q] = qpos[sm.mj_q]
    if qvel is None:
        return q
    v = np.zeros(6 + n)
    v[:3] = _quat_matrix(q[3:7]).T @ qvel[:3]
    v[3:6] = qvel[3:6]
    v[sm.pin_v] = qvel[sm.mj_v]
    return q, v


def _quat_matrix(xyzw: np.ndarray) -> np.ndarray:
    x, y, z, w = np.asarray(xyzw, dtype=float) / np.linalg.norm(xyzw)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
        ]
    )


# --------------------------------------------------------------------------- plan


@dataclass(frozen=True)
class Plan:
    """What the simulation plays: the IK's joints file and the scenario's pushes.

    Attributes:
        t, q, v, stance, com_ref, feet_ref: as in ``joints.npz`` (N samples).
        pushes: ``(start, duration, (fx, fy))`` of the scenario (N, world, at the CoM).
        zmp_t, zmp: planned ZMP at the MPC knots (from ``trajectory.npz``), if available.
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    stance: np.ndarray
    com_ref: np.ndarray
    feet_ref: np.ndarray
    pushes: tuple[tuple[float, float, tuple[float, float]], ...] = ()
    zmp_t: np.ndarray | None = None
    zmp: np.ndarray | None = None

    @property
    def dt(self) -> float:
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.001

    def push_force(self, t: float) -> np.ndarray:
        """Planar push force (2,) acting at time t."""
        f = np.zeros(2)
        for start, dur, force in self.pushes:
            if start <= t < start + dur:
                f += force
        return f


def load_plan(run_dir: Path | str) -> Plan:
    """Read ``joints.npz`` (and, when present, pushes from ``summary.json`` and the planned
    ZMP from ``trajectory.npz``) of a run directory."""
    run_dir = Path(run_dir)
    path = run_dir / "joints.npz"
    if not path.is_file():
        raise ParameterError(
            f"run_dir must contain joints.npz (run 'centauro-gait ik' first); not found: {path}"
        )
    with np.load(path) as d:
        for k in ("t", "q", "v", "stance", "com_ref", "feet_ref", "joint_names"):
            if k not in d.files:
                raise ParameterError(f"joints.npz must contain {k!r}: {path}")
        arrays = {k: d[k] for k in d.files}
    pushes: tuple = ()
    js = run_dir / "summary.json"
    if js.is_file():
        summ = json.loads(js.read_text())
        pushes = tuple(
            (float(p["start"]), float(p["duration"]), tuple(float(x) for x in p["force"]))
            for p in summ.get("pushes", [])
        )
    zmp_t = zmp = None
    tr = run_dir / "trajectory.npz"
    if tr.is_file():
        with np.load(tr) as d:
            if "zmp" in d.files:
                zmp_t, zmp = d["t"].copy(), d["zmp"].copy()
    return Plan(
        t=arrays["t"],
        q=arrays["q"],
        v=arrays["v"],
        stance=arrays["stance"].astype(bool),
        com_ref=arrays["com_ref"],
        feet_ref=arrays["feet_ref"],
        pushes=pushes,
        zmp_t=zmp_t,
        zmp=zmp,
    )


def check_joint_names(robot: Robot, names) -> None:
    """Raise ParameterError unless ``names`` is ``root_joint`` + the model's joints, in order."""
    expected = ("root_joint", *robot.joint_names)
    got = tuple(str(n) for n in names)
    if got != expected:
        raise ParameterError(
            "joint_names of joints.npz must be root_joint then the Pinocchio joints in order "
            f"({len(expected)} names), got {len(got)} names starting {got[:3]}"
        )


def load_weights(stance: np.ndarray, dt: float, ramp: float) -> np.ndarray:
    """(N, 4) share λ ∈ [0, 1] of each wheel in the force distribution.

    λ = 0 in swing; in a stance run it rises linearly from 0 at touchdown to 1 after
    ``ramp`` s and falls to 0 at the lift-off (runs touching the ends of the file are not
    ramped there). ``ramp = 0`` gives the plain 0/1 stance flags.
    """
    N = stance.shape[0]
    lam = np.zeros((N, 4))
    for j in range(4):
        s = stance[:, j].astype(bool)
        idx = np.flatnonzero(np.diff(np.r_[0, s.astype(int), 0]))
        for a, b in zip(idx[::2], idx[1::2], strict=True):  # stance run a..b-1
            k = np.arange(a, b)
            up = np.inf if a == 0 else (k - a + 1) * dt
            down = np.inf if b == N else (b - k) * dt
            lam[a:b, j] = 1.0 if ramp == 0 else np.clip(np.minimum(up, down) / ramp, 0.0, 1.0)
    return lam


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


def feedforward(robot: Robot, plan: Plan, params: SimParams, n: int | None = None) -> FeedForward:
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


# --------------------------------------------------------------------------- simulation


@dataclass
class SimResult:
    """Recorded simulation (one row per reference sample, N rows; fewer if it fell).

    Attributes:
        t: (N,) time (s).
        q: (N, nq) simulated configuration (Pinocchio layout, base quaternion x y z w).
        base_pos: (N, 3) pelvis position (world).
        base_quat: (N, 4) pelvis orientation (x, y, z, w).
        com: (N, 3) whole-body CoM (world).
        contact_forces: (N, 4, 3) floor force on each wheel (world, report leg order).
        contact_pos: (N, 4, 3) force-weighted contact point of each wheel (NaN if no contact).
        contact: (N, 4) bool, normal force above ``contact_threshold``.
        wheel_pos: (N, 4, 3) positions of the frames ``contact_i`` (wheel ground points).
        tau: (N, nv - 6) joint torques applied (after the effort limits).
        other_contact: (N,) True when a non-wheel body touches the floor.
        fall: ``None`` or ``{"t": time, "reason": text}``.
        plan: The plan that was played (full length).
        ff: Feed-forward used (None if disabled).
        params: The parameters.
        mass: MuJoCo model mass (kg).
        controller_forces: (N, 4, 3) wheel forces chosen by the ``"wbid"`` QP (zeros with
            the ``"pd"`` controller).
        slide_vel: (N, 4, 3) velocity of each wheel's material point at its (normal-force
            weighted) floor contact, world frame; 0 without contact. Its horizontal part is
            the sliding velocity (0 for rolling without slip).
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
    fall: dict | None
    plan: Plan
    ff: FeedForward | None
    params: SimParams
    mass: float
    controller_forces: np.ndarray | None = None
    slide_vel: np.ndarray | None = None
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def n(self) -> int:
        return int(self.t.shape[0])


def tilt_angle(quat_xyzw: np.ndarray) -> np.ndarray:
    """(N,) angle (rad) between the body z axis and the world vertical."""
    x, y = quat_xyzw[..., 0], quat_xyzw[..., 1]
    zz = 1 - 2 * (x * x + y * y)
    return np.arccos(np.clip(zz, -1.0, 1.0))


def simulate(
    plan: Plan,
    params: SimParams | None = None,
    robot: Robot | None = None,
    progress: bool = False,
) -> SimResult:
    """Play ``plan`` in MuJoCo with the controller of ``params`` and record what happens."""
    mujoco = _import_mujoco()
    params = params or SimParams()
    robot = robot or load_robot()
    import pinocchio as pin

    sm = build_model(robot, params)
    m = sm.model
    d = mujoco.MjData(m)
    dt = plan.dt
    n_sub = int(round(dt / params.timestep))
    if n_sub < 1 or abs(n_sub * params.timestep - dt) > 1e-9:
        raise ParameterError(
            f"timestep must divide the reference period {dt!r} s, got {params.timestep!r}"
        )
    N = len(plan.t)
    if params.duration is not None:
        N = min(N, int(np.floor(params.duration / dt + 1e-9)) + 1)
    use_wbid = params.controller == "wbid"
    ff = feedforward(robot, plan, params, N) if params.feedforward and not use_wbid else None

    # start: the IK's first configuration with the lowest wheel ground point on the floor
    q0 = plan.q[0].copy()
    pdata = robot.create_data()
    pin.framesForwardKinematics(robot.model, pdata, q0)
    q0[2] -= min(pdata.oMf[f].translation[2] for f in robot.contact_frames)
    d.qpos[:], d.qvel[:] = pin_to_mj(sm, q0, plan.v[0])
    mujoco.mj_forward(m, d)
    dist = [d.contact[c].dist for c in range(d.ncon)]
    if dist:  # the wheel cylinders may reach below the ground point (wheel tilt): no overlap
        q0[2] -= min(0.0, min(dist))
        d.qpos[2] = q0[2]
        mujoco.mj_forward(m, d)
    z_offset = q0[2] - plan.q[0, 2]

    nj = len(sm.joint_names)
    rec = {
        "q": np.zeros((N, robot.nq)),
        "com": np.zeros((N, 3)),
        "f": np.zeros((N, 4, 3)),
        "p": np.full((N, 4, 3), np.nan),
        "w": np.zeros((N, 4, 3)),
        "tau": np.zeros((N, nj)),
        "other": np.zeros(N, dtype=bool),
        "fc": np.zeros((N, 4, 3)),
        "sv": np.zeros((N, 4, 3)),
    }
    wb = ref = lam = since = None
    if use_wbid:
        wb = WholeBodyID(robot, params.wbid)
        ref = reference_from_plan(
            plan.t[:N], plan.q[:N], plan.v[:N], plan.com_ref[:N], plan.feet_ref[:N], z_offset
        )
        lam = load_weights(plan.stance[:N], dt, params.load_ramp)
        since = _samples_in_stance(plan.stance[:N])
        grace = int(round(params.slip_grace / dt))
    wheel_of_geom = {int(g): j for j, g in enumerate(sm.wheel_geoms)}
    wheel_body = [int(m.geom_bodyid[g]) for g in sm.wheel_geoms]
    jacp = np.zeros((3, m.nv))
    wheel_v = set(int(i) for i in robot.wheel_v)
    is_wheel = np.array([int(v) in wheel_v for v in sm.pin_v])
    kd = np.array([_gains(n, params)[1] for n in sm.joint_names])
    force6 = np.zeros(6)
    fall = None
    it = range(N)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc="MuJoCo", unit="step", mininterval=0.5, leave=False)
    n_done = 0
    for i in it:
        # ---- measure at t_i: mj_step leaves kinematics and contacts of the PREVIOUS state in
        # d, so recompute them (forces with the controls held since t_{i-1})
        mujoco.mj_forward(m, d)
        q, _ = mj_to_pin(sm, d.qpos, d.qvel)
        rec["q"][i] = q
        rec["com"][i] = d.subtree_com[sm.root_body]
        rec["w"][i] = d.xpos[sm.contact_bodies]
        fz_pos = np.zeros((4, 3))
        for c in range(d.ncon):
            con = d.contact[c]
            g1, g2 = int(con.geom1), int(con.geom2)
            if sm.floor_geom not in (g1, g2):
                continue
            other = g2 if g1 == sm.floor_geom else g1
            j = wheel_of_geom.get(other)
            if j is None:
                rec["other"][i] = True
                continue
            mujoco.mj_contactForce(m, d, c, force6)
            fw = con.frame.reshape(3, 3).T @ force6[:3]  # force of geom1 on geom2 (world)
            if other == g1:
                fw = -fw
            rec["f"][i, j] += fw
            fz_pos[j] += fw[2] * con.pos
            # velocity of the wheel's material point at the contact (sliding velocity)
            mujoco.mj_jac(m, d, jacp, None, con.pos, wheel_body[j])
            rec["sv"][i, j] += fw[2] * (jacp @ d.qvel)
        fz = rec["f"][i, :, 2]
        ok = fz > 1e-9
        rec["p"][i, ok] = fz_pos[ok] / fz[ok, None]
        rec["sv"][i, ok] /= fz[ok, None]
        rec["sv"][i, ~ok] = 0.0
        n_done = i + 1
        # ---- fall detection
        reason = _fall_reason(q, plan.q[i], z_offset, rec["other"][i], params)
        if reason is not None and fall is None:
            fall = {"t": float(plan.t[i]), "reason": reason}
            if params.stop_on_fall:
                break
        # ---- control for [t_i, t_{i+1})
        fp = plan.push_force(float(plan.t[i])) if params.apply_pushes else np.zeros(2)
        if wb is not None:
            _, v = mj_to_pin(sm, d.qpos, d.qvel)
            try:
                tau_c, rec["fc"][i] = wb.control(
                    q,
                    v,
                    ref,
                    i,
                    plan.stance[i],
                    lam[i],
                    since[i] >= grace,
                    fp if params.wbid.known_push else np.zeros(2),
                )
            except WbidError as exc:
                fall = {"t": float(plan.t[i]), "reason": f"controller failed: {exc}"}
                break
            # the wheels' stiff PD lock (reference 0) acts on top of the QP's torque
            d.ctrl[sm.pd_act] = 0.0
            d.ctrl[sm.ff_act] = tau_c[sm.pin_v - 6]
        else:
            _pd_controls(sm, d, plan, i, is_wheel, kd, ff)
        d.xfrc_applied[:] = 0.0
        if np.any(fp):
            F = np.array([fp[0], fp[1], 0.0])
            d.xfrc_applied[sm.root_body, :3] = F
            d.xfrc_applied[sm.root_body, 3:] = np.cross(
                d.subtree_com[sm.root_body] - d.xipos[sm.root_body], F
            )
        for _ in range(n_sub):
            mujoco.mj_step(m, d)
        rec["tau"][i] = d.qfrc_actuator[sm.mj_v]
        if not np.all(np.isfinite(d.qpos)):
            fall = {"t": float(plan.t[i]), "reason": "simulation diverged (NaN state)"}
            n_done = i + 1
            break
    n = n_done
    return _result(plan, params, sm, rec, n, fall, ff)


def _pd_controls(sm: SimModel, d, plan: Plan, i: int, is_wheel, kd, ff) -> None:
    """PD references and feed-forward of the ``"pd"`` controller for [t_i, t_{i+1})."""
    q_ref = np.where(is_wheel, 0.0, plan.q[i, sm.pin_q])
    v_ref = np.where(is_wheel, 0.0, plan.v[i, sm.pin_v])
    u_ff = kd * v_ref
    if ff is not None:
        u_ff = u_ff + np.where(is_wheel, 0.0, ff.tau[i, sm.pin_v - 6])
    d.ctrl[sm.pd_act] = q_ref
    d.ctrl[sm.ff_act] = u_ff


def _samples_in_stance(stance: np.ndarray) -> np.ndarray:
    """(N, 4) samples since the start of the current planned stance run (−1 in swing; the
    run that starts the file counts from its first sample)."""
    out = np.full(stance.shape, -1, dtype=int)
    for j, a, b in stance_runs(stance):
        out[a:b, j] = np.arange(b - a)
    return out


def _result(plan: Plan, params: SimParams, sm: SimModel, rec: dict, n: int, fall, ff) -> SimResult:
    qs = rec["q"][:n]
    fn = rec["f"][:n, :, 2]
    return SimResult(
        t=plan.t[:n].copy(),
        q=qs,
        base_pos=qs[:, :3].copy(),
        base_quat=qs[:, 3:7].copy(),
        com=rec["com"][:n],
        contact_forces=rec["f"][:n],
        contact_pos=rec["p"][:n],
        contact=fn > params.contact_threshold,
        wheel_pos=rec["w"][:n],
        tau=rec["tau"][:n],
        other_contact=rec["other"][:n],
        fall=fall,
        plan=plan,
        ff=ff,
        params=params,
        mass=sm.mass,
        controller_forces=rec["fc"][:n],
        slide_vel=rec["sv"][:n],
    )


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


def _fall_reason(
    q: np.ndarray, q_plan: np.ndarray, z_offset: float, other: bool, params: SimParams
) -> str | None:
    tilt = float(tilt_error(q[3:7], q_plan[3:7]))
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


# --------------------------------------------------------------------------- figures


def stance_runs(stance: np.ndarray) -> list[tuple[int, int, int]]:
    """(leg, first, end) sample ranges of every stance run (``first..end-1``)."""
    out = []
    for j in range(stance.shape[1]):
        s = stance[:, j].astype(int)
        idx = np.flatnonzero(np.diff(np.r_[0, s, 0]))
        out.extend((j, int(a), int(b)) for a, b in zip(idx[::2], idx[1::2], strict=True))
    return out


def wheel_slip(result: SimResult) -> np.ndarray:
    """(4,) largest horizontal displacement (m) of each wheel's ground point ``contact_i``
    within any planned stance run, measured from ``slip_grace`` s after the touchdown (for the
    run that starts the file: after the initial placement on the floor at t0)."""
    dt = result.plan.dt
    grace = int(round(result.params.slip_grace / dt))
    stance = result.plan.stance[: result.n]
    slip = np.zeros(4)
    for j, a, b in stance_runs(stance):
        a0 = a + grace
        if a0 >= b:
            continue
        xy = result.wheel_pos[a0:b, j, :2]
        slip[j] = max(slip[j], float(np.linalg.norm(xy - xy[0], axis=1).max()))
    return slip


def wheel_sliding(result: SimResult) -> tuple[np.ndarray, np.ndarray]:
    """(net, path) per wheel (4,) (m): sliding of the wheel on the floor during planned stance.

    With u_j the horizontal velocity of wheel j's material point at its contact
    (``slide_vel``; 0 while the wheel is off the floor), over each planned stance run from
    ``slip_grace`` s after the touchdown: net = max_t ‖Σ_{a0≤i<t} u_j,i δt‖ (the largest
    displacement produced by sliding), path = Σ ‖u_j,i‖ δt; the largest over the runs.
    Unlike :func:`wheel_slip` it is 0 for a wheel that rolls, steers or cambers without
    sliding (which moves the ankle-fixed point ``contact_i`` by up to r·δφ and w/2·δψ).
    """
    if result.slide_vel is None:
        raise ParameterError("the result has no slide_vel record")
    dt = result.plan.dt
    grace = int(round(result.params.slip_grace / dt))
    net = np.zeros(4)
    path = np.zeros(4)
    for j, a, b in stance_runs(result.plan.stance[: result.n]):
        a0 = a + grace
        if a0 >= b:
            continue
        u = result.slide_vel[a0:b, j, :2] * dt
        net[j] = max(net[j], float(np.linalg.norm(np.cumsum(u, axis=0), axis=1).max()))
        path[j] = max(path[j], float(np.linalg.norm(u, axis=1).sum()))
    return net, path


def centre_of_pressure(result: SimResult) -> np.ndarray:
    """(N, 2) centre of pressure Σ f_z,j p_j / Σ f_z,j of the measured wheel forces (NaN when
    nothing touches)."""
    fz = np.clip(result.contact_forces[:, :, 2], 0.0, None)
    p = np.nan_to_num(result.contact_pos[:, :, :2])
    tot = fz.sum(axis=1)
    with np.errstate(invalid="ignore", divide="ignore"):
        cop = (fz[:, :, None] * p).sum(axis=1) / tot[:, None]
    cop[tot <= 0] = np.nan
    return cop


def cop_margins(result: SimResult, stride: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """(sample indices, signed margins (m)) of the CoP in the convex hull of the wheels in
    contact (positive inside; with < 3 wheels the hull is a segment or a point, margin ≤ 0)."""
    from ..walk.metrics import point_polygon, signed_margin

    cop = centre_of_pressure(result)
    idx = np.arange(0, result.n, max(1, int(stride)))
    out = np.full(len(idx), np.nan)
    for k, i in enumerate(idx):
        on = result.contact[i]
        if on.any() and np.all(np.isfinite(cop[i])):
            out[k] = signed_margin(cop[i], point_polygon(result.contact_pos[i, on, :2]))
    return idx, out


def sim_figures(result: SimResult, cop_stride: int = 1) -> dict:
    """Figures of a simulation (JSON-serialisable): fall, slip, CoM error, CoP margin."""
    p = result.params
    n = result.n
    plan = result.plan
    com_err = np.linalg.norm(result.com - plan.com_ref[:n], axis=1)
    com_err_xy = np.linalg.norm(result.com[:, :2] - plan.com_ref[:n, :2], axis=1)
    tilt = tilt_angle(result.base_quat)
    tilt_err = tilt_error(result.base_quat, plan.q[:n, 3:7])
    slip = wheel_slip(result)
    idx, marg = cop_margins(result, cop_stride)
    on = np.isfinite(marg)
    fz = result.contact_forces[:, :, 2]
    planned_on = plan.stance[:n]
    return {
        "duration_planned": float(plan.t[-1] - plan.t[0]),
        "duration_simulated": float(result.t[-1] - result.t[0]) if n else 0.0,
        "falls": result.fall is not None,
        "fall": result.fall,
        "mass_mujoco": result.mass,
        "base_height_min": float(result.base_pos[:, 2].min()),
        "base_height_max": float(result.base_pos[:, 2].max()),
        "base_height_error_max": float(np.abs(result.base_pos[:, 2] - plan.q[:n, 2]).max()),
        "tilt_max_deg": float(np.degrees(tilt.max())),
        "tilt_plan_max_deg": float(np.degrees(tilt_angle(plan.q[:n, 3:7]).max())),
        "tilt_error_max_deg": float(np.degrees(tilt_err.max())),
        "bounds": {
            "max_tilt_error_deg": float(np.degrees(p.max_tilt)),
            "max_height_error": p.max_height_error,
        },
        "slip_per_wheel": {name: float(s) for name, s in zip(LEG_NAMES, slip, strict=True)},
        "slip_max": float(slip.max()),
        **_sliding_figures(result),
        "com_err_max": float(com_err.max()),
        "com_err_rms": float(np.sqrt(np.mean(com_err**2))),
        "com_err_xy_max": float(com_err_xy.max()),
        "com_err_final": float(com_err[-1]),
        "cop_margin_min": float(np.nanmin(marg)) if on.any() else None,
        "cop_margin_p1": float(np.percentile(marg[on], 1)) if on.any() else None,
        "cop_on_edge_fraction": float(np.mean(marg[on] < 1e-3)) if on.any() else None,
        "contact_mismatch_fraction": float(np.mean(result.contact != planned_on)),
        "unplanned_contact_fraction": float(np.mean(result.contact & ~planned_on)),
        "lost_contact_fraction": float(np.mean(~result.contact & planned_on)),
        "normal_force_max": float(fz.max()),
        "other_body_contact": bool(result.other_contact.any()),
        "torque_max": float(np.abs(result.tau).max()),
        "ff_residual_max": float(result.ff.residual[:n].max()) if result.ff is not None else None,
        "ff_unmatched_fraction": (
            float(np.mean(result.ff.residual[:n] > 0.01 * result.mass * GRAVITY))
            if result.ff is not None
            else None
        ),
        "params": asdict(p),
    }


# --------------------------------------------------------------------------- files


def _sliding_figures(result: SimResult) -> dict:
    if result.slide_vel is None:
        return {}
    net, path = wheel_sliding(result)
    return {
        "sliding_per_wheel": {k: float(s) for k, s in zip(LEG_NAMES, net, strict=True)},
        "sliding_max": float(net.max()),
        "sliding_path_per_wheel": {k: float(s) for k, s in zip(LEG_NAMES, path, strict=True)},
    }


def write_sim(run_dir: Path | str, result: SimResult, figures: dict) -> dict[str, Path]:
    """Write ``sim.npz`` and ``sim_summary.json`` into ``run_dir``; returns their paths.

    ``sim.npz``: t (N,), base_pos (N, 3), base_quat (N, 4) (x y z w), com (N, 3),
    contact_forces (N, 4, 3) (world, report leg order), contact (N, 4), plus q (N, nq),
    contact_pos (N, 4, 3), wheel_pos (N, 4, 3), tau (N, nv-6), cop (N, 2), com_ref (N, 3),
    planned_forces (N, 4, 3) (feed-forward distribution; zeros without feed-forward).
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    npz = run_dir / SIM_FILES["npz"]
    n = result.n
    np.savez_compressed(
        npz,
        t=result.t,
        base_pos=result.base_pos,
        base_quat=result.base_quat,
        com=result.com,
        contact_forces=result.contact_forces,
        contact=result.contact,
        q=result.q,
        contact_pos=result.contact_pos,
        wheel_pos=result.wheel_pos,
        tau=result.tau,
        cop=centre_of_pressure(result),
        com_ref=result.plan.com_ref[:n],
        planned_forces=_planned_forces(result),
        slide_vel=result.slide_vel if result.slide_vel is not None else np.zeros((n, 4, 3)),
    )
    js = run_dir / SIM_FILES["summary"]
    from ..runs.summary import _jsonable

    js.write_text(json.dumps(figures, indent=2, default=_jsonable))
    result.files.update({"npz": npz, "summary": js})
    return {"npz": npz, "summary": js}


def _planned_forces(result: SimResult) -> np.ndarray:
    if result.ff is not None:
        return result.ff.forces[: result.n]
    if result.controller_forces is not None:
        return result.controller_forces
    return np.zeros((result.n, 4, 3))


def planned_zmp(plan: Plan, t: np.ndarray) -> np.ndarray:
    """(len(t), 2) planned ZMP: the MPC's (``trajectory.npz``, held per knot) if known, else
    the cart-table ZMP c - c̈ z_c/g of the 1 kHz CoM reference."""
    if plan.zmp is not None and plan.zmp_t is not None and len(plan.zmp_t):
        k = np.clip(np.searchsorted(plan.zmp_t, t, side="right") - 1, 0, len(plan.zmp_t) - 1)
        return plan.zmp[k]
    c = plan.com_ref[: len(t)]
    acc = np.gradient(np.gradient(c[:, :2], plan.dt, axis=0), plan.dt, axis=0)
    return c[:, :2] - acc * (c[:, 2:3] / GRAVITY)


def plot_com_zmp(result: SimResult, path: Path | str, title: str = "") -> Path:
    """``sim_com_zmp.png``: simulated vs planned CoM and CoP/ZMP (x, y over time) and the
    CoM error."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    path = Path(path)
    t = result.t
    n = result.n
    ref = result.plan.com_ref[:n]
    cop = centre_of_pressure(result)
    zmp = planned_zmp(result.plan, t)
    w = max(1, int(round(0.02 / result.plan.dt)))  # 20 ms moving average of the CoP
    kernel = np.ones(w) / w
    cop_s = np.column_stack([np.convolve(np.nan_to_num(cop[:, a]), kernel, "same") for a in (0, 1)])
    fig, axes = plt.subplots(3, 1, figsize=(10, 8), sharex=True)
    for a, (ax, lab) in enumerate(zip(axes[:2], ("x", "y"), strict=True)):
        ax.plot(t, cop[:, a], color="tab:orange", lw=0.3, alpha=0.4, label="sim CoP (1 kHz)")
        ax.plot(t, cop_s[:, a], color="tab:orange", lw=0.8, label="sim CoP (20 ms mean)")
        ax.plot(t, zmp[:, a], color="tab:red", lw=0.8, ls="--", label="planned ZMP")
        ax.plot(t, ref[:, a], color="k", lw=1.0, ls="--", label="planned CoM")
        ax.plot(t, result.com[:, a], color="tab:blue", lw=1.0, label="sim CoM")
        ax.set_ylabel(f"{lab} (m)")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=7, ncol=3)
    err = np.linalg.norm(result.com - ref, axis=1)
    axes[2].plot(t, 1e3 * err, color="tab:blue")
    axes[2].set_ylabel("|CoM sim - plan| (mm)")
    axes[2].set_xlabel("t (s)")
    axes[2].grid(alpha=0.3)
    if result.fall is not None:
        for ax in axes:
            ax.axvline(result.fall["t"], color="r", lw=1.0)
        axes[2].set_title(f"fall at {result.fall['t']:.2f} s: {result.fall['reason']}", fontsize=8)
    fig.suptitle(f"MuJoCo playback {title}".strip())
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)
    result.files["plot"] = path
    return path


def write_gif(
    result: SimResult,
    path: Path | str,
    max_frames: int = 24,
    robot: Robot | None = None,
    size: tuple[int, int] = (320, 240),
) -> tuple[Path, str]:
    """``sim.gif`` of the simulated motion; returns (path, how it was drawn).

    MuJoCo's offscreen renderer (``MUJOCO_GL=egl`` by default here) draws the model; if no
    GL context can be created the frames are a matplotlib stick figure of the simulated
    configurations (Pinocchio forward kinematics), and the second value says so.
    """
    from PIL import Image

    path = Path(path)
    if result.n == 0:
        raise ParameterError("the simulation recorded no sample: nothing to draw")
    idx = np.unique(np.linspace(0, result.n - 1, min(result.n, max_frames)).round().astype(int))
    robot = robot or load_robot()
    try:
        frames = _render_mujoco(result, idx, robot, size)
        how = f"mujoco.Renderer (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')})"
    except Exception as exc:  # noqa: BLE001 - any GL failure falls back to the stick figure
        frames = _render_sticks(result, idx, robot, size)
        how = f"matplotlib stick figure (MuJoCo renderer failed: {type(exc).__name__})"
    imgs = [Image.fromarray(f) for f in frames]
    dur = int(round(1000 * (result.t[idx[-1]] - result.t[idx[0]]) / max(1, len(idx) - 1) / 4))
    imgs[0].save(path, save_all=True, append_images=imgs[1:], duration=max(dur, 50), loop=0)
    result.files["gif"] = path
    return path, how


def _render_mujoco(result: SimResult, idx: np.ndarray, robot: Robot, size) -> list[np.ndarray]:
    mujoco = _import_mujoco()
    sm = build_model(robot, result.params)
    d = mujoco.MjData(sm.model)
    renderer = mujoco.Renderer(sm.model, size[1], size[0])
    cam = mujoco.MjvCamera()
    cam.distance, cam.elevation, cam.azimuth = 3.2, -20.0, 135.0
    opt = mujoco.MjvOption()
    opt.geomgroup[0] = 0  # visual meshes only (group 1), not the collision copies
    frames = []
    try:
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
            renderer.scene.flags[flag] = False
        for i in idx:
            d.qpos[:] = pin_to_mj(sm, result.q[i])
            mujoco.mj_forward(sm.model, d)
            cam.lookat[:] = (result.com[i, 0], result.com[i, 1], 0.4)
            renderer.update_scene(d, camera=cam, scene_option=opt)
            frames.append(renderer.render().copy())
    finally:
        renderer.close()
    return frames


def _render_sticks(result: SimResult, idx: np.ndarray, robot: Robot, size) -> list[np.ndarray]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from ..wholebody.animation import chain_points, stick_chains

    chains = stick_chains(robot)
    pts = chain_points(robot, result.q[idx], chains)
    frames = []
    for k, i in enumerate(idx):
        fig = plt.figure(figsize=(size[0] / 80, size[1] / 80), dpi=80)
        ax = fig.add_subplot(projection="3d")
        c = result.com[i]
        for (color, _), p in zip(chains, pts[k], strict=True):
            ax.plot(p[:, 0], p[:, 1], p[:, 2], color=color, lw=1.5)
        ax.set_xlim(c[0] - 0.8, c[0] + 0.8)
        ax.set_ylim(c[1] - 0.8, c[1] + 0.8)
        ax.set_zlim(0.0, 1.6)
        ax.set_title(f"t = {result.t[i]:.1f} s", fontsize=7)
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
        plt.close(fig)
    return frames


def simulate_dir(
    run_dir: Path | str,
    params: SimParams | None = None,
    plots: bool = True,
    progress: bool = False,
) -> tuple[SimResult, dict]:
    """Simulate ``run_dir/joints.npz`` and write sim.npz, sim_summary.json (and, with
    ``plots``, sim_com_zmp.png and sim.gif). Returns the result and its figures."""
    run_dir = Path(run_dir)
    params = params or SimParams()
    robot = load_robot()
    plan = load_plan(run_dir)
    with np.load(run_dir / "joints.npz") as d:
        check_joint_names(robot, d["joint_names"])
    result = simulate(plan, params, robot, progress)
    figures = sim_figures(result)
    if plots:
        plot_com_zmp(result, run_dir / SIM_FILES["plot"], run_dir.name)
        _, how = write_gif(result, run_dir / SIM_FILES["gif"], robot=robot)
        figures["gif"] = how
    write_sim(run_dir, result, figures)
    return result, figures
