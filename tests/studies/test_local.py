"""A push study run on Dask gives the rows of the same searches computed serially in this process
(the smoke study's local run against its serial rows is in test_cluster.py, beside the cluster
tests that compare against that local run: one process computes it under xdist's loadscope)."""

from __future__ import annotations

import json

import pyarrow.parquet as pq

from centauro_gait.studies.execute import run_study, searches
from centauro_gait.studies.figures import standard_figures
from centauro_gait.studies.study import study_from_text
from centauro_gait.studies.tasks import walk_row

from .study_helpers import comparable

PUSH = """
[study]
name = "tiny-push"
kind = "push"
[scenario]
duration = 10.0
[[scenario.segment]]
start = 0.0
v = [0.0, 0.0]
[[scenario.segment]]
start = 2.0
v = [0.1, 0.0]
[grid]
planner = ["joint", "fixed"]
[push]
instants = [4.0]
directions = [270.0]
cap = 300.0
resolution = 80.0
probes = 2
settle = 2.0
"""


def _serial_search(search) -> list[dict]:
    """The k-ary search of one push search, written out as a plain loop: every round splits
    (lo, hi) at k points; the first failing probe is the new hi, the probe before it the new
    lo; no failure: the last probe is the new lo (round 0: cap*i/k, the cap survived: done)."""
    cfg, k = search.config, search.config.probes
    rows, lo, hi = [], 0.0, None
    for r in range(cfg.rounds):
        if r == 0:
            forces = [round(cfg.cap * (i + 1) / k, 2) for i in range(k)]
        elif hi is None or hi - lo <= cfg.resolution:
            break
        else:
            forces = [round(lo + (hi - lo) * (i + 1) / (k + 1), 2) for i in range(k)]
        got = [walk_row(search.spec(r, i, f)) for i, f in enumerate(forces)]
        rows += got
        fail = next((i for i, g in enumerate(got) if not g["survived"]), None)
        if fail is None:
            lo = forces[-1]
        else:
            hi = forces[fail]
            lo = forces[fail - 1] if fail else lo
    return rows


def test_push_study_equals_serial_search(tmp_path):
    study = study_from_text(PUSH)
    res = run_study(study, out=tmp_path, workers=2, progress=False)
    rows = pq.read_table(res.path).to_pylist()
    serial = [row for s in searches(study) for row in _serial_search(s)]
    assert comparable(rows) == comparable(serial)
    assert res.computed == len(rows) == len(serial)
    assert any(r["round"] == 1 for r in rows)  # a search went on after round 0 ...
    assert any(r["exit_class"] == "fall" for r in rows)  # ... because a push made it fall
    written = standard_figures(res.path, tmp_path)
    assert {p.name for p in written} == {"push_map.json", "push_map.md", "push_map.png"}
    data = json.loads((tmp_path / "push_map.json").read_text())
    assert len(data["searches"]) == 2 and study.search.rounds == 2
    for e in data["searches"]:
        mine = [r for r in serial if r["search_key"] == e["search_key"]]
        ok = [r["push_magnitude"] for r in mine if r["survived"]]
        bad = [r["push_magnitude"] for r in mine if not r["survived"]]
        assert e["failed"] == (min(bad) if bad else None)
        assert e["largest"] == max([m for m in ok if not bad or m < min(bad)], default=0.0)
        assert e["at_cap"] == (not bad)
