"""Fixtures of the study tests: the smoke study, its rows computed serially in this process,
a local Dask run of it, and a Dask cluster of separate processes on 127.0.0.1."""

from __future__ import annotations

import pytest

from centauro_gait.studies.study import load_study

from .study_helpers import SMOKE, DaskProcesses


@pytest.fixture(scope="session")
def smoke():
    return load_study(SMOKE)


@pytest.fixture(scope="session")
def serial_smoke_rows(smoke):
    """The reference: every case of the smoke study walked in this process, one by one."""
    from centauro_gait.studies.tasks import case_spec, walk_row

    return [walk_row(case_spec(c)) for c in smoke.cases]


@pytest.fixture(scope="session")
def local_smoke(smoke, tmp_path_factory):
    """The smoke study run by run_study on its embedded LocalCluster of 2 workers."""
    from centauro_gait.studies.execute import run_study

    out = tmp_path_factory.mktemp("local_smoke")
    res = run_study(smoke, out=out, workers=2, progress=False)
    return res


@pytest.fixture(scope="module")
def dask_cluster():
    cluster = DaskProcesses(2)
    try:
        yield cluster
    finally:
        cluster.close()


@pytest.fixture
def own_dask_cluster():
    """A cluster for one test (one that kills a worker)."""
    cluster = DaskProcesses(2)
    try:
        yield cluster
    finally:
        cluster.close()
