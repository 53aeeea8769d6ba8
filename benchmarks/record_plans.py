"""Record, or compare against a recording, the plans of a fixed set of walks.

Used to show that a refactor changes no behaviour: run ``--record FILE`` on the commit before
the change, ``--compare FILE`` on the commit after it. It uses only the stable public API
(``centauro_gait.run_scenario``, ``Scenario``, ``Params``) and the CLI (for the IK), so the same
script runs on both commits.

Walks: the 60 s ``report`` and ``report-push`` scenarios (executed CoM, ZMP, footholds, and the
first plan of the horizon through the executed jerks), the IK of ``report`` (joints of
``joints.npz``, with ``--ik``) and ``--random N`` random scenarios (velocities, direction
changes, stops, pushes, partitions, supports, α), drawn from ``--seed``.

    python benchmarks/record_plans.py --record /tmp/ref.npz --ik --naive      # on the old commit
    python benchmarks/record_plans.py --compare /tmp/ref.npz --ik --naive     # exit 1 beyond tol

Tolerances: positions (CoM, ZMP, feet, footholds, joint angles) ``--tol`` (1e-12 m or rad); their
derivatives get the same tolerance per unit of time at the scale of the MPC step, since
floating-point re-association (another summation order in an assembly) moves an exactly
computed plan at the last bits and the closed loop carries it on: ``--tol-rate`` for
velocities (m/s, rad/s), ×10 per further derivative (acceleration, jerk).
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

from centauro_gait import Params, Push, Scenario, Segment, load_scenario, run_scenario

KEYS = ("com", "com_vel", "com_acc", "zmp", "feet", "footholds", "jerk", "stance")


def random_scenarios(n: int, seed: int) -> list[tuple[str, Scenario]]:
    """``n`` random 12 s scenarios: 1-3 segments, 0-1 push, random partition/support/α."""
    rng = np.random.default_rng(seed)
    out = []
    for i in range(n):
        partition = ["front-back", "left-right", "adaptive"][i % 3]
        support = ["hybrid", "point", "report"][(i // 3) % 3]
        alpha = 0.5 if partition == "adaptive" else float(rng.choice([0.4, 0.5, 0.6]))
        segs = [Segment(0.0, (float(rng.uniform(-0.1, 0.15)), float(rng.uniform(-0.08, 0.08))))]
        for _ in range(int(rng.integers(0, 3))):
            v = (float(rng.uniform(-0.1, 0.15)), float(rng.uniform(-0.08, 0.08)))
            if rng.random() < 0.2:
                v = (0.0, 0.0)  # a stop
            segs.append(Segment(float(segs[-1].start + rng.uniform(3.0, 5.0)), v))
        pushes = ()
        if rng.random() < 0.5:
            ang = rng.uniform(0, 2 * np.pi)
            f = float(rng.uniform(20, 60))
            pushes = (Push(float(rng.uniform(2, 9)), 0.3, (f * np.cos(ang), f * np.sin(ang))),)
        params = {"partition": partition, "support": support, "alpha": alpha}
        out.append((f"random{i}", Scenario(f"random{i}", 12.0, tuple(segs), pushes, params=params)))
    return out


def walk_arrays(name: str, scenario: Scenario, fast: bool | None) -> dict[str, np.ndarray]:
    traj = run_scenario(scenario, fast=fast)
    arr = traj.arrays()
    out = {f"{name}/{k}": np.asarray(arr[k], dtype=float) for k in KEYS}
    out[f"{name}/n"] = np.array([len(traj.t)], dtype=float)
    return out


def ik_arrays() -> dict[str, np.ndarray]:
    with tempfile.TemporaryDirectory() as tmp:
        cmd = [sys.executable, "-m", "centauro_gait.cli", "walk", "--scenario", "report"]
        cmd += ["--out", tmp, "--ik", "--no-plots", "--quiet"]
        subprocess.run(cmd, check=True)
        with np.load(Path(tmp) / "joints.npz") as z:
            return {f"ik/{k}": np.asarray(z[k], dtype=float) for k in ("q", "v") if k in z.files}


def collect(args) -> dict[str, np.ndarray]:
    data: dict[str, np.ndarray] = {}
    walks = [("report", load_scenario("report")), ("report-push", load_scenario("report-push"))]
    walks += random_scenarios(args.random, args.seed)
    for name, sc in walks:
        data.update(walk_arrays(name, sc, fast=None))
        if args.naive:
            data.update(walk_arrays(f"{name}-naive", sc, fast=False))
        print(f"  {name}: {int(data[f'{name}/n'][0])} knots", flush=True)
    if args.ik:
        data.update(ik_arrays())
        print("  ik: done", flush=True)
    return data


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    g = ap.add_mutually_exclusive_group(required=True)
    g.add_argument("--record", type=Path, help="write the arrays to this .npz")
    g.add_argument("--compare", type=Path, help="compare with this recording")
    ap.add_argument("--random", type=int, default=20, help="random scenarios (default 20)")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--ik", action="store_true", help="also the IK of report (about a minute)")
    ap.add_argument("--naive", action="store_true", help="also every walk on the reference path")
    ap.add_argument("--tol", type=float, default=1e-12, help="positions (m, rad)")
    ap.add_argument("--tol-rate", type=float, default=1e-11, help="velocities (m/s, rad/s)")
    args = ap.parse_args(argv)
    Params()  # import check
    data = collect(args)
    if args.record:
        np.savez_compressed(args.record, **data)
        print(f"recorded {len(data)} arrays to {args.record}")
        return 0
    tol = {"com_vel": args.tol_rate, "v": args.tol_rate, "com_acc": 10 * args.tol_rate}
    tol["jerk"] = 100 * args.tol_rate
    with np.load(args.compare) as ref:
        worst: dict[str, float] = {}
        bad = []
        for k in ref.files:
            if k not in data:
                bad.append(f"{k}: missing")
                continue
            a, b = ref[k], data[k]
            if a.shape != b.shape:
                bad.append(f"{k}: shape {b.shape} != {a.shape}")
                continue
            d = float(np.max(np.abs(a - b), initial=0.0))
            key = k.split("/")[-1]
            worst[key] = max(worst.get(key, 0.0), d)
            if d > tol.get(key, args.tol):
                bad.append(f"{k}: max |difference| {d:.3g} (tolerance {tol.get(key, args.tol)})")
    print(f"compared {len(ref.files)} arrays; largest difference per quantity:")
    for key, d in sorted(worst.items()):
        print(f"  {key:10s} {d:.3g}  (tolerance {tol.get(key, args.tol):.0e})")
    for line in bad:
        print("  beyond tolerance: " + line)
    return 1 if bad else 0


if __name__ == "__main__":
    raise SystemExit(main())
