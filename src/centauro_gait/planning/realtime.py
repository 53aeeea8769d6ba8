"""Measured time, contacts and footholds of a robot's loop, for every receding-horizon planner.

``step(x, v_ref, *, t=None, contacts=None, footholds=None)`` of
:class:`~centauro_gait.planning.planner.RecedingPlanner` (the joint MPC and the baselines) plans
on a **gait clock** τ = k Δt, k an integer, that the gait (:mod:`.gait`), the phase
(:mod:`.phase`, :mod:`.phase_cache`) and the QP see; the plan it returns is stamped in
**measured time** t = τ + n_off Δt (n_off the clock offset, whole knots). Without any
measurement τ advances by one knot per call and n_off = 0: the open-loop behaviour.

**Time.** A measured time t is planned from the knot at or after it, t_n = n Δt with
n = ⌈t/Δt - 10⁻⁶⌉ (the state x is taken as the state at t_n; a caller that needs more
predicts x to t_n). A call e knots after the last one moves the gait clock by e knots: a call
late by several Δt makes the gait catch up, the swings that ended in between land (frozen
footholds below), e = 0 re-plans from the same knot. t below the last call's t is a
:class:`~centauro_gait.exceptions.ParameterError`.

**Contacts** (4,) bool, report leg order, measured at t. With the last plan's swings (the one
swing of the crawl that is in the air at a time, lift-off t_lo, touchdown t_td, in gait time)
and τ_c the gait time the call would plan from:

* *late touchdown / missed step*: t_td ≤ τ_c but the leg is not in contact. The gait clock
  waits at the last knot before t_td, the leg still swinging at knot 0 and over the first
  interval, landing at the next knot: the QP's support is the measured stance until then
  (support rows of knots 1..M and of the intervals, :mod:`.qp.support`, :mod:`.qp.point_polygon`),
  the other legs stand, and the next leg's slot starts only after the landing (the slot is
  extended by whole Δt).
* *early touchdown*: t_lo ≤ τ_c < t_td and the leg is in contact after at least
  :attr:`~.planner.RecedingPlanner.min_swing` of its swing: the clock jumps to the first knot at
  or after t_td (the slot is shortened by whole Δt); the leg stands from now, frozen at its
  measured foothold, or, without ``footholds``, where the swing reference of the last plan
  (:meth:`~.planner.RecedingPlanner.foot_positions`) had brought it at τ_c.
* *lift-off that did not happen*: in contact after less than ``min_swing`` of the swing: the
  clock waits at the lift-off knot (or the last plan's knot, if later), the leg lifts in the
  first interval of the returned plan (the support of that interval is the measured stance
  without it: the leg to lift carries no ZMP).
* a leg the gait has standing but measured off the ground (a contact lost outside a swing) is
  not a gait event: the plan keeps it in the support, and the call is recorded as a ``"lost"``
  :class:`ContactEvent` (:attr:`~.planner.RecedingPlanner.events`).

Every plan is a QP of the same family: only τ (the phase the QP is built on) and the current
footholds p_{j,0} (data of (24) and (26)) follow the measurement.

**Footholds** (4, 2) measured foot positions (m, world): a leg that touches down (planned or
early) is frozen at its measured position instead of the planned landing point; its p_{j,0}
then enters the footstep cost (24) and the footspan rows (26) of the next plans as data.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Literal

import numpy as np

from ..exceptions import ParameterError
from .gait import Swing, slot_base, slot_timing, slot_value
from .plan import Plan

_EPS = 1e-9
#: Tolerance (knots) of a measured time on the knot grid.
KNOT_TOL = 1e-6

EventKind = Literal["late", "early", "no_lift_off", "lost"]


@dataclass(frozen=True)
class ContactEvent:
    """A measured contact that differed from the plan, and what the planner did.

    Attributes:
        t: Measured knot time (s) of the call.
        leg: Leg index (report order).
        kind: ``"late"`` (waits for the touchdown), ``"early"`` (landed, clock jumped),
            ``"no_lift_off"`` (waits for the lift-off), ``"lost"`` (not handled, module doc).
    """

    t: float
    leg: int
    kind: EventKind


@dataclass(frozen=True)
class Measurement:
    """The checked measurement of one call (``None``: not given).

    Attributes:
        n: Knot index of the measured time (t_n = n Δt at or after t), or None.
        t: The measured time (s), or None.
        contacts: (4,) bool, or None.
        footholds: (4, 2) m, or None.
    """

    n: int | None
    t: float | None
    contacts: np.ndarray | None
    footholds: np.ndarray | None

    @property
    def given(self) -> bool:
        return self.t is not None or self.contacts is not None or self.footholds is not None


def check_vector(value, shape: tuple[int, ...], name: str) -> np.ndarray:
    """``value`` as a finite float array of ``shape``, else ParameterError naming it."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ParameterError(
            f"{name} must be a float array of shape {shape}, got {value!r}"
        ) from None
    if arr.shape != shape:
        raise ParameterError(f"{name} must have shape {shape}, got {arr.shape}")
    if not math.isfinite(float(arr.sum())) and not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite (no NaN or inf), got {arr.tolist()}")
    return arr


def check_measurement(t, contacts, footholds, dt: float, t_last: float | None) -> Measurement:
    """The measured inputs of ``step``, checked (one ParameterError naming the argument)."""
    n = None
    if t is not None:
        if isinstance(t, (bool, np.bool_)) or not isinstance(
            t, (int, float, np.integer, np.floating)
        ):
            raise ParameterError(f"t must be a time in s (a float), got {t!r}")
        t = float(t)
        if not math.isfinite(t):
            raise ParameterError(f"t must be finite (s), got {t!r}")
        if t_last is not None and t < t_last - _EPS:
            raise ParameterError(
                f"t must not go backwards: got t={t!r} s, the last call had t={t_last!r} s"
            )
        n = knot_after(t, dt)
    if contacts is not None:
        arr = np.asarray(contacts)
        if arr.shape != (4,):
            raise ParameterError(
                f"contacts must have shape (4,) (one bool per leg, report order), got {arr.shape}"
            )
        if arr.dtype != bool:
            if arr.dtype.kind not in "iu" or not np.isin(arr, (0, 1)).all():
                raise ParameterError(
                    f"contacts must be bool (or 0/1), got dtype {arr.dtype}: {arr.tolist()}"
                )
        contacts = arr.astype(bool)
    if footholds is not None:  # (4, 2) m, world
        footholds = check_vector(footholds, (4, 2), "footholds").copy()
    return Measurement(n, t, contacts, footholds)


def knot_after(t: float, dt: float) -> int:
    """Index of the first knot at or after ``t`` (s)."""
    return int(math.ceil(t / dt - KNOT_TOL))


@dataclass(frozen=True)
class ClockDecision:
    """Where the gait clock goes (:func:`follow_contacts`).

    Attributes:
        k: Gait knot to plan from.
        landed: {leg: position (2,)} of early touchdowns (frozen there).
        events: The contact events of the call.
    """

    k: int
    landed: dict
    events: tuple[ContactEvent, ...]


def follow_contacts(
    swings: tuple[Swing, ...],
    k_last: int,
    k_cand: int,
    contacts: np.ndarray,
    dt: float,
    min_swing: float,
    t_meas: float,
    swing_position,
) -> ClockDecision:
    """The gait knot of this call from the last plan's ``swings`` (gait time) and ``contacts``.

    ``k_last``: knot of the last plan; ``k_cand`` ≥ k_last: the knot the clock would reach;
    ``swing_position(leg, τ)``: the swing reference of the last plan. The swings are taken
    in the order of their lift-offs; the first one that contradicts the measurement decides
    (module docstring), the later ones have not started in the decided gait time.
    """
    t_last, t_c = k_last * dt, k_cand * dt
    handled: set[int] = set()
    events: list[ContactEvent] = []
    k, landed = k_cand, {}
    for s in sorted(swings, key=lambda s: s.lift_off):
        if s.touchdown <= t_last + _EPS or s.lift_off > t_c + _EPS:
            continue  # landed before the last plan, or not started by now
        handled.add(s.leg)
        in_contact = bool(contacts[s.leg])
        if s.touchdown <= t_c + _EPS:  # planned to have landed
            if not in_contact:
                k = max(k_last, knot_after(s.touchdown, dt) - 1)
                events.append(ContactEvent(t_meas, s.leg, "late"))
                break
            continue
        if not in_contact:  # swinging, as planned
            continue
        done = (t_c - s.lift_off) / (s.touchdown - s.lift_off)
        if done >= min_swing:
            k = max(k_cand, knot_after(s.touchdown, dt))
            landed[s.leg] = np.asarray(swing_position(s.leg, t_c), dtype=float)
            events.append(ContactEvent(t_meas, s.leg, "early"))
        elif t_c - s.lift_off > _EPS:
            k = max(k_last, min(k_cand, knot_after(s.lift_off, dt)))
            events.append(ContactEvent(t_meas, s.leg, "no_lift_off"))
        break
    for j in range(4):
        if j in handled or contacts[j]:
            continue
        swinging = any(s.leg == j and s.lift_off - _EPS <= k * dt < s.touchdown for s in swings)
        if not swinging:
            events.append(ContactEvent(t_meas, j, "lost"))
    return ClockDecision(k, landed, tuple(events))


def touchdown_index(plan: Plan, leg: int, touchdown: float) -> int:
    """Foothold index (1..M_P) of ``plan`` that ``leg`` lands on at ``touchdown`` (s), or the
    last predicted one if the landing is beyond the plan's predictions."""
    row = plan.phase.touchdown[leg]
    hit = np.flatnonzero(np.abs(row - touchdown) < 1e-6)
    return int(hit[0]) + 1 if hit.size else plan.footholds.shape[1] - 1


def restamp(plan: Plan, n_off: int, dt: float) -> Plan:
    """``plan`` (made in gait time) with every time moved by n_off Δt (measured time).

    The phase's slots keep their indices and their lag decreases by n_off (slot s starts at
    s T/4 - lag Δt, :func:`.gait.slot_bounds`), so that the phase is the one
    :func:`~.phase.phase_from_slots` builds at the moved time (``tests/planning/test_realtime.py``)
    and a swing keeps its (leg, slot) from one plan to the next whatever the offset.
    """
    if n_off == 0:
        return plan
    d = n_off * dt
    ph = plan.phase
    vals = tuple(
        slot_value(slot_base(v), slot_timing(v)[0], slot_timing(v)[1] - n_off)
        for v in ph.slot_values
    )
    swings = tuple(Swing(s.leg, s.slot, s.lift_off + d, s.touchdown + d) for s in ph.swings)
    phase = replace(
        ph,
        t0=ph.t0 + d,
        times=ph.times + d,
        touchdown=ph.touchdown + d,
        mid_stance=ph.mid_stance + d,
        swings=swings,
        slot_values=vals,
    )
    return replace(plan, t=plan.t + d, phase=phase)
