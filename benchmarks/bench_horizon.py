"""MPC time per iteration against the horizon length M (issue 20): fast path and naive rebuild.

    python benchmarks/bench_horizon.py [--M 20 30 40 60 80] [--duration 30] [--scenario report]
                                       [--no-naive] [--json docs/data/bench_horizon.json]

For every M, the first ``--duration`` seconds of the scenario (``report``: start from rest,
forward walk, turn to a lateral walk at 21 s) are walked in closed loop with ``M`` knots and the
smallest number of predicted footholds ``M_P`` the parameters accept (a horizon longer than a
stride needs more), once per path, each walk in its own **child process** (one BLAS thread;
a user's loop: ``WalkingMPC.step`` only, timed with ``time.perf_counter``). Paths alternate
naive, fast, prefetch per M so that all see the load of the same minutes; ``prefetch`` is the
fast path with ``WalkingMPC.prefetch`` after every step (``bench_mpc_random.timed_step``:
the step timed alone, the idle work apart, primed before the first step).

Printed and written: median, p95, p99 and max per M and path, the structure-cache misses, and
the growth exponent ``a`` of ``time ≈ c·M^a`` fitted by least squares on log-log, for the median
and the p99 of each path.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from load import uptime  # noqa: E402


def horizon_scenario(name: str, duration: float, M: int):
    """The scenario cut to ``duration`` with M knots and the smallest accepted M_P."""
    from centauro_gait import Params, Scenario, load_scenario
    from centauro_gait.exceptions import ParameterError

    base = load_scenario(name)
    for M_P in range(2, 12):
        params = {**base.params, "M": M, "M_P": M_P}
        try:
            Params().replace(**params)
        except ParameterError:
            continue
        return Scenario(base.name, duration, base.segments, base.pushes, params)
    raise SystemExit(f"no M_P accepted for M = {M}")


def child(scenario: str, duration: float, M: int, path: str) -> None:
    from bench_mpc_random import FIELDS, prime, stats, timed_step
    from centauro_gait import WalkingMPC
    from centauro_gait.planning.cart_table import discretize, push_increment

    sc = horizon_scenario(scenario, duration, M)
    p = sc.make_params()
    mpc = WalkingMPC(p, fast=path != "naive")
    A, B = discretize(p.dt)
    x, rec = np.zeros(6), {f: [] for f in FIELDS}  # the records timed_step writes
    if path == "prefetch":
        prime(mpc, sc.v_ref(0.0), x)
    for k in range(int(round(sc.duration / p.dt))):
        t = k * p.dt
        plan = timed_step(mpc, x, sc.v_ref(t), rec, path == "prefetch", sc.v_ref(t + p.dt))
        x = A @ x + B @ plan.jerk[0] + push_increment(sc.push_force(t, t + p.dt) / p.mass, p.dt)
    out = {"M": M, "M_P": p.M_P, "n_variables": p.n_variables, "iterations": len(rec["total"])}
    out |= stats(np.array(rec["total"]) * 1e3)
    out["cpu"] = stats(np.array(rec["cpu"]) * 1e3)
    if rec["idle"]:
        out["idle"] = stats(np.array(rec["idle"]) * 1e3)
    if path != "naive":
        out["structure_cache"] = mpc.strategy.cache_info()
    print(json.dumps(out))


def growth(Ms, values) -> float:
    """Least-squares slope of log(value) against log(M)."""
    return float(np.polyfit(np.log(Ms), np.log(values), 1)[0])


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--M", type=int, nargs="+", default=[20, 30, 40, 60, 80])
    ap.add_argument("--duration", type=float, default=30.0, help="seconds of the scenario")
    ap.add_argument("--scenario", default="report")
    ap.add_argument("--no-naive", action="store_true", help="fast path only")
    ap.add_argument("--json", help="write the table to this file")
    ap.add_argument("--child", nargs=2, help=argparse.SUPPRESS)  # M, path
    args = ap.parse_args(argv)
    if args.child:
        child(args.scenario, args.duration, int(args.child[0]), args.child[1])
        return 0
    load = uptime()
    paths = ("fast", "prefetch") if args.no_naive else ("naive", "fast", "prefetch")
    table: dict[str, list[dict]] = {p: [] for p in paths}
    print(
        f"{'M':>3s} {'M_P':>3s} {'n':>4s} {'path':8s} {'median':>8s} {'p95':>8s} {'p99':>8s} "
        f"{'max':>8s}  (ms)  misses"
    )
    for M in args.M:
        for path in paths:
            cmd = [sys.executable, os.path.abspath(__file__), "--child", str(M), path]
            cmd += ["--duration", str(args.duration), "--scenario", args.scenario]
            run = subprocess.run(cmd, check=True, capture_output=True, text=True)
            row = json.loads(run.stdout.strip().splitlines()[-1])
            table[path].append(row)
            miss = row["structure_cache"]["misses"] if path != "naive" else ""
            print(
                f"{M:3d} {row['M_P']:3d} {row['n_variables']:4d} {path:8s} {row['median_ms']:8.3f} "
                f"{row['p95_ms']:8.3f} {row['p99_ms']:8.3f} {row['max_ms']:8.3f}  {miss}",
                flush=True,
            )
    out: dict = {"scenario": args.scenario, "duration_s": args.duration, "uptime_before": load}
    out["table"] = table
    out["growth_exponent"] = {}
    for path in paths:
        Ms = [r["M"] for r in table[path]]
        out["growth_exponent"][path] = {
            q: growth(Ms, [r[f"{q}_ms"] for r in table[path]]) for q in ("median", "p99")
        }
        e = out["growth_exponent"][path]
        print(f"{path}: time ~ M^a, a = {e['median']:.2f} (median), {e['p99']:.2f} (p99)")
    if "naive" in table:
        for path in ("fast", "prefetch"):
            out[f"speedup_median_{path}"] = {
                str(a["M"]): a["median_ms"] / b["median_ms"]
                for a, b in zip(table["naive"], table[path], strict=True)
            }
        out["speedup_median"] = out["speedup_median_fast"]
    out["uptime_after"] = uptime()
    print(f"before: {load}\nafter:  {out['uptime_after']}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
