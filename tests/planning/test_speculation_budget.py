"""The speculation's CPU budget is checked inside a command class too (issue 20).

Under ``adaptive_rule="cost"`` a class in four-stance is two partitions (phase, structure,
gradient maps and turning data each, up to ~7 ms in all): a check between classes only let one
class run that far over :data:`.speculation.SPECULATION_BUDGET`, and the idle work of a 50 ms
period past it. With the budget already spent when the classes start, the first class now
stops after its first partition, and a turning class leaves its turning data; with time
enough, the same call does both partitions (so the setup below is in a two-partition class).
"""

import numpy as np
import pytest

from centauro_gait import WalkingMPC
from centauro_gait.planning.params import Params
from centauro_gait.planning.solve import cached, speculation, strategies


def _spied(monkeypatch, budget: float, v: tuple) -> tuple[list, list]:
    """(partitions the speculation started, solvers it built turning data in) in one
    ``prefetch()`` after three steps at ``v`` of an adaptive cost-rule planner, with ``budget``
    s of CPU."""
    p = Params(partition="adaptive", adaptive_rule="cost")
    speculation.sample_orders(p, float("inf"))  # the first periods' sampling done
    speculation.sample_turns(p, float("inf"))
    mpc, x = WalkingMPC(p, fast=True), np.zeros(6)
    for _ in range(3):
        x = mpc.step(x, v).state[1]
    parts, turned, inside = [], [], []
    phases, strategy = mpc.strategy.phases, mpc.strategy
    spec, speculate = phases.speculate, strategy.speculate
    turn_data = cached.CachedQPSolver.turn_data

    def spy_speculate(*args):  # the held command's own turning data are not the speculation's
        inside.append(True)
        try:
            return speculate(*args)
        finally:
            inside.pop()

    def spy_phase(g, t, part):
        parts.append(part)
        return spec(g, t, part)

    def spy_turn(self, *args):
        if inside:
            turned.append(self)
        return turn_data(self, *args)

    monkeypatch.setattr(phases, "speculate", spy_phase)
    monkeypatch.setattr(strategy, "speculate", spy_speculate)
    monkeypatch.setattr(cached.CachedQPSolver, "turn_data", spy_turn)
    monkeypatch.setattr(strategies, "SPECULATION_BUDGET", budget)
    mpc.prefetch()
    return parts, turned


@pytest.mark.parametrize("v", [(0.0, 0.0, 0.0), (0.0, 0.0, 0.3)], ids=["rest", "turning"])
def test_a_spent_budget_stops_the_class_after_its_first_partition(monkeypatch, v):
    parts, turned = _spied(monkeypatch, -1.0, v)  # the time is up before the first class
    assert len(parts) == 1, parts
    assert turned == []  # turning: its data left; straight: the turn starts' data come later


@pytest.mark.parametrize("v", [(0.0, 0.0, 0.0), (0.0, 0.0, 0.3)], ids=["rest", "turning"])
def test_with_time_enough_the_first_class_has_both_partitions(monkeypatch, v):
    parts, turned = _spied(monkeypatch, float("inf"), v)
    assert set(parts[:2]) == {"front-back", "left-right"}, parts[:4]
    assert len(turned) >= 2  # turning: each class's; straight: the turn starts' (after them)
