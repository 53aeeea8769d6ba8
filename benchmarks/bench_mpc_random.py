"""The random-walk set of ``bench_mpc.py`` (issue 20), and what both use: the timed step,
the issue-20 target table, the backend table and the figure.

    python benchmarks/bench_mpc_random.py [--random 20] [--seed 11] [--rounds 3] [--json FILE]
                                          [--prefetch-command next|held|latched] [--realtime]
                                          [--paced [LEAD]] [--duration S]

The random 12 s scenarios of ``record_plans.py`` (velocity changes, stops, pushes, partitions
front-back / left-right / adaptive x supports hybrid / point / report), each path walking them
in closed loop with a fresh planner per walk, in its own **child process** per round (naive,
fast, prefetch alternating); pooled and per-walk median / p95 / p99 / max, and the ratios.
``bench_mpc.py`` runs the same set (``--random``) and writes it under ``random_walks``.

Paths: ``naive`` (``fast=False``), ``fast`` (``fast=True``, ``WalkingMPC.step`` alone) and
``prefetch``: the fast path with ``WalkingMPC.prefetch`` called after every step, as a
user's loop would call it in its idle time after sending the plan, told the scenario's command
of the next step (``--prefetch-command next``, default; ``held``: not told; ``latched``: told the
command read after the step, which the next step then gets, :data:`PREFETCH_COMMAND`), with the
real-time
garbage-collector settings of :data:`IDLE_GC`. The step's wall time
(``time.perf_counter``) and its thread CPU time (``time.thread_time``: without the time the
thread waits while other processes hold the core) are recorded per iteration, and for
``prefetch`` the idle work (wall time of the prefetch call) separately: it is not part of the
step's latency but must fit in the control period. The prefetch path also calls it once after
constructing the planner, before the first step (its wall time: ``prime_ms``): that first
call also fills the memo of the swing order and speed envelope of the first direction
(``planning/stability.py``, ~0.1 s per new walking direction).

``--paced [LEAD]``: every timing child paces its loop at the MPC period Δt, as a robot's loop
does (the rest of each period slept after the step and its idle work, instead of the steps back
to back), and with LEAD (s, 0 < LEAD < Δt) the prefetch path calls ``prefetch`` once more
LEAD before the next step (``speculate=False``: the held command's own part), its CPU time
recorded as ``again_cpu``; ``overruns``: the periods whose step and idle work ended after the
period's end; ``latency``: each step's wall time from its period's start (its own time plus
the overrun of the period before, which delayed it). A paced walk takes its scenario's
duration of wall time per path and round.

``BENCH_PROBE=1 python benchmarks/bench_mpc_random.py ...`` (or ``bench_mpc.py``) records per
step the counts of :data:`PROBE` (page faults, context switches, collections, cache misses,
interrupts, ...) for the slowest steps (``worst_cpu_steps``, ``probe_steps``).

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
import resource  # noqa: E402
import subprocess  # noqa: E402
import tempfile  # noqa: E402
import time  # noqa: E402
import warnings  # noqa: E402

import numpy as np  # noqa: E402

import rt  # noqa: E402
from load import uptime  # noqa: E402

WALK_PATHS = ("naive", "fast", "prefetch")
#: Per-iteration records of a timed run (ms): step wall time, step CPU time, idle work (wall
#: and thread CPU time of ``prefetch`` and the young collection after the step).
FIELDS = ("total", "cpu", "idle", "idle_cpu")


def stats(ms: np.ndarray) -> dict[str, float]:
    q = np.percentile(ms, [50, 95, 99, 100]) if len(ms) else [np.nan] * 4
    return {
        "median_ms": float(q[0]),
        "p95_ms": float(q[1]),
        "p99_ms": float(q[2]),
        "max_ms": float(q[3]),
    }


#: What the prefetch path tells ``WalkingMPC.prefetch`` about the next command: ``"next"`` (the
#: scenario's command of the next step, ``prefetch(v_ref=...)``: a loop that knows its command
#: schedule), ``"held"`` (nothing: the last command, a joystick loop that steps with the newest
#: command) or ``"latched"`` (a joystick loop that reads the joystick once per period, after the
#: step, tells prefetch that command and steps with it in the next period: every path then walks
#: the scenario's commands one period late, :func:`command_time`). Set by the parent's
#: ``--prefetch-command`` for its children.
PREFETCH_COMMAND = os.environ.get("CENTAURO_BENCH_PREFETCH_COMMAND", "next")
PREFETCH_COMMANDS = ("next", "held", "latched")
PREFETCH_COMMAND_HELP = (
    "prefetch path: tell prefetch the next command (next, default), not (held), or the "
    "command read after the step, which the next step gets (latched: the commands one period late)"
)


def command_time(k: int, dt: float) -> float:
    """The time (s) of the scenario command that step k walks with: k Δt, or, under
    ``--prefetch-command latched`` (a loop that reads its command once per period, after the
    step, and tells prefetch), the command read after step k - 1, at (k - 1) Δt (step 0: 0).
    Every path of a run walks the same commands."""
    return (max(k - 1, 0) if PREFETCH_COMMAND == "latched" else k) * dt


def set_prefetch_command(mode: str, env: dict | None = None) -> None:
    """``--prefetch-command``: this process's and (``env``) its children's mode."""
    global PREFETCH_COMMAND
    PREFETCH_COMMAND = mode
    os.environ["CENTAURO_BENCH_PREFETCH_COMMAND"] = mode
    if env is not None:
        env["CENTAURO_BENCH_PREFETCH_COMMAND"] = mode


PACED_HELP = (
    "pace the timing children at the MPC period (sleep to each period's end); with LEAD s, "
    "the prefetch path calls prefetch once more LEAD s before the next step"
)
REALTIME_HELP = (
    "timing children as a real-time loop: SCHED_FIFO, pinned to the last core, memory locked "
    "(benchmarks/rt.py; what the system applied is written under 'realtime')"
)


def set_realtime(env: dict | None = None) -> None:
    """``--realtime``: the timing children (this process's environment, and ``env``) run
    as a real-time loop (:func:`rt.enter`)."""
    os.environ[rt.ENV] = "1"
    if env is not None:
        env[rt.ENV] = "1"


#: This process is a timing child of a ``--realtime`` run (:func:`timed_step` then rests).
REALTIME = rt.wanted()
#: This process is a timing child of a ``--paced`` run: the lead (s) of the second prefetch
#: call (0: none), None: back to back (:func:`timed_step`, :func:`pace`).
PACED = rt.paced()
#: The records of a paced run besides :data:`FIELDS` (s; ``overrun``: past the period's end).
PACED_FIELDS = ("again_cpu", "overrun")


def set_paced(lead: float, env: dict | None = None) -> None:
    """``--paced``: the timing children (this process's environment, and ``env``) pace their
    loop, with the second prefetch call ``lead`` s before the next period (0: none)."""
    global PACED
    PACED = lead
    for e in (os.environ, env) if env is not None else (os.environ,):
        e[rt.PACED_ENV] = repr(float(lead))


def child_realtime() -> dict | None:
    """In a timing child: enter real time if the parent was given ``--realtime``; what was
    applied (:func:`rt.enter`), None: not asked."""
    return rt.enter() if REALTIME else None


#: Collections of the cyclic garbage collector during the timed step: (generation, s) each
#: (recorded by :func:`_gc_watch` once a walk child installs it).
_GC_PAUSES: list[tuple[int, float]] = []
_GC_T0 = [0.0]


def _gc_watch(phase: str, info: dict) -> None:
    """``gc.callbacks`` hook: the duration of every collection into :data:`_GC_PAUSES`."""
    if phase == "start":
        _GC_T0[0] = time.perf_counter()
    else:
        _GC_PAUSES.append((int(info["generation"]), time.perf_counter() - _GC_T0[0]))


#: Per-step probe (issue 20's rare slow step), recorded outside the timed window next to each
#: step when the record holds these keys (:func:`probe_record`): the thread's minor and major
#: page faults (``getrusage(RUSAGE_THREAD)``), garbage collections (any generation, by
#: :func:`_gc_watch`), structure-cache and phase-cache misses, steps whose setup prefetch did
#: not make (``unprepared``), swing-order searches (``stability._best`` calls, the ~0.3 ms
#: evaluation of a new direction) and phase-geometry builds, and whether the command differs
#: from the previous step's (``v_changed``); also the thread's voluntary / involuntary context
#: switches (``getrusage``) and its time waiting on the run queue (µs, the second field of
#: ``/proc/thread-self/schedstat``): a step preempted by another process; ``gc_alloc``: the
#: growth of the young generation's allocation count in the step (``gc.get_count()[0]``, a
#: collection starts at 700; meaningless in a step with ``gc``); ``irq``/``softirq``: the
#: interrupts served on the whole machine during the step (``/proc/stat``; this kernel has no
#: IRQ time accounting, so those served on the step's core count in its thread CPU time) and
#: ``steal_ticks`` the machine's steal time (hypervisor; 10 ms ticks of both CPUs, so a step
#: with a few ms stolen shows 1 only now and then).
#: Counts per step.
PROBE = (
    "minflt",
    "majflt",
    "nvcsw",
    "nivcsw",
    "runq_wait_us",
    "gc",
    "struct_miss",
    "phase_miss",
    "unprepared",
    "order_search",
    "geometry_miss",
    "v_changed",
    "gc_alloc",
    "irq",
    "softirq",
    "steal_ticks",
)
_ORDER_SEARCHES = [0]


#: The per-step probe is on only with ``BENCH_PROBE=1`` in the environment (the children
#: inherit it): its reads (~50 µs of CPU per step, outside the timed window) and its wrapper of
#: ``stability._best`` are not what a user's loop does.
PROBE_ON = os.environ.get("BENCH_PROBE") == "1"


def probe_record(rec: dict) -> dict:
    """Install the garbage-collection hook (``gc2``); with :data:`PROBE_ON` also add the
    :data:`PROBE` fields to a timed record and install the hooks they need."""
    from centauro_gait.planning import stability

    if _gc_watch not in gc.callbacks:
        gc.callbacks.append(_gc_watch)
    if not PROBE_ON:
        return rec
    if not hasattr(stability._best, "__wrapped_best__"):
        best = stability._best

        def counted(*args, **kw):
            _ORDER_SEARCHES[0] += 1
            return best(*args, **kw)

        counted.__wrapped_best__ = best
        stability._best = counted
    rec.update({f: [] for f in PROBE})
    rec["_prev_v"] = [None]
    return rec


def _counters(mpc) -> tuple:
    """The probe's cumulative counters (faults, gc, caches, searches) of one planner."""
    from centauro_gait.planning import stability

    ru = resource.getrusage(resource.RUSAGE_THREAD)
    wait = _runq_wait_us()
    s = getattr(mpc, "strategy", None)
    solvers = getattr(s, "solvers", None) or {}
    smiss = sum(v.structures.misses for v in solvers.values())
    prep = sum(v.prepared for v in solvers.values())
    pmiss = s.phases.misses if hasattr(s, "phases") else 0
    geo = stability._phase_geometry.cache_info().misses
    return (
        ru.ru_minflt,
        ru.ru_majflt,
        ru.ru_nvcsw,
        ru.ru_nivcsw,
        wait,
        len(_GC_PAUSES),
        smiss,
        pmiss,
        prep,
        _ORDER_SEARCHES[0],
        geo,
        gc.get_count()[0],
        _interrupts(),
    )


def _interrupts() -> tuple[int, int, int]:
    """The machine's interrupts, softirqs and steal ticks so far (``/proc/stat``; 0s without)."""
    try:
        with open("/proc/stat", "rb") as fh:
            s = fh.read()
        i, j = s.index(b"\nintr ") + 6, s.index(b"\nsoftirq ") + 9
        steal = int(s[: s.index(b"\n")].split()[8])
        return int(s[i : s.index(b" ", i)]), int(s[j : s.index(b" ", j)]), steal
    except (OSError, ValueError, IndexError):
        return 0, 0, 0


def _runq_wait_us() -> int:
    """This thread's total time waiting on the run queue (µs; 0 without schedstat)."""
    try:
        with open("/proc/thread-self/schedstat") as fh:
            return int(fh.read().split()[1]) // 1000
    except (OSError, IndexError, ValueError):
        return 0


def _probe_append(rec: dict, before: tuple, after: tuple, v: np.ndarray) -> None:
    d = [b - a for a, b in zip(before[:-2], after[:-2], strict=True)]
    d[8] = 1 - d[8]  # prepared -> unprepared
    prev = rec["_prev_v"][0]
    d.append(int(prev is not None and not np.array_equal(prev, v)))
    rec["_prev_v"][0] = np.array(v, dtype=float)
    d.append(after[-2] - before[-2])
    d += [b - a for a, b in zip(before[-1], after[-1], strict=True)]  # irq, softirq, steal
    for f, n in zip(PROBE, d, strict=True):
        rec[f].append(n)


def timed_step(mpc, x: np.ndarray, v: np.ndarray, rec: dict, prefetch: bool, v_next=None):
    """``mpc.step(x, v)`` timed into ``rec`` (s): wall ``total``, thread CPU ``cpu``; with
    ``prefetch`` then the idle work for the next step (``idle``, wall; ``idle_cpu``, thread
    CPU), outside the step:
    ``WalkingMPC.prefetch`` (given the next step's command ``v_next`` when
    :data:`PREFETCH_COMMAND` is not ``"held"``) and a collection of the young generations
    (``gc.collect(1)``), so that the garbage collector never starts inside a step
    (:data:`IDLE_GC`). With the :data:`PROBE` keys in ``rec`` (:func:`probe_record`) its
    counters are read just before and just after the timed window (~5 µs, outside it)."""
    probe = "minflt" in rec
    _GC_PAUSES.clear()
    before = _counters(mpc) if probe else None
    c0, t0 = time.thread_time(), time.perf_counter()
    plan = mpc.step(x, v)
    t1, c1 = time.perf_counter(), time.thread_time()
    if probe:
        _probe_append(rec, before, _counters(mpc), v)
    rec["total"].append(t1 - t0)
    rec["cpu"].append(c1 - c0)
    if "gc2" in rec:  # full collections (generation 2) inside this step (s)
        rec["gc2"].append(sum(d for g, d in _GC_PAUSES if g == 2))
    if prefetch:
        mpc.prefetch(v_ref=None if PREFETCH_COMMAND == "held" else v_next)
        gc.collect(1)
        rec["idle"].append(time.perf_counter() - t1)
        rec["idle_cpu"].append(time.thread_time() - c1)
    if PACED is not None:
        pace(mpc, t0, rec, prefetch, v_next)
    elif REALTIME:
        rt.rest(t0)
    return plan


def pace(mpc, t0: float, rec: dict, prefetch: bool, v_next) -> None:
    """``--paced``: the rest of the period Δt from the step's start ``t0`` slept; with a lead
    and ``prefetch``, the second prefetch call that long before the period's end (CPU s into
    ``rec["again_cpu"]``); the time past the period's end when the sleep would start
    (``rec["overrun"]``, s, 0 within the period)."""
    end = t0 + mpc.params.dt
    if prefetch and PACED:
        rt.sleep_until(end - PACED)
        c = time.thread_time()
        mpc.prefetch(v_ref=None if PREFETCH_COMMAND == "held" else v_next, speculate=False)
        rec.setdefault("again_cpu", []).append(time.thread_time() - c)
    rec.setdefault("overrun", []).append(max(0.0, time.perf_counter() - end))
    rt.sleep_until(end)


def worst_steps(cpu: dict, wall: dict, probe: dict, top: int = 5) -> list[dict]:
    """The ``top`` steps of the longest thread CPU time over every run and round: ``cpu`` and
    ``wall`` {run: [per-round ms arrays]}, ``probe`` {field: {run: [per-round arrays]}} (the
    :data:`PROBE` fields present); each row: run, round, step index, CPU and wall ms and the
    probe's counts at that step."""
    cands = [
        (float(ms), w, i, int(k))
        for w, r in cpu.items()
        for i, a in enumerate(r)
        for k, ms in enumerate(a)
    ]
    out = []
    for ms, w, i, k in sorted(cands, reverse=True)[:top]:
        row = {"walk": w, "round": i, "step": k, "cpu_ms": ms, "wall_ms": float(wall[w][i][k])}
        # the same step of the same run in the other rounds (same inputs): CPU ms
        row["other_rounds_cpu_ms"] = [float(a[k]) for j, a in enumerate(cpu[w]) if j != i]
        for f, runs in probe.items():
            if w in runs and i < len(runs[w]) and k < len(runs[w][i]):
                row[f] = int(runs[w][i][k])
        out.append(row)
    return out


def least_over_rounds(cpu: dict, top: int = 5) -> dict:
    """Each step's least thread CPU time over the rounds (``cpu`` {run: [per-round ms
    arrays]}, the same inputs in every round): a step slow in one round only lost its time to
    something of that round (the machine, another process, a budget of idle work cut by the
    load), a step slow in every round costs that much itself. Median / p99 / max of those
    minima over every step, the steps whose minimum is over 2 ms, and the ``top`` steps by
    their minimum with every round's CPU ms (round order). Runs with one round only: {}."""
    mins, rows = [], []
    for w, runs in cpu.items():
        if len(runs) < 2 or len({a.size for a in runs}) != 1:
            return {}
        a = np.vstack(runs)
        m = a.min(axis=0)
        mins.append(m)
        rows += [(float(m[k]), w, k, a[:, k]) for k in np.argsort(m)[-top:]]
    m = np.concatenate(mins)
    rows.sort(key=lambda r: r[0], reverse=True)
    worst = [
        {"walk": w, "step": int(k), "min_cpu_ms": ms, "rounds_cpu_ms": [float(x) for x in a]}
        for ms, w, k, a in rows[:top]
    ]
    return stats(m) | {"over_2ms": int((m > 2.0).sum()), "steps": int(m.size), "worst": worst}


#: The garbage-collector settings of the prefetch path, a user loop's real-time settings: after
#: the construction (and the first prefetch) ``gc.collect(); gc.freeze()`` (what exists then
#: is never scanned again), and in the idle time after each step ``gc.collect(1)`` after
#: ``prefetch`` (~10 µs): the allocation counter is then reset before every step and no
#: automatic collection (0.1-3 ms) falls inside one. A long-running loop would also call
#: ``gc.collect()`` in its idle time now and then (cycles surviving to the oldest generation).
IDLE_GC = "gc.freeze() after construction, gc.collect(1) after each prefetch"


def prime(mpc, v: np.ndarray, x0: np.ndarray | None) -> float:
    """The idle work before the first step (after constructing the planner): ``prefetch`` for
    the first iteration with its reference ``v`` (its linear part, clipped as ``step`` clips
    it) and its state ``x0`` (the QP solved ahead for the warm start, as
    ``WalkingMPC.prefetch`` does with the last plan's state; None: not), then
    ``gc.collect(); gc.freeze()`` (:data:`IDLE_GC`); wall ms."""
    from centauro_gait.planning.planner import clip_velocity

    t0 = time.perf_counter()
    v = clip_velocity(np.asarray(v, dtype=float)[:2], mpc.params)
    mpc.strategy.prefetch(mpc.gait, mpc.t, v, mpc.partition, None, mpc.feet, None, x0)
    gc.collect()
    gc.freeze()
    return (time.perf_counter() - t0) * 1e3


def random_walks(n: int, seed: int):
    """The ``n`` random 12 s scenarios of ``record_plans.py``."""
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from record_plans import random_scenarios

    return random_scenarios(n, seed)


def walk_child(path: str, n: int, seed: int, out_file: str, duration: float = np.inf) -> None:
    """Timing child: every walk in closed loop with a fresh planner (at most ``duration`` s of
    each); (ms) arrays per walk and field, and the structure builds in the steps (``misses``)
    and in idle time."""
    from centauro_gait import WalkingMPC
    from centauro_gait.planning.cart_table import discretize, push_increment

    # full collections inside steps, per step (gc2): _gc_watch, installed by probe_record
    out = {}
    builds = {"misses": 0, "prefetched": 0, "speculated": 0, "prime_ms": [], "cache_mb_max": 0.0}
    builds["realtime"] = child_realtime()
    builds["speculated_mb_max"] = 0.0
    for name, sc in random_walks(n, seed):
        p = sc.make_params()
        mpc = WalkingMPC(p, fast=path != "naive")
        A, B = discretize(p.dt)
        x, rec = np.zeros(6), probe_record({f: [] for f in (*FIELDS, "gc2")})
        if path == "prefetch":
            builds["prime_ms"].append(prime(mpc, sc.v_ref(0.0), x))
        for k in range(int(round(min(sc.duration, duration) / p.dt))):
            t = k * p.dt
            v = sc.v_ref(command_time(k, p.dt))
            # the next step's command: latched, the one read now (:func:`command_time`)
            v_next = sc.v_ref(t if PREFETCH_COMMAND == "latched" else t + p.dt)
            plan = timed_step(mpc, x, v, rec, path == "prefetch", v_next)
            acc = sc.push_force(t, t + p.dt) / p.mass
            x = A @ x + B @ plan.jerk[0] + push_increment(acc, p.dt)
        for f in (*FIELDS, "gc2", *(k for k in PACED_FIELDS if k in rec)):
            out[f"{name}/{f}"] = np.array(rec[f]) * 1e3
        for f in PROBE if PROBE_ON else ():
            out[f"{name}/{f}"] = np.array(rec[f], dtype=np.int64)
        if path != "naive":
            info = mpc.strategy.cache_info()
            for key in ("misses", "prefetched", "speculated"):
                builds[key] += info[key]
            # the structure caches at the walk's end (MB; the speculated store of prefetch
            # not told the command apart)
            mb = info["bytes"] / 2**20
            builds["cache_mb_max"] = max(builds["cache_mb_max"], mb)
            spec = info["speculated_bytes"] / 2**20
            builds["speculated_mb_max"] = max(builds["speculated_mb_max"], spec)
    np.savez(out_file, builds=json.dumps(builds), **out)


def run_walks(n: int, seed: int, rounds: int, blas: int, duration: float = np.inf) -> dict:
    """The random-walk set (at most ``duration`` s of each walk), the paths alternating, each
    round in fresh child processes."""
    env = dict(os.environ, OPENBLAS_NUM_THREADS=str(blas), OMP_NUM_THREADS=str(blas))
    per: dict[str, dict[str, dict[str, list]]] = {p: {} for p in WALK_PATHS}
    builds: dict[str, dict] = {}
    with tempfile.TemporaryDirectory() as tmp:
        ofile = os.path.join(tmp, "walks.npz")
        for _ in range(rounds):
            for path in WALK_PATHS:
                cmd = [sys.executable, os.path.abspath(__file__), "--child", path]
                cmd += ["--child-io", str(n), ofile, "--seed", str(seed)]
                cmd += ["--duration", repr(float(duration))]
                subprocess.run(cmd, check=True, env=env)
                with np.load(ofile) as d:
                    builds[path] = json.loads(str(d["builds"]))
                    for key in d.files:
                        if key != "builds":
                            walk, f = key.split("/")
                            per[path].setdefault(f, {}).setdefault(walk, []).append(d[key])
    out: dict = {"n_walks": n, "seed": seed, "rounds": rounds, "process": "child per path/round"}
    out["duration_s"] = None if np.isinf(duration) else duration  # None: every walk whole
    out["realtime"] = builds["prefetch"].get("realtime")  # what the children applied
    out["paced"] = None if PACED is None else {"lead_s": PACED}
    out["prefetch_command"] = PREFETCH_COMMAND
    for path, fields in per.items():
        walks = fields["total"]
        pooled = np.concatenate([a for runs in walks.values() for a in runs])
        out[path] = stats(pooled) | {"iterations": int(pooled.size)}
        for f in ("cpu", "idle", "idle_cpu", "again_cpu"):
            arr = np.concatenate([a for runs in fields.get(f, {}).values() for a in runs] or [[]])
            if arr.size:
                out[path][f] = stats(arr)
        if "overrun" in fields:  # periods whose step and idle work ended after the period
            over = np.concatenate([a for runs in fields["overrun"].values() for a in runs])
            out[path]["overruns"] = int((over > 0).sum())
            out[path]["latency"] = stats(latency(fields))
        out[path]["per_walk"] = {w: stats(np.concatenate(r)) for w, r in walks.items()}
        out[path]["gc2_in_steps"] = gc_in_steps(fields)
        out[path]["worst_cpu_steps"] = worst_cpu_steps(fields, n, seed)
        out[path]["cpu_least_over_rounds"] = least_over_rounds(fields.get("cpu", {}))
        worst = max(out[path]["per_walk"].items(), key=lambda kv: kv[1]["p99_ms"])
        out[path]["worst_walk_p99"] = {"walk": worst[0], **worst[1]}
        if path != "naive":
            out[path]["structure_builds_per_round"] = builds[path]
    for path in ("fast", "prefetch"):
        out[f"speedup_{path}"] = out["naive"]["median_ms"] / out[path]["median_ms"]
        out[f"speedup_p99_{path}"] = out["naive"]["p99_ms"] / out[path]["p99_ms"]
    out["speedup"], out["speedup_p99"] = out["speedup_fast"], out["speedup_p99_fast"]
    return out


#: What a paced run adds to a path's entry (``bench_mpc.run_timing``'s meta, :func:`run_walks`).
PACED_KEYS = ("overruns", "periods", "latency")


def paced_text(entry: dict) -> str:
    """One line of a paced path's overruns and latency (``entry``: the path's figures)."""
    lat, n = entry["latency"], entry.get("periods", entry.get("iterations"))
    return (
        f"{entry['overruns']} of {n} periods overran (step and idle work past the period); "
        f"step from its period's start: median {lat['median_ms']:.3f}, p99 "
        f"{lat['p99_ms']:.3f}, max {lat['max_ms']:.3f} ms"
    )


def latency(fields: dict) -> np.ndarray:
    """Paced runs: each step's wall time from the start of its period (ms), pooled over the
    walks and rounds (:func:`latency_of`)."""
    out = []
    for walk, runs in fields["total"].items():
        for total, over in zip(runs, fields["overrun"][walk], strict=True):
            out.append(latency_of(total, over))
    return np.concatenate(out)


def latency_of(total: np.ndarray, overrun: np.ndarray) -> np.ndarray:
    """One paced run's steps from the start of their periods: each step's own wall time
    ``total`` plus how late it started, the ``overrun`` of the period before (a second
    prefetch call or idle work that ended past the period's end delays the next step)."""
    return total + np.concatenate([[0.0], overrun[:-1]])


def apply_paced(ap: argparse.ArgumentParser, lead: float | None, dts) -> None:
    """``--paced [LEAD]`` (None: not given): argparse's error (exit 2, one line) unless
    0 <= LEAD < the shortest period of ``dts`` (s); else the timing children pace
    (:func:`set_paced`)."""
    if lead is None:
        return
    dt = min(dts, default=np.inf)
    if not 0.0 <= lead < dt:
        ap.error(f"--paced: LEAD must be at least 0 s and under the period Δt ({dt} s)")
    set_paced(lead)


def worst_cpu_steps(fields: dict, n: int, seed: int, top: int = 5) -> list[dict]:
    """The ``top`` steps of the longest thread CPU time over every round (:func:`worst_steps`,
    with their :data:`PROBE` counts), and whether the scenario's command changed at that step
    (``change``) or a push acts during it (``push``)."""
    probe = {f: fields[f] for f in PROBE if f in fields}
    rows = worst_steps(fields.get("cpu", {}), fields.get("total", {}), probe, top)
    walks = dict(random_walks(n, seed))
    for row in rows:
        sc = walks[row["walk"]]
        dt = sc.make_params().dt
        k = row["step"]
        t = k * dt
        row["change"] = bool(k > 0 and not np.array_equal(sc.v_ref(t), sc.v_ref(t - dt)))
        row["push"] = bool(np.any(sc.push_force(t, t + dt)))
    return rows


def gc_in_steps(fields: dict) -> dict:
    """The full collections (gc generation 2) that fell inside steps: how many, and the
    longest with its walk, step index (first round) and the step's wall time (ms)."""
    gcs = fields.get("gc2", {})
    count = sum(int((a > 0).sum()) for runs in gcs.values() for a in runs)
    cands = [(float(r[0].max()), w, int(r[0].argmax())) for w, r in gcs.items() if r[0].size]
    if not cands or max(cands)[0] <= 0:
        return {"count": count}
    ms, walk, k = max(cands)
    step = float(fields["total"][walk][0][k])
    return {"count": count, "max_ms": ms, "walk": walk, "step": k, "step_ms": step}


def print_walks(w: dict) -> None:
    print(
        f"\nrandom walks ({w['n_walks']} x {w.get('duration_s') or 12} s, seed {w['seed']}, "
        f"{w['rounds']} rounds, "
        f"child processes alternating {'/'.join(WALK_PATHS)}):"
    )
    for path in WALK_PATHS:
        s = w[path]
        ww = s["worst_walk_p99"]
        print(
            f"  {path:8s} step wall median {s['median_ms']:.3f}  p95 {s['p95_ms']:.3f}  p99 "
            f"{s['p99_ms']:.3f}  max {s['max_ms']:.3f} ms; worst walk {ww['walk']}: p99 "
            f"{ww['p99_ms']:.3f}, max {ww['max_ms']:.3f}"
        )
        labels = (("cpu", "step CPU"), ("idle", "idle work"), ("idle_cpu", "idle CPU"),
                  ("again_cpu", "2nd call"))  # fmt: skip
        for f, label in labels:
            if f in s:
                c = s[f]
                print(
                    f"  {'':8s} {label:9s} median {c['median_ms']:.3f}  p95 {c['p95_ms']:.3f}  "
                    f"p99 {c['p99_ms']:.3f}  max {c['max_ms']:.3f} ms"
                )
        if "overruns" in s:
            print(f"  {'':8s} {paced_text(s)}")
        g = s.get("gc2_in_steps", {})
        if g.get("count"):
            print(
                f"  {'':8s} full gc collections in steps: {g['count']}, longest {g['max_ms']:.1f}"
                f" ms ({g['walk']} step {g['step']}: step {g['step_ms']:.1f} ms)"
            )
        least = s.get("cpu_least_over_rounds") or {}
        if least and path != "naive":
            print(
                f"  {'':8s} step CPU, least of the rounds: median {least['median_ms']:.3f}  "
                f"p99 {least['p99_ms']:.3f}  max {least['max_ms']:.3f} ms, "
                f"{least['over_2ms']} steps over 2 ms"
            )
        for r in s.get("worst_cpu_steps", [])[:3] if path == "prefetch" else []:
            what = ", ".join(k for k in ("change", "push") if r[k]) or "steady"
            print(
                f"  {'':8s} worst CPU step: {r['walk']} step {r['step']} {r['cpu_ms']:.3f} ms "
                f"(wall {r['wall_ms']:.3f}; {what})"
            )
        if "structure_builds_per_round" in s:
            print(f"  {'':8s} structure builds (one round): {s['structure_builds_per_round']}")
    for path in ("fast", "prefetch"):
        print(
            f"  naive/{path}: median {w[f'speedup_{path}']:.1f}x, "
            f"p99 {w[f'speedup_p99_{path}']:.1f}x"
        )


def targets(out: dict) -> dict:
    """Issue 20's targets against this run's figures: {name: {value, bound, met}}. The step
    latency bounds are checked for the fast path alone and with prefetch, on the step's wall
    time (what a user's loop sees on this machine), its thread CPU time (without the time
    other processes held the core) and, paced, its wall time from its period's start."""
    t = {}
    sets = [("report", out)] + ([("walks", out["random_walks"])] if "random_walks" in out else [])
    for name, src in sets:
        for path in ("fast", "prefetch"):
            s = src[path]
            # paced runs: also from the period's start (a late start counts)
            for clock, q in (("wall", s), ("cpu", s.get("cpu")), ("latency", s.get("latency"))):
                if q is None:
                    continue
                tag = f"{name} {path} ({clock})"
                t[f"{tag} p99 <= 1 ms"] = [q["p99_ms"], 1.0, q["p99_ms"] <= 1.0]
                t[f"{tag} max <= 2 ms"] = [q["max_ms"], 2.0, q["max_ms"] <= 2.0]
                t[f"{tag} median <= 0.4 ms"] = [q["median_ms"], 0.4, q["median_ms"] <= 0.4]
        for path in ("fast", "prefetch"):
            med, p99 = src[f"speedup_{path}"], src[f"speedup_p99_{path}"]
            t[f"{name} naive/{path} median >= 10"] = [med, 10.0, med >= 10]
            t[f"{name} naive/{path} p99 >= 3"] = [p99, 3.0, p99 >= 3]
    if "qpmpc" in out and "median_ms" in out["qpmpc"]:
        q = out["qpmpc"]
        for path in ("fast", "prefetch"):
            f = out[path]
            t[f"{path} median <= qpmpc median"] = [f["median_ms"], q["median_ms"]]
            t[f"{path} p99 <= qpmpc p99"] = [f["p99_ms"], q["p99_ms"]]
            t[f"{path} median <= qpmpc median"].append(f["median_ms"] <= q["median_ms"])
            t[f"{path} p99 <= qpmpc p99"].append(f["p99_ms"] <= q["p99_ms"])
    print("\nissue 20 targets (this run):")
    for name, (val, bound, met) in t.items():
        print(f"  {'met    ' if met else 'NOT met'} {name}: {val:.3f} (bound {bound:.3f})")
    return {k: {"value": v[0], "bound": v[1], "met": bool(v[2])} for k, v in t.items()}


def plot(times, first: dict, path: str) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    labels = {
        "naive": "naive rebuild",
        "fast": "fast path",
        "prefetch": "fast path + prefetch (step only)",
        "qpmpc": "qpmpc LIPM (reference)",
    }
    fig, ax = plt.subplots(figsize=(9, 3.6))
    for name, ms in first.items():
        ax.semilogy(times, ms, lw=0.7, label=f"{labels[name]} (median {np.median(ms):.2f} ms)")
    ax.axhline(1.0, color="k", ls="--", lw=0.6)
    ax.set_xlabel("time (s)")
    ax.set_ylabel("MPC iteration (ms)")
    ax.set_title("Time per MPC iteration (setup + solve), report scenario (cf. D2.6 Fig. 3)")
    ax.legend(loc="upper right", fontsize=8)
    ax.grid(True, which="both", alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=130)
    plt.close(fig)


REFERENCE = ("daqp", {"primal_tol": 1e-12})


def global_solution(x: np.ndarray, maps) -> np.ndarray:
    """CoM and ZMP over the horizon and the predicted footholds, one vector."""
    return np.concatenate([(maps.X[:, 0:2] @ x).ravel(), (maps.Z @ x).ravel(), x[maps.layout.P]])


def backend_table(qps, fast_plans, maps) -> dict[str, dict]:
    from centauro_gait.exceptions import InfeasibleQPError
    from centauro_gait.planning.solve.backends import available_solvers, solve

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


def print_backends(out: dict, table: dict, n: int, every: int) -> None:
    out["backends"] = table
    out["backend_reference"] = f"{REFERENCE[0]} {REFERENCE[1]}"
    print(
        f"\nbackends on {n} QPs of the naive run (every {every}th), global "
        f"solution vs {REFERENCE[0]} {REFERENCE[1]}:"
    )
    print(f"{'backend':42s} {'median ms':>10s} {'max dev (m)':>12s} {'failures':>9s}")
    for name, row in table.items():
        print(f"{name:42s} {row['median_ms']:10.3f} {row['max_dev']:12.2e} {row['failures']:9d}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--random", type=int, default=20, help="random walks")
    ap.add_argument("--seed", type=int, default=11, help="seed of the random walks")
    ap.add_argument("--rounds", type=int, default=3, help="closed-loop runs per path")
    ap.add_argument("--blas-threads", type=int, default=1)
    ap.add_argument("--json", help="write the figures to this file")
    ap.add_argument(
        "--prefetch-command",
        choices=PREFETCH_COMMANDS,
        help=PREFETCH_COMMAND_HELP,
    )
    ap.add_argument("--realtime", action="store_true", help=REALTIME_HELP)
    ap.add_argument("--paced", nargs="?", type=float, const=0.0, metavar="LEAD", help=PACED_HELP)
    ap.add_argument("--duration", type=float, default=np.inf, help="walk at most S s of each")
    ap.add_argument("--child", choices=WALK_PATHS, help=argparse.SUPPRESS)
    ap.add_argument("--child-io", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.prefetch_command:  # children inherit the parent's through the environment
        set_prefetch_command(args.prefetch_command)
    if args.realtime:
        set_realtime()
    if args.child:
        walk_child(args.child, int(args.child_io[0]), args.seed, args.child_io[1], args.duration)
        return
    if not args.duration > 0:
        ap.error("--duration: S must be over 0 s")
    if args.paced is not None:
        apply_paced(
            ap, args.paced, [sc.make_params().dt for _, sc in random_walks(args.random, args.seed)]
        )
    load = uptime()
    out = run_walks(args.random, args.seed, args.rounds, args.blas_threads, args.duration)
    out["uptime_before"] = load
    out["uptime_after"] = uptime()
    print_walks(out)
    print(f"before: {load}\nafter: {out['uptime_after']}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
