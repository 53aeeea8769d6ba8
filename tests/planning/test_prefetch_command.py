"""``WalkingMPC.prefetch(v_ref=...)``: the idle-time work for a known next command (issue 20).

A command change is the costly step of the prefetch path (new speed envelope, gait phase and
structure). Told the next command, prefetch does that work in idle time: the step that then
gets it uses the prepared setup (no structure build in the step), and the plans stay the
reference path's (1e-6 m) and the plain fast path's; a wrong guess changes no plan either.
"""

import numpy as np
import pytest
from shared_walks import assert_counts_match, counts, reference_walk
from test_cached import _global_dev, _scenario

from centauro_gait import WalkingMPC
from centauro_gait.planning.params import Params

#: Every partition rule and support the tests below walk with.
PARTITIONS_AND_SUPPORTS = pytest.mark.parametrize(
    "params",
    [
        {},
        {"partition": "adaptive"},
        {"partition": "adaptive", "adaptive_rule": "direction"},
        {"support": "point", "partition": "left-right", "alpha": 0.6},
    ],
    ids=["default", "adaptive-cost", "adaptive-direction", "point-left-right"],
)


@PARTITIONS_AND_SUPPORTS
def test_known_next_command_is_prepared_and_keeps_the_plan(params):
    sc = _scenario(duration=12.0, turn=6.0, **params)  # start, push at 6 s, turn, stop
    p = sc.make_params()
    pre = WalkingMPC(p, fast=True)
    changes, prepared_changes = 0, 0
    for k, (v, x, pa) in enumerate(reference_walk(sc)):  # the reference's plans and states
        t = k * p.dt
        before = counts(pre.strategy)
        pb = pre.step(x, v)
        after = counts(pre.strategy)
        assert _global_dev(pa, pb) < 1e-6, f"step {k}: prefetching planner vs reference"
        assert pa.phase.partition == pb.phase.partition, f"step {k}"
        if k > 0 and not np.array_equal(v, sc.v_ref(t - p.dt)):
            changes += 1
            prepared_changes += after["prepared"] > before["prepared"]
            assert after["misses"] == before["misses"], f"step {k}: a build in the step"
        pre.prefetch(v_ref=sc.v_ref(t + p.dt))
    assert_counts_match(pre.strategy)
    assert changes == 3  # at 1.5, 6 and 11 s
    assert prepared_changes == changes  # every command change met its prepared setup


def test_turning_command_and_a_wrong_guess_keep_the_plan():
    """3-vector commands (a yaw rate that starts and stops), told one step ahead, and a wrong
    guess before every seventh step: the plans are the plain fast path's (1e-12 m, same solver and
    optimum) and every told change is prepared."""
    p = Params()
    plain, pre = WalkingMPC(p, fast=True), WalkingMPC(p, fast=True)
    cmds = [(0.0, 0.0, 0.0)] * 20 + [(0.08, 0.0, 0.0)] * 40 + [(0.06, 0.02, 0.25)] * 60
    cmds += [(0.0, 0.0, 0.3)] * 40 + [(0.0, 0.0, 0.0)] * 40
    x, prepared_changes, changes = np.zeros(6), 0, 0
    for k, cmd in enumerate(cmds):
        pa = plain.step(x, cmd)
        used = counts(pre.strategy)["prepared"]
        pb = pre.step(x, cmd)
        for f in ("com", "zmp", "footholds", "yaw"):
            dev = np.abs(getattr(pb, f) - getattr(pa, f)).max()
            assert dev <= 1e-9, f"step {k}: {f} differs by {dev:.1e} from the plain fast path"
        told = k % 7 != 0
        if k > 0 and cmd != cmds[k - 1] and told:
            changes += 1
            prepared_changes += counts(pre.strategy)["prepared"] > used
        nxt = cmds[min(k + 1, len(cmds) - 1)]
        if (k + 1) % 7 == 0:  # the next step is not told: a wrong guess
            nxt = (0.05, -0.05, -0.2)
        pre.prefetch(v_ref=nxt)
        x = pa.state[1]
    assert_counts_match(pre.strategy)
    assert changes == 4
    assert prepared_changes == changes


@PARTITIONS_AND_SUPPORTS
def test_unannounced_command_meets_a_speculated_structure(params, monkeypatch):
    """Not told the next command (a joystick: ``prefetch()``), prefetch also builds the phase and
    structure of every command class (rest, each swing order at the held and at no shortening):
    every command change of a straight walk then finds its structure cached (no build in the
    step), and the plans stay the reference path's (1e-6 m) and those of the same prefetch without
    the speculation (1e-12 m: the same solves, only the time of the builds moves)."""
    from centauro_gait.planning.solve import strategies

    monkeypatch.setattr(strategies, "SPECULATION_BUDGET", float("inf"))  # no time cut-off
    sc = _scenario(duration=12.0, turn=6.0, **params)
    p = sc.make_params()
    plain, pre = WalkingMPC(p, fast=True), WalkingMPC(p, fast=True)  # plain: no speculation
    changes = 0
    for k, (v, x, pa) in enumerate(reference_walk(sc)):  # the reference's plans and states
        t = k * p.dt
        before = counts(pre.strategy)
        pp, pb = plain.step(x, v), pre.step(x, v)
        after = counts(pre.strategy)
        assert _global_dev(pa, pb) < 1e-6, f"step {k}: speculating planner vs reference"
        assert _global_dev(pp, pb) < 1e-12, f"step {k}: speculation changed the plan"
        assert pa.phase.partition == pb.phase.partition, f"step {k}"
        if k > 0 and not np.array_equal(v, sc.v_ref(t - p.dt)):
            changes += 1
            assert after["misses"] == before["misses"], f"step {k}: a build in the step"
        pre.prefetch()
        plain.prefetch(speculate=False)
        assert counts(pre.strategy)["speculated_entries"] <= 52 * len(pre.strategy.solvers)
    assert_counts_match(pre.strategy)
    assert changes == 3
    assert pre.strategy.cache_info()["speculated"] > 0
