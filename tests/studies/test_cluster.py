"""The smoke study on Dask: its embedded LocalCluster run gives the rows computed serially in
this process, a cluster of separate processes on 127.0.0.1 the same rows as the local run; and
on that cluster every row exactly once when a worker is killed, and --resume after SIGINT.

The serial rows and the local run are fixtures of this module (not of the session): xdist's
``--dist loadscope`` runs a module in one process, so every test that reads them shares one
computation (as session fixtures, each process that ran one of their users computed them)."""

from __future__ import annotations

import json
import signal
import time

import pyarrow.parquet as pq
import pytest

import centauro_gait
from centauro_gait.studies.execute import run_study
from centauro_gait.studies.figures import standard_figures
from centauro_gait.studies.study import load_study
from centauro_gait.studies.tasks import EXIT_CLASSES, case_spec, walk_row

from .study_helpers import SMOKE, comparable, sweep

#: 12 walks of 8 s (about 1 s each): long enough to be interrupted half-way.
LONG = """
[study]
name = "long"
seed = 3
[scenario]
duration = 8.0
[[scenario.segment]]
start = 0.0
v = [0.0, 0.0]
[[scenario.segment]]
start = 1.0
v = [0.1, 0.0]
[random]
n = 12
vx = {uniform = [0.02, 0.15]}
vy = {uniform = [-0.05, 0.05]}
"""


@pytest.fixture(scope="module")
def serial_smoke_rows(smoke):
    """The reference: every case of the smoke study walked in this process, one by one."""
    return [walk_row(case_spec(c)) for c in smoke.cases]


@pytest.fixture(scope="module")
def local_smoke(smoke, tmp_path_factory):
    """The smoke study run by run_study on its embedded LocalCluster of 2 workers."""
    out = tmp_path_factory.mktemp("local_smoke")
    return run_study(smoke, out=out, workers=2, progress=False)


def _rows_when(path, at_least: int, proc, timeout: float = 120.0) -> int:
    """Wait until the table at ``path`` holds ``at_least`` rows; their number."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        assert proc.poll() is None, proc.communicate()
        if path.exists():
            n = pq.read_metadata(path).num_rows
            if n >= at_least:
                return n
        time.sleep(0.05)
    raise AssertionError(f"{path}: fewer than {at_least} rows after {timeout} s")


def test_local_cluster_rows_equal_serial_rows(local_smoke, serial_smoke_rows, smoke):
    assert local_smoke.computed == len(smoke.cases) == 16 and local_smoke.workers == 2
    t = pq.read_table(local_smoke.path)  # read back with pyarrow alone
    rows = t.to_pylist()
    assert comparable(rows) == comparable(serial_smoke_rows)
    assert [r["index"] for r in rows] == list(range(16))
    assert {r["exit_class"] for r in rows} <= set(EXIT_CLASSES)
    assert all(r["survived"] == (r["exit_class"] == "ok") for r in rows)
    assert len({r["worker"] for r in rows}) == 2  # both workers walked
    meta = t.schema.metadata
    assert meta[b"study"].decode() == SMOKE.read_text()
    assert meta[b"library_version"].decode() == centauro_gait.__version__
    assert meta[b"format_version"] == b"1" and meta[b"kind"] == b"walks"


def test_heat_map_numbers_come_from_the_table(local_smoke, tmp_path):
    written = standard_figures(local_smoke.path, tmp_path)
    names = [
        "heatmap_tracking_error.json",
        "heatmap_tracking_error.md",
        "heatmap_tracking_error.png",
    ]
    assert sorted(p.name for p in written) == names
    data = json.loads((tmp_path / names[0]).read_text())
    rows = pq.read_table(local_smoke.path).to_pylist()
    for cell in data["cells"]:
        sel = [r for r in rows if r["params.alpha"] == cell["x"] and r["planner"] == cell["y"]]
        ok = [r["tracking_error"] for r in sel if r["exit_class"] == "ok"]
        assert cell["walks"] == len(sel) == 4
        assert cell["not_ok"] == len(sel) - len(ok)
        assert cell["mean"] == (sum(ok) / len(ok) if ok else None)


def test_scheduler_gives_the_local_rows(dask_cluster, local_smoke, tmp_path):
    p = sweep(str(SMOKE), "--out", str(tmp_path), "--scheduler", dask_cluster.address, "--quiet")
    out, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    rows = pq.read_table(tmp_path / "study.parquet").to_pylist()
    local = pq.read_table(local_smoke.path).to_pylist()
    assert comparable(rows) == comparable(local)
    # walked by the cluster's worker processes (their pids, asked of each worker)
    assert {int(r["worker"].rsplit(":", 1)[1]) for r in rows} <= dask_cluster.worker_pids()


def test_resume_after_sigint_recomputes_nothing_done(dask_cluster, tmp_path):
    study_file = tmp_path / "long.toml"
    study_file.write_text(LONG)
    out = tmp_path / "out"
    p = sweep(str(study_file), "--out", str(out), "--scheduler", dask_cluster.address)
    _rows_when(out / "study.parquet", 2, p)
    p.send_signal(signal.SIGINT)
    _, err = p.communicate(timeout=120)
    assert p.returncode == 130, err
    assert err.strip().splitlines()[-1] == "centauro-gait: interrupted"
    before = pq.read_table(out / "study.parquet").to_pylist()
    assert 2 <= len(before) < 12, "the study was not interrupted half-way"
    study = load_study(study_file)
    t0 = time.time()
    res = run_study(study, out=out, resume=True, scheduler=dask_cluster.address, progress=False)
    assert (res.computed, res.reused, res.rows) == (12 - len(before), len(before), 12)
    after = pq.read_table(out / "study.parquet").to_pylist()
    by_key = {r["key"]: r for r in after}
    assert len(by_key) == len(after) == 12
    assert set(by_key) == {case_spec(c).key for c in study.cases}
    for r in before:  # kept as they were: same start time and worker, not walked again
        assert by_key[r["key"]] == r
    assert sum(r["started"] >= t0 for r in after) == 12 - len(before)


def test_killed_worker_still_every_row_once(own_dask_cluster, tmp_path):
    study_file = tmp_path / "long.toml"
    study_file.write_text(LONG)
    out = tmp_path / "out"
    p = sweep(str(study_file), "--out", str(out), "--scheduler", own_dask_cluster.address)
    n = _rows_when(out / "study.parquet", 2, p)
    own_dask_cluster.kill_worker(0)
    _, err = p.communicate(timeout=300)
    assert p.returncode == 0, err
    assert n < 12, "the worker was killed after the study"
    rows = pq.read_table(out / "study.parquet").to_pylist()
    keys = [r["key"] for r in rows]
    assert len(keys) == len(set(keys)) == 12
    assert set(keys) == {case_spec(c).key for c in load_study(study_file).cases}
    assert all(r["exit_class"] == "ok" for r in rows)
