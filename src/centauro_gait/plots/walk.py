"""Plots of a walk (matplotlib, Agg backend): plane view and velocity tracking."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from scipy.signal import butter, filtfilt  # noqa: E402

from ..legs import LEG_NAMES  # noqa: E402

LEG_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")


def lowpass(x: np.ndarray, dt: float, cutoff: float = 0.2, order: int = 2) -> np.ndarray:
    """Zero-phase Butterworth low-pass (the report's Fig 2 filter, f_c = 0.2 Hz)."""
    b, a = butter(order, cutoff, fs=1.0 / dt)
    if len(x) <= 3 * max(len(a), len(b)):
        return np.asarray(x, dtype=float)
    return filtfilt(b, a, x, axis=0)


def plot_plane(arrays: dict, path: Path, title: str = "") -> None:
    """CoM, ZMP and footholds in the plane (like the report's Fig 4)."""
    fig, ax = plt.subplots(figsize=(9, 6))
    feet, stance = arrays["feet"], arrays["stance"]
    for j in range(4):
        st = stance[:, j]
        ax.plot(
            feet[st, j, 0],
            feet[st, j, 1],
            "s",
            ms=5,
            mfc="none",
            color=LEG_COLORS[j],
            label=f"foothold {j + 1} {LEG_NAMES[j]}",
        )
    ax.plot(arrays["zmp"][:, 0], arrays["zmp"][:, 1], "-", color="tab:green", lw=0.8, label="ZMP")
    ax.plot(arrays["com"][:, 0], arrays["com"][:, 1], "-", color="k", lw=1.5, label="CoM")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_aspect("equal")
    ax.grid(alpha=0.3)
    ax.legend(loc="best", fontsize=8)
    ax.set_title(title or "CoM, ZMP and footholds")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_velocity(arrays: dict, dt: float, path: Path, title: str = "") -> None:
    """CoM velocity against reference, raw (grey) and 0.2 Hz zero-phase filtered (Fig 2)."""
    t, v, vr = arrays["t"], arrays["com_vel"], arrays["v_ref"]
    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True)
    vf = lowpass(v, dt)
    for i, (ax, lab) in enumerate(zip(axes, ("x", "y"), strict=True)):
        ax.plot(t, v[:, i], color="0.7", lw=0.8, label="raw")
        ax.plot(t, vf[:, i], color="tab:blue", lw=1.5, label="filtered 0.2 Hz")
        ax.plot(t, vr[:, i], "--", color="k", lw=1.0, label="reference")
        ax.set_ylabel(f"v_{lab} [m/s]")
        ax.grid(alpha=0.3)
    axes[0].legend(loc="best", fontsize=8)
    axes[-1].set_xlabel("t [s]")
    axes[0].set_title(title or "CoM velocity")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def plot_walk(arrays: dict, dt: float, out: Path, name: str = "") -> list[Path]:
    """Write ``plane.png`` and ``velocity.png`` into ``out``."""
    out = Path(out)
    paths = [out / "plane.png", out / "velocity.png"]
    plot_plane(arrays, paths[0], title=f"{name}: CoM, ZMP and footholds")
    plot_velocity(arrays, dt, paths[1], title=f"{name}: CoM velocity")
    return paths
