"""Heading plan over the horizon, planned before the footstep QP (after Herdt et al. 2010).

The biped pattern generators the report extends turn while keeping the QP linear: the heading
over the horizon is planned first, from the yaw-rate reference, and the QP of
:mod:`centauro_gait.planning.qp` then uses the predicted headings ψ_k as data, so every rotated
term stays linear in the CoM jerks and the footholds.

Here the plan is a closed form: the yaw rate r follows the commanded rate w_z (clipped to
±``wz_max``) with its change limited to ±``wz_acc_max`` Δt per knot, and the heading integrates it
exactly for a rate that is linear within each interval::

    r_{k+1} = r_k + clip(clip(w_z, ±wz_max) - r_k, ±wz_acc_max Δt)
    ψ_{k+1} = ψ_k + Δt (r_k + r_{k+1}) / 2

With w_z = 0 and r_0 = 0 the heading stays ψ_0 and every rotation is the identity: a straight
walk gives the same QP as without a heading.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..exceptions import ParameterError


def rotation(psi: float | np.ndarray) -> np.ndarray:
    """R(ψ) (2, 2), or (..., 2, 2) for an array of headings (rad, counter-clockwise)."""
    c, s = np.cos(psi), np.sin(psi)
    return np.stack([np.stack([c, -s], -1), np.stack([s, c], -1)], -2)


def wrap_angle(a: float | np.ndarray) -> float | np.ndarray:
    """``a`` (rad) wrapped to [-π, π)."""
    return (np.asarray(a) + math.pi) % (2 * math.pi) - math.pi


@dataclass(frozen=True)
class HeadingState:
    """Planned heading at the current knot.

    Attributes:
        psi: Heading ψ (rad, world frame, counter-clockwise from +x), not wrapped.
        rate: Yaw rate ψ̇ (rad/s).
    """

    psi: float = 0.0
    rate: float = 0.0


@dataclass(frozen=True)
class HeadingPlan:
    """Headings of the knots 0..M of one horizon.

    Attributes:
        psi: (M+1,) heading ψ_k (rad, world frame).
        rate: (M+1,) yaw rate ψ̇_k (rad/s).
    """

    psi: np.ndarray
    rate: np.ndarray

    @property
    def rotations(self) -> np.ndarray:
        """(M+1, 2, 2) R(ψ_k): heading frame → world frame."""
        return rotation(self.psi)

    @property
    def straight(self) -> bool:
        """Every knot has the same heading (no rotation changes within the horizon)."""
        return bool(np.all(self.psi == self.psi[0]))

    def to_world(self, v_body: np.ndarray) -> np.ndarray:
        """(M+1, 2) world-frame velocities R(ψ_k) v of a heading-frame velocity ``v`` (m/s)."""
        return self.rotations @ np.asarray(v_body, dtype=float)

    @property
    def turning(self) -> bool:
        """The heading changes within the horizon or after it (a yaw rate is planned)."""
        return bool(self.rate.any()) or bool((self.psi != self.psi[0]).any())

    def relative(self, tau: np.ndarray, dt: float) -> np.ndarray:
        """δψ(τ) = ψ(t_0 + τ) - ψ_0 (rad) at times ``tau`` (s) after knot 0: linear between the
        knots (spacing ``dt``), extrapolated at the last knot's rate beyond the horizon and held
        at ψ_0 before knot 0 (a foothold's past is not re-planned)."""
        tau = np.asarray(tau, dtype=float)
        grid = dt * np.arange(len(self.psi))
        inside = np.interp(tau, grid, self.psi)
        beyond = self.psi[-1] + self.rate[-1] * (tau - grid[-1])
        out = np.where(tau > grid[-1], beyond, inside) - self.psi[0]
        return np.where(np.isfinite(tau), np.where(tau < 0.0, 0.0, out), 0.0)

    def next_state(self) -> HeadingState:
        """The state of knot 1: where the heading is when the next iteration starts."""
        return HeadingState(psi=float(self.psi[1]), rate=float(self.rate[1]))


def plan_heading(
    state: HeadingState,
    wz: float,
    M: int,
    dt: float,
    wz_max: float,
    wz_acc_max: float,
    walking: np.ndarray | None = None,
) -> HeadingPlan:
    """The heading plan of one horizon (module docstring) from ``state`` and the command ``wz``.

    Args:
        state: Heading and yaw rate at knot 0.
        wz: Commanded yaw rate (rad/s, counter-clockwise positive).
        M: Number of knots after knot 0.
        dt: Knot spacing Δt (s).
        wz_max: Largest yaw rate (rad/s), > 0.
        wz_acc_max: Largest yaw acceleration (rad/s²), > 0.
        walking: (M+1,) bool, the knots whose interval [t_k, t_k+1) lies in a walking slot of
            the gait (``GaitPhase.walking``); elsewhere (rest, preparation) the target rate is 0:
            the body turns only while the feet step, which re-place them in the new heading.
    """
    for name, value in (("wz_max", wz_max), ("wz_acc_max", wz_acc_max), ("dt", dt)):
        if not (math.isfinite(value) and value > 0):
            raise ParameterError(f"{name} must be a finite number > 0, got {value!r}")
    if not math.isfinite(wz):
        raise ParameterError(f"the yaw-rate command wz must be finite, got {wz!r}")
    target = min(max(float(wz), -wz_max), wz_max)
    r, ps = float(state.rate), float(state.psi)
    if r == 0.0 and target == 0.0:  # no turn: the loop below would give exactly this
        psi = np.full(M + 1, ps + 0.0)
        psi[0] = ps
        rate = np.zeros(M + 1)
        rate[0] = r  # a rate of -0.0 stays -0.0 (bit for bit the loop's plan)
        return HeadingPlan(psi=psi, rate=rate)
    step = wz_acc_max * dt
    half = 0.5 * dt
    if walking is None:
        goal = [target] * M
    else:
        goal = [target if w else 0.0 for w in np.asarray(walking, dtype=bool)[:M].tolist()]
    rate, psi = [r], [ps]
    for g in goal:  # M ≤ a few hundred: a loop of Python floats is cheaper than numpy's
        r1 = r + min(max(g - r, -step), step)
        ps = ps + half * (r + r1)
        r = r1
        rate.append(r)
        psi.append(ps)
    return HeadingPlan(psi=np.array(psi), rate=np.array(rate))
