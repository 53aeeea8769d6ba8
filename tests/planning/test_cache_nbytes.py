"""``StructureCache.nbytes`` (the bytes ``cache_info`` reports, issue 20's bounded memory)
against the arrays of the cached structures enumerated field by field here, and against the
numpy memory that dropping the cache gives back (tracemalloc's numpy domain)."""

from __future__ import annotations

import dataclasses
import gc
import tracemalloc

import numpy as np

from centauro_gait import WalkingMPC
from centauro_gait.planning.cart_table import discretize
from centauro_gait.scenario import load_scenario


def _arrays(v) -> list[np.ndarray]:
    """The arrays of one structure field, by the field's kind."""
    if isinstance(v, np.ndarray):
        return [v]
    if dataclasses.is_dataclass(v):  # the footspan rows (26)
        return [a for a in vars(v).values() if isinstance(a, np.ndarray)]
    if isinstance(v, dict):  # gradient maps, turning data
        return [a for x in v.values() for a in _arrays(x)]
    if isinstance(v, (tuple, list)):  # point groups and points
        return [a for x in v for a in _arrays(x)]
    return []


def _base(a: np.ndarray) -> np.ndarray:
    while isinstance(a.base, np.ndarray):
        a = a.base
    return a


def test_cache_bytes_count_every_array_of_the_structures_once():
    sc = load_scenario("report")
    p = sc.make_params()
    mpc = WalkingMPC(p, fast=True)
    A, B = discretize(p.dt)
    x = np.zeros(6)
    tracemalloc.start()
    try:
        for k in range(80):
            plan = mpc.step(x, sc.v_ref(3.0 + k * p.dt))  # walking: swings, footspan rows
            mpc.prefetch()  # not told: the speculated store too
            x = A @ x + B @ plan.jerk[0]
        caches = [s.structures for s in mpc.strategy.solvers.values()]
        held = [st for c in caches for st in (*c._cache.values(), *c._spec.values())]
        bases = {}
        for st in held:
            for f in dataclasses.fields(st):
                for a in _arrays(getattr(st, f.name)):
                    b = _base(a)
                    bases[id(b)] = b.nbytes
        got = sum(c.nbytes() for c in caches)
        assert len(caches) == 1 and got == sum(bases.values())
        assert any(st.footspan.C.size for st in held)  # the shared rows are among them
        del held, st  # then only the cache holds its structures
        # what dropping the cache frees is held by it (the rest is shared with the model)
        for s in mpc.strategy.solvers.values():
            s._ahead = s.last = None
        mpc.last_plan = None
        dom = tracemalloc.DomainFilter(True, np.lib.tracemalloc_domain)
        gc.collect()
        before = sum(t.size for t in tracemalloc.take_snapshot().filter_traces([dom]).traces)
        for c in caches:
            c._cache.clear(), c._spec.clear(), c._fsp.clear()
        gc.collect()
        after = sum(t.size for t in tracemalloc.take_snapshot().filter_traces([dom]).traces)
    finally:
        tracemalloc.stop()
    assert 0.9 * got < before - after <= got
