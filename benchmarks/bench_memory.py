"""Peak memory of a whole walk, fast path against the naive rebuild (issue 20).

    python benchmarks/bench_memory.py [--scenario report] [--json docs/data/bench_memory.json]
                                      [--cache-size N]

Each path runs the closed loop of the scenario (``WalkingMPC.step`` only, as a user's loop) in
its own **child process**, one BLAS thread; the child reports its peak resident set size
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``) after the imports and after the walk, the
peak of the Python allocations during the walk (``tracemalloc``, numpy's buffers included;
a second walk in the same child, since tracing slows it), and for the fast path the size of
the structure cache (entries, limit, bytes of its arrays). Paths: naive, fast, and prefetch
(the fast path with ``WalkingMPC.prefetch`` after every step). The target of issue 20: the
fast path's peak RSS within 1.5x the naive path's, measured in the same run.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import json  # noqa: E402
import resource  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402

from load import uptime  # noqa: E402

PATHS = ("naive", "fast", "prefetch")


def walk(scenario: str, fast: bool, cache_size: int | None, prefetch: bool = False):
    """One closed-loop walk (``prefetch``: ``WalkingMPC.prefetch`` after every step);
    returns the planner."""
    import numpy as np

    from centauro_gait import WalkingMPC
    from centauro_gait.planning.cart_table import discretize, push_increment
    from centauro_gait.planning.solve.strategies import CachedStrategy
    from centauro_gait.scenario import load_scenario

    sc = load_scenario(scenario)
    p = sc.make_params()
    mpc = WalkingMPC(p, fast=fast)
    if fast and cache_size is not None:  # WalkingMPC has no argument for it (yet)
        ref = mpc.strategy.reference
        mpc.strategy = CachedStrategy(p, mpc.maps, ref, False, mpc.partition, cache_size)
    A, B = discretize(p.dt)
    x = np.zeros(6)
    for k in range(int(round(sc.duration / p.dt))):
        t = k * p.dt
        plan = mpc.step(x, sc.v_ref(t))
        if prefetch:
            mpc.prefetch()
        x = A @ x + B @ plan.jerk[0] + push_increment(sc.push_force(t, t + p.dt) / p.mass, p.dt)
    return mpc


def child(path: str, scenario: str, cache_size: int | None) -> None:
    import tracemalloc

    import centauro_gait  # noqa: F401 (what a user's loop imports)

    base = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    fast, pre = path != "naive", path == "prefetch"
    mpc = walk(scenario, fast, cache_size, pre)
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    out = {"rss_after_import_mib": base, "peak_rss_mib": peak}
    if fast:
        out["structure_cache"] = mpc.strategy.cache_info()
    del mpc
    tracemalloc.start()
    walk(scenario, fast, cache_size, pre)
    out["tracemalloc_peak_mib"] = tracemalloc.get_traced_memory()[1] / 2**20
    tracemalloc.stop()
    print(json.dumps(out))


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="report")
    ap.add_argument("--json", help="write the figures to this file")
    ap.add_argument("--cache-size", type=int, help="structure cache limit (default: the solver's)")
    ap.add_argument("--child", choices=PATHS, help=argparse.SUPPRESS)
    args = ap.parse_args(argv)
    if args.child:
        child(args.child, args.scenario, args.cache_size)
        return 0
    load = uptime()
    res = {}
    for path in PATHS:
        cmd = [sys.executable, os.path.abspath(__file__), "--child", path]
        cmd += ["--scenario", args.scenario]
        if args.cache_size is not None:
            cmd += ["--cache-size", str(args.cache_size)]
        run = subprocess.run(cmd, check=True, capture_output=True, text=True)
        res[path] = json.loads(run.stdout.strip().splitlines()[-1])
    out = {"scenario": args.scenario, "uptime": load, **res}
    out["peak_rss_ratio_fast_over_naive"] = (
        res["fast"]["peak_rss_mib"] / res["naive"]["peak_rss_mib"]
    )
    out["peak_rss_ratio_prefetch_over_naive"] = (
        res["prefetch"]["peak_rss_mib"] / res["naive"]["peak_rss_mib"]
    )
    walk_mib = {p: res[p]["peak_rss_mib"] - res[p]["rss_after_import_mib"] for p in res}
    out["walk_rss_mib"] = walk_mib
    for path in PATHS:
        r = res[path]
        print(
            f"{path:8s}: peak RSS {r['peak_rss_mib']:.1f} MiB (after imports "
            f"{r['rss_after_import_mib']:.1f}), tracemalloc peak "
            f"{r['tracemalloc_peak_mib']:.1f} MiB"
        )
    sc = res["fast"]["structure_cache"]
    print(
        f"structure cache: {sc['entries']} entries in {sc['solvers']} solver(s), limit "
        f"{sc['limit_per_solver']} each, {sc['bytes'] / 2**20:.1f} MiB of arrays, "
        f"{sc['misses']} misses"
    )
    ratio = out["peak_rss_ratio_fast_over_naive"]
    pre = out["peak_rss_ratio_prefetch_over_naive"]
    print(f"peak RSS fast / naive: {ratio:.2f}, prefetch / naive {pre:.2f} (target <= 1.5); {load}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
