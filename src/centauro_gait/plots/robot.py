"""Stick-figure animation (GIF) and snapshot strip (PNG, like Fig. 6 of D2.6) of a walk.

Frame positions come from Pinocchio forward kinematics of the ``q`` rows of
``joints.npz``; only a subsample of the rows is drawn (``max_frames``) so the GIF stays
small. Chains drawn: the four legs (hip yaw → hip pitch → knee → ankle → contact), the
body outline through the hip-yaw joints, the torso, both arms and the head.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..exceptions import ParameterError
from ..legs import LEG_NAMES, URDF_LEG
from ..runs.joints import JointTrajectory, read_joints
from ..wholebody.robot import Robot, load_robot

#: Frames of one leg (``{}`` = URDF leg number), hip to ground.
LEG_CHAIN = ("hip1_{}", "hip2_{}", "knee_{}", "ankle1_{}", "ankle2_{}", "contact_{}")
ARM_CHAIN = ("torso_2", "arm{}_1", "arm{}_3", "arm{}_4", "arm{}_6", "arm{}_8")
LEG_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")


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


def _limits(points: list[list[np.ndarray]]):
    allp = np.concatenate([np.concatenate(p) for p in points])
    lo, hi = allp.min(0), allp.max(0)
    centre = (lo + hi) / 2
    half = max((hi - lo)[:2].max() / 2, 0.6)
    return centre, half, hi[2]


def _draw(ax, pts, chains, feet_ref=None, stance=None, title=None) -> list:
    artists = []
    for (color, _), p in zip(chains, pts, strict=True):
        (ln,) = ax.plot(p[:, 0], p[:, 1], p[:, 2], "-o", color=color, lw=2, ms=2)
        artists.append(ln)
    if feet_ref is not None:
        for j in range(4):
            mk = "s" if stance is None or stance[j] else "^"
            (ln,) = ax.plot(
                [feet_ref[j, 0]],
                [feet_ref[j, 1]],
                [feet_ref[j, 2]],
                mk,
                color=LEG_COLORS[j],
                ms=4,
                alpha=0.6,
            )
            artists.append(ln)
    if title:
        ax.set_title(title, fontsize=8)
    return artists


def _setup_axes(ax, centre, half, ztop, elev=18.0, azim=-60.0) -> None:
    ax.set_xlim(centre[0] - half, centre[0] + half)
    ax.set_ylim(centre[1] - half, centre[1] + half)
    ax.set_zlim(0.0, max(ztop, 1.0))
    ax.set_box_aspect((1, 1, max(ztop, 1.0) / (2 * half)))
    ax.view_init(elev=elev, azim=azim)
    ax.set_xlabel("x [m]", fontsize=7)
    ax.set_ylabel("y [m]", fontsize=7)
    ax.tick_params(labelsize=6)
    xx, yy = np.meshgrid([centre[0] - half, centre[0] + half], [centre[1] - half, centre[1] + half])
    ax.plot_surface(xx, yy, np.zeros_like(xx), color="0.85", alpha=0.3, zorder=0)


def write_animation(
    run_dir: Path | str,
    joints: JointTrajectory | None = None,
    filename: str = "walk.gif",
    max_frames: int = 80,
    fps: float = 10.0,
    robot: Robot | None = None,
    dpi: int = 90,
) -> Path:
    """GIF of the stick figure over the whole walk (``max_frames`` evenly spaced frames)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.animation import FuncAnimation, PillowWriter

    if not fps > 0:
        raise ParameterError(f"fps must be > 0, got {fps!r}")
    run_dir = Path(run_dir)
    joints = joints if joints is not None else read_joints(run_dir)
    robot = robot if robot is not None else load_robot()
    idx = _subsample(joints.q.shape[0], max_frames)
    chains = stick_chains(robot)
    pts = chain_points(robot, joints.q[idx], chains)
    centre, half, ztop = _limits(pts)
    fig = plt.figure(figsize=(5, 4))
    ax = fig.add_subplot(projection="3d")
    _setup_axes(ax, centre, half, ztop)
    artists: list = []
    feet_ref, stance = joints.feet_ref, joints.stance

    def update(k):
        for a in artists:
            a.remove()
        artists.clear()
        i = idx[k]
        artists.extend(
            _draw(
                ax,
                pts[k],
                chains,
                feet_ref[i],
                stance[i],
                f"t = {joints.t[i]:.2f} s",
            )
        )
        return artists

    anim = FuncAnimation(fig, update, frames=len(idx), blit=False)
    out = run_dir / filename
    anim.save(out, writer=PillowWriter(fps=fps), dpi=dpi)
    plt.close(fig)
    return out


def write_snapshots(
    run_dir: Path | str,
    joints: JointTrajectory | None = None,
    filename: str = "snapshots.png",
    n: int = 6,
    robot: Robot | None = None,
    dpi: int = 110,
) -> Path:
    """A strip of ``n`` snapshots evenly spaced in time (Fig. 6 style), same view and scale."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    if int(n) != n or n < 1:
        raise ParameterError(f"n must be an integer >= 1, got {n!r}")
    run_dir = Path(run_dir)
    joints = joints if joints is not None else read_joints(run_dir)
    robot = robot if robot is not None else load_robot()
    idx = _subsample(joints.q.shape[0], int(n))
    chains = stick_chains(robot)
    pts = chain_points(robot, joints.q[idx], chains)
    centre, half, ztop = _limits(pts)
    fig = plt.figure(figsize=(2.4 * len(idx), 2.8))
    for k, i in enumerate(idx):
        ax = fig.add_subplot(1, len(idx), k + 1, projection="3d")
        _setup_axes(ax, centre, half, ztop, elev=12.0, azim=-75.0)
        _draw(
            ax,
            pts[k],
            chains,
            joints.feet_ref[i],
            joints.stance[i],
            f"t = {joints.t[i]:.2f} s",
        )
    from matplotlib.lines import Line2D

    handles = [Line2D([], [], color=c, lw=2) for c in LEG_COLORS]
    fig.legend(
        handles,
        [f"leg {i + 1} {name}" for i, name in enumerate(LEG_NAMES)],
        loc="upper center",
        ncol=4,
        fontsize=8,
        frameon=False,
    )
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    out = run_dir / filename
    fig.savefig(out, dpi=dpi)
    plt.close(fig)
    return out


def animate_run(run_dir: Path | str, max_frames: int = 80, n_snapshots: int = 6) -> dict[str, Path]:
    """Write ``walk.gif`` and ``snapshots.png`` into ``run_dir`` from its ``joints.npz``."""
    joints = read_joints(run_dir)
    robot = load_robot()
    return {
        "gif": write_animation(run_dir, joints, max_frames=max_frames, robot=robot),
        "png": write_snapshots(run_dir, joints, n=n_snapshots, robot=robot),
    }
