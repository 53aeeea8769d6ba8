"""Walks and counters several planning test modules share (computed once per process).

* :func:`reference_walk` / :func:`plain_walk`: the tight reference path's and the plain fast
  path's plans of a scenario driven by the reference's jerks (with the scenario's pushes),
  the walks ``test_cached``, ``test_prefetch_command`` and ``test_predicted_warm_start``
  compare their prefetching planners against. Both planners are deterministic functions of
  the measured states and commands, so the same walk recomputed per test gave the same plans.
* :func:`counts`: ``CachedStrategy.cache_info(nbytes=False)``, the counters without the byte
  counts (which walk every array of every cached structure: most of a prefetch test's time
  when read at every step); the tests reading them check once per walk that they equal
  ``cache_info()``'s (:func:`assert_counts_match`).
"""

from __future__ import annotations

import numpy as np

from centauro_gait import WalkingMPC
from centauro_gait.planning.cart_table import discretize, push_increment
from centauro_gait.scenario import Scenario

#: The reference path solved tightly: DAQP's default primal tolerance (1e-6 in its scaled
#: least-distance space) lets the reference violate constraints by up to ~1e-6 and move the
#: global solution by a few 1e-6; the fast path solves to 1e-9.
TIGHT = {"primal_tol": 1e-12}

_WALKS: dict[tuple, list] = {}


def reference_walk(sc: Scenario) -> list[tuple[np.ndarray, np.ndarray, object]]:
    """[(v_ref, x, plan)] per step of ``sc`` (dt of its params): the command at t = k dt, the
    measured state (m, m/s, m/s²) the step planned from and the plan of the reference path
    (``fast=False``, :data:`TIGHT`); the next state is the exact integration of the plan's
    first jerk plus the push increment of [t, t + dt] (cached per scenario)."""
    key = ("reference", repr(sc))
    if key not in _WALKS:
        p = sc.make_params()
        ref = WalkingMPC(p, fast=False, solver_settings=TIGHT)
        A, B = discretize(p.dt)
        x, out = np.zeros(6), []
        for k in range(int(round(sc.duration / p.dt))):
            t = k * p.dt
            v = sc.v_ref(t)
            pa = ref.step(x, v)
            out.append((v, x, pa))
            acc = sc.push_force(t, t + p.dt) / p.mass
            x = A @ x + B @ pa.jerk[0] + push_increment(acc, p.dt)
        _WALKS[key] = out
    return _WALKS[key]


def plain_walk(sc: Scenario) -> tuple[dict, list]:
    """(cache_info, plans) of the plain fast path (``fast=True``, no prefetch) on the states
    and commands of :func:`reference_walk`: its plans and its ``strategy.cache_info()`` after
    the walk (cached per scenario; the planner itself, tens of MB of structures, is not kept)."""
    key = ("plain", repr(sc))
    if key not in _WALKS:
        plain = WalkingMPC(sc.make_params(), fast=True)
        plans = [plain.step(x, v) for v, x, _ in reference_walk(sc)]
        _WALKS[key] = (plain.strategy.cache_info(), plans)
    return _WALKS[key]


def counts(strategy) -> dict:
    """``strategy.cache_info(nbytes=False)``: the counters without the byte counts, which walk
    every cached array (no assertion of these tests reads them)."""
    return strategy.cache_info(nbytes=False)


def assert_counts_match(strategy) -> None:
    """:func:`counts` equals the same fields of ``strategy.cache_info()``."""
    info = strategy.cache_info()
    got = counts(strategy)
    assert got == {k: info[k] for k in got}, (got, info)
