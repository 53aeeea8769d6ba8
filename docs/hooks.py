"""mkdocs hook: regenerate ``docs/figures/`` from the example notebooks before the build.

``mkdocs build`` executes every notebook of ``examples/`` (nbclient, a fresh kernel each) with
``CENTAURO_FIGURES=docs/figures``; each writes its PNG (Table 1: a markdown table) there, and
``docs/figures.md`` shows them. Nothing generated is committed (``docs/figures/`` is
gitignored), so the site never carries stale images. The kernels import ``centauro_gait`` from
this checkout's ``src/`` first. ``CENTAURO_FAST=1 mkdocs build`` makes the short figures of the
test suite (seconds instead of about two minutes). Under ``mkdocs serve`` the notebooks run
once per process, not on every reload.
"""

from __future__ import annotations

import logging
import os
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
FIGURES = ROOT / "docs" / "figures"
NOTEBOOKS = (
    "table1",
    "fig2_velocity",
    "fig3_timing",
    "fig4_push",
    "fig5_support",
    "fig6_snapshots",
)

log = logging.getLogger("mkdocs.hooks.figures")
_done = False


def on_pre_build(config, **kwargs) -> None:
    global _done
    if _done:
        return
    import nbformat
    from nbclient import NotebookClient

    FIGURES.mkdir(parents=True, exist_ok=True)
    for old in FIGURES.iterdir():
        old.unlink()
    env = {
        "CENTAURO_FIGURES": str(FIGURES),
        "PYTHONPATH": os.pathsep.join(filter(None, [str(ROOT / "src"),
                                                    os.environ.get("PYTHONPATH")])),
        "OPENBLAS_NUM_THREADS": "1",
        "OMP_NUM_THREADS": "1",
        "MKL_NUM_THREADS": "1",
    }
    saved = {k: os.environ.get(k) for k in env}
    os.environ.update(env)  # the kernels inherit this environment
    try:
        for name in NOTEBOOKS:
            path = EXAMPLES / f"{name}.ipynb"
            if not path.exists():
                log.warning("figures: %s is missing, its figure will be missing", path)
                continue
            t0 = time.perf_counter()
            nb = nbformat.read(path, as_version=4)
            NotebookClient(nb, timeout=900, kernel_name="python3",
                           resources={"metadata": {"path": str(EXAMPLES)}}).execute()
            log.info("figures: %s.ipynb executed in %.1f s", name, time.perf_counter() - t0)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    _done = True
