"""Report form vs point-contact form (issue 5): violations, tracking, pushes, solve time.

    python benchmarks/bench_support.py [--json FILE] [--quick] [--table DIR] [--resume]
        [--workers N | --scheduler ADDRESS]

The three forms walk ``report`` and ``report-push`` here, one after the other (their solve
times are compared, so they do not compete for the cores). The largest survivable push (0.3 s,
-y and +x at three gait instants while walking forward at 0.1 m/s, recovery off and soft, by
bisection to 5 N, cap 400 N) comes from the study ``examples/studies/support_push.toml``
(36 bisections as dependent Dask tasks, DIR/study.parquet): a walk survives when it did not
fall and its CoM velocity stays within 0.3 m/s of the reference over its last 2 s (it ends 8 s
after the push starts). ``--quick`` skips the pushes.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

from centauro_gait.scenario import Scenario, load_scenario
from centauro_gait.walk.metrics import walk_figures
from centauro_gait.walk.runner import run_scenario

sys.path.insert(0, str(Path(__file__).resolve().parent))
from study_bench import STUDIES, add_study_args  # noqa: E402
from study_bench import run as run_study_rows  # noqa: E402

FORMS = {
    "report": {"support": "report"},
    "point": {"support": "point"},
    "hybrid": {"support": "hybrid"},
}


STUDY = STUDIES / "support_push.toml"
#: The study's directions (deg) under the names of the JSON.
AXES = {270.0: "lateral_-y", 0.0: "sagittal_+x"}


def pushes_from_rows(rows: list[dict], study) -> dict:
    """Per form: ``largest_push_N_recovery_{off,soft}`` ({"AXIS@Ts": N}) and
    ``worst_push_N_recovery_*`` (the least over the instants) from the study's table."""
    from centauro_gait.studies.figures import push_map

    out: dict = {}
    for e in push_map(rows, study.search.cap):
        first = next(r for r in rows if r["search_key"] == e["search_key"])
        form, rec = first["params.support"], first["params.recovery"]
        key = f"{AXES[e['angle']]}@{e['instant']}s"
        out.setdefault(form, {}).setdefault(f"largest_push_N_recovery_{rec}", {})[key] = e[
            "largest"
        ]
    for row in out.values():
        for rec in ("off", "soft"):
            pushes = row.get(f"largest_push_N_recovery_{rec}", {})
            row[f"worst_push_N_recovery_{rec}"] = {
                axis: min(v for k, v in pushes.items() if k.startswith(axis))
                for axis in AXES.values()
            }
    return out


def pushes_md(out: dict) -> str:
    """The push table of docs/robustness.md (``400+``: survived the cap)."""
    keys = [f"{a}@{t}s" for t in (7.5, 8.0, 8.4) for a in AXES.values()]
    lines = ["| form | recovery | " + " | ".join(keys) + " |", "|---|---|" + "---|" * len(keys)]
    for form, row in out.items():
        for rec in ("off", "soft"):
            pushes = row.get(f"largest_push_N_recovery_{rec}")
            if pushes:
                cells = [f"{pushes[k]:.0f}" + ("+" if pushes[k] >= 400.0 else "") for k in keys]
                lines.append(f"| {form} | {rec} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", help="write the figures to this file")
    ap.add_argument("--quick", action="store_true", help="skip the push bisection")
    ap.add_argument("--md", help="write the push table (markdown) to this file")
    add_study_args(ap, "support_push")
    args = ap.parse_args()
    out = {}
    for name, form in FORMS.items():
        row = {}
        for scen in ("report", "report-push"):
            base = load_scenario(scen)
            sc = Scenario(base.name, base.duration, base.segments, base.pushes, form)
            t0 = time.perf_counter()
            tr = run_scenario(sc)
            fig = walk_figures(tr)
            row[scen] = {
                "point_polygon_violations": fig["knots_outside_point_polygon"],
                "point_polygon_max_outside_mm": 1e3 * fig["max_zmp_outside_point_polygon"],
                "square_hull_violations": int(fig["min_zmp_margin_square_hull"] < -1e-6),
                "min_square_hull_margin_mm": 1e3 * fig["min_zmp_margin_square_hull"],
                "tracking": [
                    (s["v_ref"], s["rel_error"])
                    for s in fig["tracking"]
                    if s["rel_error"] is not None
                ],
                "mpc_median_ms": fig["mpc_time_median_ms"],
                "wall_s": time.perf_counter() - t0,
            }
        out[name] = row
    if not args.quick:
        from centauro_gait.studies.study import load_study

        rows = run_study_rows(STUDY.read_text(), str(STUDY), args)
        for name, pushes in pushes_from_rows(rows, load_study(STUDY)).items():
            out[name].update(pushes)
    print(
        f"{'':>8} {'scenario':>12} {'pt viol':>8} {'pt max mm':>10} {'sq viol':>8} "
        f"{'median ms':>10}  tracking errors (%)"
    )
    for name, row in out.items():
        for scen in ("report", "report-push"):
            r = row[scen]
            trk = ", ".join(f"{v}: {100 * e:.1f}" for v, e in r["tracking"])
            print(
                f"{name:>8} {scen:>12} {r['point_polygon_violations']:>8} "
                f"{r['point_polygon_max_outside_mm']:>10.1f} {r['square_hull_violations']:>8} "
                f"{r['mpc_median_ms']:>10.2f}  {trk}"
            )
        for rec in ("off", "soft"):
            if f"largest_push_N_recovery_{rec}" in row:
                print(
                    f"{name:>8} recovery={rec} largest push (0.3 s, N): "
                    f"{row[f'largest_push_N_recovery_{rec}']}"
                )
    if args.json:
        with open(args.json, "w") as f:
            json.dump(out, f, indent=2)
    if args.md and not args.quick:
        Path(args.md).write_text(pushes_md(out))


if __name__ == "__main__":
    main()
