"""Receding-horizon bookkeeping shared by every planner (joint QP, fixed footsteps, NLP).

The same crawl gait (:mod:`centauro_gait.planning.gait`), the same clock, the same rule that a leg
touching down is frozen on the last plan's landing point (or its measured foothold), the same
handling of a robot's measured time and contacts (:mod:`centauro_gait.planning.realtime`), the
same swing-foot interpolation and the same input checks, so the comparison of planners is fair.
Only the solve inside :meth:`RecedingPlanner.step` differs between planners.
"""

from __future__ import annotations

import time
from typing import Protocol, runtime_checkable

import numpy as np

from .envelope import clip_to_envelope, max_speed
from .gait import CrawlGait
from .params import Params
from .plan import Plan
from .realtime import (
    ContactEvent,
    Measurement,
    check_measurement,
    check_vector,
    follow_contacts,
    restamp,
    touchdown_index,
)

_EPS = 1e-9


def clip_velocity(v_ref: np.ndarray, params: Params) -> np.ndarray:
    """The rule for too fast references: a reference outside the speed envelope is scaled back
    onto it along its direction (:func:`centauro_gait.planning.envelope.clip_to_envelope`)."""
    return clip_to_envelope(params, v_ref)


@runtime_checkable
class Planner(Protocol):
    """What every planner offers (the joint MPC and the baselines); all the runner uses.

    Attributes:
        name: Registry name (``"joint"``, ``"fixed"``, ``"nlp"``).
        params: The planner's parameters.
        solver: Name of the QP backend (or the NLP method).
        qp_size: (variables, one-sided inequalities, equalities) of the last problem.
        t: Gait-clock time (s) of the next knot to plan from (:mod:`.realtime`).
    """

    name: str
    params: Params
    solver: str
    qp_size: tuple[int, int, int]

    @property
    def t(self) -> float: ...

    def step(
        self,
        x: np.ndarray,
        v_ref: np.ndarray,
        *,
        t: float | None = None,
        contacts: np.ndarray | None = None,
        footholds: np.ndarray | None = None,
    ) -> Plan:
        """One iteration: plan from the measured state x (6,) and the reference v_ref (2,) m/s;
        optionally the measured time t (s), contacts (4,) bool and footholds (4, 2) m
        (:mod:`.realtime`)."""
        ...

    def foot_positions(self, plan: Plan, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(feet (4, 2) m, stance (4,) bool) at time t (s) inside the first interval of ``plan``."""
        ...


class RecedingPlanner:
    """Base class: gait, footholds and clock of a receding-horizon walking planner.

    The gait clock τ = k Δt (:attr:`t`) is what the gait and the QP see; the plans are stamped
    in measured time τ + n_off Δt (:attr:`clock_offset`). Every ``step`` (module
    :mod:`.realtime` for the rules) starts with :meth:`_prepare`:

    * the gait knot k of this call: k + 1 after the last one without a measured time, else
      the last plan's k moved by the knots elapsed in measured time, then held or moved on by
      the measured contacts (late / early touchdown, missed lift-off);
    * every swing of the last plan that lands in (τ_last, τ] freezes its leg's current foothold
      p_{j,0}, the data of the footstep cost (24) and of the footspan rows (26) of the next
      plans: at the measured foothold if ``footholds`` is given, else at the last plan's landing
      point p_{j,i} (an early touchdown without ``footholds``: the swing reference at the
      measured time);
    * the gait decides the slots that have started (:meth:`.gait.CrawlGait.update` at τ).

    It ends with :meth:`_finish` (the plan re-stamped in measured time, the clock advanced).

    Args:
        params: Planner parameters.
        com: Initial planar CoM position; the feet start at the nominal stance around it.
        feet: (4, 2) initial footholds (report order), instead of the nominal stance.

    Attributes:
        min_swing: Fraction of the planned swing (0..1) from which a measured contact of the
            swinging leg is an early touchdown; before it, a lift-off that did not happen.
        events: Every :class:`~.realtime.ContactEvent` so far (measured contact ≠ plan).
    """

    #: Name used by :func:`centauro_gait.planning.registry.make_planner`.
    name = "base"
    #: Default of :attr:`min_swing` (a contact in the first quarter of a swing: no lift-off).
    min_swing = 0.25

    def __init__(
        self,
        params: Params | None = None,
        com: np.ndarray | tuple[float, float] = (0.0, 0.0),
        feet: np.ndarray | None = None,
    ):
        self.params = params if params is not None else Params()
        com = check_vector(com, (2,), "com")
        self.feet = (
            self.params.nominal_offsets + com
            if feet is None
            else check_vector(feet, (4, 2), "feet").copy()
        )
        self.gait = CrawlGait(self.params)
        self.maps = self._make_maps()
        self.k = 0
        self.last_plan: Plan | None = None
        self.events: list[ContactEvent] = []
        self._landed: set[tuple[int, int]] = set()
        self._offset = 0  # n_off: measured knot minus gait knot
        self._gait_plan: Plan | None = None  # the last plan in gait time, when n_off != 0
        self._k_last: int | None = None  # gait knot of the last plan
        self._n_last: int | None = None  # measured knot of the last plan
        self._t_meas: float | None = None  # the last measured time given
        self._elapsed = 1  # measured knots between the last two plans

    def _make_maps(self):  # pragma: no cover - abstract
        """Prediction maps of the planner's QP (:func:`~.qp.layout.build_maps`)."""
        raise NotImplementedError

    @property
    def t(self) -> float:
        """Gait-clock time (s) of the next knot to plan from (measured time minus
        :attr:`clock_offset`)."""
        return self.k * self.params.dt

    @property
    def clock_offset(self) -> float:
        """Measured time minus gait time (s) of the last plan: n_off Δt, a whole number of Δt
        (0 in open loop; grows while the gait waits for a leg, shrinks at an early touchdown)."""
        return self._offset * self.params.dt

    @property
    def gait_plan(self) -> Plan | None:
        """The last plan on the gait clock (``last_plan`` itself while the clock offset is 0):
        the one that goes with :attr:`t` and the gait (e.g. for idle-time prefetching)."""
        return self._gait_plan if self._gait_plan is not None else self.last_plan

    def max_speed(self, direction) -> float:
        """The speed envelope (m/s) along ``direction``: faster references are clipped to it
        (:func:`centauro_gait.planning.envelope.max_speed`)."""
        return max_speed(self.params, direction)

    def _inputs(self, x: np.ndarray, v_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = check_vector(x, (6,), "x (measured CoM state)")
        v = clip_velocity(check_vector(v_ref, (2,), "v_ref"), self.params)
        return x, v

    def _prepare(
        self, x: np.ndarray, v_ref: np.ndarray, t=None, contacts=None, footholds=None
    ) -> tuple[np.ndarray, np.ndarray, float]:
        """Start of every ``step``: checked inputs, clock and touchdowns from the measurement
        (class docstring), gait slots decided.

        Returns (x, clipped v_ref, perf_counter at the start, for the setup time).
        """
        x, v = self._inputs(x, v_ref)
        meas = check_measurement(t, contacts, footholds, self.params.dt, self._t_meas)
        t_start = time.perf_counter()
        if meas.given:
            self._follow(meas)
        else:
            self._elapsed = 1
            self._freeze_touchdowns()
        self.gait.update(self.t, v)
        return x, v, t_start

    def _finish(self, plan: Plan) -> Plan:
        """End of every ``step``: ``plan`` (gait time) kept, returned in measured time; the
        clock moves to the next knot."""
        self._gait_plan = plan if self._offset != 0 else None
        self.last_plan = restamp(plan, self._offset, self.params.dt)
        self._k_last, self._n_last = self.k, self.k + self._offset
        self.k += 1
        return self.last_plan

    def _follow(self, meas: Measurement) -> None:
        """The gait knot and the frozen footholds of a call with a measurement."""
        dt = self.params.dt
        if meas.t is not None:
            self._t_meas = meas.t
        prev = self.gait_plan
        if self._k_last is None or prev is None:  # first call: the gait starts now
            n = meas.n if meas.n is not None else self.k + self._offset
            self._offset, self._elapsed = n - self.k, 1
            return
        n = meas.n if meas.n is not None else self._n_last + 1
        self._elapsed = n - self._n_last
        k = self._k_last + self._elapsed
        landed: dict = {}
        if meas.contacts is not None:
            decision = follow_contacts(
                prev.phase.swings,
                self._k_last,
                k,
                meas.contacts,
                dt,
                self.min_swing,
                n * dt,
                lambda j, tau: self.foot_positions(prev, tau)[0][j],
            )
            k, landed = decision.k, decision.landed
            self.events.extend(decision.events)
        self.k, self._offset = k, n - k
        self._freeze_between(prev, self._k_last * dt, k * dt, meas, landed)

    def _freeze_between(
        self, plan: Plan, t_a: float, t_b: float, meas: Measurement, landed: dict
    ) -> None:
        """Legs of ``plan`` whose swing lands in (t_a, t_b] (gait time) stand on their measured
        foothold, the early-touchdown position of ``landed``, or the plan's landing point."""
        for s in plan.phase.swings:
            key = (s.leg, s.slot)
            if key in self._landed or not t_a + _EPS < s.touchdown <= t_b + _EPS:
                continue
            if meas.footholds is not None and (meas.contacts is None or meas.contacts[s.leg]):
                self.feet[s.leg] = meas.footholds[s.leg]
            elif s.leg in landed:
                self.feet[s.leg] = landed[s.leg]
            else:
                self.feet[s.leg] = plan.footholds[s.leg, touchdown_index(plan, s.leg, s.touchdown)]
            self._landed.add(key)

    def _freeze_touchdowns(self) -> None:
        """Legs that touched down by now stand on the last plan's landing point."""
        plan = self.gait_plan
        if plan is None:
            return
        for s in plan.phase.swings:
            key = (s.leg, s.slot)
            if s.touchdown <= self.t + _EPS and s.touchdown > self.t - self.params.dt - _EPS:
                if key not in self._landed:
                    self.feet[s.leg] = plan.footholds[s.leg, 1]
                    self._landed.add(key)

    def step(self, x: np.ndarray, v_ref: np.ndarray, **measured) -> Plan:  # pragma: no cover
        raise NotImplementedError

    def foot_positions(self, plan: Plan, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(feet (4, 2), stance (4,)) at time t inside the first interval of ``plan``.

        A swinging foot moves from its lift-off point to the planned landing point with a
        smooth (zero end-velocity) interpolation.
        """
        feet = plan.footholds[:, 0].copy()
        stance = np.ones(4, dtype=bool)
        for j in range(4):
            s = plan.phase.swing_at(j, t)
            if s is not None:
                stance[j] = False
                r = np.clip((t - s.lift_off) / (s.touchdown - s.lift_off), 0.0, 1.0)
                r = r * r * (3 - 2 * r)
                feet[j] = (1 - r) * plan.footholds[j, 0] + r * plan.footholds[j, 1]
        return feet, stance
