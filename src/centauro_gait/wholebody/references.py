"""Task references for the IK at a fixed rate (1 kHz) from an executed trajectory.

CoM (exact, not resampled). Within interval k, τ = t - t_k ∈ [0, Δt):

    c(τ)  = c_k + ċ_k τ + (c̈_k + a_push,k) τ²/2 + u_k τ³/6
    ċ(τ)  = ċ_k + (c̈_k + a_push,k) τ + u_k τ²/2

and the CoM height is the constant h of the cart-table model.

Feet. A stance foot stays at the planar foothold of the first row of its stance run, on
the ground z = 0. A swing (run of ``False`` rows a..b-1) goes from the lift-off point p_0
(``feet`` at row a-1, the last stance row; row a if the file starts in swing) at
t_0 = t_a to the landing point p_1 (``feet`` at row b, the first stance row) at t_1 = t_b.
With s = (t - t_0)/(t_1 - t_0):

    xy(s) = p_0 + (p_1 - p_0) σ(s),   σ(s) = 10 s³ - 15 s⁴ + 6 s⁵   (minimum-jerk quintic)
    z(s)  = H · 64 s³ (1 - s)³                                          (peak H at s = ½)

Both have zero velocity and zero acceleration at lift-off and touchdown. A swing still
open at the end of the file lands at t_0 + (1-β)T on the last ``feet`` row, or at the end of
the file if that is later: a swing landing just at the end holds its landing point at the
last sample (not the lift-off point its run of rows started from).

Heading (issue 18, walks whose ``yaw`` is not all 0): ψ(t) linear between the knots' planned
headings ψ_k (``trajectory.npz`` ``yaw``; the plan's rate is linear within an interval, its
heading within Δt² ψ̈_max / 8 of the chord), over the last interval at the rate of the one
before it (holding the heading there stopped a 0.1 rad/s turn within 1 ms: 386 rad/s² at the
joints); its rate the slope of the interval (feed-forward of the IK's heading task).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..exceptions import ParameterError
from ..runs.trajectory import ExecutedTrajectory


@dataclass(frozen=True)
class SwingSegment:
    """One swing of leg ``leg`` (report index) from ``p0`` at ``t0`` to ``p1`` at ``t1``."""

    leg: int
    t0: float
    t1: float
    p0: np.ndarray
    p1: np.ndarray


@dataclass(frozen=True)
class References:
    """Sampled task references (N samples).

    Attributes:
        t: (N,) sample times (s).
        com, com_vel: (N, 3) CoM position and velocity references (world).
        feet, feet_vel: (N, 4, 3) contact-point references (world, report order).
        stance: (N, 4) bool, True where the foot must not move.
        swings: the swing segments the feet references were built from.
        lift_height: swing apex height H (m).
        yaw, yaw_rate: (N,) base heading (rad, world) and its rate (rad/s), or None: the walk
            does not turn (no ``yaw``, or all 0) and the IK has no heading task.
    """

    t: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    feet: np.ndarray
    feet_vel: np.ndarray
    stance: np.ndarray
    swings: tuple[SwingSegment, ...]
    lift_height: float
    yaw: np.ndarray | None = None
    yaw_rate: np.ndarray | None = None

    @property
    def n(self) -> int:
        return int(self.t.shape[0])


def sample_times(traj: ExecutedTrajectory, rate: float, t_max: float | None = None) -> np.ndarray:
    """t_0 + i/rate for i = 0..N-1 up to the end of the last interval t_{K-1} + Δt (inclusive)."""
    if not (np.isfinite(rate) and rate > 0):
        raise ParameterError(f"rate must be a finite number > 0 (Hz), got {rate!r}")
    t_end = traj.t_end if t_max is None else min(traj.t_end, float(traj.t[0]) + float(t_max))
    n = int(np.floor((t_end - traj.t[0]) * rate + 1e-9)) + 1
    return traj.t[0] + np.arange(n) / rate


def interval_index(traj: ExecutedTrajectory, t: np.ndarray) -> np.ndarray:
    """Index k of the interval [t_k, t_k + Δt) holding each time (the last one is closed)."""
    k = np.searchsorted(traj.t, np.asarray(t) + 1e-9, side="right") - 1
    return np.clip(k, 0, traj.n_knots - 1)


def com_reference(
    traj: ExecutedTrajectory, t: np.ndarray, h: float
) -> tuple[np.ndarray, np.ndarray]:
    """Exact piecewise-cubic CoM position and velocity (N, 3) at times ``t`` (z = h)."""
    t = np.asarray(t, dtype=float)
    k = interval_index(traj, t)
    tau = (t - traj.t[k])[:, None]
    acc = traj.com_acc[k] + traj.push_acc[k]
    jerk = traj.jerk[k]
    pos = traj.com[k] + traj.com_vel[k] * tau + acc * tau**2 / 2 + jerk * tau**3 / 6
    vel = traj.com_vel[k] + acc * tau + jerk * tau**2 / 2
    n = t.shape[0]
    return (np.column_stack([pos, np.full(n, float(h))]), np.column_stack([vel, np.zeros(n)]))


def swing_segments(traj: ExecutedTrajectory, swing_time: float) -> tuple[SwingSegment, ...]:
    """All swings in the file: runs of ``False`` stance rows, per leg."""
    segs: list[SwingSegment] = []
    K = traj.n_knots
    for leg in range(4):
        st = traj.stance[:, leg]
        k = 0
        while k < K:
            if st[k]:
                k += 1
                continue
            a = k
            while k < K and not st[k]:
                k += 1
            b = k  # first stance row after the run (K if none)
            p0 = traj.feet[a - 1 if a > 0 else a, leg]
            t0 = float(traj.t[a])
            if b < K:
                t1, p1 = float(traj.t[b]), traj.feet[b, leg]
            else:
                t1 = max(t0 + swing_time, traj.t_end)
                p1 = traj.feet[K - 1, leg]
            segs.append(SwingSegment(leg, t0, t1, p0.copy(), p1.copy()))
    return tuple(segs)


def swing_profile(s: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """σ(s), σ'(s) of the quintic and the bump b(s) = 64 s³(1-s)³, b'(s), for s ∈ [0, 1]."""
    s = np.clip(s, 0.0, 1.0)
    sig = s**3 * (10 - 15 * s + 6 * s**2)
    dsig = 30 * s**2 * (1 - s) ** 2
    bump = 64 * s**3 * (1 - s) ** 3
    dbump = 192 * s**2 * (1 - s) ** 2 * (1 - 2 * s)
    return sig, dsig, bump, dbump


def feet_reference(
    traj: ExecutedTrajectory, t: np.ndarray, lift_height: float, swing_time: float
) -> tuple[np.ndarray, np.ndarray, np.ndarray, tuple[SwingSegment, ...]]:
    """Feet position and velocity (N, 4, 3), stance flags (N, 4) and the swing segments."""
    if not (np.isfinite(lift_height) and 0.0 <= lift_height <= 0.4):
        raise ParameterError(f"lift_height must be in [0, 0.4] m, got {lift_height!r}")
    t = np.asarray(t, dtype=float)
    n = t.shape[0]
    k = interval_index(traj, t)
    # stance feet: foothold of the first row of the stance run holding row k
    K = traj.n_knots
    hold = np.empty((K, 4, 2))
    for leg in range(4):
        start = 0
        for r in range(K):
            if r == 0 or traj.stance[r, leg] != traj.stance[r - 1, leg]:
                start = r
            hold[r, leg] = traj.feet[start, leg]
    pos = np.zeros((n, 4, 3))
    vel = np.zeros((n, 4, 3))
    pos[:, :, :2] = hold[k]
    stance = np.ones((n, 4), dtype=bool)
    segs = swing_segments(traj, swing_time)
    t_end = traj.t_end
    for seg in segs:
        mask = (t >= seg.t0 - 1e-9) & (t < seg.t1 - 1e-9)
        if seg.t1 <= t_end + 1e-9 and not traj.stance[-1, seg.leg]:
            # a swing that lands at the file's end (no stance row after it): its last sample
            # is the landing point, not the lift-off point its stance run started from
            mask |= (t >= seg.t0 - 1e-9) & (t <= seg.t1 + 1e-9)
        if not np.any(mask):
            continue
        T = seg.t1 - seg.t0
        s = (t[mask] - seg.t0) / T
        sig, dsig, bump, dbump = swing_profile(s)
        d = seg.p1 - seg.p0
        pos[mask, seg.leg, :2] = seg.p0 + np.outer(sig, d)
        vel[mask, seg.leg, :2] = np.outer(dsig / T, d)
        pos[mask, seg.leg, 2] = lift_height * bump
        vel[mask, seg.leg, 2] = lift_height * dbump / T
        stance[mask, seg.leg] = False
    return pos, vel, stance, segs


def yaw_reference(
    traj: ExecutedTrajectory, t: np.ndarray
) -> tuple[np.ndarray | None, np.ndarray | None]:
    """Heading (N,) and rate (N,) at times ``t`` (module docstring), or (None, None) when the
    trajectory has no heading or a zero one."""
    if traj.yaw is None or not np.any(traj.yaw != 0.0):
        return None, None
    t = np.asarray(t, dtype=float)
    psi = np.asarray(traj.yaw, dtype=float)
    slope = np.zeros(traj.n_knots)
    if traj.n_knots > 1:
        slope[:-1] = np.diff(psi) / np.diff(traj.t)
        slope[-1] = slope[-2]  # the last interval turns on at the rate that led to it
    k = interval_index(traj, t)
    return psi[k] + slope[k] * (t - traj.t[k]), slope[k]


def build_references(
    traj: ExecutedTrajectory,
    h: float,
    swing_time: float,
    rate: float = 1000.0,
    lift_height: float = 0.1,
    t_max: float | None = None,
) -> References:
    """All IK references sampled at ``rate`` Hz over the executed trajectory.

    Args:
        traj: Executed trajectory.
        h: CoM height (m).
        swing_time: Planned swing duration (1-β)T (s), used only for a swing open at the end.
        rate: Sampling rate (Hz), 1000 for the 1 kHz IK.
        lift_height: Swing apex height H (m), in [0, 0.4].
        t_max: Optional duration limit (s) from t_0.
    """
    if not (np.isfinite(h) and h > 0):
        raise ParameterError(f"h must be > 0 (m), got {h!r}")
    t = sample_times(traj, rate, t_max)
    com, com_vel = com_reference(traj, t, h)
    feet, feet_vel, stance, segs = feet_reference(traj, t, lift_height, swing_time)
    yaw, yaw_rate = yaw_reference(traj, t)
    return References(
        t=t,
        com=com,
        com_vel=com_vel,
        feet=feet,
        feet_vel=feet_vel,
        stance=stance,
        swings=segs,
        lift_height=float(lift_height),
        yaw=yaw,
        yaw_rate=yaw_rate,
    )
