"""Time every figure of a run directory, drawn from its files (``centauro_gait.plots``).

    centauro-gait walk --scenario report --out results/report --ik
    centauro-gait simulate results/report            # optional: the sim figures
    python benchmarks/bench_figures.py results/report [--json FILE]

Prints the wall time (s) of plane.png + velocity.png, snapshots.png, walk.gif, and (when the
directory has sim.npz) sim_com_zmp.png and sim.gif, and the size (bytes) of each file, with
the load average; the figures are redrawn into a temporary copy (the run is not touched).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import tempfile
import time
from pathlib import Path


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("dir", type=Path, help="run directory (walk --ik, optionally simulate)")
    ap.add_argument("--json", type=Path, help="write the figures to this file")
    args = ap.parse_args()
    from centauro_gait.plots import robot, sim, walk
    from centauro_gait.wholebody.robot import load_robot

    res: dict = {"load_before": os.getloadavg()[0], "seconds": {}, "bytes": {}}
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        for name in ("trajectory.npz", "summary.json", "joints.npz", "sim.npz", "sim_summary.json"):
            if (args.dir / name).is_file():
                shutil.copy(args.dir / name, d / name)
        model = load_robot()
        jobs = [("plane+velocity", lambda: walk.plot_walk(d))]
        if (d / "joints.npz").is_file():
            jobs += [
                ("snapshots", lambda: [robot.write_snapshots(d, robot=model)]),
                ("walk.gif", lambda: [robot.write_animation(d, robot=model)]),
            ]
        if (d / "sim.npz").is_file():
            jobs += [
                ("sim_com_zmp", lambda: [sim.plot_com_zmp(d)]),
                ("sim.gif", lambda: [sim.write_gif(d, robot=model)[0]]),
            ]
        for name, job in jobs:
            t0 = time.perf_counter()
            paths = job()
            res["seconds"][name] = time.perf_counter() - t0
            res["bytes"].update({p.name: p.stat().st_size for p in paths})
            print(f"{name:15} {res['seconds'][name]:6.1f} s", flush=True)
    res["load_after"] = os.getloadavg()[0]
    load = f"{res['load_before']:.1f} -> {res['load_after']:.1f}"
    print(f"bytes: {res['bytes']}; load average {load}")
    if args.json:
        args.json.write_text(json.dumps(res, indent=2) + "\n")


if __name__ == "__main__":
    main()
