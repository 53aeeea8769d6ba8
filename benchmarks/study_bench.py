"""Helpers of the benchmarks that run a study (``bench_lateral``, ``bench_support``,
``bench_claims``, ``sweep_random``): run it (or reuse a table) and read its rows back."""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import tomllib

ROOT = Path(__file__).resolve().parents[1]
STUDIES = ROOT / "examples" / "studies"


def add_study_args(ap: argparse.ArgumentParser, name: str) -> None:
    """--table DIR (the study's output directory), --resume, --workers, --scheduler."""
    ap.add_argument(
        "--table",
        default=f"results/{name}",
        metavar="DIR",
        help=f"study output directory (DIR/study.parquet; default results/{name})",
    )
    ap.add_argument("--resume", action="store_true", help="complete or reuse DIR/study.parquet")
    ap.add_argument("--workers", type=int, default=None, help="local Dask workers (cores)")
    ap.add_argument("--scheduler", default=None, help="an existing Dask scheduler (tcp://h:p)")


def with_params(text: str, params: dict) -> str:
    """The study text with ``params`` added to its ``[scenario.params]`` (an override of every
    walk, e.g. ``--support report``): the new text is the study stored in the table."""
    if not params:
        return text
    data = tomllib.loads(text)
    assert "scenario" in data, "the study needs a [scenario] table"
    lines = ["", "[scenario.params]          # added by the benchmark's options"]
    lines += [f"{k} = {json.dumps(v)}" for k, v in params.items()]
    return text.rstrip("\n") + "\n" + "\n".join(lines) + "\n"


def run(text: str, source: str, args: argparse.Namespace) -> list[dict]:
    """Run the study of ``text`` into ``args.table`` (``--resume``: keep its rows) and return
    every row of the table."""
    from centauro_gait.studies.execute import run_study
    from centauro_gait.studies.study import study_from_text
    from centauro_gait.studies.table import read_rows

    study = study_from_text(text, source, default_name=Path(source).stem)
    res = run_study(
        study,
        out=args.table,
        workers=args.workers,
        scheduler=args.scheduler,
        resume=args.resume,
    )
    print(
        f"study {study.name}: {res.rows} rows ({res.computed} walked, {res.reused} kept) in "
        f"{res.wall_s:.1f} s on {res.workers} workers -> {res.path}",
        flush=True,
    )
    if res.lost:
        raise SystemExit(f"{len(res.lost)} task(s) lost: --resume runs them")
    return read_rows(res.path)[0]
