"""MPC time per iteration (issue 3): fast path against the naive rebuild, and the QP backends.

    python benchmarks/bench_mpc.py [--json FILE] [--png FILE] [--scenario report]
                                   [--every 10] [--blas-threads 1] [--rounds 3]

Both paths run in the same process, in two passes:

* **timing** (``--rounds`` R, default 3): each path replays the measured CoM states of the
  reference closed loop (the push of the scenario included) with a fresh planner, one whole
  run after the other, alternating naive, fast, naive, fast, ... so that both see the machine
  load of the same minutes. Times are ``time.perf_counter`` around ``WalkingMPC.step``
  (total), the setup (gait, phase, QP data) and the solve as each path reports them, pooled
  over the R rounds. This is how a controller runs the MPC: alone, one iteration per control
  period. The speedup is the ratio of the medians.
* **lockstep**: one naive iteration then one fast iteration on the same state, for the
  largest difference of the global solutions and the QPs of the backend table. Its times are
  printed too; interleaving the two paths pollutes each other's CPU caches, so they are
  slower than in the timing pass (the fast path more, its data being reused).

Quote medians: the machine is shared.

The backend table solves every ``--every``-th QP of the naive run with each installed
backend (the qpsolvers ones and the native ProxQP path) and compares the global solution
(CoM, ZMP over the horizon, predicted footholds) with DAQP at ``primal_tol = 1e-12``; the
fast path's plans at the same iterations are compared the same way.

OpenBLAS is limited to ``--blas-threads`` threads (default 1) before numpy is imported: with
its default thread pool the naive path's small products spend most of their time waiting for
threads on a loaded 2-core machine (32 ms instead of 5 ms per iteration here).
"""

from __future__ import annotations

import argparse
import os
import sys


def _blas_threads() -> int:
    for i, a in enumerate(sys.argv):
        if a == "--blas-threads" and i + 1 < len(sys.argv):
            return int(sys.argv[i + 1])
        if a.startswith("--blas-threads="):
            return int(a.split("=", 1)[1])
    return 1


for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = str(_blas_threads())

import json  # noqa: E402
import subprocess  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

from centauro_gait import WalkingMPC  # noqa: E402
from centauro_gait.exceptions import InfeasibleQPError  # noqa: E402
from centauro_gait.planning.cart_table import discretize, push_increment  # noqa: E402
from centauro_gait.planning.solve.backends import available_solvers, solve  # noqa: E402
from centauro_gait.scenario import load_scenario  # noqa: E402

REFERENCE = ("daqp", {"primal_tol": 1e-12})


def stats(ms: np.ndarray) -> dict[str, float]:
    q = np.percentile(ms, [50, 95, 99, 100])
    return {
        "median_ms": float(q[0]),
        "p95_ms": float(q[1]),
        "p99_ms": float(q[2]),
        "max_ms": float(q[3]),
    }


def global_solution(x: np.ndarray, maps) -> np.ndarray:
    """CoM and ZMP over the horizon and the predicted footholds, one vector."""
    return np.concatenate([(maps.X[:, 0:2] @ x).ravel(), (maps.Z @ x).ravel(), x[maps.layout.P]])


def run_lockstep(scenario: str, every: int):
    """Both paths on the same states, one naive then one fast iteration per knot."""
    sc = load_scenario(scenario)
    p = sc.make_params()
    naive, fast = WalkingMPC(p, fast=False), WalkingMPC(p, fast=True)
    A, B = discretize(p.dt)
    K = int(round(sc.duration / p.dt))
    rec = {name: {"total": [], "setup": [], "solve": []} for name in ("naive", "fast")}
    qps, fast_plans, dev, states = [], [], 0.0, []
    x = np.zeros(6)
    for k in range(K):
        t = k * p.dt
        v = sc.v_ref(t)
        states.append((x.copy(), np.asarray(v, dtype=float)))
        for name, mpc in (("naive", naive), ("fast", fast)):
            t0 = time.perf_counter()
            plan = mpc.step(x, v)
            rec[name]["total"].append(time.perf_counter() - t0)
            rec[name]["setup"].append(plan.setup_time)
            rec[name]["solve"].append(plan.solve_time)
            if name == "naive":
                pa = plan
        dev = max(
            dev,
            float(
                np.abs(
                    global_solution(pa.x, naive.maps) - global_solution(plan.x, naive.maps)
                ).max()
            ),
        )
        if k % every == 0:
            qps.append(naive.last_qp)
            fast_plans.append(plan.x)
        acc = sc.push_force(t, t + p.dt) / p.mass
        x = A @ x + B @ pa.jerk[0] + push_increment(acc, p.dt)
    out = {n: {f: np.array(v) * 1e3 for f, v in r.items()} for n, r in rec.items()}
    info = {
        "iterations": K,
        "fast_vs_naive_max_dev": dev,
        "times": np.arange(K) * p.dt,
        "states": states,
        "params": p,
    }
    return out, info, qps, fast_plans, naive.maps


def replay(params, states, fast: bool) -> tuple[dict, WalkingMPC]:
    """One path alone with a fresh planner on the recorded states; times in ms."""
    mpc = WalkingMPC(params, fast=fast)
    rec = {"total": [], "setup": [], "solve": []}
    for x, v in states:
        t0 = time.perf_counter()
        plan = mpc.step(x, v)
        rec["total"].append(time.perf_counter() - t0)
        rec["setup"].append(plan.setup_time)
        rec["solve"].append(plan.solve_time)
    return {f: np.array(v) * 1e3 for f, v in rec.items()}, mpc


def run_timing(params, states, rounds: int) -> tuple[dict, dict]:
    """Alternating whole-run replays of both paths; per-iteration times pooled per path."""
    pooled = {name: {"total": [], "setup": [], "solve": []} for name in ("naive", "fast")}
    first: dict = {}
    caches: dict = {}
    for _ in range(rounds):
        for name in ("naive", "fast"):
            rec, mpc = replay(params, states, fast=name == "fast")
            first.setdefault(name, rec["total"])
            for f, v in rec.items():
                pooled[name][f].append(v)
            if name == "fast":
                caches = {
                    "structure_cache": {
                        "hits": mpc.strategy.current.hits,
                        "misses": mpc.strategy.current.misses,
                    },
                    "phase_cache": {
                        "hits": mpc.strategy.phases.hits,
                        "misses": mpc.strategy.phases.misses,
                    },
                }
    out = {n: {f: np.concatenate(v) for f, v in r.items()} for n, r in pooled.items()}
    caches["first_round"] = first
    return out, caches


def backend_table(qps, fast_plans, maps) -> dict[str, dict]:
    warnings.filterwarnings("ignore")
    refs = [global_solution(solve(q, REFERENCE[0], **REFERENCE[1]).x, maps) for q in qps]
    table = {}
    for name in available_solvers():
        ts, devs, fails = [], [], 0
        for q, ref in zip(qps, refs, strict=True):
            t0 = time.perf_counter()
            try:
                x = solve(q, name).x
            except InfeasibleQPError:
                fails += 1
                continue
            finally:
                ts.append(time.perf_counter() - t0)
            devs.append(float(np.abs(global_solution(x, maps) - ref).max()))
        table[name] = {
            "median_ms": float(np.median(ts) * 1e3),
            "max_dev": float(max(devs)) if devs else float("nan"),
            "failures": fails,
            "n_qps": len(qps),
        }
    fdev = [
        float(np.abs(global_solution(x, maps) - r).max())
        for x, r in zip(fast_plans, refs, strict=True)
    ]
    table["fast (daqp, least-distance form, warm)"] = {
        "median_ms": float("nan"),
        "max_dev": float(max(fdev)),
        "failures": 0,
        "n_qps": len(qps),
    }
    return table


def plot(times, naive_ms, fast_ms, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(9, 3.6))
    for ms, label in ((naive_ms, "naive rebuild"), (fast_ms, "fast path")):
        ax.semilogy(times, ms, lw=0.7, label=f"{label} (median {np.median(ms):.2f} ms)")
    ax.axhline(1.0, color="k", ls="--", lw=0.6)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("MPC iteration (ms)")
    ax.set_title("Time per MPC iteration (setup + solve), report scenario (cf. D2.6 Fig. 3)")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenario", default="report")
    ap.add_argument("--json", help="write the figures to this file")
    ap.add_argument("--png", default="fig3_mpc_time.png", help="time per iteration figure")
    ap.add_argument("--every", type=int, default=10, help="QPs of the backend table: every n-th")
    ap.add_argument("--blas-threads", type=int, default=1, help="OpenBLAS threads (set first)")
    ap.add_argument("--no-backends", action="store_true", help="skip the backend table")
    ap.add_argument("--rounds", type=int, default=3, help="whole-run replays per path")
    args = ap.parse_args()

    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    lock, info, qps, fast_plans, maps = run_lockstep(args.scenario, args.every)
    res, caches = run_timing(info["params"], info["states"], args.rounds)
    out: dict = {
        "scenario": args.scenario,
        "uptime_before": load,
        "blas_threads": args.blas_threads,
        "rounds": args.rounds,
        "iterations_per_round": info["iterations"],
    }
    print(
        f"{args.scenario}: {info['iterations']} iterations x {args.rounds} rounds per path, "
        f"whole runs alternating naive/fast; {load}"
    )
    print(f"{'path':6s} {'part':6s} {'median':>8s} {'p95':>8s} {'p99':>8s} {'max':>8s}  (ms)")
    for name in ("naive", "fast"):
        out[name] = stats(res[name]["total"])
        for part in ("setup", "solve", "total"):
            s = stats(res[name][part])
            if part != "total":
                out[name][part] = s
            print(
                f"{name:6s} {part:6s} {s['median_ms']:8.3f} {s['p95_ms']:8.3f} "
                f"{s['p99_ms']:8.3f} {s['max_ms']:8.3f}"
            )
    out["speedup"] = out["naive"]["median_ms"] / out["fast"]["median_ms"]
    out["speedup_p99"] = out["naive"]["p99_ms"] / out["fast"]["p99_ms"]
    out["fast_vs_naive_max_dev"] = info["fast_vs_naive_max_dev"]
    out["structure_cache"] = caches["structure_cache"]
    out["phase_cache"] = caches["phase_cache"]
    out["lockstep"] = {name: stats(lock[name]["total"]) for name in ("naive", "fast")}
    out["lockstep"]["speedup"] = (
        out["lockstep"]["naive"]["median_ms"] / out["lockstep"]["fast"]["median_ms"]
    )
    print(
        f"speedup naive/fast: median {out['speedup']:.1f}x, p99 {out['speedup_p99']:.1f}x; "
        f"structure cache per run {caches['structure_cache']}, phase cache "
        f"{caches['phase_cache']}"
    )
    print(
        f"lockstep (interleaved, same states): naive median "
        f"{out['lockstep']['naive']['median_ms']:.3f} ms, fast "
        f"{out['lockstep']['fast']['median_ms']:.3f} ms, ratio "
        f"{out['lockstep']['speedup']:.1f}x; largest CoM/ZMP/foothold difference "
        f"{info['fast_vs_naive_max_dev']:.1e} m"
    )
    if args.png:
        first = caches["first_round"]
        plot(info["times"], first["naive"], first["fast"], args.png)
        print(f"wrote {args.png}")
    if not args.no_backends:
        table = backend_table(qps, fast_plans, maps)
        out["backends"] = table
        out["backend_reference"] = f"{REFERENCE[0]} {REFERENCE[1]}"
        print(
            f"\nbackends on {len(qps)} QPs of the naive run (every {args.every}th), global "
            f"solution vs {REFERENCE[0]} {REFERENCE[1]}:"
        )
        print(f"{'backend':42s} {'median ms':>10s} {'max dev (m)':>12s} {'failures':>9s}")
        for name, row in table.items():
            print(
                f"{name:42s} {row['median_ms']:10.3f} {row['max_dev']:12.2e} {row['failures']:9d}"
            )
    out["uptime_after"] = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
