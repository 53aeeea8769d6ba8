"""Stick-figure animation (``walk.gif``) and snapshots (``snapshots.png``, like Fig. 6 of
D2.6) of a walk, from ``joints.npz`` (and ``trajectory.npz`` for the ZMP and footholds).

Frame positions come from Pinocchio forward kinematics of the ``q`` rows of ``joints.npz``;
only a subsample of the rows is drawn (``max_frames``) so the GIF stays small. Chains drawn:
the four legs (hip yaw → hip pitch → knee → ankle → contact), the body outline through the
hip-yaw joints, the torso, both arms and the head. On the ground: the support polygon of the
stance feet (the colour of its phase, :data:`centauro_gait.plots.walk.PHASE_COLORS`), the CoM's
projection, the planned ZMP and the footholds of the walk. Every panel and frame is centred
on the CoM at the same scale (:data:`HALF_WIDTH`).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..exceptions import ParameterError
from ..legs import LEG_NAMES, URDF_LEG
from ..runs.joints import JointTrajectory, read_joints
from ..runs.trajectory import read_trajectory, trajectory_path
from ..wholebody.robot import Robot, load_robot
from .walk import LEG_COLORS, LEG_MARKERS, SupportPhase, hull_vertices, touchdowns

#: Frames of one leg (``{}`` = URDF leg number), hip to ground.
LEG_CHAIN = ("hip1_{}", "hip2_{}", "knee_{}", "ankle1_{}", "ankle2_{}", "contact_{}")
ARM_CHAIN = ("torso_2", "arm{}_1", "arm{}_3", "arm{}_4", "arm{}_6", "arm{}_8")
#: Half the width (m) of the ground square shown around the CoM; height of the view (m).
HALF_WIDTH, HEIGHT = 0.75, 1.5
#: Footholds shown: the touch-downs within this time (s) of the sample.
FOOTHOLD_WINDOW = 3.0
#: Size (inches) of one snapshot panel.
SNAPSHOT_PANEL = (4.8, 4.6)
#: Colours of the CoM and of the planned ZMP (neither a leg's).
COM_COLOR, ZMP_COLOR = "k", "gold"


def stick_chains(robot: Robot) -> list[tuple[str, list[int]]]:
    """(colour, frame ids) of every polyline of the stick figure."""
    m = robot.model

    def ids(names):
        return [int(m.getFrameId(n)) for n in names if m.existFrame(n)]

    chains = [
        (LEG_COLORS[i], ids([f.format(u) for f in LEG_CHAIN])) for i, u in enumerate(URDF_LEG)
    ]
    hips = [f"hip1_{u}" for u in URDF_LEG] + [f"hip1_{URDF_LEG[0]}"]
    chains.append(("k", ids(hips)))
    chains.append(("k", ids(["pelvis", "torso_2", "d435_head_motor"])))
    chains.append(("dimgray", ids([f.format(1) for f in ARM_CHAIN])))
    chains.append(("dimgray", ids([f.format(2) for f in ARM_CHAIN])))
    return chains


def chain_points(robot: Robot, q: np.ndarray, chains) -> list[np.ndarray]:
    """For each row of ``q`` (M, nq): list over chains of (len(chain), 3) world points."""
    import pinocchio as pin

    data = robot.create_data()
    out = []
    for qi in np.atleast_2d(q):
        pin.framesForwardKinematics(robot.model, data, qi)
        out.append([np.array([data.oMf[f].translation for f in ids]) for _, ids in chains])
    return out


def _subsample(n: int, max_frames: int) -> np.ndarray:
    if max_frames < 1:
        raise ParameterError(f"max_frames must be >= 1, got {max_frames!r}")
    return np.unique(np.linspace(0, n - 1, min(n, max_frames)).round().astype(int))


def _in_swing(joints: JointTrajectory, idx: np.ndarray, reach: float = 1.5) -> np.ndarray:
    """Each sample of ``idx`` moved to the middle of the nearest swing (a leg in the air)
    within ``reach`` s, as the report's Fig 6 shows the legs stepping; kept when none."""
    swing = ~joints.stance.all(axis=1)
    out = []
    for i in idx:
        near = np.flatnonzero(swing & (np.abs(joints.t - joints.t[i]) <= reach))
        if len(near) == 0:
            out.append(int(i))
            continue
        k = int(near[np.argmin(np.abs(near - i))])
        a, b = k, k
        while a > 0 and swing[a - 1] and np.array_equal(joints.stance[a - 1], joints.stance[k]):
            a -= 1
        while b + 1 < len(swing) and np.array_equal(joints.stance[b + 1], joints.stance[k]):
            b += 1
        out.append((a + b) // 2)
    return np.array(out, dtype=int)


def _with_pushes(run_dir: Path, joints: JointTrajectory, idx: np.ndarray) -> np.ndarray:
    """``idx`` with the inner sample nearest each push (``summary.json``) moved to the end of
    that push, where the robot reacts to it; unchanged without pushes or with < 3 samples."""
    from ..runs.summary import read_summary, summary_path

    if len(idx) < 3 or not summary_path(run_dir).is_file():
        return idx
    out = idx.copy()
    for p in read_summary(run_dir).pushes:
        t = min(float(p["start"]) + float(p["duration"]), float(joints.t[-1]))
        k = 1 + int(np.argmin(np.abs(joints.t[out[1:-1]] - t)))
        out[k] = int(np.searchsorted(joints.t, t))
    return np.sort(out)


class _Ground:
    """What is drawn on the ground, from ``trajectory.npz`` when the run has one: the planned
    ZMP at the times of ``joints.npz`` (held per knot) and the footholds (touch-downs)."""

    def __init__(self, run_dir: Path, joints: JointTrajectory):
        self.zmp = self.footholds = None
        if trajectory_path(run_dir).is_file():
            tr = read_trajectory(run_dir)
            k = np.clip(np.searchsorted(tr.t, joints.t, side="right") - 1, 0, tr.n_knots - 1)
            self.zmp = tr.zmp[k]
            steps = [(tr.t[k], j, p) for k, j, p in touchdowns(tr.feet, tr.stance)]
            self.footholds = [(tr.t[0], j, tr.feet[0, j]) for j in range(4)] + steps


def support_polygon(joints: JointTrajectory, i: int) -> tuple[np.ndarray, str]:
    """(ground vertices (m, 3), colour) of the support polygon of sample ``i``: the convex
    hull of the stance feet of ``feet_ref``, coloured by its phase."""
    legs = tuple(int(j) for j in np.flatnonzero(joints.stance[i]))
    hull = hull_vertices(joints.feet_ref[i, list(legs), :2])
    return np.column_stack([hull, np.zeros(len(hull))]), SupportPhase(0, 0, legs, hull).color


def _setup_axes(ax, centre: np.ndarray, ground: _Ground, elev: float, azim: float) -> None:
    """Axes centred on ``centre`` (x, y), same scale everywhere, 3 ticks per axis."""
    h = HALF_WIDTH
    ax.set_xlim(centre[0] - h, centre[0] + h)
    ax.set_ylim(centre[1] - h, centre[1] + h)
    ax.set_zlim(0.0, HEIGHT)
    ax.set_box_aspect((1, 1, HEIGHT / (2 * h)))
    ax.view_init(elev=elev, azim=azim)
    for axis in (ax.xaxis, ax.yaxis, ax.zaxis):
        axis.set_major_locator(_ticks())
    ax.tick_params(labelsize=7, pad=0)
    ax.set_xlabel("x [m]", fontsize=8, labelpad=-2)
    ax.set_ylabel("y [m]", fontsize=8, labelpad=-2)
    ax.set_zticklabels([])


def _ticks():
    from matplotlib.ticker import MaxNLocator

    return MaxNLocator(nbins=3)


def _dynamic(ax, pts, chains, joints: JointTrajectory, ground: _Ground, i: int) -> list:
    """The artists of sample ``i``: stick figure, support polygon, CoM, ZMP, the footholds
    of the touch-downs within :data:`FOOTHOLD_WINDOW` of it."""
    from mpl_toolkits.mplot3d.art3d import Poly3DCollection

    out = []
    for tk, j, p in ground.footholds or ():
        near = abs(tk - joints.t[i]) <= FOOTHOLD_WINDOW
        if near and np.all(np.abs(p - joints.com[i, :2]) < HALF_WIDTH):
            out += ax.plot([p[0]], [p[1]], [0.0], LEG_MARKERS[j], mfc="none", mec=LEG_COLORS[j])
    for (color, _), p in zip(chains, pts, strict=True):
        out += ax.plot(p[:, 0], p[:, 1], p[:, 2], "-o", color=color, lw=2, ms=2)
    poly, color = support_polygon(joints, i)
    if len(poly) >= 3:
        out.append(ax.add_collection3d(Poly3DCollection([poly], fc=color, ec=color, alpha=0.35)))
    c = joints.com[i]
    out += ax.plot([c[0], c[0]], [c[1], c[1]], [c[2], 0.0], ":", color=COM_COLOR, lw=1)
    out += ax.plot([c[0]], [c[1]], [c[2]], "o", color=COM_COLOR, ms=6)
    out += ax.plot([c[0]], [c[1]], [0.0], "x", color=COM_COLOR, ms=7, mew=2)
    if ground.zmp is not None:
        z = ground.zmp[i]
        out += ax.plot([z[0]], [z[1]], [0.0], "*", color=ZMP_COLOR, mec="k", ms=11, mew=0.6)
    return out


def _legend(fig, ground: _Ground, y: float) -> None:
    from matplotlib.lines import Line2D
    from matplotlib.patches import Patch

    handles = [Line2D([], [], color=c, lw=2) for c in LEG_COLORS]
    labels = [f"leg {i + 1} {name}" for i, name in enumerate(LEG_NAMES)]
    handles += [
        Line2D([], [], color=COM_COLOR, marker="o", ls=""),
        Line2D([], [], color=COM_COLOR, marker="x", ls="", mew=2),
        Patch(color="tab:purple", alpha=0.35),
    ]
    labels += [
        "CoM",
        "CoM on the ground",
        "support polygon (colour: the swinging leg's, as in plane.png; grey: 4 legs)",
    ]
    if ground.zmp is not None:
        handles += [
            Line2D([], [], color=ZMP_COLOR, marker="*", mec="k", ls="", ms=10),
            Line2D([], [], color="0.3", marker="o", mfc="none", ls=""),
        ]
        labels += ["planned ZMP", "footholds (leg colour)"]
    fig.legend(handles, labels, loc="upper center", ncol=5, fontsize=9, frameon=False,
               bbox_to_anchor=(0.5, y))  # fmt: skip


def _frame(ax, pts, chains, joints, ground, i: int, elev: float, azim: float, old=()) -> list:
    """Draw sample ``i`` on ``ax`` (after removing the artists ``old``); its artists."""
    for a in old:
        a.remove()
    _setup_axes(ax, joints.com[i, :2], ground, elev, azim)
    ax.set_title(f"t = {joints.t[i]:.1f} s", fontsize=10)
    return _dynamic(ax, pts, chains, joints, ground, i)


def write_animation(
    run_dir: Path | str,
    joints: JointTrajectory | None = None,
    filename: str = "walk.gif",
    max_frames: int = 60,
    fps: float = 10.0,
    robot: Robot | None = None,
    dpi: int = 80,
) -> Path:
    """GIF of the stick figure over the whole walk (``max_frames`` evenly spaced frames), the
    view following the CoM, with the ground drawing of :func:`write_snapshots`."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from PIL import Image

    if not fps > 0:
        raise ParameterError(f"fps must be > 0, got {fps!r}")
    run_dir = Path(run_dir)
    joints = joints if joints is not None else read_joints(run_dir)
    robot = robot if robot is not None else load_robot()
    idx = _subsample(joints.q.shape[0], max_frames)
    chains = stick_chains(robot)
    pts = chain_points(robot, joints.q[idx], chains)
    ground = _Ground(run_dir, joints)
    fig = plt.figure(figsize=(6.4, 5.4), dpi=dpi)
    ax = fig.add_subplot(projection="3d")
    fig.subplots_adjust(0.0, 0.0, 1.0, 0.95)
    frames, drawn = [], []
    for k, i in enumerate(idx):
        drawn = _frame(ax, pts[k], chains, joints, ground, i, 18.0, -60.0, drawn)
        fig.canvas.draw()
        rgb = Image.fromarray(np.asarray(fig.canvas.buffer_rgba())[..., :3])
        frames.append(rgb.quantize(colors=64, method=Image.Quantize.MEDIANCUT))
    plt.close(fig)
    out = run_dir / filename
    ms = int(round(1000 / fps))
    frames[0].save(out, save_all=True, append_images=frames[1:], duration=ms, loop=0)
    return out


def write_snapshots(
    run_dir: Path | str,
    joints: JointTrajectory | None = None,
    filename: str = "snapshots.png",
    n: int = 6,
    robot: Robot | None = None,
    dpi: int = 100,
) -> Path:
    """``n`` snapshots about evenly spaced in time (Fig. 6 style: each in the middle of the
    nearest swing, :func:`_in_swing`; one at the end of each push, :func:`_with_pushes`) in
    rows of at most 4 large panels, each centred on the CoM at the same scale, with the
    ground drawing (support polygon, CoM projection, planned ZMP, footholds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if int(n) != n or n < 1:
        raise ParameterError(f"n must be an integer >= 1, got {n!r}")
    run_dir = Path(run_dir)
    joints = joints if joints is not None else read_joints(run_dir)
    robot = robot if robot is not None else load_robot()
    idx = _with_pushes(run_dir, joints, _in_swing(joints, _subsample(joints.q.shape[0], int(n))))
    chains = stick_chains(robot)
    pts = chain_points(robot, joints.q[idx], chains)
    ground = _Ground(run_dir, joints)
    cols = len(idx) if len(idx) <= 3 else min(4, math.ceil(len(idx) / 2))
    rows = math.ceil(len(idx) / cols)
    fig = plt.figure(figsize=(SNAPSHOT_PANEL[0] * cols, SNAPSHOT_PANEL[1] * rows + 0.9))
    for k, i in enumerate(idx):
        ax = fig.add_subplot(rows, cols, k + 1, projection="3d")
        _frame(ax, pts[k], chains, joints, ground, i, 20.0, -62.0)
    _legend(fig, ground, 1.0)
    fig.subplots_adjust(0.0, 0.0, 1.0, 1.0 - 0.9 / fig.get_figheight(), wspace=0.02, hspace=0.1)
    out = run_dir / filename
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def animate_run(
    run_dir: Path | str, max_frames: int = 60, n_snapshots: int = 6, gif: bool = True
) -> dict[str, Path]:
    """Write ``snapshots.png`` and (``gif``) ``walk.gif`` into ``run_dir`` from its
    ``joints.npz`` (and ``trajectory.npz``)."""
    joints = read_joints(run_dir)
    robot = load_robot()
    out = {"png": write_snapshots(run_dir, joints, n=n_snapshots, robot=robot)}
    if gif:
        out["gif"] = write_animation(run_dir, joints, max_frames=max_frames, robot=robot)
    return out
