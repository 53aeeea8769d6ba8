"""Planner factory: the joint QP of the report and its two baselines, by name.

* ``"joint"``: :class:`~.mpc.WalkingMPC`, the auxiliary-biped QP (the report);
* ``"fixed"``: :class:`~.baselines.fixed_footsteps.FixedFootstepMPC`, heuristic footholds, (13);
* ``"nlp"``: :class:`~.baselines.nlp.NLPPlanner`, the exact bilinear problem (12).

Every planner has ``step(x, v_ref, *, t=None, contacts=None, footholds=None) -> Plan`` (the
optional measured time, contacts and footholds of a robot's loop: :mod:`.realtime`),
``foot_positions(plan, t)``, ``qp_size`` and ``solver``, which is all
:func:`centauro_gait.walk.runner.run_scenario` uses.
"""

from __future__ import annotations

from typing import Any

from ..exceptions import ParameterError
from .params import Params
from .solve.backends import DEFAULT_SOLVER

PLANNERS: tuple[str, ...] = ("joint", "fixed", "nlp")


def make_planner(
    name: str = "joint", params: Params | None = None, solver: str = DEFAULT_SOLVER, **options: Any
):
    """A planner by name.

    Args:
        name: One of :data:`PLANNERS`.
        params: Planner parameters.
        solver: QP backend of the QP planners (``joint``, ``fixed``); the NLP ignores it.
        **options: Keyword arguments of the planner class (e.g. ``method``, ``support``,
            ``random_init`` of :class:`~centauro_gait.planning.baselines.nlp.NLPPlanner`).
    """
    if name == "joint":
        from .mpc import WalkingMPC

        return WalkingMPC(params, solver=solver, **options)
    if name == "fixed":
        from .baselines.fixed_footsteps import FixedFootstepMPC

        return FixedFootstepMPC(params, solver=solver, **options)
    if name == "nlp":
        from .baselines.nlp import NLPPlanner

        return NLPPlanner(params, **options)
    raise ParameterError(f"planner must be one of {list(PLANNERS)}, got {name!r}")
