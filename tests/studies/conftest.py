"""Fixtures of the study tests: the smoke study and a Dask cluster of separate processes on
127.0.0.1 (the smoke study's serial rows and local run: test_cluster.py, their only user)."""

from __future__ import annotations

import pytest

from centauro_gait.studies.study import load_study

from .study_helpers import SMOKE, DaskProcesses


@pytest.fixture(scope="session")
def smoke():
    return load_study(SMOKE)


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
