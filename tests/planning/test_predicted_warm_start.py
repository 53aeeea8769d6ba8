"""The prefetch path's warm start from the predicted state (issue 20): ``WalkingMPC.prefetch``
solves the next step's QP at the last plan's knot-1 state in idle time and hands its working
set to the step. Only DAQP's start changes: the plans stay the reference's and the plain fast
path's, with a push (the state off the prediction) too, and the step's DAQP iterations fall
(touchdowns no longer start cold)."""

import numpy as np
import pytest
from shared_walks import plain_walk, reference_walk
from test_cached import _global_dev, _scenario

from centauro_gait import WalkingMPC


@pytest.mark.parametrize(
    "params",
    [{}, {"partition": "adaptive"}, {"support": "point", "partition": "left-right", "alpha": 0.6}],
    ids=["default", "adaptive-cost", "point-left-right"],
)
def test_predicted_warm_start_keeps_the_plan_and_saves_iterations(params):
    sc = _scenario(duration=12.0, turn=6.0, **params)  # a push at 6 s, a turn, a stop
    p = sc.make_params()
    pre = WalkingMPC(p, fast=True)
    its_plain, its_pre, pushed = 0, 0, 0
    worst_plain = worst_pre = 0.0
    # the reference's plans and states and the plain fast path's plans on them (shared)
    plain_plans = plain_walk(sc)[1]
    for k, ((v, x, pa), pb) in enumerate(zip(reference_walk(sc), plain_plans, strict=True)):
        t = k * p.dt
        pc = pre.step(x, v)
        assert _global_dev(pa, pc) < 1e-6, f"step {k}: prefetching planner vs reference"
        worst_plain = max(worst_plain, _global_dev(pa, pb))
        worst_pre = max(worst_pre, _global_dev(pa, pc))
        np.testing.assert_array_equal(pb.phase.stance, pc.phase.stance)
        assert pb.phase.partition == pc.phase.partition, f"step {k}"
        assert pb.recovered == pc.recovered, f"step {k}"
        if not pb.recovered:  # the soft QP (reference solver, cold) has no warm start
            its_plain += pb.iterations
            its_pre += pc.iterations
        pre.prefetch()
        pushed += bool(np.any(sc.push_force(t, t + p.dt)))
    assert pushed > 0  # a step whose state was not the predicted one
    print(f"\n{params}: DAQP iterations plain {its_plain}, predicted warm start {its_pre}")
    print(f"largest deviation from the reference: plain {worst_plain:.1e}, {worst_pre:.1e} m")
    assert its_pre < 0.5 * its_plain
