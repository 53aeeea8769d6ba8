"""Quickstart 1 of the README, measured as a new user runs it: fresh clone, fresh venv.

    python benchmarks/quickstart.py --json docs/data/quickstart.json [--branch NAME]

Clones this repository (``--branch``, default the checked-out one) into a temporary folder,
makes a venv there and runs, timed, in one shell as the README gives it::

    pip install ".[robot]" && centauro-gait walk --scenario report --out results/report --ik

then records the size of ``results/report`` (``du -sb``) and of each file in it, the load
(``uptime``) before and after, and the times of the install and of the walk apart. The pip
cache is not cleared (``pip_cache_bytes`` says how warm it was); ``PYTHONPATH`` is removed
from the environment so the walk runs the installed package.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
INSTALL = 'pip install ".[robot]"'
WALK = "centauro-gait walk --scenario report --out results/report --ik"


def _sh(cmd: str, cwd: Path, env: dict) -> tuple[float, subprocess.CompletedProcess]:
    t0 = time.perf_counter()
    res = subprocess.run(
        ["bash", "-c", cmd], cwd=cwd, env=env, capture_output=True, text=True, check=False
    )
    return time.perf_counter() - t0, res


def _du(path: Path) -> int:
    return int(subprocess.run(["du", "-sb", str(path)], capture_output=True, text=True,
                              check=True).stdout.split()[0])  # fmt: skip


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", default="docs/data/quickstart.json")
    ap.add_argument("--branch", default=None, help="branch to clone (default: the current one)")
    ap.add_argument("--keep", action="store_true", help="keep the temporary folder")
    args = ap.parse_args()
    branch = args.branch or subprocess.run(
        ["git", "-C", str(ROOT), "rev-parse", "--abbrev-ref", "HEAD"],
        capture_output=True, text=True, check=True,
    ).stdout.strip()  # fmt: skip
    work = Path(tempfile.mkdtemp(prefix="centauro_quickstart_"))
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    out: dict = {"branch": branch, "python": platform.python_version(), "command": {
        "install": INSTALL, "walk": WALK}}  # fmt: skip
    try:
        clone = work / "clone"
        subprocess.run(["git", "clone", "-q", "--branch", branch, str(ROOT), str(clone)],
                       check=True)  # fmt: skip
        out["commit"] = subprocess.run(["git", "-C", str(clone), "rev-parse", "HEAD"],
                                       capture_output=True, text=True).stdout.strip()  # fmt: skip
        subprocess.run([sys.executable, "-m", "venv", str(work / "venv")], check=True)
        act = f"source {work / 'venv' / 'bin' / 'activate'}"
        cache = subprocess.run(["bash", "-c", f"{act} && pip cache dir"], capture_output=True,
                               text=True, env=env).stdout.strip()  # fmt: skip
        out["pip_cache_bytes"] = _du(Path(cache)) if cache and Path(cache).exists() else 0
        out["pip_find_links"] = bool(env.get("PIP_FIND_LINKS"))  # wheels from a local folder
        out["uptime_before"] = os.popen("uptime").read().strip()
        out["load_before"] = list(os.getloadavg())
        t_install, res = _sh(f"{act} && {INSTALL}", clone, env)
        if res.returncode != 0:
            raise SystemExit(f"install failed:\n{res.stderr[-3000:]}")
        t_walk, res = _sh(f"{act} && {WALK}", clone, env)
        out["uptime_after"] = os.popen("uptime").read().strip()
        out["load_after"] = list(os.getloadavg())
        out["walk_exit"] = res.returncode
        out["walk_output_tail"] = res.stdout.strip().split("\n")[-12:]
        out["install_s"], out["walk_s"], out["total_s"] = t_install, t_walk, t_install + t_walk
        run = clone / "results" / "report"
        out["bytes"] = _du(run)
        out["files"] = {p.name: p.stat().st_size for p in sorted(run.iterdir()) if p.is_file()}
        out["mb"] = out["bytes"] / 1e6
        out["minutes"] = out["total_s"] / 60
    finally:
        if not args.keep:
            shutil.rmtree(work, ignore_errors=True)
    Path(args.json).write_text(json.dumps(out, indent=2) + "\n")
    print(json.dumps(out, indent=2))
    return 0 if out.get("walk_exit") == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
