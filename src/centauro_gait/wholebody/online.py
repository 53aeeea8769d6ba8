"""Task references built online from the latest MPC plan (the closed loop of
:mod:`centauro_gait.physics.closed_loop`): CoM, feet, stance and load shares at every 1 kHz tick.

Unlike :mod:`.references`, which samples a whole executed trajectory after the walk, the
references here only know the plans made so far. Every Δt the MPC re-plans from the measured
state (D2.6 Section 5: the planner runs as a non-real-time node, the IK at 1 kHz) and
:meth:`OnlineReferences.new_plan` takes the new plan; :meth:`OnlineReferences.at` evaluates the
references at a tick. They are C² in time (positions, velocities and accelerations continuous),
so the IK's joint velocities stay continuous across re-plans:

* **CoM** (xy; z = h): inside [t_k, t_k + Δt) the plan's first interval, the jerk-input
  cart-table motion of eqs (4)-(5), ``c(τ) = c₀ + ċ₀ τ + c̈₀ τ²/2 + u₀ τ³/6`` with (c₀, ċ₀, c̈₀)
  the measured state the plan starts from; plus a blend δ(τ), the quintic from the jump
  (old reference − new plan) in position, velocity and acceleration at τ = 0 to zero at
  τ = ``blend`` (zero velocity and acceleration there). Without it the reference would jump by
  the CoM tracking error at every re-plan.
* **Feet**: a stance foot stands on its foothold, z = 0. A swing starts when the plan says the
  leg swings (:meth:`GaitPhase.swing_at`), from its foothold at the plan's lift-off time t₀ to
  the plan's next foothold at the touchdown time t₁: xy a quintic with zero velocity and
  acceleration at both ends (the minimum-jerk σ of :mod:`.references`), z = H · 64 s³(1 − s)³.
  When a later plan moves the landing point (footstep adaptation after a push) and at least
  ``min_retarget`` s of the swing remain, the xy quintic is re-planned from the reference's
  current position, velocity and acceleration to the new point at the same t₁. The touchdown
  time of a started swing does not change (the crawl schedule of the first pass does not
  depend on the measured state).
* **Heading** (issue 18; plans with a ``yaw``): inside [t_k, t_k + Δt) the heading plan of
  :mod:`centauro_gait.planning.heading` itself, whose rate is linear within an interval:
  ψ(τ) = ψ₀ + r₀ τ + (r₁ − r₀) τ²/(2Δt), ψ̇ = r₀ + (r₁ − r₀) τ/Δt, with ψ₀ = ``plan.yaw[0]``
  and r₀, r₁ the planned rates at the plan's knots 0 and 1. The heading is planned open loop
  (from the command, never from the measured yaw), so ψ₀ of a plan is ψ(Δt) of the one before
  and ψ, ψ̇ are continuous across re-plans. A plan without a heading leaves ψ = ψ̇ = 0.
* **Load shares** λ ∈ [0, 1] of the balance controller (as
  :func:`centauro_gait.physics.motion.load_weights`): 0 in swing, rising over ``load_ramp`` s
  after a touchdown and falling to 0 at the next lift-off the latest plan schedules.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..planning.params import Params
from ..planning.plan import Plan


def quintic(x0, v0, a0, x1, v1, a1, T: float) -> np.ndarray:
    """(6, ...) coefficients c of x(τ) = Σ c_n τⁿ from (x0, v0, a0) at 0 to (x1, v1, a1) at T."""
    x0, v0, a0, x1, v1, a1 = (np.asarray(a, dtype=float) for a in (x0, v0, a0, x1, v1, a1))
    d = x1 - x0
    c3 = (20 * d - (8 * v1 + 12 * v0) * T - (3 * a0 - a1) * T**2) / (2 * T**3)
    c4 = (-30 * d + (14 * v1 + 16 * v0) * T + (3 * a0 - 2 * a1) * T**2) / (2 * T**4)
    c5 = (12 * d - 6 * (v1 + v0) * T - (a0 - a1) * T**2) / (2 * T**5)
    return np.stack([x0, v0, a0 / 2, c3, c4, c5])


def poly_eval(c: np.ndarray, tau: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Position, velocity, acceleration of the polynomial ``c`` (n, ...) at τ."""
    out = _poly3(c, tau)
    return out[0], out[1], out[2]


def _poly3(c: np.ndarray, tau: float) -> np.ndarray:
    """(3, ...) rows of :func:`poly_eval`: one product of the (3, n) matrix of τᵏ and its
    derivatives with ``c`` (the 1 kHz loop evaluates a few such polynomials per tick)."""
    n = c.shape[0]
    W = np.zeros((3, n))
    t = 1.0
    for k in range(n):  # W[0, k] = τᵏ, W[1, k + 1] = (k + 1) τᵏ, W[2, k + 2] = (k + 2)(k + 1) τᵏ
        W[0, k] = t
        if k + 1 < n:
            W[1, k + 1] = (k + 1) * t
        if k + 2 < n:
            W[2, k + 2] = (k + 2) * (k + 1) * t
        t *= tau
    return (W @ c.reshape(n, -1)).reshape((3, *c.shape[1:]))


@dataclass
class OnlineSwing:
    """A started swing of one leg: xy quintic ``cxy`` from ``ts`` to ``t_end``, z bump over
    [t0, t_end] of apex ``height`` (m; times in s); the leg stands again at ``t1`` (= ``t_end``
    unless a plan made from measured contacts extends the swing: a late touchdown, during
    which the foot is held at the landing point on the ground). ``slot``: the gait slot of the
    swing (None: unknown)."""

    leg: int
    t0: float
    t1: float
    ts: float
    cxy: np.ndarray
    target: np.ndarray
    height: float
    slot: int | None = None
    t_end: float | None = None

    def __post_init__(self) -> None:
        if self.t_end is None:
            self.t_end = self.t1

    def at(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Position, velocity, acceleration (3,) at t ∈ [t0, t1]."""
        tau = min(max(t, self.ts), self.t_end) - self.ts
        pxy, vxy, axy = poly_eval(self.cxy, tau)
        T = self.t_end - self.t0
        s = min(max((t - self.t0) / T, 0.0), 1.0)
        H = self.height
        z = H * 64 * s**3 * (1 - s) ** 3
        dz = H * 192 * s**2 * (1 - s) ** 2 * (1 - 2 * s) / T
        ddz = H * 384 * s * (1 - s) * (5 * s * s - 5 * s + 1) / T**2  # d²/dt² of 64 s³(1-s)³
        if t > self.t_end:  # a late touchdown: search the ground downwards (SEARCH_SPEED)
            z, dz = -SEARCH_SPEED * min(t - self.t_end, SEARCH_TIME), -SEARCH_SPEED
            if t - self.t_end >= SEARCH_TIME:
                dz = 0.0
        out = np.empty((3, 3))
        out[:, :2] = pxy, vxy, axy
        out[:, 2] = z, dz, ddz
        return out[0], out[1], out[2]


#: A swing extended by a late touchdown moves its foot reference down at this speed (m/s) ...
SEARCH_SPEED = 0.1
#: ... for at most this long (s): 2 cm below the floor.
SEARCH_TIME = 0.2


@dataclass
class RefSample:
    """References at one tick (world frame, report leg order; m, m/s, m/s²).

    Attributes:
        com, dcom, ddcom: (3,) CoM position, velocity, acceleration (blended: C² in time).
        plan_com: (3, 3) position, velocity, acceleration of the running plan itself (rows; not
            blended: it jumps to the measured state at every re-plan).
        feet, dfeet, ddfeet: (4, 3) contact points and their derivatives.
        stance: (4,) bool, the leg stands (its foot must not move).
        load: (4,) load share λ of the balance controller.
        ticks_in_stance: (4,) ticks since the leg's touchdown (−1 in swing).
        yaw, dyaw: planned base heading (rad, world) and its rate (rad/s) (0 without a
            heading plan).
    """

    com: np.ndarray
    dcom: np.ndarray
    ddcom: np.ndarray
    plan_com: np.ndarray
    feet: np.ndarray
    dfeet: np.ndarray
    ddfeet: np.ndarray
    stance: np.ndarray
    load: np.ndarray
    ticks_in_stance: np.ndarray
    yaw: float = 0.0
    dyaw: float = 0.0


@dataclass
class OnlineReferences:
    """The references of the module doc, built from the plans made so far.

    Args:
        params: Planner parameters (``h``, ``dt``).
        feet: (4, 2) initial footholds (m).
        com: (2,) initial planar CoM (m).
        tick: Control period δt (s).
        lift_height: Swing apex H (m).
        load_ramp: Load share ramp (s) of the balance controller.
        blend: Duration (s) of the CoM blend after a re-plan (default: Δt).
        min_retarget: A swing is re-aimed at a moved landing point only while at least this
            much of it remains (s); below one MPC period, so that the landing point of the last
            plan before a touchdown (the foothold the planner freezes) is the one reached.
    """

    params: Params
    feet: np.ndarray
    com: np.ndarray
    tick: float = 0.001
    lift_height: float = 0.1
    load_ramp: float = 0.1
    blend: float | None = None
    min_retarget: float = 0.04
    swings: list[OnlineSwing | None] = field(default_factory=lambda: [None] * 4)
    #: (leg, t0, t1, landing point of the swing) of every finished swing.
    landed: list[tuple[int, float, float, np.ndarray]] = field(default_factory=list)

    def __post_init__(self) -> None:
        self.footholds = np.asarray(self.feet, dtype=float).copy()
        c0 = np.asarray(self.com, dtype=float)
        self._t_plan = 0.0
        self._cpoly = np.stack([c0, np.zeros(2), np.zeros(2), np.zeros(2)])  # cubic of the plan
        self._blend = np.zeros((6, 2))
        self._T_blend = self.blend if self.blend is not None else self.params.dt
        self._plan: Plan | None = None
        self._td_tick = np.full(4, -(10**9), dtype=np.int64)  # touchdown tick (start: long ago)
        self._ypoly = np.zeros(3)  # heading ψ(τ) = Σ c_n τⁿ of the running plan (module doc)
        self._done: set = set()  # (leg, slot) of the finished swings
        self._lifts: tuple = (None, [[] for _ in range(4)])  # (plan, lift-offs per leg)

    # ----------------------------------------------------------------------------- CoM
    def _com_xy(self, t: float, blended: bool = True) -> tuple[np.ndarray, ...]:
        tau = t - self._t_plan
        p, v, a = poly_eval(self._cpoly, tau)
        if blended and tau < self._T_blend:
            bp, bv, ba = poly_eval(self._blend, tau)
            p, v, a = p + bp, v + bv, a + ba
        return p, v, a

    def com_acc_planned(self, t: float) -> np.ndarray:
        """(2,) planar CoM acceleration of the reference at t (s) (the running plan's)."""
        return self._com_xy(t, blended=False)[2]

    def com_vel_planned(self, t: float) -> np.ndarray:
        """(2,) planar CoM velocity of the running plan at t (s)."""
        return self._com_xy(t, blended=False)[1]

    def heading(self, t: float) -> tuple[float, float]:
        """Planned heading ψ (rad, world) and its rate ψ̇ (rad/s) at t (s) (module doc)."""
        tau = t - self._t_plan
        c = self._ypoly
        return float(c[0] + tau * (c[1] + tau * c[2])), float(c[1] + 2.0 * tau * c[2])

    def new_plan(self, t: float, plan: Plan, yaw_rates: tuple[float, float] | None = None) -> None:
        """Take the plan made at time t (s) from the measured state (knot 0 of ``plan``).

        ``yaw_rates``: the planned yaw rates (r₀, r₁) (rad/s) at the plan's knots 0 and 1 (the
        MPC's heading state before and after the step); None: r₀ is the reference's rate at
        t and r₁ = 2 (ψ₁ − ψ₀)/Δt − r₀ (the trapezoid of :mod:`~centauro_gait.planning.heading`).
        Ignored for a plan without a ``yaw``.
        """
        if plan.yaw is not None:
            psi0, psi1 = float(plan.yaw[0]), float(plan.yaw[1])
            dt = self.params.dt
            if yaw_rates is None:
                r0 = self.heading(t)[1]
                r1 = 2.0 * (psi1 - psi0) / dt - r0
            else:
                r0, r1 = (float(r) for r in yaw_rates)
            self._ypoly = np.array([psi0, r0, (r1 - r0) / (2.0 * dt)])
        old = self._com_xy(t)
        c0, v0, a0, u0 = plan.com[0], plan.com_vel[0], plan.com_acc[0], plan.jerk[0]
        self._cpoly = np.stack([c0, v0, a0 / 2, u0 / 6])
        self._t_plan = t
        z = np.zeros(2)
        self._blend = quintic(old[0] - c0, old[1] - v0, old[2] - a0, z, z, z, self._T_blend)
        self._plan = plan
        for j, sw in enumerate(self.swings):  # footstep adaptation of a started swing
            if sw is None:
                continue
            if self._follow_timing(j, sw, plan, t):
                continue
            target = plan.footholds[j, 1]
            if np.allclose(target, sw.target) or sw.t_end - t < self.min_retarget:
                continue
            p, v, a = sw.at(t)
            z2 = np.zeros(2)
            sw.cxy = quintic(p[:2], v[:2], a[:2], target, z2, z2, sw.t_end - t)
            sw.ts, sw.target = t, target.copy()

    def _follow_timing(self, j: int, sw: OnlineSwing, plan: Plan, t: float) -> bool:
        """A plan made from measured contacts (:mod:`centauro_gait.planning.realtime`) may
        time a started swing (the same gait slot) otherwise: landed already (an early
        touchdown: the swing ends now, the foot stands where the plan froze it) or later (a
        late touchdown: the leg stands at the plan's new touchdown). True if the swing ended."""
        s = next((x for x in plan.phase.swings if x.leg == j and x.slot == sw.slot), None)
        if s is None or sw.slot is None:
            return False
        if s.touchdown <= t + 1e-9 < sw.t1:  # landed early
            self.footholds[j] = plan.footholds[j, 0]
            self._end_swing(j, sw, self.footholds[j], int(round(t / self.tick)))
            return True
        if s.touchdown > sw.t1 + 1e-9:  # late: stands at the new touchdown
            sw.t1 = float(s.touchdown)
        return False

    def _end_swing(self, j: int, sw: OnlineSwing, foothold: np.ndarray, i: int) -> None:
        self.landed.append((j, sw.t0, sw.t1, np.array(foothold, dtype=float).copy()))
        self._done.add((j, sw.slot))
        self.swings[j] = None
        self._td_tick[j] = i

    # --------------------------------------------------------------------------- ticks
    def at(self, i: int) -> RefSample:
        """References at tick i (t = i δt); starts and ends swings as the latest plan says.

        Call once per tick, in order (a swing's start and end are events of the tick).
        """
        t = i * self.tick
        h = self.params.h
        tau = t - self._t_plan
        plan = np.zeros((3, 3))  # the running plan (rows: position, velocity, acceleration)
        plan[:, :2] = _poly3(self._cpoly, tau)
        plan[0, 2] = h
        com = np.zeros((3, 3))  # blended (:meth:`_com_xy`)
        com[:, :2] = plan[:, :2] + _poly3(self._blend, tau) if tau < self._T_blend else plan[:, :2]
        com[0, 2] = h
        feet = np.zeros((4, 3))
        dfeet = np.zeros((4, 3))
        ddfeet = np.zeros((4, 3))
        stance = np.ones(4, dtype=bool)
        for j in range(4):
            self._update_swing(j, i, t)
            sw = self.swings[j]
            if sw is None:
                feet[j, :2] = self.footholds[j]
                continue
            stance[j] = False
            feet[j], dfeet[j], ddfeet[j] = sw.at(t)
        since = np.where(stance, i - self._td_tick, -1)
        yaw, dyaw = self.heading(t)
        return RefSample(
            com=com[0],
            dcom=com[1],
            ddcom=com[2],
            plan_com=plan,
            feet=feet,
            dfeet=dfeet,
            ddfeet=ddfeet,
            stance=stance,
            load=self._load(i, stance),
            ticks_in_stance=since,
            yaw=yaw,
            dyaw=dyaw,
        )

    def _update_swing(self, j: int, i: int, t: float) -> None:
        """End the swing of leg j at its touchdown; start one where the plan has it swing."""
        eps = 1e-9
        sw = self.swings[j]
        if sw is not None and t >= sw.t1 - eps:
            self.footholds[j] = sw.target
            self._end_swing(j, sw, sw.target, i)
        if self.swings[j] is not None or self._plan is None:
            return
        s = self._plan.phase.swing_at(j, t)
        if s is None or t >= s.touchdown - eps or (j, s.slot) in self._done:
            return
        p0 = self.footholds[j]
        target = self._plan.footholds[j, 1].copy()
        z2 = np.zeros(2)
        T = s.touchdown - s.lift_off
        self.swings[j] = OnlineSwing(
            leg=j,
            t0=float(s.lift_off),
            t1=float(s.touchdown),
            ts=float(s.lift_off),
            cxy=quintic(p0, z2, z2, target, z2, z2, T),
            target=target,
            height=self.lift_height,
            slot=int(s.slot),
        )

    def _load(self, i: int, stance: np.ndarray) -> np.ndarray:
        """(4,) load shares: ramps after the touchdown and before the next planned lift-off."""
        lam = np.zeros(4)
        ramp = self.load_ramp
        t = i * self.tick + 1e-9
        lifts, td = self._lift_offs(), self._td_tick.tolist()  # Python ints: the same products
        for j, st in enumerate(stance.tolist()):
            if not st:
                continue
            up = (i - td[j] + 1) * self.tick
            down = min(
                ((first - i) * self.tick for lo, first in lifts[j] if lo > t), default=math.inf
            )
            lam[j] = 1.0 if ramp == 0 else min(max(min(up, down) / ramp, 0.0), 1.0)
        return lam

    def _lift_offs(self) -> list[list[tuple[float, int]]]:
        """Per leg, (lift-off time (s), first swing tick) of every swing of the latest plan
        (built once per plan)."""
        plan = self._plan
        if self._lifts[0] is not plan:
            per: list[list[tuple[float, int]]] = [[] for _ in range(4)]
            if plan is not None:
                for s in plan.phase.swings:
                    per[s.leg].append((s.lift_off, math.ceil(s.lift_off / self.tick - 1e-9)))
            self._lifts = (plan, per)
        return self._lifts[1]
