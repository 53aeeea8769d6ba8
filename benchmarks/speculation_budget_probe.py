"""Do the slow command-change steps of held prefetch come from the speculation's CPU budget?

    python benchmarks/speculation_budget_probe.py [--random 20] [--seed 11]
        [--budgets 0.015 0.06] [--json docs/data/speculation_budget_probe.json]

Issue 20's held random walks (``bench_mpc_random.py --prefetch-command held``: ``prefetch()``
after every step, the next command not told) have command-change steps over 2 ms. One
explanation was that the speculation's budget (``speculation.SPECULATION_BUDGET``, thread CPU
time per period) builds too few command classes on a slow machine. This probe walks the same
walks once per budget, each in its own child process (one BLAS thread, the real-time loop's
garbage-collector settings of ``bench_mpc_random``), and records per budget the step CPU time
(``time.thread_time``), the idle work's, and every step over 2 ms with whether it built a
structure (``cache_info`` misses) — if the budget were the cause, a larger one would remove
those steps.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from load import uptime  # noqa: E402

SLOW_MS = 2.0  # the bound on every step


def child(budget: float, n: int, seed: int) -> dict:
    """The held walks with ``SPECULATION_BUDGET = budget`` (s): step/idle CPU (ms) and the
    steps over :data:`SLOW_MS`."""
    import centauro_gait.planning.solve.strategies as strategies
    from bench_mpc_random import prime, random_walks
    from centauro_gait import WalkingMPC
    from centauro_gait.planning.cart_table import discretize, push_increment

    strategies.SPECULATION_BUDGET = budget  # read by CachedStrategy.speculate at each call
    steps, idle, slow = [], [], []
    for name, sc in random_walks(n, seed):
        p = sc.make_params()
        mpc = WalkingMPC(p, fast=True)
        A, B = discretize(p.dt)
        x = np.zeros(6)
        prime(mpc, sc.v_ref(0.0), x)
        for k in range(int(round(sc.duration / p.dt))):
            t = k * p.dt
            before = mpc.strategy.cache_info(nbytes=False)["misses"]
            c0 = time.thread_time()
            plan = mpc.step(x, sc.v_ref(t))
            c1 = time.thread_time()
            built = mpc.strategy.cache_info(nbytes=False)["misses"] - before
            mpc.prefetch()
            gc.collect(1)
            steps.append((c1 - c0) * 1e3)
            idle.append((time.thread_time() - c1) * 1e3)
            if steps[-1] > SLOW_MS:
                change = bool(k and np.any(sc.v_ref(t) != sc.v_ref(t - p.dt)))
                slow.append(
                    {"walk": name, "step": k, "cpu_ms": steps[-1], "built": built, "change": change}
                )
            acc = sc.push_force(t, t + p.dt) / p.mass
            x = A @ x + B @ plan.jerk[0] + push_increment(acc, p.dt)
    s, i = np.array(steps), np.array(idle)
    return {
        "budget_s": budget,
        "steps": len(s),
        "step_cpu": {"median_ms": float(np.median(s)), "p99_ms": float(np.percentile(s, 99)),
                     "max_ms": float(s.max())},
        "idle_cpu": {"median_ms": float(np.median(i)), "p99_ms": float(np.percentile(i, 99)),
                     "max_ms": float(i.max())},
        "over_2ms": len(slow),
        "slow_steps": slow,
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--random", type=int, default=20, help="number of random walks")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--budgets", type=float, nargs="+", default=[0.015, 0.06], help="s")
    ap.add_argument("--json", help="write the figures to this file")
    ap.add_argument("--child", type=float, help=argparse.SUPPRESS)
    a = ap.parse_args()
    if a.child is not None:
        print(json.dumps(child(a.child, a.random, a.seed)))
        return
    out = {"walks": a.random, "seed": a.seed, "uptime_before": uptime(), "runs": []}
    here = os.path.dirname(os.path.abspath(__file__))
    for b in a.budgets:
        cmd = [sys.executable, os.path.join(here, os.path.basename(__file__)), "--child", str(b)]
        cmd += ["--random", str(a.random), "--seed", str(a.seed)]
        got = json.loads(subprocess.run(cmd, capture_output=True, text=True, check=True).stdout)
        out["runs"].append(got)
        sc, ic = got["step_cpu"], got["idle_cpu"]
        print(
            f"budget {b * 1e3:.0f} ms: step CPU median {sc['median_ms']:.3f} p99 "
            f"{sc['p99_ms']:.3f} max {sc['max_ms']:.3f} ms, {got['over_2ms']} steps > 2 ms; "
            f"idle CPU median {ic['median_ms']:.1f} max {ic['max_ms']:.1f} ms"
        )
        for r in got["slow_steps"]:
            print(f"   {r['walk']} step {r['step']}: {r['cpu_ms']:.2f} ms, built {r['built']}, "
                  f"change {r['change']}")  # fmt: skip
    slow = [{(r["walk"], r["step"]) for r in run["slow_steps"]} for run in out["runs"]]
    out["slow_in_every_run"] = len(set.intersection(*slow)) if slow else 0
    out["uptime_after"] = uptime()
    print(f"steps over 2 ms in every run: {out['slow_in_every_run']}")
    if a.json:
        with open(a.json, "w") as f:
            json.dump(out, f, indent=1)
        print(f"wrote {a.json}")


if __name__ == "__main__":
    main()
