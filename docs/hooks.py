"""mkdocs hook: regenerate ``docs/figures/`` and ``docs/walks/`` before the build.

``mkdocs build`` executes every notebook of ``examples/`` (nbclient, a fresh kernel each) with
``CENTAURO_FIGURES=docs/figures``; each writes its PNG (Table 1: a markdown table) there, and
``docs/figures.md`` shows them. Nothing generated is committed (``docs/figures/`` is
gitignored), so the site never carries stale images. The kernels import ``centauro_gait`` from
this checkout's ``src/`` first. ``CENTAURO_FAST=1 mkdocs build`` makes the short figures of the
test suite (seconds instead of about two minutes). Under ``mkdocs serve`` the notebooks run
once per process, not on every reload.

It then writes ``docs/walks/report_walk.html``, the 3-D viewer's self-contained HTML of the
``report`` walk that ``docs/viewer.md`` embeds, with the commands a user types
(``centauro-gait walk``, ``ik``, ``view --html``; ``CENTAURO_FAST=1``: a 10 s forward walk
instead of the 60 s one). Without the ``viewer`` extra (meshcat, Pinocchio) it is skipped
with a warning and the page's frame stays empty. ``docs/figures/params.md``, the table of
every ``Params`` field with its default (from the dataclass) and its description with units
(from the class docstring), is included by ``docs/api.md``.
"""

from __future__ import annotations

import dataclasses
import logging
import os
import re
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = ROOT / "examples"
FIGURES = ROOT / "docs" / "figures"
WALKS = ROOT / "docs" / "walks"
SHORT_WALK = """\
duration = 10.0
[[segment]]
start = 0.0
v = [0.0, 0.0]
[[segment]]
start = 3.0
v = [0.1, 0.0]
"""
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
        "PYTHONPATH": os.pathsep.join(
            filter(None, [str(ROOT / "src"), os.environ.get("PYTHONPATH")])
        ),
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
            NotebookClient(
                nb,
                timeout=900,
                kernel_name="python3",
                resources={"metadata": {"path": str(EXAMPLES)}},
            ).execute()
            log.info("figures: %s.ipynb executed in %.1f s", name, time.perf_counter() - t0)
    finally:
        for k, v in saved.items():
            if v is None:
                os.environ.pop(k, None)
            else:
                os.environ[k] = v
    params_table(FIGURES / "params.md")
    fast = os.environ.get("CENTAURO_FAST", "") not in ("", "0")
    walk_html(WALKS / "report_walk.html", env, fast=fast)
    _done = True


def params_table(out: Path) -> None:
    """Markdown table of the ``Params`` fields: name, default, description (units)."""
    sys.path.insert(0, str(ROOT / "src"))
    from centauro_gait.planning.params import Params

    doc = Params.__doc__.split("Attributes:", 1)[1]
    entries, name = {}, None
    for line in doc.split("\n"):
        m = re.match(r"\s{8}(\w[\w, ]*):\s*(.*)", line)
        if m:
            name = m[1]
            entries[name] = m[2]
        elif name and line.strip():
            entries[name] += " " + line.strip()
    desc = {}
    for names, text in entries.items():
        for n in names.split(","):
            desc[n.strip()] = text
    rows = ["| field | default | meaning (units) |", "|---|---|---|"]
    for f in dataclasses.fields(Params):
        default = f.default if f.default is not dataclasses.MISSING else f.default_factory()
        text = desc.get(f.name, "").replace("|", "\\|")
        text = re.sub(r":\w+:`~?\.?([^`]+)`", r"`\1`", text)  # reST roles as code
        rows.append(f"| `{f.name}` | `{default!r}` | {text} |")
    out.write_text("\n".join(rows) + "\n")


def walk_html(out: Path, env: dict[str, str], fast: bool) -> None:
    """``docs/walks/report_walk.html`` from a walk made with the CLI (short one in fast mode)."""
    import importlib.util

    missing = [m for m in ("meshcat", "pinocchio") if importlib.util.find_spec(m) is None]
    if missing:
        log.warning("viewer: no %s (the viewer extra); docs/walks/ not written", missing)
        return
    out.parent.mkdir(parents=True, exist_ok=True)
    cli = [sys.executable, "-c", "from centauro_gait.cli import main; raise SystemExit(main())"]
    full_env = {**os.environ, **env}
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory(prefix="centauro_docs_walk_") as tmp:
        run, scenario = Path(tmp) / "run", "report"
        if fast:
            scenario = str(Path(tmp) / "short.toml")
            Path(scenario).write_text(SHORT_WALK)
        for args in (
            ["walk", "--scenario", scenario, "--out", str(run), "--quiet", "--no-plots"],
            ["ik", str(run), "--quiet", "--no-plots"],
            ["view", str(run), "--html", str(out), "--quiet"],
        ):
            res = subprocess.run([*cli, *args], env=full_env, capture_output=True, text=True)
            if res.returncode != 0:
                log.warning("viewer: centauro-gait %s failed: %s", args[0], res.stderr.strip())
                return
    log.info("viewer: %s written in %.1f s", out.relative_to(ROOT), time.perf_counter() - t0)
