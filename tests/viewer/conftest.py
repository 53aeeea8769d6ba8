"""Fixtures of the viewer tests (the run directory: :mod:`viewer_run`)."""

from __future__ import annotations

import pytest
from viewer_run import write_run


@pytest.fixture(scope="session")
def run_dir(tmp_path_factory):
    """A small run directory (trajectory, summary, joints) shared by the viewer tests."""
    return write_run(tmp_path_factory.mktemp("viewer_run"))


@pytest.fixture(scope="session")
def recorded(run_dir):
    """(MeshCat commands, view data) of the run, drawn without a server."""
    from centauro_gait.viewer.export import record_walk

    return record_walk(run_dir)


@pytest.fixture(scope="session")
def html(run_dir, tmp_path_factory):
    """The HTML of the run, written by ``write_html`` into a directory of its own."""
    from centauro_gait.viewer.export import write_html

    return write_html(run_dir, tmp_path_factory.mktemp("viewer_html") / "walk.html")
