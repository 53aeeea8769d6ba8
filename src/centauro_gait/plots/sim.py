"""Pictures of a simulation, drawn from ``sim.npz`` (+ ``trajectory.npz``, ``summary.json``,
``sim_summary.json``): ``sim_com_zmp.png`` (:func:`sim_figure`) and ``sim.gif``
(:func:`write_gif`, MuJoCo's offscreen renderer or a matplotlib stick figure).

``sim_com_zmp.png`` plots the differences sim − plan in millimetres: the CoM error per axis
and its norm, and the centre of pressure of the measured wheel forces minus the planned ZMP
(a centred 100 ms mean, :data:`COP_MEAN`, no zero padding at the ends). The CoP axis is
scaled to the 0.5-99.5 percentiles of its samples so that a spike (the last samples of a
fall, a touch-down) does not flatten the rest; the samples off the scale are counted in the
legend.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..exceptions import ParameterError
from ..runs import sim as sim_file
from ..runs.summary import read_summary
from ..runs.trajectory import read_trajectory, trajectory_path
from ..runs.verdict import Thresholds
from ..wholebody.robot import Robot, load_robot

#: Figure size (inches) and resolution of sim_com_zmp.png; size of sim.gif (pixels).
FIGURE_SIZE, DPI, GIF_SIZE = (11.0, 8.0), 120, (640, 480)
#: Window (s) of the centred moving mean of the measured CoP.
COP_MEAN = 0.1
#: Frames of sim.gif (evenly spaced in time) and their playback speed-up.
GIF_FRAMES, GIF_SPEEDUP = 30, 4.0


def _zmp_at(run_dir: Path, t: np.ndarray) -> np.ndarray | None:
    """The planned ZMP of ``trajectory.npz`` held per knot at the times ``t`` (None: no file)."""
    if not trajectory_path(run_dir).is_file():
        return None
    tr = read_trajectory(run_dir)
    k = np.clip(np.searchsorted(tr.t, t, side="right") - 1, 0, tr.n_knots - 1)
    return tr.zmp[k]


def _mean(x: np.ndarray, w: int) -> np.ndarray:
    """Centred moving mean of (N, 2) ``x`` over ``w`` samples, NaN samples and the ends left
    out of the mean (no zero padding: no false spike at the first and last samples)."""
    kernel = np.ones(w)
    ok = np.isfinite(x).all(axis=1).astype(float)
    n = np.convolve(ok, kernel, "same")
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.column_stack(
            [np.convolve(np.nan_to_num(x[:, a]) * ok, kernel, "same") / n for a in (0, 1)]
        )


def sim_figure(run_dir: Path | str, title: str = ""):
    """The figure of ``sim_com_zmp.png`` (the caller saves and closes it)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    s = sim_file.read_sim(run_dir)
    figs = sim_file.read_sim_summary(run_dir)
    pushes = read_summary(run_dir).pushes if (run_dir / "summary.json").is_file() else []
    t = s.t
    err = 1e3 * (s.com - s.com_ref)
    fig, axes = plt.subplots(3, 1, figsize=FIGURE_SIZE, sharex=True)
    for a, (lab, color) in enumerate(zip("xyz", ("tab:blue", "tab:orange", "0.5"), strict=True)):
        axes[0].plot(t, err[:, a], color=color, lw=0.9, label=f"CoM {lab} sim - plan")
    axes[0].set_ylabel("CoM error [mm]")
    axes[1].plot(t, np.linalg.norm(err, axis=1), color="k", lw=0.9, label="|CoM sim - plan|")
    limit = 1e3 * Thresholds().com_error
    axes[1].axhline(limit, color="r", ls="--", lw=0.8, label=f"verdict threshold {limit:g} mm")
    axes[1].set_ylabel("|CoM error| [mm]")
    zmp = _zmp_at(run_dir, t)
    dt = float(np.median(np.diff(t))) if len(t) > 1 else 1e-3
    if zmp is not None:
        d = 1e3 * (_mean(s.cop, max(1, int(round(COP_MEAN / dt)))) - zmp)
        d[~np.isfinite(s.cop).all(axis=1)] = np.nan
        lo, hi = np.nanpercentile(d, [0.5, 99.5]) if np.isfinite(d).any() else (-1.0, 1.0)
        pad = 0.1 * (hi - lo) + 1.0
        off = int(np.sum((d < lo - pad) | (d > hi + pad)))
        for a, (lab, color) in enumerate(zip("xy", ("tab:blue", "tab:orange"), strict=True)):
            axes[2].plot(t, d[:, a], color=color, lw=0.8, label=f"CoP {lab} - planned ZMP {lab}")
        axes[2].set_ylim(lo - pad, hi + pad)
        axes[2].plot([], [], " ", label=f"{off} samples off this scale")
    axes[2].set_ylabel(f"CoP - ZMP ({1e3 * COP_MEAN:.0f} ms mean) [mm]")
    axes[-1].set_xlabel("t [s]")
    fall = figs.get("fall") if figs.get("falls") else None
    for ax in axes:
        for p in pushes:
            ax.axvspan(p["start"], p["start"] + p["duration"], color="crimson", alpha=0.25)
        if fall is not None:
            ax.axvline(fall["t"], color="r", lw=1.0)
        ax.grid(alpha=0.3)
        ax.legend(loc="upper left", fontsize=8, ncol=3)
    if fall is not None:
        axes[0].set_title(f"fall at {fall['t']:.2f} s: {fall['reason']}", fontsize=8, color="r")
    fig.suptitle(title or f"MuJoCo: simulated - planned ({run_dir.name})")
    fig.tight_layout()
    return fig


def plot_com_zmp(run_dir: Path | str, title: str = "") -> Path:
    """Write ``run_dir/sim_com_zmp.png`` (:func:`sim_figure`); return its path."""
    import matplotlib.pyplot as plt

    fig = sim_figure(run_dir, title)
    path = Path(run_dir) / "sim_com_zmp.png"
    fig.savefig(path, dpi=DPI)
    plt.close(fig)
    return path


def write_gif(
    run_dir: Path | str,
    max_frames: int = GIF_FRAMES,
    robot: Robot | None = None,
    size: tuple[int, int] = GIF_SIZE,
) -> tuple[Path, str]:
    """``run_dir/sim.gif`` of ``sim.npz``, each frame stamped with its time; returns (path,
    how it was drawn).

    MuJoCo's offscreen renderer (``MUJOCO_GL=egl`` by default here) draws the model; if no
    GL context can be created the frames are a matplotlib stick figure of the simulated
    configurations (Pinocchio forward kinematics), and the second value says so.
    """
    from PIL import Image

    run_dir = Path(run_dir)
    s = sim_file.read_sim(run_dir)
    if s.n_samples == 0:
        raise ParameterError("the simulation recorded no sample: nothing to draw")
    if max_frames < 1:
        raise ParameterError(f"max_frames must be >= 1, got {max_frames!r}")
    idx = np.unique(np.linspace(0, s.n_samples - 1, min(s.n_samples, max_frames)).round())
    idx = idx.astype(int)
    robot = robot or load_robot()
    try:
        frames = _render_mujoco(s, idx, robot, size)
        how = f"mujoco.Renderer (MUJOCO_GL={os.environ.get('MUJOCO_GL', '')})"
    except Exception as exc:  # noqa: BLE001 - any GL failure falls back to the stick figure
        frames = _render_sticks(s, idx, robot, size)
        how = f"matplotlib stick figure (MuJoCo renderer failed: {type(exc).__name__})"
    imgs = [
        _stamp(Image.fromarray(f), f"t = {s.t[i]:.1f} s") for f, i in zip(frames, idx, strict=True)
    ]
    span = s.t[idx[-1]] - s.t[idx[0]]
    dur = int(round(1000 * span / max(1, len(idx) - 1) / GIF_SPEEDUP))
    path = run_dir / "sim.gif"
    imgs[0].save(path, save_all=True, append_images=imgs[1:], duration=max(dur, 50), loop=0)
    return path, how


def _stamp(img, text: str):
    """``img`` with ``text`` in its top-left corner (white box, black text)."""
    from PIL import ImageDraw, ImageFont

    draw = ImageDraw.Draw(img)
    try:
        font = ImageFont.load_default(size=max(12, img.height // 20))
    except TypeError:  # Pillow < 10.1: the fixed bitmap font
        font = ImageFont.load_default()
    box = draw.textbbox((8, 6), text, font=font)
    draw.rectangle((box[0] - 4, box[1] - 3, box[2] + 4, box[3] + 3), fill="white")
    draw.text((8, 6), text, fill="black", font=font)
    return img


def _render_mujoco(s, idx: np.ndarray, robot: Robot, size) -> list[np.ndarray]:
    """Frames of MuJoCo's renderer, a camera following the CoM from far enough to hold the
    whole robot (the geometry does not depend on the SimParams: the defaults build it)."""
    from ..physics.mjcf import build_model, import_mujoco, pin_to_mj
    from ..physics.params import SimParams

    mujoco = import_mujoco()
    sm = build_model(robot, SimParams())
    d = mujoco.MjData(sm.model)
    renderer = mujoco.Renderer(sm.model, size[1], size[0])
    cam = mujoco.MjvCamera()
    cam.distance, cam.elevation, cam.azimuth = 4.2, -18.0, 135.0
    opt = mujoco.MjvOption()
    opt.geomgroup[0] = 0  # visual meshes only (group 1), not the collision copies
    frames = []
    try:
        for flag in (mujoco.mjtRndFlag.mjRND_SHADOW, mujoco.mjtRndFlag.mjRND_REFLECTION):
            renderer.scene.flags[flag] = False
        for i in idx:
            d.qpos[:] = pin_to_mj(sm, s.q[i])
            mujoco.mj_forward(sm.model, d)
            cam.lookat[:] = (s.com[i, 0], s.com[i, 1], 0.55)
            renderer.update_scene(d, camera=cam, scene_option=opt)
            frames.append(renderer.render().copy())
    finally:
        renderer.close()
    return frames


def _render_sticks(s, idx: np.ndarray, robot: Robot, size) -> list[np.ndarray]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from .robot import chain_points, stick_chains

    chains = stick_chains(robot)
    pts = chain_points(robot, s.q[idx], chains)
    fig = plt.figure(figsize=(size[0] / 80, size[1] / 80), dpi=80)
    ax = fig.add_subplot(projection="3d")
    frames = []
    for k, i in enumerate(idx):
        ax.cla()
        c = s.com[i]
        for (color, _), p in zip(chains, pts[k], strict=True):
            ax.plot(p[:, 0], p[:, 1], p[:, 2], color=color, lw=1.5)
        ax.set_xlim(c[0] - 0.9, c[0] + 0.9)
        ax.set_ylim(c[1] - 0.9, c[1] + 0.9)
        ax.set_zlim(0.0, 1.8)
        fig.canvas.draw()
        frames.append(np.asarray(fig.canvas.buffer_rgba())[..., :3].copy())
    plt.close(fig)
    return frames


def plot_sim(run_dir: Path | str, gif: bool = True, robot: Robot | None = None) -> dict:
    """Write ``sim_com_zmp.png`` and (``gif``) ``sim.gif`` into ``run_dir`` from its files;
    return ``{"plot": path, "gif": path, "gif_how": str}`` (the GIF keys only with ``gif``)."""
    out: dict = {"plot": plot_com_zmp(run_dir)}
    if gif:
        out["gif"], out["gif_how"] = write_gif(run_dir, robot=robot)
    return out
