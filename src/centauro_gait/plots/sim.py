"""Pictures of a simulation: ``sim_com_zmp.png`` (:func:`plot_com_zmp`) and ``sim.gif``
(:func:`write_gif`, MuJoCo's offscreen renderer or a matplotlib stick figure)."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from ..exceptions import ParameterError
from ..physics.evaluation import centre_of_pressure
from ..physics.loop import SimResult
from ..physics.mjcf import build_model, import_mujoco, pin_to_mj
from ..physics.motion import planned_zmp
from ..wholebody.robot import Robot, load_robot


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
    mujoco = import_mujoco()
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

    from .robot import chain_points, stick_chains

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
