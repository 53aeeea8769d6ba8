"""A fixed amount of pure-Python work timed over and over: the machine's own CPU-clock tail.

    python benchmarks/cpu_canary.py [--seconds 120] [--chunk-us 300] [--json FILE]

Issue 20's rare slow MPC step (6.5 ms CPU once in ~18000 steps, no cache miss, fault, gc or
preemption in its probe, ``bench_mpc.py``) is compared here with a loop that does the same
work in every chunk (integer arithmetic, no allocation, no numpy, no I/O), sized to
``--chunk-us`` of CPU time (about a median MPC step). Each chunk's thread CPU time
(``time.thread_time``) and wall time (``time.perf_counter``) are recorded, with the thread's
involuntary context switches (``getrusage(RUSAGE_THREAD)``) around it. A chunk whose CPU time
is several times the median with no context switch and wall ≈ CPU did no extra work: the time
was lost outside the process (interrupts served on its core, which this kernel charges to the
running thread without IRQ time accounting; the hypervisor running another guest on the core).
Printed and written: median / p99 / max of the chunks' CPU ms, the chunks above 2 ms CPU and
above 4× the median without a context switch, per 18000 chunks, and the machine's steal ticks
(``/proc/stat``) over the run.
"""

from __future__ import annotations

import argparse
import json
import resource
import time

import numpy as np

from load import uptime


def work(n: int) -> int:
    """The fixed chunk: ``n`` rounds of integer arithmetic on locals."""
    a = 1
    for i in range(n):
        a = (a * 1103515245 + i) & 0xFFFFFFFF
    return a


def steal_ticks() -> int:
    """The machine's steal time so far (USER_HZ ticks, all CPUs; 0 without /proc/stat)."""
    try:
        with open("/proc/stat") as fh:
            return int(fh.readline().split()[8])
    except (OSError, IndexError, ValueError):
        return 0


def calibrate(chunk_us: float) -> int:
    """Rounds of :func:`work` that take about ``chunk_us`` µs of CPU (median of 50)."""
    n = 10000
    t = []
    for _ in range(50):
        c0 = time.thread_time()
        work(n)
        t.append(time.thread_time() - c0)
    return max(1, int(n * chunk_us * 1e-6 / float(np.median(t))))


def run(seconds: float, chunk_us: float) -> dict:
    """Chunks for ``seconds`` of wall time; their figures (ms) and the slow ones."""
    n = calibrate(chunk_us)
    cpu, wall, csw = [], [], []
    s0, end = steal_ticks(), time.perf_counter() + seconds
    while time.perf_counter() < end:
        r0 = resource.getrusage(resource.RUSAGE_THREAD).ru_nivcsw
        c0, t0 = time.thread_time(), time.perf_counter()
        work(n)
        t1, c1 = time.perf_counter(), time.thread_time()
        csw.append(resource.getrusage(resource.RUSAGE_THREAD).ru_nivcsw - r0)
        cpu.append(c1 - c0)
        wall.append(t1 - t0)
    c, w, k = np.array(cpu) * 1e3, np.array(wall) * 1e3, np.array(csw)
    med = float(np.median(c))
    quiet = k == 0
    slow = quiet & (c > 4 * med)
    return {
        "rounds_per_chunk": n,
        "chunks": int(c.size),
        "cpu_ms": {
            "median_ms": med,
            "p99_ms": float(np.percentile(c, 99)),
            "max_ms": float(c.max()),
        },
        "max_quiet_cpu_ms": float(c[quiet].max()) if quiet.any() else 0.0,
        "quiet_over_2ms": int((quiet & (c > 2.0)).sum()),
        "quiet_over_4x_median": int(slow.sum()),
        "per_18000_quiet_over_4x_median": float(slow.sum() / c.size * 18000),
        "slowest_quiet": [
            {"cpu_ms": float(c[i]), "wall_ms": float(w[i])}
            for i in np.argsort(np.where(quiet, c, 0.0))[::-1][:5]
        ],
        "steal_ticks": steal_ticks() - s0,
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--seconds", type=float, default=120.0, help="wall time of the run (s)")
    ap.add_argument("--chunk-us", type=float, default=300.0, help="CPU time of one chunk (µs)")
    ap.add_argument("--json", help="write the figures to this file")
    args = ap.parse_args()
    load = uptime()
    out = {"uptime_before": load} | run(args.seconds, args.chunk_us)
    out["uptime_after"] = uptime()
    c = out["cpu_ms"]
    print(
        f"{out['chunks']} chunks: CPU median {c['median_ms']:.3f} p99 {c['p99_ms']:.3f} max "
        f"{c['max_ms']:.3f} ms; without a context switch: max {out['max_quiet_cpu_ms']:.3f} ms, "
        f"{out['quiet_over_2ms']} over 2 ms, {out['quiet_over_4x_median']} over 4x the median "
        f"({out['per_18000_quiet_over_4x_median']:.1f} per 18000); steal "
        f"{out['steal_ticks']} ticks; {load}"
    )
    print("slowest without a context switch (CPU, wall ms):", out["slowest_quiet"])
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
