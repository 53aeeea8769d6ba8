"""The MuJoCo model of CENTAURO: URDF → MJCF editing, compilation and Pinocchio state maps.

The example-robot-data URDF is read by MuJoCo after replacing the ``package://`` mesh prefix
and adding ``<mujoco><compiler fusestatic="false" discardvisual="false"/></mujoco>`` (without
it the fixed-joint bodies are fused and the root loses 27 kg); the resulting MJCF (saved by
``mj_saveLastXML``) is edited in memory with ``xml.etree``: a free joint ``root_joint`` on the
pelvis, a floor plane, gravity, the timestep, the ``implicitfast`` integrator and two
actuators per joint (a PD "position" actuator and a torque "motor"). Only robot-vs-floor
collisions are enabled (no self-collision). The wheels keep the URDF's collision cylinder
(radius 0.124 m, width 0.03 m) or, with ``wheel_geom="sphere"``, a sphere of the same radius
at the wheel centre (a point contact at the same ground point).
"""

from __future__ import annotations

import math
import os
import tempfile
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import SimError
from ..legs import URDF_LEG
from ..planning.params import GRAVITY
from ..wholebody.robot import Robot, find_centauro_description
from .params import SimParams


def import_mujoco():
    """The ``mujoco`` module (SimError if it is not installed); headless GL by default."""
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
    mujoco = import_mujoco()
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
        kp, kd = gains(name, params)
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


#: Name prefix of the steering (ankle-yaw) joints, the PD of ``SimParams.kp_steer``.
STEER_PREFIX = "ankle_yaw_"


def gains(joint: str, params: SimParams) -> tuple[float, float]:
    """(K_p, K_d) of the PD actuator of ``joint`` (N·m/rad, N·m·s/rad); 0 for torque control."""
    if joint.startswith("j_wheel_"):
        return params.kp_wheel, params.kd_wheel
    if params.controller == "wbid":  # torque control (the wheels stay locked by their PD)
        if joint.startswith(STEER_PREFIX):  # and the steering held by its own (SimParams)
            return params.kp_steer, params.kd_steer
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
        steer: Indices (into ``joint_names``) of the four steering joints (ankle yaw).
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
    steer: np.ndarray
    wheel_geoms: np.ndarray
    contact_bodies: np.ndarray
    floor_geom: int
    root_body: int
    mass: float


def build_model(robot: Robot, params: SimParams) -> SimModel:
    """Compile :func:`mjcf_string` and map its joints to the Pinocchio model by name."""
    mujoco = import_mujoco()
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
        steer=np.array([k for k, n in enumerate(names) if n.startswith(STEER_PREFIX)]),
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
    qvel[:3] = _rotation(q[3:7]) @ v[:3]
    qvel[3:6] = v[3:6]
    qvel[sm.mj_v] = v[sm.pin_v]
    return qpos, qvel


def mj_to_pin(sm: SimModel, qpos: np.ndarray, qvel: np.ndarray | None = None):
    """Inverse of :func:`pin_to_mj`; ``nq`` = ``nv`` + 1 of the Pinocchio model."""
    n = len(sm.joint_names)
    q = np.zeros(7 + n)
    q[:3] = qpos[:3]
    q[3:6], q[6] = qpos[4:7], qpos[3]
    q[sm.pin_q] = qpos[sm.mj_q]
    if qvel is None:
        return q
    v = np.zeros(6 + n)
    v[:3] = _rotation(q[3:7]).T @ qvel[:3]
    v[3:6] = qvel[3:6]
    v[sm.pin_v] = qvel[sm.mj_v]
    return q, v


def _rotation(xyzw: np.ndarray) -> np.ndarray:
    """Rotation matrix of the quaternion (x, y, z, w) (normalised first)."""
    import pinocchio as pin

    q = np.asarray(xyzw, dtype=float)  # math.sqrt(q·q): np.linalg.norm's value, without its checks
    return pin.Quaternion(q / math.sqrt(q.dot(q))).toRotationMatrix()
