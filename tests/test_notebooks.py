"""The report-reproduction notebooks and example scripts of ``examples/`` run (fast mode).

Every notebook is executed top to bottom with ``CENTAURO_FAST=1`` (short walks); a cell that
raises fails the test. The kernel imports the same ``centauro_gait`` as this test process
(its parent directory is put first on the kernel's ``PYTHONPATH``).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

import centauro_gait

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
NOTEBOOKS = sorted(EXAMPLES.glob("*.ipynb"))
SCRIPTS = sorted(EXAMPLES.glob("*.py"))


def _env(tmp_path: Path) -> dict[str, str]:
    env = dict(os.environ)
    pkg_parent = str(Path(centauro_gait.__file__).resolve().parents[1])
    env["PYTHONPATH"] = os.pathsep.join([pkg_parent, *filter(None, [env.get("PYTHONPATH")])])
    env["CENTAURO_FAST"] = "1"
    env["CENTAURO_FIGURES"] = str(tmp_path / "figures")
    env["MPLBACKEND"] = "Agg"
    for var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
        env[var] = "1"  # small matrices: BLAS threads only slow the MPC down
    return env


def test_examples_present():
    names = {p.name for p in NOTEBOOKS} | {p.name for p in SCRIPTS}
    expected = {
        "table1.ipynb",
        "fig2_velocity.ipynb",
        "fig3_timing.ipynb",
        "fig4_push.ipynb",
        "fig5_support.ipynb",
        "fig6_snapshots.ipynb",
        "plan_one_step.py",
        "run_scenario.py",
        "run_ik.py",
    }
    assert expected <= names, expected - names


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_committed_without_outputs(path):
    nbformat = pytest.importorskip("nbformat")
    nb = nbformat.read(path, as_version=4)
    for i, cell in enumerate(nb.cells):
        if cell.cell_type == "code":
            assert cell.outputs == [], f"{path.name} cell {i} has outputs: strip them"
            assert cell.execution_count is None, f"{path.name} cell {i} has an execution count"
    assert nb.cells[0].cell_type == "markdown", "first cell: what the report shows vs ours"


@pytest.mark.scenario
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.stem)
def test_notebook_runs(path, tmp_path, monkeypatch):
    nbformat = pytest.importorskip("nbformat")
    nbclient = pytest.importorskip("nbclient")
    pytest.importorskip("ipykernel")
    if path.stem == "fig6_snapshots":
        pytest.importorskip("pinocchio")
    for key, value in _env(tmp_path).items():
        monkeypatch.setenv(key, value)  # the kernel inherits this environment
    nb = nbformat.read(path, as_version=4)
    client = nbclient.NotebookClient(
        nb, timeout=300, kernel_name="python3", resources={"metadata": {"path": str(tmp_path)}}
    )
    client.execute()  # raises CellExecutionError on the first failing cell
    written = list((tmp_path / "figures").iterdir())
    assert written, f"{path.name} wrote no figure into CENTAURO_FIGURES"


@pytest.mark.scenario
@pytest.mark.parametrize("path", SCRIPTS, ids=lambda p: p.stem)
def test_example_script_runs(path, tmp_path):
    if path.stem == "run_ik":
        pytest.importorskip("pinocchio")
    args = [sys.executable, str(path), "--fast"]
    if path.stem != "plan_one_step":
        args += ["--out", str(tmp_path / "out")]
    res = subprocess.run(
        args, cwd=tmp_path, env=_env(tmp_path), capture_output=True, text=True, timeout=300
    )
    assert res.returncode == 0, res.stderr[-3000:]
    assert res.stdout.strip()


def test_the_notebooks_extra_installs_what_getting_started_runs():
    tomllib = pytest.importorskip("tomllib" if sys.version_info >= (3, 11) else "tomli")

    root = Path(__file__).resolve().parents[1]
    extras = tomllib.loads((root / "pyproject.toml").read_text())["project"][
        "optional-dependencies"
    ]
    names = {req.split(">")[0].split("[")[0].strip() for req in extras["notebooks"]}
    assert {"jupyterlab", "nbconvert", "ipykernel"} <= names, names
    page = (root / "docs" / "getting-started.md").read_text()
    assert 'pip install ".[notebooks]"' in page
    assert "jupyter lab examples/" in page and "jupyter nbconvert --execute" in page
