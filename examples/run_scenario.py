"""Walk a scenario in closed loop and write its files and plots.

    python examples/run_scenario.py [--scenario report] [--out results/example] [--fast]

Writes ``OUT/trajectory.npz``, ``OUT/summary.json``, ``OUT/plane.png`` and
``OUT/velocity.png`` (docs/files.md). ``--fast`` (or ``CENTAURO_FAST=1``) walks only the
first 10 s.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
from pathlib import Path

from centauro_gait import load_scenario, run_scenario
from centauro_gait.plots.walk import plot_walk
from centauro_gait.walk.output import write_walk


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="report", help="report, report-push or a .toml file")
    ap.add_argument("--out", type=Path, default=Path("results/example"))
    ap.add_argument("--fast", action="store_true", help="walk only the first 10 s")
    args = ap.parse_args(argv)
    fast = args.fast or os.environ.get("CENTAURO_FAST", "") not in ("", "0")

    scenario = load_scenario(args.scenario)
    if fast:
        scenario = dataclasses.replace(scenario, duration=min(scenario.duration, 10.0))
    traj = run_scenario(scenario)
    summary = write_walk(traj, args.out)
    plot_walk(args.out)
    fig = summary["figures"]
    print(
        f"walked {scenario.name!r} for {scenario.duration:g} s: {fig['knots']} knots, "
        f"fall {traj.fall}"
    )
    print(
        f"QP {summary['n_variables']} variables, {summary['n_inequalities']} inequalities; "
        f"MPC time median {fig['mpc_time_median_ms']:.1f} ms"
    )
    print(f"smallest ZMP margin to the wheels' polygon {fig['min_zmp_margin_point_polygon']:.4f} m")
    for seg in fig["tracking"]:
        print(
            f"  {seg['start']:5.1f}-{seg['end']:5.1f} s  v_ref {seg['v_ref']}  mean "
            f"({seg['v_mean'][0]:+.4f}, {seg['v_mean'][1]:+.4f}) m/s"
        )
    print(f"files in {args.out}: {sorted(p.name for p in args.out.iterdir())}")


if __name__ == "__main__":
    main()
