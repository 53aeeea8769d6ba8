"""What the prefetch path's warm start from the predicted state buys (issue 20), in one run.

    python benchmarks/bench_mpc_warm.py [--random 20] [--seed 11] [--rounds 2] [--json FILE]

``WalkingMPC.prefetch()`` solves, in idle time, the next step's QP at the last plan's state of
knot 1 and hands its working set to the step as DAQP's warm start
(``CachedQPSolver.prefetch(..., x0)``); ``prefetch(solve_ahead=False)`` keeps the shifted
working set of the last solve (cold after a touchdown), the warm start before. Both variants
walk the 20 random 12 s scenarios of ``record_plans.py`` (seed 11) and ``report`` in closed
loop in **one process**, a fresh planner per walk, the two variants alternating per walk (the
order swapped every round), with the real-time garbage-collector settings of
``bench_mpc_random.IDLE_GC``. Per step: thread CPU time (``time.thread_time``) and wall time
of ``step``, DAQP iterations of the returned plan; per period the idle work (wall).

Single-threaded BLAS, set before numpy is imported.
"""

from __future__ import annotations

import argparse
import os
import sys

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import gc  # noqa: E402
import json  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_mpc_random import prime, random_walks, stats  # noqa: E402
from load import uptime  # noqa: E402

#: The two warm starts compared: solve_ahead=True (predicted state) and False (shifted set).
VARIANTS = ("shifted", "predicted")


def walk(sc, solve_ahead: bool, rec: dict) -> None:
    """``sc`` in closed loop on the prefetch path (the plan's first jerk executed, pushes
    added), records appended to ``rec``."""
    from centauro_gait import WalkingMPC
    from centauro_gait.planning.cart_table import discretize, push_increment

    p = sc.make_params()
    mpc = WalkingMPC(p, fast=True)
    A, B = discretize(p.dt)
    x = np.zeros(6)
    prime(mpc, sc.v_ref(0.0), x if solve_ahead else None)
    for k in range(int(round(sc.duration / p.dt))):
        t = k * p.dt
        c0, t0 = time.thread_time(), time.perf_counter()
        plan = mpc.step(x, sc.v_ref(t))
        t1, c1 = time.perf_counter(), time.thread_time()
        mpc.prefetch(solve_ahead)
        gc.collect(1)
        rec["cpu"].append((c1 - c0) * 1e3)
        rec["wall"].append((t1 - t0) * 1e3)
        rec["idle"].append((time.perf_counter() - t1) * 1e3)
        rec["iterations"].append(plan.iterations)
        x = A @ x + B @ plan.jerk[0] + push_increment(sc.push_force(t, t + p.dt) / p.mass, p.dt)
    gc.unfreeze()
    gc.collect()


def summary(rec: dict) -> dict:
    cpu = np.array(rec["cpu"])
    its = np.array(rec["iterations"])
    return {
        "iterations": int(cpu.size),
        "cpu": stats(cpu),
        "wall": stats(np.array(rec["wall"])),
        "idle": stats(np.array(rec["idle"])),
        "share_cpu_over_1ms": float(np.mean(cpu > 1.0)),
        "share_cpu_over_2ms": float(np.mean(cpu > 2.0)),
        "daqp_iterations": {"median": float(np.median(its)), "p99": float(np.percentile(its, 99)),
                            "total": int(its.sum())},
    }  # fmt: skip


def run(n: int, seed: int, rounds: int) -> dict:
    from centauro_gait import load_scenario

    sets = {"random_walks": random_walks(n, seed), "report": [("report", load_scenario("report"))]}
    out: dict = {"n_walks": n, "seed": seed, "rounds": rounds}
    out["process"] = "one, the variants alternating per walk"
    for name, walks in sets.items():
        recs = {v: {f: [] for f in ("cpu", "wall", "idle", "iterations")} for v in VARIANTS}
        for r in range(rounds):
            for _, sc in walks:
                for v in VARIANTS if r % 2 == 0 else VARIANTS[::-1]:
                    walk(sc, v == "predicted", recs[v])
        out[name] = {v: summary(recs[v]) for v in VARIANTS}
        a, b = out[name]["shifted"]["cpu"], out[name]["predicted"]["cpu"]
        out[name]["p99_ratio_shifted_over_predicted"] = a["p99_ms"] / b["p99_ms"]
        out[name]["median_ratio_shifted_over_predicted"] = a["median_ms"] / b["median_ms"]
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--random", type=int, default=20, help="random walks")
    ap.add_argument("--seed", type=int, default=11, help="seed of the random walks")
    ap.add_argument("--rounds", type=int, default=2, help="runs of every walk per variant")
    ap.add_argument("--json", help="write the figures to this file")
    args = ap.parse_args()
    before = uptime()
    out = run(args.random, args.seed, args.rounds)
    out["uptime_before"], out["uptime_after"] = before, uptime()
    for name in ("random_walks", "report"):
        for v in VARIANTS:
            s = out[name][v]
            c, i = s["cpu"], s["idle"]
            print(
                f"{name:12s} {v:9s} step CPU median {c['median_ms']:.3f} p95 {c['p95_ms']:.3f} "
                f"p99 {c['p99_ms']:.3f} max {c['max_ms']:.3f} ms, > 1 ms "
                f"{s['share_cpu_over_1ms']:.2%}; DAQP iterations median "
                f"{s['daqp_iterations']['median']:.0f} p99 {s['daqp_iterations']['p99']:.0f}; "
                f"idle median {i['median_ms']:.3f} p99 {i['p99_ms']:.3f} ms"
            )
    print(f"before: {before}\nafter: {out['uptime_after']}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
