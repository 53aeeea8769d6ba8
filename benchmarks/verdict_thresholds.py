"""Write the verdict's thresholds (``centauro_gait.runs.verdict.Thresholds``) to
``docs/data/verdict_thresholds.json``, from which docs/files.md quotes them.

    python benchmarks/verdict_thresholds.py [--json docs/data/verdict_thresholds.json]
"""

from __future__ import annotations

import argparse
import json
from dataclasses import asdict
from pathlib import Path

from centauro_gait.runs.verdict import Thresholds


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    default = Path(__file__).resolve().parents[1] / "docs" / "data" / "verdict_thresholds.json"
    ap.add_argument("--json", type=Path, default=default, help="output file")
    args = ap.parse_args()
    data = {"units": {"zmp_margin": "m", "slip": "m", "com_error": "m", "tilt": "deg"}}
    data.update(asdict(Thresholds()))
    args.json.write_text(json.dumps(data, indent=2) + "\n")
    print(json.dumps(data))


if __name__ == "__main__":
    main()
