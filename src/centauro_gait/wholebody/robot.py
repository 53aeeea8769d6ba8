"""The CENTAURO robot model (example-robot-data ``centauro_description``) on Pinocchio.

The URDF is loaded with a free-flyer root joint (the SRDF's virtual joint is
commented out), so ``nq = 46`` (7 for the free-flyer, 39 revolute joints) and
``nv = 45``. Everything leg-indexed here follows the REPORT order (index 0..3 =
legs 1 FL, 2 FR, 3 RR, 4 RL); the URDF suffix of leg ``i`` is ``URDF_LEG[i]``.

The wheels ``j_wheel_i`` have position limits [0, 0] in the URDF: they are locked
at 0 and are not IK variables (:attr:`Robot.active_v` lists the velocity indices
that are). Pinocchio is imported lazily so that the planner never needs it.
"""

from __future__ import annotations

import importlib.metadata
import sys
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path
from typing import Any

import numpy as np

from ..exceptions import IKError, ParameterError
from ..legs import LEG_NAMES, URDF_LEG

#: Relative location of the model files inside the example-robot-data share directory.
_CENTAURO_SUBDIR = Path("robots") / "centauro_description"
_SHARE = Path("cmeel.prefix") / "share" / "example-robot-data"

#: Joint names of one leg, hip to wheel, with ``{}`` for the URDF leg number.
LEG_JOINTS = ("hip_yaw_{}", "hip_pitch_{}", "knee_pitch_{}", "ankle_pitch_{}", "ankle_yaw_{}")
WHEEL_JOINT = "j_wheel_{}"
#: Joints of the upper body held by the postural task (torso, arms, head).
UPPER_BODY_PREFIXES = ("torso_yaw", "j_arm", "d435_head_joint", "velodyne_joint")


def find_centauro_description() -> Path:
    """Directory ``.../robots/centauro_description`` of the installed example-robot-data.

    Looked up from the distribution's file list first, then in every ``sys.path`` entry.
    Raises :class:`IKError` if it cannot be found.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
        for f in dist.files or ():
            s = str(f).replace("\\", "/")
            if s.endswith("centauro_description/urdf/centauro.urdf"):
                return Path(dist.locate_file(f)).resolve().parent.parent
    except importlib.metadata.PackageNotFoundError:
        pass
    for entry in sys.path:
        cand = Path(entry) / _SHARE / _CENTAURO_SUBDIR
        if (cand / "urdf" / "centauro.urdf").is_file():
            return cand
    raise IKError(
        "example-robot-data with centauro_description not found (pip install example-robot-data)"
    )


def parse_group_state(srdf_path: Path, name: str) -> dict[str, float]:
    """Joint values of the SRDF ``<group_state name=...>`` (e.g. ``homing_balanced``)."""
    root = ET.parse(srdf_path).getroot()
    names = []
    for gs in root.iter("group_state"):
        names.append(gs.get("name"))
        if gs.get("name") == name:
            return {j.get("name"): float(j.get("value")) for j in gs.iter("joint")}
    raise ParameterError(f"group_state must be one of {names}, got {name!r}")


@dataclass
class Robot:
    """The Pinocchio model of CENTAURO and the indices the IK needs.

    Attributes:
        model: ``pin.Model`` with a free-flyer root (``root_joint``).
        urdf_path, srdf_path: Files the model was read from.
        contact_frames: Frame ids of the wheel ground points ``contact_<URDF_LEG[i]>``,
            report order.
        knee_frames: Frame ids of ``knee_<URDF_LEG[i]>``, report order.
        hip_frames: Frame ids of ``hip2_<URDF_LEG[i]>`` (after the hip pitch), report order.
        ankle_frames: Frame ids of ``ankle1_<URDF_LEG[i]>`` (after the ankle pitch), report order.
        base_frame: Frame id of ``pelvis`` (the waist / floating base).
        q_homing: ``homing_balanced`` configuration, base at the origin with identity orientation.
        joint_names: Names of the 1-dof joints in Pinocchio order (root excluded).
        wheel_v: Velocity indices of the locked wheels.
        active_v: Velocity indices of the IK variables (6 base + 35 joints).
        upper_body_v: Velocity indices of torso, arms and head joints.
        leg_v: (4, 5) velocity indices of each leg's joints (report order), hip to ankle yaw.
        q_lower, q_upper: Joint position limits (nq,), from the model (free-flyer entries ±inf).
        v_limit: Joint velocity limits (nv,), from the model (free-flyer entries +inf).
        mass: Total mass (kg).
    """

    model: Any
    urdf_path: Path
    srdf_path: Path
    contact_frames: tuple[int, int, int, int]
    knee_frames: tuple[int, int, int, int]
    hip_frames: tuple[int, int, int, int]
    ankle_frames: tuple[int, int, int, int]
    base_frame: int
    q_homing: np.ndarray
    joint_names: tuple[str, ...]
    wheel_v: np.ndarray
    active_v: np.ndarray
    upper_body_v: np.ndarray
    leg_v: np.ndarray
    q_lower: np.ndarray
    q_upper: np.ndarray
    v_limit: np.ndarray
    mass: float

    @property
    def nq(self) -> int:
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        return int(self.model.nv)

    def joint_q_index(self, name: str) -> int:
        """Configuration index of the 1-dof joint ``name``."""
        return int(self.model.joints[self.model.getJointId(name)].idx_q)

    def joint_v_index(self, name: str) -> int:
        """Velocity index of the 1-dof joint ``name``."""
        return int(self.model.joints[self.model.getJointId(name)].idx_v)

    def create_data(self) -> Any:
        return self.model.createData()


def load_robot(group_state: str = "homing_balanced") -> Robot:
    """Load CENTAURO with a free-flyer and the SRDF posture ``group_state``.

    The result is cached per ``group_state``: treat it as read-only (use
    :meth:`Robot.create_data` for per-user Pinocchio data).
    """
    return _load_robot_cached(group_state)


@lru_cache(maxsize=4)
def _load_robot_cached(group_state: str) -> Robot:
    import pinocchio as pin

    base = find_centauro_description()
    urdf = base / "urdf" / "centauro.urdf"
    srdf = base / "srdf" / "centauro.srdf"
    model = pin.buildModelFromUrdf(str(urdf), pin.JointModelFreeFlyer())

    def frame(name: str) -> int:
        if not model.existFrame(name):
            raise IKError(f"frame {name!r} not in the centauro model")
        return int(model.getFrameId(name))

    def vidx(name: str) -> int:
        if not model.existJointName(name):
            raise IKError(f"joint {name!r} not in the centauro model")
        return int(model.joints[model.getJointId(name)].idx_v)

    q = pin.neutral(model)
    for jname, value in parse_group_state(srdf, group_state).items():
        if model.existJointName(jname):
            q[model.joints[model.getJointId(jname)].idx_q] = value

    joint_names = tuple(model.names[j] for j in range(2, model.njoints))
    wheel_v = np.array([vidx(WHEEL_JOINT.format(u)) for u in URDF_LEG])
    active = np.setdiff1d(np.arange(model.nv), wheel_v)
    upper = np.array([vidx(n) for n in joint_names if n.startswith(UPPER_BODY_PREFIXES)], dtype=int)
    leg_v = np.array([[vidx(j.format(u)) for j in LEG_JOINTS] for u in URDF_LEG], dtype=int)

    q_lower = np.array(model.lowerPositionLimit, dtype=float)
    q_upper = np.array(model.upperPositionLimit, dtype=float)
    q_lower[:7] = -np.inf
    q_upper[:7] = np.inf
    v_limit = np.array(model.velocityLimit, dtype=float)
    v_limit[:6] = np.inf
    mass = float(sum(inertia.mass for inertia in model.inertias))
    if len(LEG_NAMES) != 4:  # pragma: no cover - guards the mapping table
        raise IKError("LEG_NAMES must name four legs")
    return Robot(
        model=model,
        urdf_path=urdf,
        srdf_path=srdf,
        contact_frames=tuple(frame(f"contact_{u}") for u in URDF_LEG),
        knee_frames=tuple(frame(f"knee_{u}") for u in URDF_LEG),
        hip_frames=tuple(frame(f"hip2_{u}") for u in URDF_LEG),
        ankle_frames=tuple(frame(f"ankle1_{u}") for u in URDF_LEG),
        base_frame=frame("pelvis"),
        q_homing=q,
        joint_names=joint_names,
        wheel_v=wheel_v,
        active_v=active,
        upper_body_v=upper,
        leg_v=leg_v,
        q_lower=q_lower,
        q_upper=q_upper,
        v_limit=v_limit,
        mass=mass,
    )


def frame_positions(robot: Robot, q: np.ndarray, frames: tuple[int, ...] | list[int]) -> np.ndarray:
    """World positions (len(frames), 3) of ``frames`` at configuration ``q``."""
    import pinocchio as pin

    data = robot.create_data()
    pin.framesForwardKinematics(robot.model, data, q)
    return np.array([data.oMf[f].translation for f in frames])


def center_of_mass(robot: Robot, q: np.ndarray) -> np.ndarray:
    """World CoM (3,) at configuration ``q``."""
    import pinocchio as pin

    data = robot.create_data()
    return np.array(pin.centerOfMass(robot.model, data, q))
