"""What the viewer shows, read from a run directory: robot frames and the plan's markers.

The robot's configurations come from ``joints.npz`` (the IK, 1 kHz) or ``sim.npz`` (the
MuJoCo check); they are sub-sampled to ``fps`` frames per second (default
:data:`DEFAULT_FPS`: the browser interpolates linearly between frames, so 10 fps keeps the
motion smooth and the HTML small). The CoM, ZMP, footholds and the support polygon of each
knot come from ``trajectory.npz``. Every file is read through :mod:`centauro_gait.runs`, so a
missing, corrupt or stale file is a :class:`~centauro_gait.exceptions.RunFileError` naming it.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Literal

import numpy as np

from ..exceptions import ParameterError, RunFileError
from ..runs import joints as joints_file
from ..runs import sim as sim_file
from ..runs import trajectory as trajectory_file
from ..runs.trajectory import ExecutedTrajectory

Source = Literal["joints", "sim"]
SOURCES: tuple[str, ...] = ("joints", "sim")

#: Frames per second of the animation unless told (``--fps``).
DEFAULT_FPS = 10.0
#: Allowed ``--fps`` range (frames per second).
FPS_RANGE = (1.0, 100.0)
#: Two consecutive stance positions of a foot closer than this are one foothold (m).
FOOTHOLD_TOL = 1e-3


@dataclass(frozen=True)
class SupportPolygon:
    """The support polygon of a run of knots with the same stance feet.

    Attributes:
        t_start, t_end: Interval of the knots it holds for, [t_start, t_end) (s).
        vertices: (P, 2) stance feet in counter-clockwise order (m, world plane).
        swing: Report index (0..3) of the swinging leg, -1 when all four stand.
    """

    t_start: float
    t_end: float
    vertices: np.ndarray
    swing: int


@dataclass(frozen=True)
class ViewData:
    """Everything the scene draws.

    Attributes:
        source: ``"joints"`` or ``"sim"``: the file the configurations came from.
        fps: Frame rate of the animation (frames/s).
        times: (F,) time of each frame (s, the run's clock; the animation starts at times[0]).
        q: (F, nq) configurations, Pinocchio order (free-flyer x y z qx qy qz qw, joints).
        com: (F, 3) whole-body CoM at each frame (m, world).
        zmp: (F, 2) planned ZMP at each frame (m), linear between knots.
        com_path: (K, 3) CoM path at the knots (planar CoM of the plan, height of the robot's) (m).
        zmp_path: (K, 2) ZMP at the knots (m).
        footholds: Per leg (report order), (M_i, 2) footholds in stepping order (m).
        polygons: Support polygons, one per run of knots with the same stance feet.
    """

    source: str
    fps: float
    times: np.ndarray
    q: np.ndarray
    com: np.ndarray
    zmp: np.ndarray
    com_path: np.ndarray
    zmp_path: np.ndarray
    footholds: tuple[np.ndarray, ...]
    polygons: tuple[SupportPolygon, ...]

    @property
    def n_frames(self) -> int:
        return int(self.times.shape[0])

    @property
    def duration(self) -> float:
        """Length of the animation (s)."""
        return float(self.times[-1] - self.times[0])


def check_fps(fps: float) -> float:
    """``fps`` as a float; ParameterError unless within :data:`FPS_RANGE`."""
    lo, hi = FPS_RANGE
    if not (np.isfinite(fps) and lo <= fps <= hi):
        raise ParameterError(f"--fps must be in [{lo:g}, {hi:g}] frames/s, got {fps!r}")
    return float(fps)


def frame_indices(t: np.ndarray, fps: float) -> np.ndarray:
    """Indices of the samples ``t`` (increasing, s) nearest to a clock ticking at ``fps``
    from t[0] to t[-1] (the last sample always included)."""
    ticks = np.arange(t[0], t[-1], 1.0 / fps)
    idx = np.clip(np.searchsorted(t, ticks), 0, len(t) - 1)
    prev = np.clip(idx - 1, 0, len(t) - 1)
    idx = np.where(np.abs(t[prev] - ticks) < np.abs(t[idx] - ticks), prev, idx)
    return np.unique(np.append(idx, len(t) - 1))


def support_polygons(traj: ExecutedTrajectory) -> tuple[SupportPolygon, ...]:
    """One polygon per run of consecutive knots whose stance feet (set and positions) agree."""
    out: list[SupportPolygon] = []
    start = 0
    for k in range(1, traj.n_knots + 1):
        if k < traj.n_knots and _same_support(traj, start, k):
            continue
        stance = traj.stance[start]
        swing = np.flatnonzero(~stance)
        out.append(
            SupportPolygon(
                t_start=float(traj.t[start]),
                t_end=float(traj.t[k - 1] + traj.dt),
                vertices=_ccw(traj.feet[start][stance]),
                swing=int(swing[0]) if swing.size == 1 else -1,
            )
        )
        start = k
    return tuple(out)


def _same_support(traj: ExecutedTrajectory, a: int, b: int) -> bool:
    if not np.array_equal(traj.stance[a], traj.stance[b]):
        return False
    s = traj.stance[a]
    return bool(np.allclose(traj.feet[a][s], traj.feet[b][s], atol=1e-6))


def _ccw(points: np.ndarray) -> np.ndarray:
    """The points (P, 2) ordered counter-clockwise around their centroid."""
    if len(points) < 3:
        return points
    d = points - points.mean(axis=0)
    return points[np.argsort(np.arctan2(d[:, 1], d[:, 0]))]


def footholds(traj: ExecutedTrajectory) -> tuple[np.ndarray, ...]:
    """Per leg, the distinct stance positions in stepping order (m)."""
    out = []
    for leg in range(4):
        pts = traj.feet[traj.stance[:, leg], leg]
        keep = [
            p for i, p in enumerate(pts) if i == 0 or np.hypot(*(p - pts[i - 1])) > FOOTHOLD_TOL
        ]
        out.append(np.array(keep).reshape(-1, 2))
    return tuple(out)


def _configurations(run_dir: Path, source: Source) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t, q, com) of the chosen file, and its run id checked against the run's manifest."""
    from ..runs.manifest import check_files

    if source == "joints":
        data = joints_file.read_joints(run_dir)
        name = joints_file.FILE_NAME
    elif source == "sim":
        data = sim_file.read_sim(run_dir)
        name = sim_file.FILE_NAME
    else:
        raise ParameterError(f"--source must be one of {SOURCES}, got {source!r}")
    check_files(run_dir, [trajectory_file.FILE_NAME], derived={name: data.run_id})
    if data.t.shape[0] < 1 or not np.all(np.isfinite(data.q)):
        raise RunFileError(run_dir / name, "q must hold at least one finite configuration")
    return np.asarray(data.t, float), np.asarray(data.q, float), np.asarray(data.com, float)


def load_view(run_dir: Path | str, source: Source = "joints", fps: float = DEFAULT_FPS) -> ViewData:
    """The frames and markers of the run in ``run_dir``.

    Raises:
        RunFileError: ``trajectory.npz``, ``summary.json`` or the ``source`` file missing,
            corrupt, of another version or of another run.
        ParameterError: ``fps`` or ``source`` out of range.
    """
    run_dir = Path(run_dir)
    fps = check_fps(fps)
    traj = trajectory_file.read_trajectory(run_dir)
    t, q, com = _configurations(run_dir, source)
    idx = frame_indices(t, fps)
    times = t[idx]
    zmp = np.column_stack([np.interp(times, traj.t, traj.zmp[:, i]) for i in range(2)])
    height = float(np.median(com[:, 2]))
    com_path = np.column_stack([traj.com, np.full(traj.n_knots, height)])
    return ViewData(
        source=source,
        fps=fps,
        times=times,
        q=q[idx],
        com=com[idx],
        zmp=zmp,
        com_path=com_path,
        zmp_path=np.asarray(traj.zmp),
        footholds=footholds(traj),
        polygons=support_polygons(traj),
    )
