"""``WalkingMPC.prefetch`` called a second time before the step changes no plan (issue 20).

A loop paced at 1/Δt gets much of the back-to-back step time back by calling ``prefetch``
once more just before the next step (docs/performance.md, *What the idle time before a step
costs the step*): told the command with the same ``v_ref``, not told with
``speculate=False``. That call finds its caches filled and solves the prepared QP ahead again;
the plans must stay those of one call per period, step for step, through starts, a turn, a
lateral walk, a stop, and under every partition rule.
"""

import numpy as np
import pytest

from centauro_gait import WalkingMPC
from centauro_gait.planning.params import Params

#: 0.05 s steps: start, forward, turn on the spot, walk and turn, sideways, stop.
COMMANDS = (
    [(0.0, 0.0, 0.0)] * 10
    + [(0.1, 0.0, 0.0)] * 30
    + [(0.0, 0.0, 0.3)] * 30
    + [(0.06, 0.0, -0.2)] * 30
    + [(0.0, -0.06, 0.0)] * 30
    + [(0.0, 0.0, 0.0)] * 20
)


@pytest.mark.parametrize("told", [True, False], ids=["told", "held"])
@pytest.mark.parametrize(
    "params",
    [{}, {"partition": "adaptive"}, {"support": "point", "partition": "left-right"}],
    ids=["default", "adaptive-cost", "point-left-right"],
)
def test_a_second_prefetch_changes_no_plan(params, told, monkeypatch):
    from centauro_gait.planning.solve import strategies

    # held: a few classes per period are enough (the second call does not speculate)
    monkeypatch.setattr(strategies, "SPECULATION_BUDGET", 0.003)
    p = Params(**params)
    once, twice = WalkingMPC(p, fast=True), WalkingMPC(p, fast=True)
    x = np.zeros(6)
    for k, cmd in enumerate(COMMANDS):
        a, b = once.step(x, cmd), twice.step(x, cmd)
        for f in ("com", "zmp", "footholds", "yaw", "jerk"):
            dev = np.abs(getattr(a, f) - getattr(b, f)).max()
            assert dev <= 1e-12, f"step {k}: {f} differs by {dev:.1e}"
        assert a.phase.partition == b.phase.partition, f"step {k}"
        nxt = COMMANDS[min(k + 1, len(COMMANDS) - 1)] if told else None
        once.prefetch(v_ref=nxt)
        twice.prefetch(v_ref=nxt)
        twice.prefetch(v_ref=nxt, speculate=False)  # just before the next step
        x = a.state[1]
