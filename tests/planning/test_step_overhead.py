"""The per-step shortcuts of issue 20 give what the plain code gives: the cached hash of
``Params``, ``Plan.with_yaw`` against ``dataclasses.replace``, and the gait's memoised slot
shortening against its unmemoised computation."""

from __future__ import annotations

import pickle
from dataclasses import fields, replace

import numpy as np

from centauro_gait import Params, WalkingMPC
from centauro_gait.planning.gait import CrawlGait


def test_params_hash_is_cached_and_not_pickled():
    p = Params(alpha=0.4, partition="left-right")
    ref = hash(tuple(getattr(p, f.name) for f in fields(p) if f.compare))
    assert hash(p) == ref and hash(p) == ref  # the second from the cache
    q = pickle.loads(pickle.dumps(p))
    assert "_hash" not in q.__dict__  # a string's hash is per process: recomputed
    assert q == p and hash(q) == hash(p)
    r = p.replace(alpha=0.6)
    assert "_hash" not in r.__dict__ and r != p
    assert hash(r) == hash(tuple(getattr(r, f.name) for f in fields(r) if f.compare))
    assert {p: 1}[Params(alpha=0.4, partition="left-right")] == 1


def test_with_yaw_equals_replace():
    p = Params()
    mpc = WalkingMPC(p, fast=True)
    plan = mpc.step(np.zeros(6), np.array([0.05, 0.02]))
    yaw = np.linspace(0.0, 0.1, p.M + 1)
    a, b = plan.with_yaw(yaw), replace(plan, yaw=yaw.copy())
    assert type(a) is type(b) and a is not plan
    for f in fields(b):
        x, y = getattr(a, f.name), getattr(b, f.name)
        if isinstance(y, np.ndarray):
            np.testing.assert_array_equal(x, y)
        else:
            assert x is y or x == y, f.name
    assert a.yaw is not yaw and plan.yaw is not a.yaw  # copied, the original plan unchanged
    yaw[:] = 7.0
    assert a.yaw[-1] == 0.1


def test_memoised_shortening_equals_the_computation():
    rng = np.random.default_rng(3)
    p = Params()
    gait = CrawlGait(p)
    vs = [np.zeros(2), np.array([0.001, 0.0])]
    vs += [rng.uniform([-0.2, -0.12], [0.2, 0.12]) for _ in range(40)]
    calls = 0
    for _ in range(400):
        v = vs[int(rng.integers(len(vs)))]
        gait.wz = float(rng.choice([0.0, 0.0, 0.05, -0.2, 0.3]))
        for _ in range(int(rng.integers(1, 3))):  # repeats hit the memo
            assert gait._short(v) == gait._shortening(v)
            calls += 1
    assert calls > 400
    assert {gait._short(v) for v in vs} != {0}  # some speeds shorten the slots
