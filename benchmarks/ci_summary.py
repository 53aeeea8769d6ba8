"""The suite's figures for README's *Tests* from the output of a CI dry run.

    rm -rf /tmp/ci && git clone -q . /tmp/ci && python -m venv /tmp/ci/.venv
    source /tmp/ci/.venv/bin/activate && cd /tmp/ci && (time bash .ci/run) > ci.log 2>&1
    python benchmarks/ci_summary.py ci.log [--json docs/data/ci_run.json] [--commit REV]

Reads pytest's last summary line (passed, skipped, xfailed, failed and its seconds) and bash's
``real`` time of the whole run (install included); writes them with the commit and the date.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from datetime import datetime, timezone
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]


def parse(text: str) -> dict:
    """The figures of a CI log (ValueError if it has no pytest summary)."""
    lines = [ln for ln in text.splitlines() if re.search(r"\d+ passed.* in [\d.]+s", ln)]
    if not lines:
        raise ValueError("no pytest summary line ('N passed ... in S s') in the log")
    last = lines[-1]
    out = {k: 0 for k in ("passed", "skipped", "xfailed", "failed", "errors")}
    for n, what in re.findall(r"(\d+) (passed|skipped|xfailed|failed|errors?)", last):
        out["errors" if what.startswith("error") else what] = int(n)
    out["pytest_s"] = float(re.search(r" in ([\d.]+)s", last).group(1))
    real = re.search(r"^real\s+(\d+)m([\d.]+)s", text, re.M)
    out["total_s"] = int(real.group(1)) * 60 + float(real.group(2)) if real else None
    workers = re.search(r"created: (\d+)/\d+ workers", text)
    out["workers"] = int(workers.group(1)) if workers else 1
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("log")
    ap.add_argument("--json", default=str(ROOT / "docs" / "data" / "ci_run.json"))
    ap.add_argument("--commit", default="", help="the commit the run tested (default: HEAD)")
    args = ap.parse_args(argv)
    try:
        data = parse(Path(args.log).read_text())
    except (OSError, ValueError) as exc:
        print(f"ci_summary: {args.log}: {exc}", file=sys.stderr)
        return 2
    commit = (
        args.commit
        or subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"], capture_output=True, text=True
        ).stdout.strip()
    )
    data |= {
        "pytest_min": data["pytest_s"] / 60,
        "total_min": None if data["total_s"] is None else data["total_s"] / 60,
        "commit": commit,
        "date": datetime.now(timezone.utc).isoformat(timespec="minutes"),
    }
    Path(args.json).write_text(json.dumps(data, indent=2) + "\n")
    print(json.dumps(data))
    return 0


if __name__ == "__main__":
    sys.exit(main())
