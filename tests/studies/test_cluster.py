"""A study on a Dask cluster of separate processes on 127.0.0.1: the same rows as the local
run, every row exactly once when a worker is killed, and --resume after SIGINT."""

from __future__ import annotations

import signal
import time

import pyarrow.parquet as pq

from centauro_gait.studies.execute import run_study
from centauro_gait.studies.study import load_study
from centauro_gait.studies.tasks import case_spec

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
