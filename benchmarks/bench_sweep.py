"""Speed-up of a study on 2 local Dask workers against 1, measured in one run, identical rows.

    python benchmarks/bench_sweep.py [--n 200] [--json docs/data/studies_bench_sweep.json]

The study: N seeded random walks of 6 s (stand 1 s, then a drawn velocity inside the envelope,
α and partition drawn, one push of 0-120 N in a drawn direction at 3 s). It runs on an
embedded LocalCluster of 1 worker process and then of 2 (``--order`` chooses), each timed from
the first task submitted to the last row written (the cluster's start, timed apart, excluded);
the two tables must hold the same rows (wall-clock columns aside) or the script fails. Prints
both times, the speed-up and the load average before, between and after (the machine may be
shared: a loaded machine cannot show the 2-core speed-up).
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import sys
import tempfile
import time
from pathlib import Path

from centauro_gait.studies.execute import run_study
from centauro_gait.studies.study import study_from_text
from centauro_gait.studies.table import RUN_COLUMNS, read_rows

STUDY = """
[study]
name = "bench_sweep"
seed = 2026
[scenario]
duration = 6.0
[[scenario.segment]]
start = 0.0
v = [0.0, 0.0]
[[scenario.segment]]
start = 1.0
v = [0.1, 0.0]
[random]
n = {n}
vx = {{uniform = [-0.15, 0.15]}}
vy = {{uniform = [-0.08, 0.08]}}
"params.alpha" = {{uniform = [0.35, 0.65]}}
"params.partition" = {{choice = ["front-back", "left-right"]}}
"push.magnitude" = {{uniform = [0.0, 120.0]}}
"push.angle" = {{uniform = [0.0, 360.0]}}
[push]
start = 3.0
duration = 0.3
"""


def load() -> list[float]:
    return [round(x, 2) for x in os.getloadavg()]


def timed_run(study, workers: int, out: Path) -> dict:
    """Run ``study`` on a fresh LocalCluster of ``workers`` processes; times and rows."""
    from distributed import Client, LocalCluster

    t0 = time.perf_counter()
    with (
        LocalCluster(
            n_workers=workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",
            silence_logs=logging.CRITICAL,
        ) as cluster,
        Client(cluster) as client,
    ):
        client.wait_for_workers(workers)
        start = time.perf_counter() - t0
        res = run_study(study, client=client, out=out, progress=False)
    rows, _ = read_rows(res.path)
    return {
        "workers": workers,
        "cluster_start_s": round(start, 2),
        "study_s": round(res.wall_s, 2),
        "walks": res.computed,
        "exit_classes": {c: sum(r["exit_class"] == c for r in rows) for c in _classes(rows)},
        "walk_cpu_s": round(sum(r["wall_s"] for r in rows), 2),
        "rows": {r["key"]: {k: v for k, v in r.items() if k not in RUN_COLUMNS} for r in rows},
    }


def _classes(rows: list[dict]) -> list[str]:
    return sorted({r["exit_class"] for r in rows})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--n", type=int, default=200, help="walks of the study")
    ap.add_argument("--order", default="1,2", help="worker counts in the order run")
    ap.add_argument("--json", help="write the figures to this file")
    args = ap.parse_args(argv)
    study = study_from_text(STUDY.format(n=args.n))
    runs, loads = {}, [load()]
    print(f"{len(study.cases)} walks; load average (1, 5, 15 min) {loads[0]}", flush=True)
    with tempfile.TemporaryDirectory(prefix="bench_sweep_") as tmp:
        for w in (int(x) for x in args.order.split(",")):
            runs[w] = timed_run(study, w, Path(tmp) / f"w{w}")
            loads.append(load())
            r = runs[w]
            print(
                f"{w} worker(s): {r['study_s']:.1f} s for {r['walks']} walks "
                f"(cluster start {r['cluster_start_s']:.1f} s, walks' own time "
                f"{r['walk_cpu_s']:.1f} s); load average {loads[-1]}; {r['exit_classes']}",
                flush=True,
            )
    same = runs[1]["rows"] == runs[2]["rows"]
    speedup = runs[1]["study_s"] / runs[2]["study_s"]
    print(f"identical rows: {same}; speed-up 2 vs 1 worker: {speedup:.2f}x (target >= 1.8x)")
    if args.json:
        data = {
            "walks": len(study.cases),
            "study": STUDY.format(n=args.n),
            "order": args.order,
            "load_average": loads,
            "cpu_count": os.cpu_count(),
            "identical_rows": same,
            "speedup": round(speedup, 3),
            "runs": {w: {k: v for k, v in r.items() if k != "rows"} for w, r in runs.items()},
        }
        Path(args.json).write_text(json.dumps(data, indent=1) + "\n")
    return 0 if same else 1


if __name__ == "__main__":
    sys.exit(main())
