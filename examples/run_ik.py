"""Whole-body IK on a short walk: joint trajectories and a snapshot strip (needs ``[robot]``).

    python examples/run_ik.py [--seconds 10] [--rate 1000] [--out results/example-ik] [--fast]

Walks the first ``--seconds`` of the ``report`` scenario, runs the hierarchical IK at
``--rate`` Hz and writes ``joints.npz`` and ``snapshots.png`` next to the walk's
files. ``--fast`` (or ``CENTAURO_FAST=1``): 6 s at 200 Hz.
"""

from __future__ import annotations

import argparse
import dataclasses
import os
from pathlib import Path

from centauro_gait import load_scenario, run_scenario
from centauro_gait.plots.robot import write_snapshots
from centauro_gait.walk.output import write_walk
from centauro_gait.wholebody.pipeline import run_ik_on_dir


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seconds", type=float, default=10.0, help="length of the walk (s)")
    ap.add_argument("--rate", type=float, default=1000.0, help="IK rate (Hz)")
    ap.add_argument("--out", type=Path, default=Path("results/example-ik"))
    ap.add_argument("--fast", action="store_true", help="6 s at 200 Hz")
    args = ap.parse_args(argv)
    if args.fast or os.environ.get("CENTAURO_FAST", "") not in ("", "0"):
        args.seconds, args.rate = 6.0, 200.0

    scenario = dataclasses.replace(load_scenario("report"), duration=args.seconds)
    write_walk(run_scenario(scenario), args.out)
    result = run_ik_on_dir(args.out, rate=args.rate, progress=False)
    s = result.summary()
    print(
        f"IK {s['n_steps']} steps at {args.rate:g} Hz: CoM error RMS {s['com_err_rms']:.2e} m "
        f"(max {s['com_err_max']:.2e}), feet RMS {s['feet_err_rms']:.2e} m "
        f"(max {s['feet_err_max']:.2e}), step median {s['step_median'] * 1e3:.2f} ms"
    )
    print(
        f"joints: {result.q.shape[1]} configuration columns, {len(result.joint_names) - 1} "
        f"joints; files {[str(p) for p in result.files.values()]}"
    )
    print(f"snapshots: {write_snapshots(args.out, n=6)}")


if __name__ == "__main__":
    main()
