"""A/B timing of the default (cached) MPC path: this checkout against another commit, one process.

    python benchmarks/ab_fast_path.py --old 9314fab [--rounds 6] [--scenario report] [--json FILE]

The package of ``--old`` is exported with ``git archive`` into a temporary directory as
``centauro_gait_old`` (its imports are relative), so both versions run in the same process,
alternating whole 60 s walks (old, new, new, old, ...): the same interpreter, the same minutes,
the same CPU caches. Each walk replays the closed loop of the scenario with ``WalkingMPC.step``
only (what a controller calls) and one BLAS thread. Prints the per-round medians, the pooled
median / p95 / p99 of each side, and the per-round ratios new/old with their median. Pin it to
one core (``taskset -c 1``) on a shared machine. ``--json`` writes the pooled figures, the
per-round ratios and the ``uptime`` before and after.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
import tarfile
import tempfile
import time
from pathlib import Path

import numpy as np

from load import uptime

ROOT = Path(__file__).resolve().parents[1]


def export_src(rev: str, into: Path) -> Path:
    """``src/centauro_gait`` of ``rev`` under ``into/src``; returns that ``src``."""
    tar = into / "old.tar"
    with open(tar, "wb") as fh:
        subprocess.run(
            ["git", "-C", str(ROOT), "archive", rev, "src/centauro_gait"], stdout=fh, check=True
        )
    with tarfile.open(tar) as tf:
        tf.extractall(into, filter="data")
    return into / "src"


def run_with_package(src: Path, cmd: list[str], env: dict, who: str) -> None:
    """Run ``cmd`` (a child that prints its ``centauro_gait.__file__`` last) with the package
    under ``src`` first on ``PYTHONPATH`` (``env``: the rest of its environment); exit with one
    line naming ``who`` if the child imported another copy."""
    got = subprocess.run(cmd, env=dict(env, PYTHONPATH=str(src)), check=True,
                         capture_output=True, text=True)  # fmt: skip
    where = got.stdout.strip().splitlines()[-1]
    if not where.startswith(str(src)):
        sys.exit(f"{who}: the child imported {where}, not the package under {src}")


def export_old(rev: str, into: Path) -> None:
    """``src/centauro_gait`` of ``rev`` as ``into/centauro_gait_old``."""
    (export_src(rev, into) / "centauro_gait").rename(into / "centauro_gait_old")


def walk_times(mod, scenario, A, B, clock=time.perf_counter) -> np.ndarray:
    """Step times (ms) of one closed-loop walk of ``scenario`` with ``mod.WalkingMPC``."""
    p = scenario.make_params()
    mpc, x, out = mod.WalkingMPC(p), np.zeros(6), []
    for k in range(int(round(scenario.duration / p.dt))):
        t0 = clock()
        plan = mpc.step(x, scenario.v_ref(k * p.dt))
        out.append(clock() - t0)
        x = A @ x + B @ plan.jerk[0]
    return np.array(out) * 1e3


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--old", required=True, help="the commit to compare with")
    ap.add_argument("--rounds", type=int, default=6)
    ap.add_argument("--scenario", default="report")
    ap.add_argument("--json", help="write the figures to this file")
    ap.add_argument(
        "--clock",
        choices=("wall", "cpu"),
        default="wall",
        help="wall: perf_counter; cpu: this thread's CPU time (leaves out the time the thread "
        "waits for a core on a loaded machine)",
    )
    args = ap.parse_args(argv)
    load = uptime()
    from threadpoolctl import threadpool_limits

    with tempfile.TemporaryDirectory() as tmp:
        export_old(args.old, Path(tmp))
        sys.path.insert(0, tmp)
        import centauro_gait_old as old

        import centauro_gait as new
        from centauro_gait.planning.cart_table import discretize

        sides = {
            "old": (old, old.load_scenario(args.scenario)),
            "new": (new, new.load_scenario(args.scenario)),
        }
        A, B = discretize(sides["new"][1].make_params().dt)
        clock = time.perf_counter if args.clock == "wall" else time.thread_time
        res: dict[str, list[np.ndarray]] = {"old": [], "new": []}
        with threadpool_limits(1, "blas"):
            for r in range(args.rounds):
                for name in ("old", "new") if r % 2 == 0 else ("new", "old"):
                    mod, sc = sides[name]
                    res[name].append(walk_times(mod, sc, A, B, clock))
    for name, runs in res.items():
        pooled = np.concatenate(runs)
        meds = " ".join(f"{np.median(a):.3f}" for a in runs)
        print(
            f"{name}: round medians {meds} ms; pooled median {np.median(pooled):.3f}, "
            f"p95 {np.percentile(pooled, 95):.3f}, p99 {np.percentile(pooled, 99):.3f} ms"
        )
    ratios = [np.median(a) / np.median(b) for a, b in zip(res["new"], res["old"], strict=True)]
    out: dict = {"old": args.old, "scenario": args.scenario, "rounds": args.rounds}
    out["clock"] = args.clock
    for name, runs in res.items():
        q = np.percentile(np.concatenate(runs), [50, 95, 99, 100])
        out[name] = dict(
            zip(("median_ms", "p95_ms", "p99_ms", "max_ms"), map(float, q), strict=True)
        )
    for q in ("median", "p95", "p99", "max"):
        out[f"new_over_old_{q}"] = out["new"][f"{q}_ms"] / out["old"][f"{q}_ms"]
    out["new_over_old_per_round_median"] = [float(r) for r in ratios]
    print(
        "new/old per round " + " ".join(f"{r:.3f}" for r in ratios),
        f"; median ratio {np.median(ratios):.3f}",
    )
    print(
        "pooled new/old: "
        + ", ".join(f"{q} {out[f'new_over_old_{q}']:.3f}" for q in ("median", "p95", "p99", "max"))
    )
    out["uptime_before"] = load
    out["uptime_after"] = uptime()
    if args.json:
        import json

        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
