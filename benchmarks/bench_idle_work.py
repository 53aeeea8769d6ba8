"""What the idle time between two steps does to the next step's CPU time (issue 20, held mode).

    python benchmarks/bench_idle_work.py [--random 2] [--seed 11] [--rounds 3] [--realtime]
                                         [--modes told,held,busy,sleep,late,spin,sleep_spin]
                                         [--duration S] [--lead S] [--json FILE]

The prefetch path not told the next command (``WalkingMPC.prefetch()``, a joystick held) has
a higher step median than the one told it (``prefetch(v_ref=...)``) although the command
changes in few of its steps. This script runs ``report`` and ``--random`` random 12 s walks
(``bench_mpc_random.random_walks``) on the prefetch path with one of these idle works after
every step (then ``gc.collect(1)``, as ``bench_mpc_random.timed_step``):

* ``told``: ``prefetch(v_ref=next command)``, the steps back to back as in ``bench_mpc.py``;
* ``held``: ``prefetch()``: the same, and the speculation over the command classes (up to
  :data:`~centauro_gait.planning.solve.speculation.SPECULATION_BUDGET` of thread CPU);
* ``busy``: ``told``, then a pure-Python loop for as much thread CPU as ``held``'s idle work
  took at the same step of the same walk in the same round (nothing of the planner's);
* ``sleep``: ``told``, then sleep to the end of the MPC period Δt from the step's start: a
  loop paced at 1/Δt as on the robot, not back to back;
* ``late``: paced as ``sleep``, the told prefetch not right after the step but at the end of
  the period, ``--lead`` (default :data:`LATE_LEAD`) before the next step (then sleep to the
  period's end);
* ``spin``: paced as ``sleep``, but waiting in a loop on ``time.perf_counter`` (the vDSO
  clock: no system call) instead of sleeping: the thread keeps its core and never enters the
  kernel between two steps (not with ``--realtime``: a real-time thread that never sleeps is
  stopped by the kernel's throttling, ``rt.py``);
* ``again``: paced as ``sleep``, the told prefetch right after the step and the same call
  once more ``--lead`` before the next step (its own work done, it finds its caches filled);
* ``held_sleep``, ``held_again``: ``sleep`` and ``again`` with ``held``'s idle work
  (``held_again``'s second call ``prefetch(speculate=False)``: the held command's own part);
* ``sleep_spin``: paced, sleeping to :data:`SPIN_LEAD` before the period's end, then waiting
  as ``spin`` (the thread's core held for the last part of the period only).

Each walk runs once per mode and round, the modes in turn within a round (the same minutes;
``held`` first, the others' order turning from round to round), each in a fresh planner primed
as ``bench_mpc_random.prime`` (whose ``gc.freeze()`` is undone after the walk). Only the steps
whose command is the previous step's are counted (a command change is the costly step whatever
the idle work). Per mode: the least CPU of each step over the rounds (``time.thread_time``),
pooled over the walks, its median and p99, and their ratios to ``told``; the ``uptime`` before
and after.
``--realtime``: this process enters real time (``rt.enter``: SCHED_FIFO, pinned, memory
locked) and rests after each step as the timing children of ``bench_mpc.py --realtime``.
"""

from __future__ import annotations

import argparse
import gc
import json
import os
import sys
import time
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")

import numpy as np  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
import rt  # noqa: E402
from bench_mpc_random import prime, random_walks  # noqa: E402
from load import uptime  # noqa: E402

MODES = ("told", "held", "busy", "sleep", "late", "again", "spin", "sleep_spin", "held_sleep",
         "held_again")  # fmt: skip
#: The modes whose prefetch is not told the next command, those paced by sleeping to the end
#: of the period, and those that call prefetch again ``--lead`` before the next step.
HELD, PACED, AGAIN = ("held", "held_sleep", "held_again"), ("sleep", "late", "again",
                      "held_sleep", "held_again"), ("again", "held_again")  # fmt: skip
#: ``late``: the prefetch starts this long (s) before the next step's period.
LATE_LEAD = 0.005
#: ``sleep_spin``: the wait in a loop starts this long (s) before the next step's period.
SPIN_LEAD = 0.002


def _busy(cpu_s: float) -> None:
    """A Python loop for ``cpu_s`` of thread CPU time (integers only, no allocation)."""
    end = time.thread_time() + cpu_s
    while time.thread_time() < end:
        s = 0
        for i in range(200):
            s += i


def walk(
    sc, mode: str, held_idle, realtime: bool, duration: float, lead: float = LATE_LEAD
) -> tuple:
    """((steps,) step CPU ms, (steps,) command changed, (steps,) idle CPU s) of one walk
    (``held_idle``: the held mode's idle CPU s of the same walk, for ``busy``; ``lead``: s,
    ``late``'s)."""
    from centauro_gait import WalkingMPC
    from centauro_gait.planning.cart_table import discretize, push_increment

    p = sc.make_params()
    mpc = WalkingMPC(p, fast=True)
    A, B = discretize(p.dt)
    x = np.zeros(6)
    prime(mpc, sc.v_ref(0.0), x)  # gc.freeze(): undone at the end (one process, many walks)
    n = int(round(min(sc.duration, duration) / p.dt))
    cpu, changed, idle = np.zeros(n), np.zeros(n, dtype=bool), np.zeros(n)
    v_prev = sc.v_ref(0.0)
    for k in range(n):
        t = k * p.dt
        v = sc.v_ref(t)
        t0, c0 = time.perf_counter(), time.thread_time()
        plan = mpc.step(x, v)
        c1 = time.thread_time()
        cpu[k], changed[k], v_prev = (c1 - c0) * 1e3, bool(np.any(v != v_prev)), v
        if mode == "late":
            rt.sleep_until(t0 + p.dt - lead)
            c1 = time.thread_time()
        v_next = None if mode in HELD else sc.v_ref(t + p.dt)
        mpc.prefetch(v_ref=v_next)
        if mode == "busy":
            _busy(max(0.0, held_idle[k] - (time.thread_time() - c1)))
        gc.collect(1)
        idle[k] = time.thread_time() - c1
        if mode in AGAIN:
            rt.sleep_until(t0 + p.dt - lead)
            c2 = time.thread_time()
            mpc.prefetch(v_ref=v_next, speculate=False)
            idle[k] += time.thread_time() - c2
        if mode in PACED:
            rt.sleep_until(t0 + p.dt)
        elif mode in ("spin", "sleep_spin"):
            if mode == "sleep_spin":
                rt.sleep_until(t0 + p.dt - SPIN_LEAD)
            while time.perf_counter() < t0 + p.dt:
                pass
        elif realtime:
            rt.rest(t0)
        x = A @ x + B @ plan.jerk[0] + push_increment(sc.push_force(t, t + p.dt) / p.mass, p.dt)
    del mpc, plan
    gc.unfreeze()  # the next walk's planner starts from the same heap, not a growing one
    gc.collect()
    return cpu, changed, idle


def main() -> None:
    from centauro_gait.scenario import load_scenario

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--random", type=int, default=2, help="random walks besides report")
    ap.add_argument("--seed", type=int, default=11)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--modes", default=",".join(MODES), help=f"some of {','.join(MODES)}")
    ap.add_argument("--realtime", action="store_true", help="enter real time (rt.enter)")
    ap.add_argument("--duration", type=float, default=np.inf, help="walk at most S s of each")
    ap.add_argument("--lead", type=float, default=LATE_LEAD, help="late: s before the step")
    ap.add_argument("--json", default="", help="write the figures here")
    args = ap.parse_args()
    modes = args.modes.split(",")
    bad = [m for m in modes if m not in MODES]
    if bad or args.rounds < 1 or args.random < 0 or not args.duration > 0 or not args.lead >= 0:
        sys.exit(
            f"bench_idle_work: --modes must be among {MODES}, --rounds >= 1, --random >= 0, "
            "--duration > 0, --lead >= 0"
        )
    if args.realtime and "spin" in modes:
        sys.exit("bench_idle_work: --modes spin cannot run with --realtime (a real-time thread "
                 "that never sleeps is throttled by the kernel, rt.py)")  # fmt: skip
    if "busy" in modes and "held" not in modes:
        modes.insert(0, "held")  # busy spends held's idle CPU time: held runs first in a round
    out: dict = {"uptime_before": uptime(), "command": " ".join(["python", *sys.argv])}
    out["realtime"] = rt.enter() if args.realtime else None
    walks = [("report", load_scenario("report")), *random_walks(args.random, args.seed)]
    runs: dict = {}
    others = [m for m in modes if m != "held"]
    for r in range(args.rounds):
        turn = r % len(others) if others else 0  # the other modes' order turns round by round
        order = (["held"] if "held" in modes else []) + others[turn:] + others[:turn]
        for name, sc in walks:
            held_idle = None
            for mode in order:
                cpu, changed, idle = walk(
                    sc, mode, held_idle, args.realtime, args.duration, args.lead
                )
                held_idle = idle if mode == "held" else held_idle
                runs.setdefault(mode, {}).setdefault(name, []).append((cpu, changed, idle))
    out.update(figures(runs, [n for n, _ in walks]))
    out["uptime_after"] = uptime()
    print(json.dumps({k: v for k, v in out.items() if k != "walks"}, indent=1))
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")


def figures(runs: dict, names: list[str]) -> dict:
    """Per mode: the steady steps' least-over-rounds CPU, median / p99 (pooled and per walk),
    the idle CPU median, and the ratios to ``told``."""
    out: dict = {"modes": {}, "walks": {}}
    for mode, per in runs.items():
        pooled, idle = [], []
        for name in names:
            cpu = np.min([r[0] for r in per[name]], axis=0)
            steady = ~per[name][0][1]
            pooled.append(cpu[steady])
            idle.append(np.concatenate([r[2] for r in per[name]]))
            out["walks"].setdefault(name, {})[mode] = float(np.median(cpu[steady]))
        ms = np.concatenate(pooled)
        out["modes"][mode] = {
            "median_ms": float(np.median(ms)),
            "p99_ms": float(np.percentile(ms, 99)),
            "steps": int(len(ms)),
            "idle_cpu_median_ms": float(np.median(np.concatenate(idle)) * 1e3),
        }
    if "told" in out["modes"]:
        ref = out["modes"]["told"]
        for f in out["modes"].values():
            f["median_over_told"] = f["median_ms"] / ref["median_ms"]
            f["p99_over_told"] = f["p99_ms"] / ref["p99_ms"]
    return out


if __name__ == "__main__":
    main()
