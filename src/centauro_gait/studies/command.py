"""The ``sweep`` subcommand: ``sweep STUDY.toml --out DIR [--workers N] [--scheduler ADDRESS]
[--resume]``.

``centauro_gait.cli`` registers it with :func:`add_parser` and dispatches to :func:`run`;
``python -m centauro_gait.studies sweep ...`` runs the same code. Exit status: 0 done (falls
are rows of the table, not errors), 1 some tasks lost (a worker died more often than the
scheduler allows; the table holds every other row, ``--resume`` runs them), 2 a user mistake
(one line naming the file or option), 130 interrupted (the rows done are in the table).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

EXIT_OK, EXIT_LOST = 0, 1

EPILOG = """exit status:
  0    done (a fall is a row of the table, not an error)
  1    some tasks lost (a worker died too often); the table holds the rest, --resume runs them
  2    user mistake: bad study file, option, or a table of another study (one line naming it)
  130  interrupted (SIGINT); every row done is in the table"""


def add_parser(subparsers) -> argparse.ArgumentParser:
    """Add ``sweep`` to ``subparsers`` (of ``argparse``); its ``func`` is :func:`run`."""
    p = subparsers.add_parser(
        "sweep",
        help="run a study (parameter sweep, random walks, push-recovery map) on Dask",
        description="Walk every case of a study file as Dask tasks (an embedded LocalCluster,\n"
        "or an existing cluster with --scheduler) and write DIR/study.parquet, one row\n"
        "per walk (docs/studies.md).",
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("study", metavar="STUDY.toml", help="study file (docs/studies.md)")
    p.add_argument(
        "--out", required=True, metavar="DIR", help="output directory: DIR/study.parquet, figures"
    )
    p.add_argument(
        "--workers",
        type=int,
        default=None,
        metavar="N",
        help="worker processes of the local cluster (cores)",
    )
    p.add_argument(
        "--scheduler",
        default=None,
        metavar="ADDRESS",
        help="address of a Dask scheduler (tcp://h:p)",
    )
    p.add_argument("--resume", action="store_true", help="keep the rows of DIR/study.parquet")
    p.add_argument(
        "--retries", type=int, default=2, metavar="R", help="extra tries of a failing task"
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    p.add_argument("--no-plots", action="store_true", help="no figures")
    p.set_defaults(func=run)
    return p


def run(args: argparse.Namespace) -> int:
    """Run the study of ``args``; its exit status. Library errors propagate to the caller
    (``cli.main`` prints them as one line, exit status 2)."""
    from .execute import run_study
    from .study import load_study

    study = load_study(args.study)
    res = run_study(
        study,
        out=args.out,
        workers=args.workers,
        resume=args.resume,
        scheduler=args.scheduler,
        retries=args.retries,
        progress=not args.quiet,
    )
    if not args.no_plots:
        from .figures import standard_figures

        standard_figures(res.path, Path(args.out))
    if not args.quiet:
        print(
            f"wrote {res.path}: {res.rows} rows ({res.computed} walked now, {res.reused} kept) "
            f"in {res.wall_s:.1f} s on {res.workers} workers"
        )
    for lost in res.lost:
        print(f"centauro-gait: lost task {lost}", file=sys.stderr)
    if res.lost:
        print(f"centauro-gait: {len(res.lost)} task(s) lost; --resume runs them", file=sys.stderr)
        return EXIT_LOST
    return EXIT_OK
