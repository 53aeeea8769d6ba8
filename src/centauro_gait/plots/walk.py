"""``plane.png`` and ``velocity.png`` of a walk, drawn from ``trajectory.npz`` + ``summary.json``.

``plane.png`` is the report's Fig 5 over the whole walk: the support polygon of every support
phase (a run of knots with the same stance feet at the same places), coloured by the phase
(which leg swings; grey: four legs stand), the ZMP of that phase in the same colour, the CoM,
the footholds numbered in touch-down order, the pushes as arrows at the CoM where they act,
and heading arrows along the CoM path when the walk turns. No phase colour is a leg's colour
(:data:`LEG_COLORS` are the legs' in every figure). ``velocity.png`` is Fig 2: the CoM
velocity, its zero-phase low-pass (:func:`lowpass`) and the reference.

The artists a test checks carry a ``gid``: ``"support"`` (polygons), ``"step N"`` (the
numbers), ``"push"`` (arrows), ``"heading"`` (the quiver).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.lines import Line2D  # noqa: E402
from matplotlib.patches import Patch, Polygon  # noqa: E402
from scipy.signal import butter, filtfilt  # noqa: E402
from scipy.spatial import ConvexHull, QhullError  # noqa: E402

from ..legs import LEG_NAMES  # noqa: E402
from ..runs.summary import read_summary  # noqa: E402
from ..runs.trajectory import ExecutedTrajectory, read_trajectory  # noqa: E402

#: Colour of leg j (report order) in every figure.
LEG_COLORS = ("tab:blue", "tab:orange", "tab:green", "tab:red")
#: Marker of leg j's footholds.
LEG_MARKERS = ("o", "s", "^", "D")
#: Colour of a three-stance phase while leg j swings (none is a leg's colour).
PHASE_COLORS = ("tab:purple", "tab:brown", "tab:pink", "tab:cyan")
#: Four legs standing; any other phase (two or more legs swinging).
FOUR_STANCE_COLOR, OTHER_PHASE_COLOR = "0.55", "tab:olive"
#: The low-pass of :func:`lowpass`, as the velocity figure's legend names it.
FILTER_LABEL = "filtered: zero-phase Butterworth (filtfilt), order 2, f_c = 0.2 Hz"
#: Figure sizes (inches) and resolution of the files.
PLANE_SIZE, VELOCITY_SIZE, DPI = (13.0, 11.0), (11.0, 6.0), 120
#: A yaw range above this (rad) draws heading arrows.
TURN_MIN = 0.02


def lowpass(x: np.ndarray, dt: float, cutoff: float = 0.2, order: int = 2) -> np.ndarray:
    """Zero-phase Butterworth low-pass (the report's Fig 2 filter, f_c = 0.2 Hz)."""
    b, a = butter(order, cutoff, fs=1.0 / dt)
    if len(x) <= 3 * max(len(a), len(b)):
        return np.asarray(x, dtype=float)
    return filtfilt(b, a, x, axis=0)


@dataclass(frozen=True)
class SupportPhase:
    """Knots ``k0..k1`` (inclusive) with the same stance legs ``legs`` at the same places;
    ``hull``: the vertices (m, counter-clockwise) of their convex hull."""

    k0: int
    k1: int
    legs: tuple[int, ...]
    hull: np.ndarray

    @property
    def color(self):
        """:data:`PHASE_COLORS` of the swinging leg, or the four-stance / other colour."""
        swing = [j for j in range(4) if j not in self.legs]
        if not swing:
            return FOUR_STANCE_COLOR
        return PHASE_COLORS[swing[0]] if len(swing) == 1 else OTHER_PHASE_COLOR


def hull_vertices(points: np.ndarray) -> np.ndarray:
    """Convex hull of planar ``points`` (n, 2), counter-clockwise; a segment or a point when
    they are collinear or one."""
    pts = np.unique(np.asarray(points, dtype=float).reshape(-1, 2), axis=0)
    if len(pts) >= 3:
        try:
            return pts[ConvexHull(pts).vertices]
        except QhullError:  # collinear: the two extreme points
            pass
    if len(pts) <= 1:
        return pts
    d = pts - pts.mean(0)
    axis = np.linalg.svd(d)[2][0]
    s = d @ axis
    return pts[[int(np.argmin(s)), int(np.argmax(s))]]


def support_phases(feet: np.ndarray, stance: np.ndarray) -> list[SupportPhase]:
    """The support phases of a walk (K knots): maximal runs of knots with the same stance
    legs whose stance feet do not move."""
    out, k0 = [], 0
    for k in range(1, len(stance) + 1):
        if k < len(stance):
            same = np.array_equal(stance[k], stance[k0]) and np.allclose(
                feet[k][stance[k]], feet[k0][stance[k0]], atol=1e-9
            )
            if same:
                continue
        legs = tuple(int(j) for j in np.flatnonzero(stance[k0]))
        out.append(SupportPhase(k0, k - 1, legs, hull_vertices(feet[k0][list(legs)])))
        k0 = k
    return out


def touchdowns(feet: np.ndarray, stance: np.ndarray) -> list[tuple[int, int, np.ndarray]]:
    """(knot, leg, foothold) of every touch-down (a leg standing after a swing), in stepping
    order (time, then leg)."""
    down = stance[1:] & ~stance[:-1]
    return [(int(k) + 1, int(j), feet[k + 1, j]) for k, j in zip(*np.nonzero(down), strict=True)]


def _draw_phases(ax, traj: ExecutedTrajectory, phases: list[SupportPhase], fill: bool) -> None:
    """The support polygons of ``phases`` (four legs: dotted, unfilled) and the ZMP of each
    phase in its colour; ``fill`` False: outlines only (the whole walk)."""
    for ph in phases:
        four = len(ph.legs) == 4
        if len(ph.hull) >= 3:
            rgb = matplotlib.colors.to_rgb(ph.color)
            ax.add_patch(
                Polygon(
                    ph.hull,
                    closed=True,
                    fc=(*rgb, 0.08) if fill and not four else "none",
                    ec=(*rgb, 1.0 if fill else 0.4),
                    lw=(0.6 if four else 1.1) if fill else 0.5,
                    ls=":" if four else "-",
                    gid="support",
                )
            )
        k_end = min(ph.k1 + 1, traj.n_knots - 1)  # up to the next phase's first knot
        z = traj.zmp[ph.k0 : k_end + 1]
        ax.plot(z[:, 0], z[:, 1], color=ph.color, lw=1.0 if four else 1.8)


def _draw_footholds(ax, traj: ExecutedTrajectory) -> None:
    for j in range(4):  # the start, unnumbered
        ax.plot(*traj.feet[0, j], LEG_MARKERS[j], ms=7, mfc="none", mec=LEG_COLORS[j], mew=1.5)
    for n, (_, j, p) in enumerate(touchdowns(traj.feet, traj.stance), start=1):
        ax.plot(*p, LEG_MARKERS[j], ms=7, mfc="none", mec=LEG_COLORS[j], mew=1.2)
        ax.annotate(
            str(n), p, xytext=(4, 4), textcoords="offset points", fontsize=6, gid=f"step {n}"
        )


def _draw_pushes(ax, traj: ExecutedTrajectory, pushes: list[dict], span: float) -> int:
    """Arrows at the CoM where each push starts, length ∝ |F| (the largest 12 % of ``span``)."""
    fmax = max((float(np.hypot(*p["force"])) for p in pushes), default=0.0)
    for p in pushes:
        f = np.asarray(p["force"], dtype=float)
        k = int(np.clip(np.searchsorted(traj.t, p["start"]), 0, traj.n_knots - 1))
        d = f / fmax * 0.12 * span if fmax > 0 else np.zeros(2)
        c = traj.com[k]
        ax.arrow(*c, *d, width=0.004 * span, color="crimson", length_includes_head=True, gid="push")
        ax.annotate(
            f"{np.hypot(*f):.0f} N, {p['duration']:g} s at {p['start']:g} s",
            c + d,
            xytext=(-8, -14),
            ha="right",
            textcoords="offset points",
            fontsize=7,
            color="crimson",
        )
    return len(pushes)


def _draw_heading(ax, traj: ExecutedTrajectory, span: float) -> bool:
    """Heading arrows along the CoM path (about 1.5 s apart) when the walk turns."""
    yaw = traj.yaw
    if yaw is None or np.ptp(yaw) < TURN_MIN:
        return False
    step = max(1, int(round(1.5 / traj.dt)))
    k = np.arange(0, traj.n_knots, step)
    ax.quiver(
        traj.com[k, 0],
        traj.com[k, 1],
        np.cos(yaw[k]),
        np.sin(yaw[k]),
        angles="xy",
        scale_units="xy",
        scale=1.0 / (0.08 * span),
        width=0.003,
        color="k",
        alpha=0.7,
        gid="heading",
    )
    return True


def zoom_window(traj: ExecutedTrajectory, pushes: list[dict], length: float = 6.0):
    """(t0, t1) of the zoomed panel: two strides of 3 s around the first push (from 2 s
    before it), else from just before the first touch-down."""
    if pushes:
        t0 = min(p["start"] for p in pushes) - 2.0
    else:
        td = touchdowns(traj.feet, traj.stance)
        t0 = traj.t[td[0][0]] - 0.5 if td else traj.t[0]
    t0 = float(np.clip(t0, traj.t[0], max(traj.t[0], traj.t[-1] - length)))
    return t0, t0 + length


def _legend_handles(n_push: int, turns: bool) -> list:
    handles = [Line2D([], [], color="k", lw=1.4, label="CoM")]
    handles += [
        Line2D([], [], color=PHASE_COLORS[j], lw=1.8, label=f"ZMP and support, leg {j + 1} swings")
        for j in range(4)
    ]
    handles.append(Line2D([], [], color=FOUR_STANCE_COLOR, ls=":", label="ZMP and support, 4 legs"))
    for j in range(4):
        label = f"foothold leg {j + 1} {LEG_NAMES[j]}"
        handles.append(
            Line2D([], [], ls="", marker=LEG_MARKERS[j], mfc="none", mec=LEG_COLORS[j], label=label)
        )
    handles.append(Line2D([], [], ls="", marker="$7$", color="k", label="touch-down order"))
    if n_push:
        handles.append(Patch(color="crimson", label="push at the CoM (length ∝ force)"))
    if turns:
        handles.append(Line2D([], [], color="k", marker=">", ls="", label="heading"))
    return handles


def plane_figure(traj: ExecutedTrajectory, pushes: list[dict], title: str = ""):
    """The figure of ``plane.png`` (the caller saves and closes it): the whole walk (support
    outlines) above a zoom on two strides (:func:`zoom_window`, filled polygons as Fig 5)."""
    fig, axes = plt.subplots(2, 1, figsize=PLANE_SIZE, height_ratios=(1.25, 1.0))
    pts = np.concatenate([traj.com, traj.zmp, traj.feet.reshape(-1, 2)])
    span = float(np.ptp(pts, axis=0).max()) or 1.0
    phases = support_phases(traj.feet, traj.stance)
    t0, t1 = zoom_window(traj, pushes)
    zoom = [ph for ph in phases if traj.t[ph.k1] >= t0 and traj.t[ph.k0] < t1]
    n_push, turns = 0, False
    window = (traj.t >= t0) & (traj.t < t1)
    for ax, shown, fill, com in (
        (axes[0], phases, False, traj.com),
        (axes[1], zoom, True, traj.com[window]),
    ):
        _draw_phases(ax, traj, shown, fill)
        _draw_footholds(ax, traj)
        ax.plot(com[:, 0], com[:, 1], "-", color="k", lw=1.4)
        n_push = _draw_pushes(ax, traj, pushes, span)
        turns = _draw_heading(ax, traj, span)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.grid(alpha=0.3)
    box = np.concatenate([ph.hull for ph in zoom] or [pts])
    lo, hi = box.min(0) - 0.08, box.max(0) + 0.08
    axes[0].set_aspect("equal", adjustable="datalim")
    axes[1].set_aspect("equal", adjustable="box")
    axes[1].set_xlim(lo[0], hi[0])
    axes[1].set_ylim(lo[1], hi[1])
    handles = _legend_handles(n_push, turns)
    axes[0].legend(handles=handles, loc="upper left", bbox_to_anchor=(1.01, 1.0), fontsize=8)
    axes[0].set_title(title or "support polygons, ZMP, CoM and footholds")
    axes[1].set_title(f"t = {t0:.1f}-{t1:.1f} s (as the report's Fig 5)", fontsize=10)
    fig.tight_layout()
    return fig


def velocity_figure(traj: ExecutedTrajectory, pushes: list[dict], title: str = ""):
    """The figure of ``velocity.png``: raw, filtered (:data:`FILTER_LABEL`) and reference."""
    t, v = traj.t, traj.com_vel
    fig, axes = plt.subplots(2, 1, figsize=VELOCITY_SIZE, sharex=True)
    vf = lowpass(v, traj.dt)
    for i, (ax, lab) in enumerate(zip(axes, ("x", "y"), strict=True)):
        ax.plot(t, v[:, i], color="0.7", lw=0.8, label="raw (per knot)")
        ax.plot(t, vf[:, i], color="tab:blue", lw=1.5, label=FILTER_LABEL)
        if traj.v_ref is not None:
            ax.plot(t, traj.v_ref[:, i], "--", color="k", lw=1.0, label="reference (world)")
        for p in pushes:
            ax.axvspan(p["start"], p["start"] + p["duration"], color="crimson", alpha=0.3)
        ax.set_ylabel(f"v_{lab} [m/s]")
        ax.grid(alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    if pushes:
        handles.append(Patch(color="crimson", alpha=0.3))
        labels.append("push")
    fig.suptitle(title or "CoM velocity")
    fig.legend(handles, labels, loc="upper center", ncol=len(labels), fontsize=8, frameon=False,
               bbox_to_anchor=(0.5, 0.95))  # fmt: skip
    axes[-1].set_xlabel("t [s]")
    fig.tight_layout(rect=(0, 0, 1, 0.92))
    return fig


def save_figure(fig, path: Path | str, dpi: int = DPI) -> Path:
    """Save ``fig`` to ``path`` at ``dpi`` and close it; return the path."""
    fig.savefig(path, dpi=dpi)
    plt.close(fig)
    return Path(path)


def plot_walk(run_dir: Path | str) -> list[Path]:
    """Write ``plane.png`` and ``velocity.png`` into ``run_dir`` from its ``trajectory.npz``
    and ``summary.json`` (pushes, scenario name); return their paths."""
    run_dir = Path(run_dir)
    traj = read_trajectory(run_dir)
    summ = read_summary(run_dir)
    name = summ.scenario or run_dir.name
    pushes = list(summ.pushes)
    plane = plane_figure(traj, pushes, f"{name}: support polygons, ZMP, CoM, footholds")
    velocity = velocity_figure(traj, pushes, f"{name}: CoM velocity")
    return [
        save_figure(plane, run_dir / "plane.png"),
        save_figure(velocity, run_dir / "velocity.png"),
    ]
