"""A/B timing of the prefetch path on the random walks: this checkout against another commit.

    python benchmarks/ab_prefetch.py --old df27eb2 [--rounds 3] [--random 20] [--seed 11]
                                     [--prefetch-command next|held] [--json FILE]

The package of ``--old`` is exported with ``git archive`` into a temporary directory; each
round runs the prefetch path of ``bench_mpc_random.py`` (``walk_child("prefetch", ...)``: the
random 12 s walks in closed loop, ``WalkingMPC.prefetch`` after every step, told the next
command or not, the real-time garbage-collector settings) once per side, each side in its own
child process with that side's package first on ``PYTHONPATH``, the order alternating
(old, new, new, old, ...) so that both sides see the load of the same minutes. Prints and
writes (``--json``) per side the step CPU time (``time.thread_time``) pooled over the rounds
(median / p95 / p99 / max), each step's least CPU over the rounds (a step slow in every round
is slow because of the code, one slow in one round lost its time to the machine), the steps
over 1 and 2 ms in every round, the idle work's CPU per period (``idle_cpu``: the prefetch and
its collection after each step, median / p95 / p99 / max pooled), and the ratios new / old; the
``uptime`` before and after.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
from pathlib import Path

import numpy as np

from ab_fast_path import export_src, run_with_package
from load import uptime

ROOT = Path(__file__).resolve().parents[1]
HERE = Path(__file__).resolve().parent


def child(out: str, n: int, seed: int) -> None:
    """One side's walks (the package on ``PYTHONPATH``), written to ``out``."""
    import centauro_gait

    sys.path.insert(0, str(HERE))
    import bench_mpc_random

    bench_mpc_random.walk_child("prefetch", n, seed, out)
    print(centauro_gait.__file__)


def stats(ms: np.ndarray) -> dict:
    q = np.percentile(ms, [50, 95, 99, 100])
    return dict(zip(("median_ms", "p95_ms", "p99_ms", "max_ms"), map(float, q), strict=True))


def run_side(src: Path, out: Path, n: int, seed: int, mode: str) -> tuple[np.ndarray, ...]:
    """((steps,) CPU ms of every step, (steps,) CPU ms of the idle work after each) of one
    child run of the side whose package is in ``src``."""
    env = dict(os.environ, CENTAURO_BENCH_PREFETCH_COMMAND=mode)
    env["OPENBLAS_NUM_THREADS"] = env["OMP_NUM_THREADS"] = "1"
    cmd = [sys.executable, str(Path(__file__)), "--child", str(out), str(n), str(seed)]
    run_with_package(src, cmd, env, "ab_prefetch")
    data = np.load(out)
    names = sorted({k.split("/")[0] for k in data.files if k.endswith("/cpu")})
    return tuple(np.concatenate([data[f"{w}/{f}"] for w in names]) for f in ("cpu", "idle_cpu"))


def summary(runs: list[tuple[np.ndarray, ...]]) -> dict:
    cpu = np.stack([r[0] for r in runs])  # (rounds, steps)
    least = cpu.min(axis=0)
    return {
        "cpu": stats(cpu.ravel()),
        "idle_cpu": stats(np.concatenate([r[1] for r in runs])),
        "cpu_least_over_rounds": stats(least),
        "over_1ms_every_round": int((least > 1.0).sum()),
        "over_2ms_every_round": int((least > 2.0).sum()),
        "steps": int(cpu.shape[1]),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--old", help="the commit to compare with")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--random", type=int, default=20, help="random walks")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--prefetch-command", choices=("next", "held"), default="next")
    ap.add_argument("--json", help="write the figures to this file")
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child[0], int(args.child[1]), int(args.child[2]))
        return
    if not args.old:
        ap.error("--old is required")
    before = uptime()
    runs: dict[str, list] = {"old": [], "new": []}
    with tempfile.TemporaryDirectory() as tmp:
        srcs = {"old": export_src(args.old, Path(tmp)), "new": ROOT / "src"}
        for r in range(args.rounds):
            for side in ("old", "new") if r % 2 == 0 else ("new", "old"):
                out = Path(tmp) / f"{side}{r}.npz"
                runs[side].append(run_side(srcs[side], out, args.random, args.seed,
                                           args.prefetch_command))  # fmt: skip
                print(f"round {r + 1} {side}: CPU median {np.median(runs[side][-1][0]):.3f} ms",
                      flush=True)  # fmt: skip
    res = {"old_commit": args.old, "prefetch_command": args.prefetch_command,
           "rounds": args.rounds, "random": args.random, "seed": args.seed,
           "uptime_before": before}  # fmt: skip
    for side in ("old", "new"):
        res[side] = summary(runs[side])
    for clock in ("cpu", "cpu_least_over_rounds", "idle_cpu"):
        res[f"ratio_new_over_old_{clock}"] = {
            k: res["new"][clock][k] / res["old"][clock][k] for k in res["new"][clock]
        }
    res["uptime_after"] = uptime()
    for side in ("old", "new"):
        c, m, i = (res[side][k] for k in ("cpu", "cpu_least_over_rounds", "idle_cpu"))
        print(f"{side}: CPU median / p99 / max {c['median_ms']:.3f} / {c['p99_ms']:.3f} / "
              f"{c['max_ms']:.3f} ms; least over rounds {m['median_ms']:.3f} / {m['p99_ms']:.3f}"
              f" / {m['max_ms']:.3f} ms; over 2 ms in every round: "
              f"{res[side]['over_2ms_every_round']}; idle CPU median / p99 / max "
              f"{i['median_ms']:.1f} / {i['p99_ms']:.1f} / {i['max_ms']:.1f} ms")  # fmt: skip
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2) + "\n")
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
