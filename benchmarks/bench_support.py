"""Report form vs point-contact form (issue 5): violations, tracking, pushes, solve time.

    python benchmarks/bench_support.py [--json FILE] [--quick]

Both forms walk the same scenarios in one run; the largest survivable push (0.3 s, -y and +x,
while walking forward at 0.1 m/s) is found by bisection to 5 N.
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np

from centauro_gait.exceptions import InfeasibleQPError
from centauro_gait.scenario import Push, Scenario, Segment, load_scenario
from centauro_gait.walk.metrics import walk_figures
from centauro_gait.walk.runner import run_scenario

FORMS = {
    "report": {"support": "report"},
    "point": {"support": "point"},
    "hybrid": {"support": "hybrid"},
}


#: Push instants while walking forward (s): 7.5 is in a four-stance phase 0.15 s before a
#: lift-off, 8.0 in the middle of a swing, 8.4 exactly at a lift-off.
PUSH_TIMES = (7.5, 8.0, 8.4)


def survives(form: dict, force: tuple[float, float], t_push: float, recovery: str) -> bool:
    """Walks on for 8 s after the push without failure (recovery "off") or fall ("soft")."""
    sc = Scenario(
        "push",
        t_push + 8.0,
        (Segment(0.0, (0.0, 0.0)), Segment(2.0, (0.1, 0.0))),
        (Push(t_push, 0.3, force),),
        {**form, "recovery": recovery},
    )
    try:
        tr = run_scenario(sc)
    except InfeasibleQPError:
        return False
    if tr.fall is not None:
        return False
    after = tr.t > t_push + 6.0
    return bool(np.all(np.isfinite(tr.com)) and np.abs(tr.com_vel[after] - [0.1, 0.0]).max() < 0.3)


def largest_push(
    form: dict,
    direction: tuple[float, float],
    t_push: float,
    recovery: str = "off",
    cap: float = 400.0,
) -> float:
    """Largest force (N, 0.3 s) survived, by bisection to 5 N (cap: survived the cap)."""
    lo, hi = 0.0, cap
    if survives(form, (cap * direction[0], cap * direction[1]), t_push, recovery):
        return cap
    while hi - lo > 5.0:
        mid = 0.5 * (lo + hi)
        if survives(form, (mid * direction[0], mid * direction[1]), t_push, recovery):
            lo = mid
        else:
            hi = mid
    return lo


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json", help="write the figures to this file")
    ap.add_argument("--quick", action="store_true", help="skip the push bisection")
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
        if not args.quick:
            for rec in ("off", "soft"):
                pushes = {
                    f"{axis}@{tp}s": largest_push(form, d, tp, rec)
                    for tp in PUSH_TIMES
                    for axis, d in (("lateral_-y", (0.0, -1.0)), ("sagittal_+x", (1.0, 0.0)))
                }
                row[f"largest_push_N_recovery_{rec}"] = pushes
                row[f"worst_push_N_recovery_{rec}"] = {
                    axis: min(v for k, v in pushes.items() if k.startswith(axis))
                    for axis in ("lateral_-y", "sagittal_+x")
                }
        out[name] = row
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


if __name__ == "__main__":
    main()
