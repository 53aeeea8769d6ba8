"""The slow steps of repeated ``bench_mpc.py --prefetch-command held`` runs, classified.

    python benchmarks/held_probe_summary.py RUN.json [RUN.json ...] [--path prefetch]
                                            [--over 2.0] [--json FILE]

Reads each run's ``worst_cpu_steps`` (the 5 slowest steps of the path by thread CPU time, with
the probe of ``bench_mpc_random.PROBE``) and lists every step above ``--over`` ms CPU with its
record, classified by what the probe saw at it: ``preempted`` (an involuntary context switch or
run-queue wait: the step's caches went cold while another process ran), ``miss`` (a structure,
phase or geometry cache miss, a swing-order search, a gc collection, a page fault beyond the
first, or a step whose setup prefetch did not make), else ``none`` (the step did its usual work
on the CPU: the same step of the other rounds is quoted for comparison). Also each run's load,
its path's CPU median / p99 / max and the steps counted.
"""

from __future__ import annotations

import argparse
import json

MISS = ("struct_miss", "phase_miss", "geometry_miss", "order_search", "gc", "unprepared")


def kind(row: dict) -> str:
    """``preempted``, ``miss`` or ``none`` (see the module docstring)."""
    if row.get("nivcsw", 0) or row.get("runq_wait_us", 0):
        return "preempted"
    if any(row.get(f, 0) for f in MISS) or row.get("minflt", 0) > 1 or row.get("majflt", 0):
        return "miss"
    return "none"


def summarise(files: list[str], path: str, over: float) -> dict:
    runs, slow, steps = [], [], 0
    for f in files:
        with open(f) as fh:
            d = json.load(fh)
        p = d[path]
        n = d["rounds"] * d["iterations_per_round"]
        steps += n
        runs.append(
            {
                "file": f,
                "uptime_before": d["uptime_before"],
                "steps": n,
                "cpu_median_ms": p["cpu"]["median_ms"],
                "cpu_p99_ms": p["cpu"]["p99_ms"],
                "cpu_max_ms": p["cpu"]["max_ms"],
            }
        )
        for r in p.get("worst_cpu_steps", []):
            if r["cpu_ms"] > over:
                slow.append({"file": f, "kind": kind(r)} | r)
    kinds = {k: sum(s["kind"] == k for s in slow) for k in ("preempted", "miss", "none")}
    return {
        "path": path,
        "over_ms": over,
        "runs": len(runs),
        "steps": steps,
        "slow_steps": len(slow),
        "by_kind": kinds,
        "max_cpu_ms": max(r["cpu_max_ms"] for r in runs),
        "slow": sorted(slow, key=lambda s: -s["cpu_ms"]),
        "per_run": runs,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("files", nargs="+", help="bench_mpc.py --json outputs")
    ap.add_argument("--path", default="prefetch", help="timed path (fast, prefetch)")
    ap.add_argument("--over", type=float, default=2.0, help="slow: CPU ms above this")
    ap.add_argument("--json", help="write the summary to this file")
    args = ap.parse_args()
    s = summarise(args.files, args.path, args.over)
    print(
        f"{s['runs']} runs, {s['steps']} {s['path']} steps: {s['slow_steps']} over "
        f"{s['over_ms']} ms CPU {s['by_kind']}; max {s['max_cpu_ms']:.3f} ms"
    )
    for r in s["slow"]:
        keys = ("cpu_ms", "wall_ms", "step", "round", "other_rounds_cpu_ms")
        extra = {k: v for k, v in r.items() if k not in (*keys, "file", "kind", "walk") and v}
        print(
            f"  {r['kind']:9s} {r['cpu_ms']:.3f} ms CPU (wall {r['wall_ms']:.3f}) step {r['step']}"
            f" round {r['round']} other rounds {r.get('other_rounds_cpu_ms')} {extra}"
        )
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(s, fh, indent=2)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
