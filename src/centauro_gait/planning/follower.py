"""Path following: waypoints (world frame) to velocity commands [vx, vy, wz] (heading frame).

A scenario may give ``[[waypoint]]`` tables (``x``, ``y``, optional ``yaw``) instead of segments.
At every MPC iteration :meth:`PathFollower.command` looks at the CoM position p and the heading ψ
and aims at the current waypoint w:

* the linear velocity points from p to w, with speed min(``speed``, ``k_pos`` d) on the way to
  the last waypoint (d = ‖w - p‖; it slows down to stop there) and ``speed`` before, scaled by
  max(0, cos e_ψ) while the heading error e_ψ is large (turn first, then walk); it is given in
  the heading frame, R(ψ)ᵀ (w - p)/d · speed;
* the heading faces the direction of travel while d > ``face_radius``; within it, and at a
  waypoint with ``yaw``, it turns to that yaw; the yaw rate is ``k_yaw`` e_ψ clipped to ±``wz_max``;
* a waypoint counts as reached when d ≤ ``reach_tolerance`` (and, if it has a yaw, the heading
  is within ``yaw_tolerance``); the follower then aims at the next one, and after the last it
  commands zero and reports :attr:`PathFollower.done`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..exceptions import ScenarioError
from .heading import rotation, wrap_angle


@dataclass(frozen=True)
class Waypoint:
    """One waypoint of a path.

    Attributes:
        x, y: Position of the CoM to reach (m, world frame).
        yaw: Heading to reach there (rad, world frame), or ``None``: any heading.
    """

    x: float
    y: float
    yaw: float | None = None


@dataclass(frozen=True)
class FollowerParams:
    """Gains and limits of :class:`PathFollower`.

    Attributes:
        speed: Cruise speed (m/s) along the path.
        k_pos: Position gain (1/s) of the approach to the last waypoint.
        k_yaw: Heading gain (1/s).
        wz_max: Largest commanded yaw rate (rad/s).
        reach_tolerance: Distance (m) at which a waypoint counts as reached.
        yaw_tolerance: Heading error (rad) at which a waypoint's yaw counts as reached.
        face_radius: Within this distance (m) of a waypoint the heading is no longer turned
            toward it (the direction to a point nearly reached is ill-defined).
    """

    speed: float = 0.1
    k_pos: float = 0.5
    k_yaw: float = 0.8
    wz_max: float = 0.1
    reach_tolerance: float = 0.03
    yaw_tolerance: float = 0.05
    face_radius: float = 0.15

    def __post_init__(self) -> None:
        for name in ("speed", "k_pos", "k_yaw", "wz_max", "reach_tolerance", "yaw_tolerance"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise ScenarioError(f"[follower] {name} must be a number > 0, got {value!r}")
        if not (math.isfinite(self.face_radius) and self.face_radius >= 0):
            raise ScenarioError(f"[follower] face_radius must be ≥ 0, got {self.face_radius!r}")


class PathFollower:
    """Turns a list of waypoints into velocity commands (module docstring).

    Args:
        waypoints: The path, at least one waypoint.
        params: Gains and limits.
    """

    def __init__(self, waypoints: list[Waypoint] | tuple[Waypoint, ...], params=None):
        if not waypoints:
            raise ScenarioError("a path needs at least one [[waypoint]]")
        self.waypoints = tuple(waypoints)
        self.params = params if params is not None else FollowerParams()
        #: Index of the waypoint aimed at.
        self.index = 0
        #: Time (s) each waypoint was reached (NaN: not yet).
        self.reached_at = np.full(len(self.waypoints), np.nan)

    @property
    def done(self) -> bool:
        """The last waypoint is reached."""
        return self.index >= len(self.waypoints)

    def _reached(self, w: Waypoint, d: float, psi: float) -> bool:
        if d > self.params.reach_tolerance:
            return False
        return w.yaw is None or abs(float(wrap_angle(w.yaw - psi))) <= self.params.yaw_tolerance

    def command(self, t: float, com: np.ndarray, psi: float) -> np.ndarray:
        """[vx (m/s), vy (m/s), wz (rad/s)] in the heading frame for CoM ``com`` (2,) and ψ."""
        p = self.params
        while not self.done:
            w = self.waypoints[self.index]
            e = np.array([w.x, w.y]) - np.asarray(com, dtype=float)
            d = float(np.hypot(*e))
            if not self._reached(w, d, psi):
                break
            self.reached_at[self.index] = t
            self.index += 1
        if self.done:
            return np.zeros(3)
        last = self.index == len(self.waypoints) - 1
        if d > p.face_radius:
            psi_des = math.atan2(e[1], e[0])
        else:
            psi_des = psi if w.yaw is None else w.yaw
        err = float(wrap_angle(psi_des - psi))
        speed = min(p.speed, p.k_pos * d) if last else p.speed
        if d <= p.reach_tolerance:
            speed = 0.0  # only the yaw is left to reach
        speed *= max(0.0, math.cos(err)) if d > p.face_radius else 1.0
        v_world = speed * e / d if d > 0 else np.zeros(2)
        v_body = rotation(psi).T @ v_world
        wz = min(max(p.k_yaw * err, -p.wz_max), p.wz_max)
        return np.array([v_body[0], v_body[1], wz])
