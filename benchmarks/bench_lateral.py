"""Front-back vs left-right vs adaptive partition over forward, lateral, diagonal and
direction-changing walks (issue 8), as the study ``examples/studies/lateral.toml``.

    python benchmarks/bench_lateral.py [--json FILE] [--md FILE] [--table DIR] [--plots DIR]
        [--support FORM] [--set NAME=VALUE ...] [--workers N | --scheduler ADDRESS] [--resume]

Runs the study (16 walks on Dask) into DIR/study.parquet and writes FILE from the table: per
walk and mode the figures of ``centauro_gait.studies.metrics.lateral_figures`` (the table's
``metrics`` column): per axis, RMS tracking error of the zero-phase 0.2 Hz low-pass filtered CoM
velocity (as in the report's Fig 2) and peak-to-peak oscillation of the raw velocity, both over
the second half of every walking segment (18 s long); the mean speed along the reference
relative to it (signed, the worst segment); the largest ZMP jump between consecutive knots;
constraint violations (ZMP outside the δp-square hull or the point-contact polygon, footspan).
``--support``/``--set`` add Params fields to every walk (the study stored in the table says
so). ``--plots DIR``: a Fig 2-like plot per mode of the direction-changing walk (walked again
here, serially, from the table's scenario).
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from study_bench import STUDIES, add_study_args, run, with_params  # noqa: E402

STUDY = STUDIES / "lateral.toml"


def figures_from_rows(rows: list[dict]) -> dict:
    """``{walk: {mode: lateral figures}}`` of the table's rows (the JSON of docs/lateral.md)."""
    res: dict = {}
    for r in rows:
        fig = json.loads(r["metrics"])["lateral"] if r["metrics"] else {"error": r["reason"]}
        res.setdefault(r["label.walk"], {})[r["label.mode"]] = fig
    return res


def table_md(res: dict) -> str:
    """The markdown table of docs/lateral.md (a data-table of docs/data/NAME.md)."""
    head = (
        "| walk | partition | filtered RMS error x / y (mm/s) | raw p2p x / y (mm/s) | mean speed "
        "error | max ZMP jump (mm) | violations: δp-hull / point polygon / footspan (m) | "
        "partitions used, switches |\n|---|---|---|---|---|---|---|---|\n"
    )
    lines = []
    for name, modes in res.items():
        for mode, f in modes.items():
            if "error" in f:
                lines.append(f"| {name} | {mode} | {f['error']} | | | | | |")
                continue
            e, o = f["filtered_rms_error"], f["oscillation_p2p"]
            used = "+".join(sorted({q for _, q in f["partitions"]}))
            fell = f", fell at {f['fall']['t']:.2f} s" if f["fall"] else ""
            lines.append(
                f"| {name} | {mode} | {e[0] * 1e3:.2f} / {e[1] * 1e3:.2f} | {o[0] * 1e3:.1f} / "
                f"{o[1] * 1e3:.1f} | {f['mean_speed_error'] * 100:+.1f} % | "
                f"{f['max_zmp_jump'] * 1e3:.0f} | {f['square_hull_violations']} / "
                f"{f['point_polygon_violations']} / {f['footspan_violation']:.0e} | "
                f"{used}, {len(f['partitions']) - 1}{fell} |"
            )
    return head + "\n".join(lines) + "\n"


def plots(rows: list[dict], out: Path) -> None:
    from centauro_gait.plots.walk import save_figure, velocity_figure
    from centauro_gait.scenario import scenario_from_dict
    from centauro_gait.walk.runner import run_scenario

    out.mkdir(parents=True, exist_ok=True)
    for r in rows:
        if r["label.walk"] != "changing":
            continue
        mode = r["label.mode"]
        tr = run_scenario(scenario_from_dict(json.loads(r["scenario"]), name=f"changing-{mode}"))
        title = f"direction changes, partition {mode}"
        save_figure(velocity_figure(tr, [], title), out / f"fig2_{mode}.png")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json")
    ap.add_argument("--md", help="write the markdown table of docs/lateral.md to this file")
    ap.add_argument("--plots", "--out", default=None, metavar="DIR", help="Fig 2-like plots here")
    ap.add_argument("--support", default=None, help="Params.support (default: the default)")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a Params field for every run (VALUE in JSON, e.g. stance_length=0.8)",
    )
    add_study_args(ap, "bench_lateral")
    args = ap.parse_args()
    extra = {"support": args.support} if args.support else {}
    for item in args.set:
        name, _, value = item.partition("=")
        extra[name] = json.loads(value)
    rows = run(with_params(STUDY.read_text(), extra), str(STUDY), args)
    res = figures_from_rows(rows)
    for name, modes in res.items():
        for mode, f in modes.items():
            if "error" in f:
                print(f"{name:>9} {mode:>18}  no figures: {f['error']}")
                continue
            used = sorted({q for _, q in f["partitions"]})
            print(
                f"{name:>9} {mode:>18}  filtered err x/y "
                f"{f['filtered_rms_error'][0] * 1e3:6.2f}/{f['filtered_rms_error'][1] * 1e3:6.2f}"
                f" mm/s  p2p x/y {f['oscillation_p2p'][0] * 1e3:6.1f}/"
                f"{f['oscillation_p2p'][1] * 1e3:6.1f} mm/s  mean speed "
                f"{f['mean_speed_error'] * 100:+5.1f} %  zmp jump "
                f"{f['max_zmp_jump'] * 1e3:5.1f} mm  viol sq/pt/fs {f['square_hull_violations']}/"
                f"{f['point_polygon_violations']}/{f['footspan_violation']:.1e}"
                + f"  partitions {'+'.join(used)} ({len(f['partitions']) - 1} switches)"
                + (f"  FELL at {f['fall']['t']:.2f} s" if f["fall"] else "")
            )
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2))
    if args.md:
        Path(args.md).write_text(table_md(res))
    if args.plots:
        plots(rows, Path(args.plots))


if __name__ == "__main__":
    main()
