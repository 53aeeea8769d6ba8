"""Transfer a planned walk to joint trajectories: 1 kHz IK over a run and the joints files.

Pipeline of :func:`run_ik_on_dir`: read ``trajectory.npz``/``summary.json``
(:mod:`centauro_gait.runs.trajectory`, :mod:`centauro_gait.runs.summary`), sample the
references at ``rate`` (:mod:`centauro_gait.wholebody.references`), converge from
``homing_balanced`` to the nominal stance (:mod:`centauro_gait.wholebody.posture`), run the
hierarchical IK (:mod:`centauro_gait.wholebody.ik`) once per sample and write
``joints.npz`` (:mod:`centauro_gait.runs.joints`; ``joints.csv`` on request, ``--csv``).

Feed-forward: at sample i the tasks get v_ff = (r_{i+1} - r_i)/δt (the exact secant of the
reference over the step, so a perfectly linear task would land on r_{i+1}) plus the CLIK
feedback K (r_i - x_i). Errors are measured at the recorded configuration q_i.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np

from ..exceptions import ParameterError
from ..planning.params import Params
from ..runs import manifest
from ..runs.joints import JointTrajectory, write_joints
from ..runs.summary import read_params
from ..runs.trajectory import FILE_NAME as TRAJECTORY_NAME
from ..runs.trajectory import ExecutedTrajectory, read_trajectory
from .ik import IKParams, PostureTargets, TaskTargets, WholeBodyIK
from .posture import StanceCheck, converge, initial_posture
from .references import References, build_references
from .robot import Robot, load_robot


@dataclass(kw_only=True)
class IKResult(JointTrajectory):
    """Joint trajectory (the content of ``joints.npz``, see
    :class:`~centauro_gait.runs.joints.JointTrajectory`) and the diagnostics of one IK transfer.

    Attributes:
        mode: ``"hierarchical"`` or ``"weighted"``.
        n_level2_fallback: Steps where the level-2 QP failed and the level-1 optimum was used.
        stance_check: Reachability check of the nominal stance.
        files: Paths written (``"npz"``, ``"csv"``), if any.
    """

    mode: str
    n_level2_fallback: int = 0
    stance_check: StanceCheck | None = None
    files: dict[str, Path] = field(default_factory=dict)

    @property
    def com_error(self) -> np.ndarray:
        """(N,) Euclidean CoM error (m)."""
        return np.linalg.norm(self.com - self.com_ref, axis=1)

    @property
    def feet_error(self) -> np.ndarray:
        """(N, 4) Euclidean contact-point errors (m)."""
        return np.linalg.norm(self.feet - self.feet_ref, axis=2)

    def summary(self) -> dict[str, float]:
        """Max / RMS errors (m), step-time percentiles (s), smallest knee separation (m)."""
        st = self.step_time
        return {
            "n_steps": int(self.t.shape[0]),
            "com_err_max": float(self.com_error.max()),
            "com_err_rms": float(np.sqrt(np.mean(self.com_error**2))),
            "feet_err_max": float(self.feet_error.max()),
            "feet_err_rms": float(np.sqrt(np.mean(self.feet_error**2))),
            "step_median": float(np.median(st)),
            "step_p95": float(np.percentile(st, 95)),
            "step_p99": float(np.percentile(st, 99)),
            "knee_min": float(self.knee_distance.min()),
            "n_level2_fallback": int(self.n_level2_fallback),
        }


def track(
    ik: WholeBodyIK,
    refs: References,
    q0: np.ndarray,
    mode: str = "hierarchical",
    progress: bool = False,
) -> IKResult:
    """Run ``ik`` once per reference sample from ``q0``."""
    N = refs.n
    robot = ik.robot
    nq, nv = robot.nq, robot.nv
    dt = ik.p.dt
    Q = np.empty((N, nq))
    V = np.empty((N, nv))
    com = np.empty((N, 3))
    feet = np.empty((N, 4, 3))
    knee = np.empty((N, 4))
    st = np.empty(N)
    # feed-forward: secant over the step (analytic rate at the last sample)
    com_ff = np.empty((N, 3))
    feet_ff = np.empty((N, 4, 3))
    com_ff[:-1] = np.diff(refs.com, axis=0) / dt
    feet_ff[:-1] = np.diff(refs.feet, axis=0) / dt
    com_ff[-1] = refs.com_vel[-1]
    feet_ff[-1] = refs.feet_vel[-1]
    yaw_ff = None
    if refs.yaw is not None:  # heading: the same secant feed-forward
        yaw_ff = np.empty(N)
        yaw_ff[:-1] = np.diff(refs.yaw) / dt
        yaw_ff[-1] = refs.yaw_rate[-1]
    it = range(N)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc=f"IK {mode}", unit="step", mininterval=0.5, leave=False)
    q = q0.copy()
    fallback = 0
    ik.reset_wheel_axles()  # a new trajectory: no touchdown axle from an earlier run
    for i in it:
        target = TaskTargets(refs.com[i], com_ff[i], refs.feet[i], feet_ff[i], refs.stance[i])
        if yaw_ff is not None:
            target.yaw, target.yaw_rate = float(refs.yaw[i]), float(yaw_ff[i])
        t0 = time.perf_counter()
        x, info = ik.solve(q, target, mode)
        q_next, v = ik.integrate(q, x)
        st[i] = time.perf_counter() - t0
        Q[i] = q
        V[i] = v
        com[i] = refs.com[i] - info.com_error
        feet[i] = refs.feet[i] - info.feet_error
        knee[i] = info.knee_distance
        fallback += info.status != "ok"
        q = q_next
    names = ("root_joint", *robot.joint_names)
    return IKResult(
        t=refs.t.copy(),
        q=Q,
        v=V,
        joint_names=names,
        com_ref=refs.com.copy(),
        feet_ref=refs.feet.copy(),
        com=com,
        feet=feet,
        stance=refs.stance.copy(),
        knee_distance=knee,
        step_time=st,
        mode=mode,
        n_level2_fallback=int(fallback),
    )


@dataclass
class Transfer:
    """Everything set up for tracking a trajectory: IK, references, start configuration."""

    robot: Robot
    ik: WholeBodyIK
    refs: References
    q0: np.ndarray
    posture: PostureTargets
    stance_check: StanceCheck


def prepare(
    traj: ExecutedTrajectory,
    params: Params,
    rate: float = 1000.0,
    lift_height: float = 0.1,
    max_time: float | None = None,
    ik_params: IKParams | None = None,
    robot: Robot | None = None,
) -> Transfer:
    """References, reachability check, converged start posture and the walking IK."""
    if not (np.isfinite(rate) and 50.0 <= rate <= 10000.0):
        raise ParameterError(f"rate must be in [50, 10000] Hz, got {rate!r}")
    if max_time is not None and not max_time > 0:
        raise ParameterError(f"max_time must be > 0 s or None, got {max_time!r}")
    if traj.n_knots < 1:
        raise ParameterError("the trajectory must hold at least one knot, got 0")
    robot = robot if robot is not None else load_robot()
    ikp = replace(ik_params if ik_params is not None else IKParams(), dt=1.0 / rate)
    refs = build_references(traj, params.h, params.swing_time, rate, lift_height, max_time)
    q0, posture, chk = initial_posture(
        robot, params.stance_length, params.stance_width, params.h, com_xy=traj.com[0], params=ikp
    )
    ik = WholeBodyIK(robot, ikp, posture)
    # the file's first row may differ from the nominal stance: converge onto it
    first = TaskTargets(refs.com[0], np.zeros(3), refs.feet[0], np.zeros((4, 3)))
    if refs.yaw is not None:  # a walk that starts turned: the base to its heading
        first.yaw = float(refs.yaw[0])
    q0, _, _ = converge(ik, q0, first, tol=1e-9)
    return Transfer(robot=robot, ik=ik, refs=refs, q0=q0, posture=posture, stance_check=chk)


def run_ik(
    traj: ExecutedTrajectory,
    params: Params,
    rate: float = 1000.0,
    progress: bool = False,
    max_time: float | None = None,
    lift_height: float = 0.1,
    ik_params: IKParams | None = None,
    mode: str = "hierarchical",
    robot: Robot | None = None,
) -> IKResult:
    """IK transfer of an in-memory trajectory (no files written); a walk with a heading plan
    (``yaw`` not all 0) gets the heading task of :mod:`.ik`."""
    tr = prepare(traj, params, rate, lift_height, max_time, ik_params, robot)
    res = track(tr.ik, tr.refs, tr.q0, mode, progress)
    res.stance_check = tr.stance_check
    return res


def run_ik_on_dir(
    run_dir: Path | str,
    rate: float = 1000.0,
    progress: bool = True,
    max_time: float | None = None,
    lift_height: float = 0.1,
    ik_params: IKParams | None = None,
) -> IKResult:
    """Run the hierarchical IK on ``run_dir/trajectory.npz`` and write the joints files.

    The trajectory must be the one of the run manifest of ``summary.json`` (same sha256,
    :func:`centauro_gait.runs.manifest.check_files`); the joints files store that run's id
    and replace the run's earlier IK and simulation files in its manifest.

    Args:
        run_dir: Directory holding ``trajectory.npz`` and ``summary.json`` (planner output).
        rate: IK rate (Hz); 1000 for the 1 kHz loop of the report.
        progress: Show a tqdm progress bar.
        max_time: Only transfer the first ``max_time`` seconds.
        lift_height: Swing apex height (m).
        ik_params: Gains, weights, clearance (defaults: :class:`IKParams`).

    Returns:
        The :class:`IKResult` (its ``files`` holds the path of joints.npz).

    Raises:
        RunFileError: a file is missing or bad, or ``trajectory.npz`` is not of the run.
    """
    traj, params = read_trajectory(run_dir), read_params(run_dir)
    run = manifest.check_files(run_dir, [TRAJECTORY_NAME])
    res = run_ik(traj, params, rate, progress, max_time, lift_height, ik_params)
    res.run_id = run.id
    manifest.drop_files(run_dir, run.id, manifest.STAGE_FILES["ik"])
    res.files = write_joints(run_dir, res)
    manifest.add_files(run_dir, run.id, [p.name for p in res.files.values()])
    return res
