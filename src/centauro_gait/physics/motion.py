"""The planned motion the physics check plays, read from a run directory.

:func:`load_planned_motion` is the one place of :mod:`centauro_gait.physics` that reads the
run's ``joints.npz``, ``trajectory.npz`` and ``summary.json``. The helpers below derive the
planned contact schedule (stance runs, load shares) used by the controllers and the figures.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..exceptions import ParameterError
from ..planning.params import GRAVITY
from ..runs import manifest
from ..runs.joints import FILE_NAME as JOINTS_NAME
from ..runs.joints import read_joints
from ..runs.summary import read_summary
from ..runs.trajectory import FILE_NAME as TRAJECTORY_NAME
from ..runs.trajectory import read_trajectory, trajectory_path
from ..wholebody.robot import Robot


@dataclass(frozen=True)
class PlannedMotion:
    """What the simulation plays: the IK's joint trajectory and the scenario's pushes.

    Not the MPC's :class:`centauro_gait.planning.plan.Plan` (one receding-horizon solution):
    this is the whole 1 kHz whole-body motion of a run directory.

    Attributes:
        t: (N,) time (s).
        q: (N, nq) configurations (Pinocchio layout, base quaternion x y z w; m, rad).
        v: (N, nv) secant velocities from q_i to q_{i+1} (m/s, rad/s; base frame).
        stance: (N, 4) planned stance flags (report leg order).
        com_ref: (N, 3) planned CoM (m, world).
        feet_ref: (N, 4, 3) planned wheel ground points (m, world).
        pushes: ``(start (s), duration (s), (fx, fy) (N))`` of the scenario (world, at the CoM).
        zmp_t, zmp: planned ZMP (K, 2) (m) at the MPC knot times (K,) (s), if available.
        joint_names: ``root_joint`` then the Pinocchio joints of ``q`` (empty: not known).
        run_id: Id of the run the files belong to (``""``: not read from a run directory).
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
    joint_names: tuple[str, ...] = ()
    run_id: str = ""

    @property
    def dt(self) -> float:
        """Reference period (s)."""
        return float(self.t[1] - self.t[0]) if len(self.t) > 1 else 0.001

    def push_force(self, t: float) -> np.ndarray:
        """Planar push force (2,) acting at time t."""
        f = np.zeros(2)
        for start, dur, force in self.pushes:
            if start <= t < start + dur:
                f += force
        return f


def load_planned_motion(run_dir: Path | str) -> PlannedMotion:
    """The planned motion of a run directory: ``joints.npz``, the pushes of ``summary.json``
    and, when present, the planned ZMP of ``trajectory.npz``.

    The only place of :mod:`centauro_gait.physics` reading run files other than ``sim.npz``;
    it goes through the readers of :mod:`centauro_gait.runs`. The files read must be of one
    run: ``joints.npz`` derived from the run of ``summary.json`` and both it and
    ``trajectory.npz`` with the sha256 of the run's manifest
    (:func:`centauro_gait.runs.manifest.check_files`).

    Raises:
        RunFileError: one of the files is missing (``joints.npz``, ``summary.json``),
            corrupt, of another format version or of another run (naming the file).
    """
    run_dir = Path(run_dir)
    joints = read_joints(run_dir)
    summ = read_summary(run_dir)
    pushes = tuple(
        (float(p["start"]), float(p["duration"]), tuple(float(x) for x in p["force"]))
        for p in summ.pushes
    )
    zmp_t = zmp = None
    has_traj = trajectory_path(run_dir).is_file()
    if has_traj:
        traj = read_trajectory(run_dir)
        zmp_t, zmp = traj.t.copy(), traj.zmp.copy()
    names = [JOINTS_NAME, *([TRAJECTORY_NAME] if has_traj else [])]
    run = manifest.check_files(run_dir, names, derived={JOINTS_NAME: joints.run_id})
    return PlannedMotion(
        t=joints.t,
        q=joints.q,
        v=joints.v,
        stance=joints.stance.astype(bool),
        com_ref=joints.com_ref,
        feet_ref=joints.feet_ref,
        pushes=pushes,
        zmp_t=zmp_t,
        zmp=zmp,
        joint_names=tuple(joints.joint_names),
        run_id=run.id,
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


def stance_runs(stance: np.ndarray) -> list[tuple[int, int, int]]:
    """(leg, first, end) sample ranges of every stance run (``first..end-1``)."""
    out = []
    for j in range(stance.shape[1]):
        s = stance[:, j].astype(int)
        idx = np.flatnonzero(np.diff(np.r_[0, s, 0]))
        out.extend((j, int(a), int(b)) for a, b in zip(idx[::2], idx[1::2], strict=True))
    return out


def samples_in_stance(stance: np.ndarray) -> np.ndarray:
    """(N, 4) samples since the start of the current planned stance run (−1 in swing; the
    run that starts the file counts from its first sample)."""
    out = np.full(stance.shape, -1, dtype=int)
    for j, a, b in stance_runs(stance):
        out[a:b, j] = np.arange(b - a)
    return out


def planned_zmp(plan: PlannedMotion, t: np.ndarray) -> np.ndarray:
    """(len(t), 2) planned ZMP: the MPC's (``trajectory.npz``, held per knot) if known, else
    the cart-table ZMP c - c̈ z_c/g of the 1 kHz CoM reference."""
    if plan.zmp is not None and plan.zmp_t is not None and len(plan.zmp_t):
        k = np.clip(np.searchsorted(plan.zmp_t, t, side="right") - 1, 0, len(plan.zmp_t) - 1)
        return plan.zmp[k]
    c = plan.com_ref[: len(t)]
    acc = np.gradient(np.gradient(c[:, :2], plan.dt, axis=0), plan.dt, axis=0)
    return c[:, :2] - acc * (c[:, 2:3] / GRAVITY)
