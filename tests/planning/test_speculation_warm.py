"""The warm start by structural row id (``solve/working_set.sense_by_id``, issue 20): a step
whose inputs differ from the prepared ones (a command not told) starts DAQP from prefetch's
working set moved onto its own structure's rows. Checked against a row-by-row construction,
and in the MPC: with it the plans stay the reference path's."""

import numpy as np
from test_cached import TIGHT, _global_dev

from centauro_gait import WalkingMPC
from centauro_gait.planning.cart_table import discretize
from centauro_gait.planning.params import Params
from centauro_gait.planning.solve import cached
from centauro_gait.planning.solve.working_set import ACTIVE, INF, LOWER, sense_by_id


def test_sense_by_id_against_rows():
    rng = np.random.default_rng(2)
    ids = rng.choice([0, ACTIVE, ACTIVE | LOWER], size=300).astype(np.int32)
    ids0 = ids.copy()
    row_id = rng.permutation(300)[:120]
    lo = np.where(rng.random(120) < 0.3, -INF, -1.0)
    hi = np.where(rng.random(120) < 0.3, INF, 1.0)
    got = sense_by_id(ids, row_id, lo, hi)
    for r, (i, a, b) in enumerate(zip(row_id, lo, hi, strict=True)):
        s = int(ids[i])
        if s == ACTIVE and b >= INF or s == ACTIVE | LOWER and a <= -INF:
            s = 0
        assert got[r] == s, f"row {r}"
    assert np.array_equal(ids, ids0)  # not changed in place


def test_unannounced_changes_start_from_the_predicted_set_and_keep_the_plan(monkeypatch):
    """Joystick commands changed every 1.5 s (direction, stop, start), prefetch not told: the
    change steps take the id-mapped working set (counted by a spy), and every plan is the
    reference path's (1e-6 m)."""
    used = []
    orig = cached.CachedQPSolver._ahead_sense

    def spy(self, *a):
        out = orig(self, *a)
        used.append(out is not None)
        return out

    monkeypatch.setattr(cached.CachedQPSolver, "_ahead_sense", spy)
    p = Params()
    ref, pre = WalkingMPC(p, fast=False, solver_settings=TIGHT), WalkingMPC(p, fast=True)
    A, B = discretize(p.dt)
    cmds = [(0.1, 0.0), (0.03, -0.06), (0.0, 0.0), (-0.08, 0.02), (0.05, 0.07), (0.12, -0.02)]
    x = np.zeros(6)
    for k in range(180):
        v = np.array(cmds[(k // 30) % len(cmds)])
        pa, pb = ref.step(x, v), pre.step(x, v)
        assert _global_dev(pa, pb) < 1e-6, f"step {k}"
        pre.prefetch()
        x = A @ x + B @ pa.jerk[0]
    assert sum(used) >= 3  # changes at a touchdown may not match the predicted feet
