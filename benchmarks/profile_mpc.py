"""Where the fast MPC path spends its time (issue 3): cProfile and a per-kind breakdown.

    python benchmarks/profile_mpc.py [--scenario report] [--top 25] [--json FILE] [--prefetch]
    python benchmarks/profile_mpc.py --walks 20 [--seed 11] [--told] [--top 25] [--json FILE]

Runs the scenario's closed loop with the fast path twice (the first run warms up numpy and
the allocator), then

* times every ``WalkingMPC.step`` of a third run with ``time.perf_counter`` and splits the
  iterations by kind: both caches hit (gait structure and phase template known), phase
  template new but structure known, structure new (Hessian, factorisation and row transform
  built); median, p95 and count of each;
* profiles the steps of a fourth run with cProfile and prints the functions with the largest
  own time.

``--prefetch``: ``WalkingMPC.prefetch`` after every step (untimed, unprofiled; primed
before the first step; the GC settings of ``bench_mpc_random.IDLE_GC``): the kinds then count
what is left to the step itself.

``--changes``: only the steps whose command differs from the step before, in the first run of
the process (where a direction is met for the first time, nothing memoised yet): their thread
CPU time each and a cProfile of them, sorted by cumulative time (issue 20's tail).

``--walks N``: the N random walks of ``bench_mpc_random.py`` with prefetch not told the command
(``prefetch()``, a joystick loop; ``--told``: told it), the CPU time of each step split into
parts (thread CPU time inside the functions of :data:`PARTS`, nested ones counted in both),
with the step's structure and phase misses, prepared setups, command change, push, DAQP
iterations and garbage collections; the ``--top`` longest steps printed, the mean parts of
the command-change and of the other steps, and with ``--json`` every step's record.

``--json`` writes the per-kind table (count, share, median, p95, share of the time) and the
``uptime`` of the run.

Single-threaded BLAS, set before numpy is imported (as in bench_mpc.py).
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ[_var] = "1"

import argparse  # noqa: E402
import cProfile  # noqa: E402
import gc  # noqa: E402
import json  # noqa: E402
import pstats  # noqa: E402
import subprocess  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

from centauro_gait import WalkingMPC  # noqa: E402
from centauro_gait.planning.cart_table import discretize, push_increment  # noqa: E402
from centauro_gait.scenario import load_scenario  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from bench_mpc_random import _GC_PAUSES, _gc_watch, prime, random_walks  # noqa: E402

#: ``--walks``: (module, object, attribute, label) of the functions timed as parts of a step.
PARTS = (
    ("centauro_gait.planning.solve.structure", "StructureCache", "build", "structure build"),
    ("centauro_gait.planning.phase_cache", None, "phase_from_slots", "phase template"),
    ("centauro_gait.planning.gait", "CrawlGait", "swings", "slot prediction"),
    ("centauro_gait.planning.gait", "CrawlGait", "update", "gait update"),
    ("centauro_gait.planning.stability", None, "_best", "swing order of a new direction"),
    ("centauro_gait.planning.swing_order", None, "_proven", "swing order from the table"),
    ("centauro_gait.planning.envelope", None, "max_speed", "envelope (incl. swing order)"),
    ("centauro_gait.planning.solve.cached", "CachedQPSolver", "_prepare", "setup in the step"),
    ("centauro_gait.planning.solve.cached", "CachedQPSolver", "_template_maps", "gradient maps"),
    ("centauro_gait.planning.solve.cached", "CachedQPSolver", "_daqp", "DAQP"),
    ("centauro_gait.planning.solve.cached", None, "solve_on", "solve on the working set"),
    ("centauro_gait.planning.solve.cached", "CachedQPSolver", "_checked", "checks"),
    ("centauro_gait.planning.mpc", "WalkingMPC", "_compare_partitions", "second partition"),
    ("centauro_gait.planning.solve.strategies", None, "make_plan", "plan"),
)
_ACC: dict[str, float] = {}
_ON = [False]


def _instrument() -> None:
    """Wrap every function of :data:`PARTS`: thread CPU time into :data:`_ACC` while on."""
    import importlib

    for mod, cls, attr, label in PARTS:
        owner = importlib.import_module(mod)
        owner = getattr(owner, cls) if cls else owner
        f = getattr(owner, attr)

        def timed(*a, _f=f, _label=label, **k):
            if not _ON[0]:
                return _f(*a, **k)
            c0 = time.thread_time()
            try:
                return _f(*a, **k)
            finally:
                _ACC[_label] = _ACC.get(_label, 0.0) + time.thread_time() - c0

        setattr(owner, attr, timed)


def walk_parts(n: int, seed: int, told: bool) -> list[dict]:
    """Every step of the random walks with prefetch (module docstring, ``--walks``)."""
    _instrument()
    gc.callbacks.append(_gc_watch)
    rows = []
    for name, sc in random_walks(n, seed):
        p = sc.make_params()
        mpc = WalkingMPC(p, fast=True)
        A, B = discretize(p.dt)
        x = np.zeros(6)
        prime(mpc, sc.v_ref(0.0), x)
        for k in range(int(round(sc.duration / p.dt))):
            t = k * p.dt
            v, st = sc.v_ref(t), mpc.strategy
            before = (st.cache_info(), st.phases.misses)
            _ACC.clear()
            _GC_PAUSES.clear()
            _ON[0] = True
            c0, t0 = time.thread_time(), time.perf_counter()
            plan = mpc.step(x, v)
            t1, c1 = time.perf_counter(), time.thread_time()
            _ON[0] = False
            info = st.cache_info()
            push = sc.push_force(t, t + p.dt)
            rows.append(
                {
                    "walk": name,
                    "step": k,
                    "cpu_ms": (c1 - c0) * 1e3,
                    "wall_ms": (t1 - t0) * 1e3,
                    "parts_ms": {a: b * 1e3 for a, b in _ACC.items()},
                    "structure_misses": info["misses"] - before[0]["misses"],
                    "phase_misses": st.phases.misses - before[1],
                    "prepared": info["prepared"] - before[0]["prepared"],
                    "change": bool(k > 0 and not np.array_equal(v, sc.v_ref(t - p.dt))),
                    "push": bool(np.any(push)),
                    "gc_ms": sum(d for _, d in _GC_PAUSES) * 1e3,
                    "iterations": int(plan.iterations),
                    "partition": mpc.partition,
                }
            )
            mpc.prefetch(v_ref=sc.v_ref(t + p.dt) if told else None)
            gc.collect(1)  # bench_mpc_random.IDLE_GC
            x = A @ x + B @ plan.jerk[0] + push_increment(push / p.mass, p.dt)
    return rows


def print_walk_parts(rows: list[dict], top: int) -> None:
    cpu = np.array([r["cpu_ms"] for r in rows])
    q = np.percentile(cpu, [50, 99, 100])
    print(f"{len(rows)} steps, CPU median {q[0]:.3f}  p99 {q[1]:.3f}  max {q[2]:.3f} ms")
    for r in sorted(rows, key=lambda r: -r["cpu_ms"])[:top]:
        tags = [k for k in ("change", "push") if r[k]]
        tags += [f"{r[k]} {k.replace('_', ' ')}" for k in ("structure_misses", "phase_misses")]
        tags += [f"prepared {r['prepared']}", f"{r['iterations']} it", r["partition"]]
        if r["gc_ms"]:
            tags.append(f"gc {r['gc_ms']:.2f} ms")
        parts = sorted(r["parts_ms"].items(), key=lambda kv: -kv[1])
        what = ", ".join(f"{a} {b:.2f}" for a, b in parts if b >= 0.02)
        head = f"  {r['walk']:9s} step {r['step']:3d} CPU {r['cpu_ms']:.3f}"
        print(f"{head} (wall {r['wall_ms']:.3f}) [{'; '.join(map(str, tags))}]: {what}")
    for label, sel in (("change", [r for r in rows if r["change"]]),
                       ("other", [r for r in rows if not r["change"]])):  # fmt: skip
        if not sel:
            continue
        mean = {a: np.mean([r["parts_ms"].get(a, 0.0) for r in sel]) for a in _labels()}
        body = ", ".join(f"{a} {m:.3f}" for a, m in sorted(mean.items(), key=lambda kv: -kv[1]))
        print(f"  mean parts of the {len(sel)} {label} steps (ms): {body}")


def _labels() -> list[str]:
    return [label for *_, label in PARTS]


def closed_loop(sc, record=False, prefetch=False, prof=None, changes=None):
    """The closed loop of ``sc``; ``changes``: a list that receives (k, CPU ms) of every step
    whose command differs from the step before, the only steps then profiled."""
    p = sc.make_params()
    A, B = discretize(p.dt)
    mpc = WalkingMPC(p, fast=True)
    x = np.zeros(6)
    if prefetch:
        prime(mpc, sc.v_ref(0.0), x)
    rows = []
    for k in range(int(round(sc.duration / p.dt))):
        t = k * p.dt
        v = sc.v_ref(t)
        s_miss, p_miss = mpc.strategy.current.misses, mpc.strategy.phases.misses
        new = changes is not None and k > 0 and not np.array_equal(v, sc.v_ref(t - p.dt))
        on = prof is not None and (changes is None or new)
        if on:
            prof.enable()
        t0, c0 = time.perf_counter(), time.thread_time()
        plan = mpc.step(x, v)
        dt, cpu = time.perf_counter() - t0, time.thread_time() - c0
        if on:
            prof.disable()
        if new:
            changes.append((k, cpu * 1e3))
        if record:
            kind = (
                "structure new"
                if mpc.strategy.current.misses > s_miss
                else "phase new"
                if mpc.strategy.phases.misses > p_miss
                else "both cached"
            )
            rows.append((kind, dt * 1e3))
        if prefetch:  # untimed idle work (its phase misses are not the step's)
            mpc.prefetch()
            gc.collect(1)  # the bench's real-time GC settings (bench_mpc_random.IDLE_GC)
        x = A @ x + B @ plan.jerk[0] + push_increment(sc.push_force(t, t + p.dt) / p.mass, p.dt)
    return rows


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenario", default="report")
    ap.add_argument("--top", type=int, default=25)
    ap.add_argument("--json", help="write the per-kind table to this file")
    ap.add_argument("--prefetch", action="store_true", help="prefetch after every step")
    ap.add_argument("--changes", action="store_true", help="command-change steps, cold")
    ap.add_argument("--walks", type=int, help="the random walks, parts of every step")
    ap.add_argument("--seed", type=int, default=11, help="--walks: their seed")
    ap.add_argument("--told", action="store_true", help="--walks: prefetch told the command")
    args = ap.parse_args()
    load = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    if args.walks:
        rows = walk_parts(args.walks, args.seed, args.told)
        after = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
        print(f"random walks, prefetch {'told' if args.told else 'not told'} ({load}; {after})")
        print_walk_parts(rows, args.top)
        if args.json:
            with open(args.json, "w") as fh:
                json.dump({"uptime_before": load, "uptime_after": after, "steps": rows}, fh)
            print(f"wrote {args.json}")
        return
    sc = load_scenario(args.scenario)
    pre = args.prefetch
    if args.changes:
        prof, steps = cProfile.Profile(), []
        closed_loop(sc, prefetch=pre, prof=prof, changes=steps)
        print(f"{args.scenario}, first run ({load}): command-change steps (k, CPU ms):")
        print("  " + ", ".join(f"{k}: {ms:.3f}" for k, ms in steps))
        pstats.Stats(prof).sort_stats("cumulative").print_stats(args.top)
        return
    closed_loop(sc, prefetch=pre)
    closed_loop(sc, prefetch=pre)
    rows = closed_loop(sc, record=True, prefetch=pre)
    ms = np.array([r[1] for r in rows])
    kinds = np.array([r[0] for r in rows])
    print(
        f"{args.scenario}: {len(ms)} fast iterations, median {np.median(ms):.3f} ms, "
        f"p95 {np.percentile(ms, 95):.3f}, p99 {np.percentile(ms, 99):.3f}, max {ms.max():.3f}"
    )
    print(
        f"{'iteration kind':16s} {'count':>6s} {'share':>6s} {'median ms':>10s} {'p95 ms':>8s} "
        f"{'time share':>10s}"
    )
    table = {}
    for kind in ("both cached", "phase new", "structure new"):
        sel = ms[kinds == kind]
        if sel.size:
            table[kind] = {
                "count": int(sel.size),
                "share": sel.size / ms.size,
                "median_ms": float(np.median(sel)),
                "p95_ms": float(np.percentile(sel, 95)),
                "time_share": float(sel.sum() / ms.sum()),
            }
            print(
                f"{kind:16s} {sel.size:6d} {sel.size / ms.size:6.1%} {np.median(sel):10.3f} "
                f"{np.percentile(sel, 95):8.3f} {sel.sum() / ms.sum():10.1%}"
            )
    if args.json:
        q = np.percentile(ms, [50, 95, 99, 100])
        out = {"scenario": args.scenario, "uptime": load, "iterations": int(ms.size)}
        out["prefetch"] = pre
        out |= dict(zip(("median_ms", "p95_ms", "p99_ms", "max_ms"), map(float, q), strict=True))
        with open(args.json, "w") as fh:
            json.dump(out | {"kinds": table}, fh, indent=2)
        print(f"wrote {args.json}")
    prof = cProfile.Profile()
    closed_loop(sc, prefetch=pre, prof=prof)
    print("\ncProfile of one more run (own time; the profiler inflates small calls):")
    pstats.Stats(prof).sort_stats("tottime").print_stats(args.top)


if __name__ == "__main__":
    main()
