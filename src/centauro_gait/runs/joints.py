"""The ``joints.npz`` format (and its ``joints.csv`` export): the IK's joint trajectory.

N samples at the IK rate. ``q`` is in Pinocchio's order, free-flyer first
(x y z qx qy qz qw), then the 1-dof joints; ``v`` is the velocity applied from q_i to
q_{i+1} (free-flyer twist in the base frame, then the joint rates). ``joints.csv`` (written
on request only, ``--csv``: :func:`write_csv`) holds t and q only (header
``t,base_x,...,base_qw,<joint names>``), for other tools; this library reads ``joints.npz``
only.

One schema (:data:`SCHEMA`), one dataclass (:class:`JointTrajectory`), one writer
(:func:`write_joints`) and one reader (:func:`read_joints`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import RunFileError
from .storage import Field, atomic_write, read_npz, write_npz

#: Version of the format, stored in the file under ``format_version``.
FORMAT_VERSION = 1

#: File names inside a run directory.
FILE_NAME = "joints.npz"
CSV_NAME = "joints.csv"

#: Names of the free-flyer columns of joints.csv (Pinocchio's q[:7] order).
BASE_COLUMNS = ("base_x", "base_y", "base_z", "base_qx", "base_qy", "base_qz", "base_qw")

#: key → shape (N samples, nq, nv, nj joint names), unit, meaning. Order of the file.
SCHEMA: dict[str, Field] = {
    "t": Field(("N",), "s", "sample times"),
    "q": Field(("N", "nq"), "m, -, rad", "configurations (free-flyer position, quaternion, joint)"),
    "v": Field(("N", "nv"), "m/s, rad/s", "velocity applied from q_i to q_{i+1}"),
    "joint_names": Field(("nj",), "-", "'root_joint' then the 1-dof joints", kind="str"),
    "com_ref": Field(("N", 3), "m", "CoM reference (world)"),
    "feet_ref": Field(("N", 4, 3), "m", "contact point references, report leg order"),
    "com": Field(("N", 3), "m", "CoM achieved at q_i"),
    "feet": Field(("N", 4, 3), "m", "contact points achieved at q_i"),
    "stance": Field(("N", 4), "-", "True when the leg stands", kind="bool"),
    "knee_distance": Field(("N", 4), "m", "knee separations of wholebody.ik.KNEE_PAIRS"),
    "step_time": Field(("N",), "s", "wall time of each IK step"),
    "run_id": Field((), "-", "id of the run (summary.json 'run') the IK transferred", kind="str"),
}


@dataclass
class JointTrajectory:
    """Content of ``joints.npz`` (N samples); the fields are the keys of :data:`SCHEMA`.

    Attributes:
        t: (N,) times (s).
        q: (N, nq) configurations (Pinocchio order, free-flyer first: x y z qx qy qz qw).
        v: (N, nv) velocities applied from q_i to q_{i+1}.
        joint_names: ``("root_joint", <1-dof joints in Pinocchio order>)``.
        com_ref, feet_ref: (N, 3), (N, 4, 3) references (world, report leg order) (m).
        com, feet: (N, 3), (N, 4, 3) achieved CoM and contact points at q_i (m).
        stance: (N, 4) bool.
        knee_distance: (N, 4) knee separations (m).
        step_time: (N,) wall time (s) of each IK step (kinematics + QPs).
        run_id: Id of the run the joints were derived from (``""``: none, e.g. a test).
    """

    t: np.ndarray
    q: np.ndarray
    v: np.ndarray
    joint_names: tuple[str, ...]
    com_ref: np.ndarray
    feet_ref: np.ndarray
    com: np.ndarray
    feet: np.ndarray
    stance: np.ndarray
    knee_distance: np.ndarray
    step_time: np.ndarray
    run_id: str = ""

    @property
    def n_samples(self) -> int:
        return int(self.t.shape[0])

    def joint_arrays(self) -> dict[str, np.ndarray]:
        """The arrays of the file, keys of :data:`SCHEMA`."""
        out = {k: np.asarray(getattr(self, k)) for k in SCHEMA}
        out["joint_names"] = np.array(self.joint_names, dtype=str)
        out["run_id"] = np.array(str(self.run_id), dtype=str)
        return out


def joints_path(run_dir: Path | str) -> Path:
    """``run_dir/joints.npz``."""
    return Path(run_dir) / FILE_NAME


def write_joints(
    run_dir: Path | str, joints: JointTrajectory, csv: bool = False
) -> dict[str, Path]:
    """Write ``joints.npz`` (and, with ``csv``, ``joints.csv``: :func:`write_csv`) into
    ``run_dir`` atomically; return their paths (``"npz"``, ``"csv"``)."""
    run_dir = Path(run_dir)
    npz = write_npz(joints_path(run_dir), joints.joint_arrays(), FORMAT_VERSION, compressed=True)
    return {"npz": npz, **({"csv": write_csv(run_dir, joints)} if csv else {})}


def write_csv(run_dir: Path | str, joints: JointTrajectory) -> Path:
    """Write ``run_dir/joints.csv`` (t and q, header ``t,base_x,...``) atomically: the export
    for other tools, only on request (``--csv``; uncompressed text, about half a kilobyte per
    sample)."""
    header = ",".join(("t", *BASE_COLUMNS, *joints.joint_names[1:]))
    table = np.column_stack([joints.t, joints.q])
    return atomic_write(
        Path(run_dir) / CSV_NAME,
        lambda f: np.savetxt(f, table, delimiter=",", header=header, comments="", fmt="%.9g"),
    )


def read_joints(run_dir: Path | str) -> JointTrajectory:
    """Content of ``run_dir/joints.npz``.

    Raises:
        RunFileError: missing, truncated or not an .npz; no or another ``format_version``;
            a key missing; a wrong shape; ``joint_names`` not starting with ``root_joint``.
    """
    path = joints_path(run_dir)
    a = read_npz(path, SCHEMA, FORMAT_VERSION, hint=" (run 'centauro-gait ik' first)")
    names = tuple(str(n) for n in a["joint_names"])
    if not names or names[0] != "root_joint":
        raise RunFileError(path, f"joint_names must start with 'root_joint', got {names[:1]}")
    kw = {k: a[k] for k in SCHEMA if k not in ("joint_names", "run_id")}
    kw["stance"] = kw["stance"].astype(bool)
    kw["run_id"] = str(a["run_id"])
    return JointTrajectory(joint_names=names, **kw)
