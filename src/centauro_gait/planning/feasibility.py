"""Walkable or refused: the feasibility check of a parameter set at planner construction.

:class:`~centauro_gait.planning.params.Params` accepts every field in its range; some valid
combinations still cannot walk: the closed-loop walk falls with no push at small speeds. The
random study ``benchmarks/feasibility_study.py`` (results in ``docs/data/feasibility.json``,
discussed in ``docs/walkable.md``) found three causes, each checked here analytically
(arithmetic on the parameters, no simulation; microseconds):

* **time** (every support): the four-stance phase (β - 3/4)T of a slot is where the ZMP crosses
  from the stance triangle of one swing to the next. Shorter than :data:`FOUR_STANCE_MIN` the
  crossing does not fit: the ZMP leaves the wheels' polygon or the CoM runs away (the fall does
  not go away with a finer Δt, so the bound is a time, not a number of knots).
* **grid** (``support="report"``): the report's form bounds the ZMP at the knots only. When a
  touchdown falls between two knots (T/4 or (β - 3/4)T not a whole number of Δt), the plan
  relies on the landing foot at the knot after it, and between the knots the ZMP leaves the
  hull of the δp-squares of the feet standing. On the grid it does not.
* **margin** (``support="point"``, ``"hybrid"``): a three-stance knot keeps the ZMP
  ``zmp_margin`` inside the triangle of the standing feet; a margin at or above the inradius of
  the smallest triangle of the nominal stance leaves no point there, so the first swing's QP is
  infeasible (a necessary condition, found by the bad-input catalogue: 0.2 m on the default
  stance, inradius 0.185 m).

The geometric condition (the δp-square around the designated point ``zmp_margin`` inside the
stance triangle, ``Params.inset`` below 0.5) is not a check: sets beyond it walked in the
study's spot checks (docs/walkable.md).

:func:`check_walkable` raises :class:`~centauro_gait.exceptions.ParameterError` naming the
parameters and what would be allowed.
"""

from __future__ import annotations

import math

from ..exceptions import ParameterError
from .params import Params

#: Shortest four-stance phase (β - 3/4)T (s) that walked in the random study (every support).
FOUR_STANCE_MIN = 0.11
#: Tolerance (in knots) of "a whole number of Δt" (1e-3 knots: 50 µs at Δt = 0.05 s).
_GRID_TOL = 1e-3


def four_stance_time(p: Params) -> float:
    """Length (β - 3/4)T (s) of the four-stance phase at the start of every slot."""
    return (p.beta - 0.75) * p.T


def _off_grid(value: float, dt: float) -> bool:
    n = value / dt
    return abs(n - round(n)) > _GRID_TOL


def _check_four_stance(p: Params) -> None:
    t4 = four_stance_time(p)
    if t4 < FOUR_STANCE_MIN - 1e-12:
        beta_min = 0.75 + FOUR_STANCE_MIN / p.T
        raise ParameterError(
            f"beta={p.beta} and T={p.T} give a four-stance phase (beta - 3/4)*T = {t4:.3g} s; "
            f"the ZMP needs >= {FOUR_STANCE_MIN} s to cross between stance triangles: use "
            f"beta >= {math.ceil(beta_min * 1000) / 1000} for T={p.T} "
            f"(or T >= {FOUR_STANCE_MIN / (p.beta - 0.75):.3g} s for beta={p.beta})"
            if p.beta > 0.75
            else f"beta={p.beta} leaves no four-stance phase (beta - 3/4)*T = 0 s; the ZMP "
            f"needs >= {FOUR_STANCE_MIN} s to cross between stance triangles: use "
            f"beta >= {math.ceil(beta_min * 1000) / 1000} for T={p.T}"
        )


def _check_report_grid(p: Params) -> None:
    if p.support != "report":
        return
    slot, t4 = p.slot_time, four_stance_time(p)
    if not (_off_grid(slot, p.dt) or _off_grid(t4, p.dt)):
        return
    T_grid = max(round(slot / p.dt), 1) * 4 * p.dt
    swing = max(round((1.0 - p.beta) * T_grid / p.dt), 1) * p.dt
    raise ParameterError(
        f"support='report' bounds the ZMP at the knots only, so lift-off and touchdown must "
        f"fall on knots: T/4 = {slot:.4g} s and (beta - 3/4)*T = {t4:.4g} s must be whole "
        f"multiples of dt={p.dt} (T={p.T}, beta={p.beta}); e.g. T={T_grid:.4g}, "
        f"beta={1.0 - swing / T_grid:.6f}, or support='hybrid'"
    )


def inradius(points) -> float:
    """Radius (m) of the circle inscribed in the triangle ``points`` (3, 2): 2·area/perimeter."""
    (ax, ay), (bx, by), (cx, cy) = points
    area = abs((bx - ax) * (cy - ay) - (cx - ax) * (by - ay)) / 2
    per = math.dist((ax, ay), (bx, by)) + math.dist((bx, by), (cx, cy))
    return 2 * area / (per + math.dist((cx, cy), (ax, ay)))


def _check_margin(p: Params) -> None:
    if p.support == "report":
        return
    feet = [tuple(f) for f in p.nominal_offsets]
    r = min(inradius([f for i, f in enumerate(feet) if i != j]) for j in range(4))
    if p.zmp_margin >= r:
        raise ParameterError(
            f"zmp_margin={p.zmp_margin} m leaves no room for the ZMP in a three-stance triangle "
            f"of the nominal stance (stance_length={p.stance_length}, "
            f"stance_width={p.stance_width}: smallest inradius {r:.4f} m): use zmp_margin < {r:.4f}"
        )


#: The checks, in this order (the first that fails raises).
CHECKS = (_check_four_stance, _check_report_grid, _check_margin)


def check_walkable(params: Params) -> None:
    """Raise :class:`ParameterError` unless ``params`` can walk (see the module docstring).

    Called by :class:`~centauro_gait.planning.mpc.WalkingMPC` at construction; pure arithmetic
    on the parameters (no simulation).
    """
    for check in CHECKS:
        check(params)


def refusal(params: Params) -> str | None:
    """The message :func:`check_walkable` would raise for ``params``, or ``None`` (walkable)."""
    try:
        check_walkable(params)
    except ParameterError as exc:
        return str(exc)
    return None
