"""What the held prefetch path keeps between periods (issue 20's memory bound).

``WalkingMPC.prefetch()`` not told the next command speculates the command classes of the next
step (:meth:`~centauro_gait.planning.solve.strategies.CachedStrategy.speculate`). Two things
kept its peak RSS above 1.5x the naive path's (``benchmarks/bench_memory.py``): the gradient
maps it memoised on the walk's own structures for classes no step met, and the footspan rows
of every combination it met (full rows, and a copy of the active ones on each structure).
These tests walk the held path with command changes (straight, sideways, a turn, a stop) next
to the plain fast path and check that the plans are the plain path's, that no map speculation
added to a structure of the LRU outlives the next period unless a step or the held prefetch
used it (recorded here by wrapping the solver's map memo, not by the store's bookkeeping),
and that the structures of one footspan combination share its rows, equal to the full rows'
active ones built anew.
"""

import numpy as np
import pytest

from centauro_gait import WalkingMPC
from centauro_gait.planning.params import Params
from centauro_gait.planning.qp.footspan import footspan_rows
from centauro_gait.planning.solve import cached, strategies

CMDS = (
    [(0.0, 0.0, 0.0)] * 10
    + [(0.1, 0.0, 0.0)] * 40
    + [(0.0, 0.05, 0.0)] * 30
    + [(0.06, 0.0, 0.2)] * 30
    + [(0.0, 0.0, 0.0)] * 20
)


def _recorded_walk(monkeypatch):
    """(plain fast planner, held-prefetch planner, per period the maps speculation added to
    structures of the LRU that are still held and unused after the next period's prefetch).

    A map is (structure, template) of ``CachedQPSolver._template_maps``; speculation's calls
    are those made inside ``CachedStrategy.speculate``; a call from anywhere else (a step, the
    held prefetch) uses the map."""
    state = {"spec": False, "period": 0}
    pending: dict = {}  # (id(st), template) -> (st, period added)

    orig_maps = cached.CachedQPSolver._template_maps
    orig_spec = strategies.CachedStrategy.speculate

    def maps(self, st, phase, template):
        had = template is None or template in st.templates
        out = orig_maps(self, st, phase, template)
        if not state["spec"]:
            pending.pop((id(st), template), None)  # used
        elif not had and any(s is st for s in self.structures._cache.values()):
            pending[(id(st), template)] = (st, state["period"])
        return out

    def speculate(self, *args, **kw):
        state["spec"] = True
        try:
            return orig_spec(self, *args, **kw)
        finally:
            state["spec"] = False

    monkeypatch.setattr(cached.CachedQPSolver, "_template_maps", maps)
    monkeypatch.setattr(strategies.CachedStrategy, "speculate", speculate)
    p = Params()
    plain, pre = WalkingMPC(p, fast=True), WalkingMPC(p, fast=True)
    x, stale, added = np.zeros(6), [], 0
    for k, cmd in enumerate(CMDS):
        pa = plain.step(x, cmd)
        pb = pre.step(x, cmd)
        for f in ("com", "zmp", "footholds", "yaw"):
            dev = np.abs(getattr(pb, f) - getattr(pa, f)).max()
            assert dev <= 1e-9, f"step {k}: {f} differs by {dev:.1e} from the plain fast path"
        state["period"] = k
        pre.prefetch()
        added += sum(1 for _, per in pending.values() if per == k)
        solvers = pre.strategy.solvers.values()
        lru = {id(s): s for sv in solvers for s in sv.structures._cache.values()}
        for (sid, template), (st, per) in list(pending.items()):
            if per < k:  # a later period's prefetch has run: dropped unless used
                if lru.get(sid) is st and template in st.templates:
                    stale.append((k, per, template))
                del pending[(sid, template)]
        x = pa.state[1]
    return plain, pre, stale, added


@pytest.fixture(scope="module")
def walk():
    with pytest.MonkeyPatch.context() as mp:
        return _recorded_walk(mp)


def test_held_prefetch_drops_unused_speculated_maps_and_keeps_the_plan(walk):
    _, pre, stale, added = walk
    assert added > 0, "speculation added no map to the walk's structures: nothing tested"
    assert not stale, f"{len(stale)} unused speculated maps kept, first {stale[:3]}"
    assert pre.strategy.cache_info(nbytes=False)["speculated"] > 0


def test_structures_share_the_active_footspan_rows(walk):
    p = Params()
    _, pre, _, _ = walk
    lay = pre.strategy.maps.layout
    seen = {}
    for solver in pre.strategy.solvers.values():
        c = solver.structures
        held = list(c._cache.items()) + list(c._spec.items())
        for key, st in held:
            combos = key[4]  # phase_cache.structure_key: the footspan combinations
            seen.setdefault(combos, set()).add(id(st.footspan))
            act, rows = c._fsp[combos]
            assert st.footspan is rows
            full = footspan_rows(p, lay, combos)  # built anew: the reference
            ref = full.subset(np.flatnonzero(full.active))
            np.testing.assert_array_equal(st.fsp_act, np.flatnonzero(full.active))
            for f in ("C", "F", "active", "lo", "hi"):
                np.testing.assert_array_equal(getattr(st.footspan, f), getattr(ref, f))
                assert not getattr(st.footspan, f).flags.writeable
    assert len(seen) > 1
    assert all(len(ids) == 1 for ids in seen.values())
