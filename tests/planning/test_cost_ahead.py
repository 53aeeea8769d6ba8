"""The cost rule of the adaptive partition from the solve ahead (issue 20: the compare steps).

Under ``adaptive_rule="cost"`` a four-stance step plans with both partitions. With prefetch's
solve ahead, the other partition's global cost comes from the affine maps of its working set
(``CachedStrategy.cost_ahead``), and when it loses that partition is not solved. Checked against
the other partition's plan solved in full (its ``global_cost``), and in the walk: the same
partitions and plans as the reference path, while most compare steps skip the second solve."""

import time
import types

import numpy as np
from shared_walks import reference_walk
from test_cached import _global_dev, _scenario

from centauro_gait import WalkingMPC
from centauro_gait.planning.global_cost import global_cost


def _scenario_adaptive():
    return _scenario(duration=12.0, turn=6.0, partition="adaptive")  # a push, a turn, a stop


def _spy_full_solve(mpc: WalkingMPC, found: list) -> None:
    """Make ``mpc``'s compare steps also solve the other partition in full first (as the
    compare does without the solve ahead) and record (cost ahead, cost of that plan)."""
    compare = WalkingMPC._compare_partitions

    def spy(self, plan, x, v, feet):
        other = "left-right" if self.partition == "front-back" else "front-back"
        ahead = self.strategy.cost_ahead(self.gait, self.t, other, x, v, feet, self._turn)
        saved = self.strategy.save()
        alt = self._solve(other, x, v, feet, time.perf_counter())  # uses up the solve ahead
        self.strategy.restore(saved)
        if ahead is not None:
            found.append((ahead, global_cost(alt, self.params), alt.recovered))
        return compare(self, plan, x, v, feet)

    mpc._compare_partitions = types.MethodType(spy, mpc)


def test_cost_ahead_is_the_cost_of_the_other_partitions_plan():
    sc = _scenario_adaptive()
    pre = WalkingMPC(sc.make_params(), fast=True)
    found: list = []
    _spy_full_solve(pre, found)
    walk = reference_walk(sc)
    for k, (v, x, _) in enumerate(walk):
        pre.step(x, v)
        pre.prefetch(v_ref=walk[k + 1][0] if k + 1 < len(walk) else v)
    assert len(found) > 60
    for ahead, full, recovered in found:
        assert not recovered
        assert abs(ahead - full) <= 1e-9 * max(1.0, full), (ahead, full)


def test_compare_steps_skip_the_losing_solve_and_keep_the_plan():
    sc = _scenario_adaptive()
    pre = WalkingMPC(sc.make_params(), fast=True)
    answers = []
    cost_ahead = pre.strategy.cost_ahead

    def counted(*args):
        answers.append(cost_ahead(*args))
        return answers[-1]

    pre.strategy.cost_ahead = counted
    walk = reference_walk(sc)
    switches = 0
    for k, (v, x, pa) in enumerate(walk):
        before = pre.partition
        pc = pre.step(x, v)
        assert pc.phase.partition == pa.phase.partition, f"step {k}"
        assert _global_dev(pa, pc) < 1e-6, f"step {k}: prefetching planner vs reference"
        switches += pre.partition != before
        pre.prefetch(v_ref=walk[k + 1][0] if k + 1 < len(walk) else v)
    known = sum(a is not None for a in answers)
    assert switches > 0  # the walk meets both partitions' winning
    assert known > 0.8 * len(answers) and len(answers) > 50, (known, len(answers))
    assert np.isfinite([a for a in answers if a is not None]).all()
