"""Receding-horizon bookkeeping shared by every planner (joint QP, fixed footsteps, NLP).

The same crawl gait (:mod:`centauro_gait.planning.gait`), the same clock, the same rule that a leg
touching down is frozen on the last plan's landing point, the same swing-foot interpolation
and the same input checks, so the comparison of planners is fair. Only
:meth:`RecedingPlanner.step` differs between planners.
"""

from __future__ import annotations

import math
import time
from typing import Protocol, runtime_checkable

import numpy as np

from ..exceptions import ParameterError
from .envelope import clip_to_envelope, max_speed
from .gait import CrawlGait
from .params import Params
from .plan import Plan

_EPS = 1e-9


def check_vector(value, shape: tuple[int, ...], name: str) -> np.ndarray:
    """``value`` as a finite float array of ``shape``, else ParameterError naming it."""
    arr = np.asarray(value, dtype=float)
    if arr.shape != shape:
        raise ParameterError(f"{name} must have shape {shape}, got {arr.shape}")
    if not math.isfinite(float(arr.sum())) and not np.all(np.isfinite(arr)):
        raise ParameterError(f"{name} must be finite (no NaN or inf), got {arr.tolist()}")
    return arr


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
        t: Time (s) of the next knot to plan from.
    """

    name: str
    params: Params
    solver: str
    qp_size: tuple[int, int, int]

    @property
    def t(self) -> float: ...

    def step(self, x: np.ndarray, v_ref: np.ndarray) -> Plan:
        """One iteration: plan from the measured state x (6,) and the reference v_ref (2,) m/s."""
        ...

    def foot_positions(self, plan: Plan, t: float) -> tuple[np.ndarray, np.ndarray]:
        """(feet (4, 2) m, stance (4,) bool) at time t (s) inside the first interval of ``plan``."""
        ...


class RecedingPlanner:
    """Base class: gait, footholds and clock of a receding-horizon walking planner.

    Args:
        params: Planner parameters.
        com: Initial planar CoM position; the feet start at the nominal stance around it.
        feet: (4, 2) initial footholds (report order), instead of the nominal stance.
    """

    #: Name used by :func:`centauro_gait.planning.registry.make_planner`.
    name = "base"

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
        self._landed: set[tuple[int, int]] = set()

    def _make_maps(self):  # pragma: no cover - abstract
        """Prediction maps of the planner's QP (:func:`~.qp.layout.build_maps`)."""
        raise NotImplementedError

    @property
    def t(self) -> float:
        """Time (s) of the next knot to plan from."""
        return self.k * self.params.dt

    def max_speed(self, direction) -> float:
        """The speed envelope (m/s) along ``direction``: faster references are clipped to it
        (:func:`centauro_gait.planning.envelope.max_speed`)."""
        return max_speed(self.params, direction)

    def _inputs(self, x: np.ndarray, v_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        x = check_vector(x, (6,), "x (measured CoM state)")
        v = clip_velocity(check_vector(v_ref, (2,), "v_ref"), self.params)
        return x, v

    def _prepare(self, x: np.ndarray, v_ref: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
        """Start of every ``step``: checked inputs, touchdowns frozen, gait slots decided.

        Returns (x, clipped v_ref, perf_counter at the start, for the setup time).
        """
        x, v = self._inputs(x, v_ref)
        t_start = time.perf_counter()
        self._freeze_touchdowns()
        self.gait.update(self.t, v)
        return x, v, t_start

    def _freeze_touchdowns(self) -> None:
        """Legs that touched down by now stand on the last plan's landing point."""
        if self.last_plan is None:
            return
        for s in self.last_plan.phase.swings:
            key = (s.leg, s.slot)
            if s.touchdown <= self.t + _EPS and s.touchdown > self.t - self.params.dt - _EPS:
                if key not in self._landed:
                    self.feet[s.leg] = self.last_plan.footholds[s.leg, 1]
                    self._landed.add(key)

    def step(self, x: np.ndarray, v_ref: np.ndarray) -> Plan:  # pragma: no cover - abstract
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
