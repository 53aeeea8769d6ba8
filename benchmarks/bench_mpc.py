"""MPC time per iteration (issues 3, 20): fast path, naive rebuild, qpmpc LIPM, QP backends.

    python benchmarks/bench_mpc.py [--json FILE] [--png FILE] [--scenario report]
                                   [--every 10] [--blas-threads 1] [--rounds 3]
                                   [--no-backends] [--no-qpmpc] [--random 20] [--seed 11]
                                   [--no-turning] [--prefetch-command next|held|latched]
                                   [--realtime]
                                   [--paced [LEAD]] [--duration S]

Three passes:

* **timing** (``--rounds`` R, default 3): each path replays the measured CoM states of the
  reference closed loop (the push of the scenario included) with a fresh planner, one whole
  run per **child process** (``python bench_mpc.py --child PATH``, started with
  ``subprocess``; only one path alive at a time, the parent idle waiting): the child imports
  what a user's loop imports and builds one planner, nothing else, so its process is as lean
  as a user's control loop. Rounds alternate naive, fast, prefetch, qpmpc, naive, ... so that
  the paths see the machine load of the same minutes. Times are ``time.perf_counter`` around
  ``WalkingMPC.step`` (total), its thread CPU time (``time.thread_time``, ``cpu``: without the
  time other processes held the core), the setup (gait, phase, QP data) and the solve as each
  path reports them, pooled over the R rounds. Path ``prefetch`` is the fast path with
  ``WalkingMPC.prefetch`` called after every step (what a user's loop does in the idle
  time after sending the plan), told the next step's command (``prefetch(v_ref=...)``: the
  recorded command schedule, a loop that knows its commands; ``--prefetch-command held``:
  not told, the last command, a joystick loop; ``latched``: a joystick loop that reads the
  command once per period after the step and tells it: the reference closed loop and so every
  path's replay walk the commands one period late): its step times are the step alone, the
  prefetch work is recorded apart (``idle``) and must only fit in the control period.
* **qpmpc reference line** (``pip install centauro-gait[bench]``, qpmpc >= 3.3): in the same
  rounds, a child rebuilds and solves every iteration a linear-inverted-pendulum MPC with
  qpmpc at the same horizon M and step Δt, the same ω and the same ZOH jerk model per axis
  (state [c, ċ, c̈] of both axes, input the jerk, 2M variables, DAQP through qpsolvers), on
  the same recorded states: a stage cost tracking a CoM moving at the reference velocity
  from the current position, the jerk weight ``w_jerk``, a terminal cost, and at every knot
  the ZMP in a box around the reference CoM (half-sides stance_length/4 and stance_width/4,
  less ``zmp_margin``), moving with the reference as a walking controller's support would.
  No footsteps, no gait: a much smaller problem, quoted as a reference line only. Timed is
  ``MPCProblem`` + ``MPCQP`` (setup) and ``qpsolvers.solve_problem`` (solve), what
  ``qpmpc.solve_mpc`` does. Without qpmpc the line says so and the rest runs.
* **lockstep**: one naive iteration then one fast iteration on the same state, for the
  largest difference of the global solutions and the QPs of the backend table. Its times are
  printed too; interleaving the two paths pollutes each other's CPU caches, so they are
  slower than in the timing pass (the fast path more, its data being reused).

* **turning** (issue 18; ``--no-turning`` skips it): the turning walk of
  ``bench_mpc_turning.py`` (circle, turn in place, forward turn, push; Table 1 parameters)
  timed the same way (naive, fast and prefetch, child processes, ``--rounds``), printed next
  to the straight-line fast figures and written under ``turning`` in the JSON.
* **random walks** (``--random`` N, default 20, ``--seed``): the random 12 s scenarios of
  ``record_plans.py`` (velocity changes, stops, pushes, every partition and support), each
  path walking them in closed loop in its own child process per round (naive, fast,
  prefetch alternating); pooled and per-walk median / p95 / p99 / max, and the ratios
  (``bench_mpc_random.py``, which also runs alone).

At the end the issue-20 targets are printed against this run's figures (and written under
``targets`` in the JSON): fast p99 <= 1 ms, max <= 2 ms and median <= 0.4 ms on ``report`` and
the walks, naive/fast >= 10x at the median and >= 3x at p99, fast median and p99 at or below
qpmpc's; each for the fast path alone and with prefetch, the latency bounds on the wall and
on the CPU clock.

``--paced [LEAD]``: every timing child (our paths and qpmpc's, of ``report``, the turning
walk and the random walks) paces its loop at the period Δt as a robot's loop does, instead of
stepping back to back: after each step and its idle work it sleeps to the period's end
(``bench_mpc_random.py --paced``, whose LEAD, a second prefetch call, this passes on). Each
path's entry then has ``overruns`` (periods whose step and idle work ended past the period's
end) and ``latency`` (each step's wall time from its period's start), and the targets are
judged on the paced steps. A paced run takes the scenarios' duration of wall time per path
and round. ``--duration S``: at most the first S s of every scenario (the smoke test's).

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
import tempfile  # noqa: E402
import time  # noqa: E402

import numpy as np  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import rt  # noqa: E402
from bench_mpc_random import (  # noqa: E402
    FIELDS,
    PACED,
    PACED_FIELDS,
    PACED_HELP,
    PACED_KEYS,
    PREFETCH_COMMAND_HELP,
    PREFETCH_COMMANDS,
    PROBE,
    REALTIME,
    REALTIME_HELP,
    apply_paced,
    backend_table,
    child_realtime,
    command_time,
    global_solution,
    latency_of,
    least_over_rounds,
    paced_text,
    plot,
    prime,
    print_backends,
    print_walks,
    probe_record,
    random_walks,
    run_walks,
    set_prefetch_command,
    set_realtime,
    stats,
    targets,
    timed_step,
    worst_steps,
)
from bench_mpc_turning import TURNING, params_of, print_turning, run_turning  # noqa: E402
from load import uptime  # noqa: E402

# centauro_gait and qpmpc are imported inside the functions that use them, so that each timing
# child imports only what its path needs (a user's loop imports one planner, not the other).


def run_lockstep(scenario: str, every: int, duration: float = np.inf):
    """Both paths on the same states, one naive then one fast iteration per knot (at most
    ``duration`` s of the scenario)."""
    from centauro_gait import WalkingMPC
    from centauro_gait.planning.cart_table import discretize, push_increment
    from centauro_gait.scenario import load_scenario

    sc = load_scenario(scenario)
    p = sc.make_params()
    naive, fast = WalkingMPC(p, fast=False), WalkingMPC(p, fast=True)
    A, B = discretize(p.dt)
    K = int(round(min(sc.duration, duration) / p.dt))
    rec = {name: {"total": [], "setup": [], "solve": []} for name in ("naive", "fast")}
    qps, fast_plans, dev, states = [], [], 0.0, []
    x = np.zeros(6)
    for k in range(K):
        t = k * p.dt
        v = sc.v_ref(command_time(k, p.dt))  # latched: the last step's (states to match)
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


PATHS = ("naive", "fast", "prefetch", "qpmpc")
#: Labels of our paths in the tables.
LABELS = {
    "naive": "naive rebuild + cold solve (`fast=False`)",
    "fast": "**fast** (`WalkingMPC(fast=True)`, step alone)",
    "prefetch": "**fast + prefetch** (step; `prefetch` in the idle time after it)",
}


def replay(scenario: str, x0s: np.ndarray, vs: np.ndarray, path: str) -> tuple[dict, dict]:
    """One of our paths with a fresh planner on the recorded states; times in ms (``idle``:
    the prefetch work after each step, path ``prefetch`` only), and the per-step
    :data:`PROBE` counts (``probe_record``) under their names."""
    from centauro_gait import WalkingMPC

    mpc = WalkingMPC(params_of(scenario), fast=path != "naive")
    rec = probe_record({f: [] for f in FIELDS + ("setup", "solve")})
    rec |= {f: [] for f in PACED_FIELDS} if PACED is not None else {}
    prime_ms = prime(mpc, vs[0], x0s[0]) if path == "prefetch" else None
    for i, (x, v) in enumerate(zip(x0s, vs, strict=True)):
        v_next = vs[min(i + 1, len(vs) - 1)]  # the recorded command of the next step
        plan = timed_step(mpc, x, v, rec, path == "prefetch", v_next)
        rec["setup"].append(plan.setup_time)
        rec["solve"].append(plan.solve_time)
    meta: dict = {}
    if path != "naive":
        info = mpc.strategy.cache_info()
        meta = {
            "structure_cache": {k: info[k] for k in ("hits", "misses", "prefetched")},
            "phase_cache": {"hits": mpc.strategy.phases.hits, "misses": mpc.strategy.phases.misses},
        }
        if prime_ms is not None:
            meta["prime_ms"] = prime_ms
    out = {
        f: np.array(rec[f]) * 1e3 for f in FIELDS + ("setup", "solve", *PACED_FIELDS) if f in rec
    }
    return out | {f: np.array(rec[f], dtype=np.int64) for f in PROBE if f in rec}, meta


def lipm_problem(x: np.ndarray, v: np.ndarray, lipm: dict):
    """qpmpc LIPM MPC from state x = [c, ċ, c̈] (both axes) toward a CoM moving at v (m/s).

    Same ZOH jerk model as ours (kron of the per-axis matrices, layout [cx, cy, vx, vy, ax,
    ay]); ZMP z = c - c̈/ω² boxed at every knot around the reference CoM (``lipm`` holds M,
    dt, omega, half-sides hx, hy in m, w_jerk).
    """
    from qpmpc import MPCProblem

    M, dt, om = lipm["M"], lipm["dt"], lipm["omega"]
    a = np.array([[1.0, dt, dt * dt / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    b = np.array([[dt**3 / 6], [dt * dt / 2], [dt]])
    A, B = np.kron(a, np.eye(2)), np.kron(b, np.eye(2))
    Z = np.hstack([np.eye(2), np.zeros((2, 2)), -np.eye(2) / om**2])
    t = np.arange(M) * dt  # knots 0..M-1 of qpmpc's stage cost and constraints
    c_ref = x[0:2] + np.outer(t, v)
    targets = np.hstack([c_ref, np.tile(v, (M, 1)), np.zeros((M, 2))])
    half = np.array([lipm["hx"], lipm["hy"]])
    ineq = [np.concatenate([c + half, -(c - half)]) for c in c_ref]
    goal = np.concatenate([x[0:2] + v * M * dt, v, np.zeros(2)])
    return MPCProblem(
        transition_state_matrix=A,
        transition_input_matrix=B,
        ineq_state_matrix=np.vstack([Z, -Z]),
        ineq_input_matrix=None,
        ineq_vector=ineq,
        nb_timesteps=M,
        terminal_cost_weight=1.0,
        stage_state_cost_weight=1.0,
        stage_input_cost_weight=lipm["w_jerk"],
        initial_state=x,
        goal_state=goal,
        target_states=targets.ravel(),
    )


def replay_qpmpc(x0s: np.ndarray, vs: np.ndarray, lipm: dict) -> tuple[dict, dict]:
    """qpmpc's LIPM MPC rebuilt and solved (DAQP) at every recorded state; times in ms."""
    from qpmpc import MPCQP
    from qpsolvers import solve_problem

    rec = {"total": [], "cpu": [], "setup": [], "solve": []}
    rec |= {"overrun": []} if PACED is not None else {}
    failures = bound = 0
    for x, v in zip(x0s, vs, strict=True):
        c0, t0 = time.thread_time(), time.perf_counter()
        qp = MPCQP(lipm_problem(x, v, lipm))
        t1 = time.perf_counter()
        sol = solve_problem(qp.problem, solver="daqp")
        t2, c2 = time.perf_counter(), time.thread_time()
        rec["cpu"].append(c2 - c0)
        failures += not sol.found
        if sol.found:  # outside the timed window: knots whose ZMP box binds
            bound += bool(np.any(qp.G @ sol.x > qp.h - 1e-7))
        rec["total"].append(t2 - t0)
        rec["setup"].append(t1 - t0)
        rec["solve"].append(t2 - t1)
        if PACED is not None:  # as bench_mpc_random.pace sleeps (no idle work here)
            end = t0 + lipm["dt"]
            rec["overrun"].append(max(0.0, time.perf_counter() - end))
            rt.sleep_until(end)
        elif REALTIME:  # as timed_step rests
            rt.rest(t0)
    meta = {"failures": failures, "iterations_zmp_bound_active": bound}
    meta |= {"n_variables": int(qp.P.shape[0]), "n_rows": len(qp.h)}
    return {f: np.array(v) * 1e3 for f, v in rec.items()}, meta


def child(path: str, states_file: str, out_file: str) -> None:
    """Timing child: one whole replay of one path, written to ``out_file`` (npz)."""
    applied = child_realtime()
    d = np.load(states_file)
    info = json.loads(str(d["info"]))
    if path == "qpmpc":
        rec, meta = replay_qpmpc(d["x"], d["v"], info["lipm"])
    else:
        rec, meta = replay(info["scenario"], d["x"], d["v"], path)
    meta["realtime"] = applied
    np.savez(out_file, meta=json.dumps(meta), **rec)


def qpmpc_version() -> str | None:
    from importlib import metadata

    try:
        return metadata.version("qpmpc")
    except metadata.PackageNotFoundError:
        return None


def run_timing(
    info: dict, rounds: int, blas: int, with_qpmpc: bool, paths: tuple | None = None
) -> tuple[dict, dict]:
    """Alternating whole-run replays, each in a fresh child process; times pooled per path
    (``paths``: those of the straight-line pass by default)."""
    paths = paths or (PATHS if with_qpmpc else PATHS[:3])
    pooled = {name: {f: [] for f in FIELDS + ("setup", "solve", *PACED_FIELDS)} for name in paths}
    rounds_of = {name: {f: [] for f in ("cpu", "total", "overrun", *PROBE)} for name in paths}
    meta: dict = {}
    p = info["params"]
    half = (p.stance_length / 4 - p.zmp_margin, p.stance_width / 4 - p.zmp_margin)
    lipm = {"M": p.M, "dt": p.dt, "omega": p.omega, "hx": half[0], "hy": half[1]}
    lipm["w_jerk"] = p.w_jerk
    x = np.array([s[0] for s in info["states"]])
    v = np.array([s[1] for s in info["states"]])
    env = dict(os.environ, OPENBLAS_NUM_THREADS=str(blas), OMP_NUM_THREADS=str(blas))
    env["MKL_NUM_THREADS"] = str(blas)
    with tempfile.TemporaryDirectory() as tmp:
        sfile, ofile = os.path.join(tmp, "states.npz"), os.path.join(tmp, "out.npz")
        np.savez(sfile, x=x, v=v, info=json.dumps({"scenario": info["scenario"], "lipm": lipm}))
        for _ in range(rounds):
            for name in paths:
                cmd = [sys.executable, os.path.abspath(__file__), "--child", name]
                cmd += ["--child-io", sfile, ofile, "--blas-threads", str(blas)]
                subprocess.run(cmd, check=True, env=env)
                d = np.load(ofile)
                meta.setdefault("first_round", {}).setdefault(name, d["total"])
                meta[name] = json.loads(str(d["meta"]))
                for f in pooled[name]:
                    if f in d.files:
                        pooled[name][f].append(d[f])
                for f in rounds_of[name]:
                    if f in d.files:
                        rounds_of[name][f].append(d[f])
    meta["lipm"] = lipm
    for name, r in rounds_of.items():  # paced: the overruns and each step's latency
        if r["overrun"]:
            lat = [latency_of(a, o) for a, o in zip(r["total"], r["overrun"], strict=True)]
            meta[name]["overruns"] = int(sum((o > 0).sum() for o in r["overrun"]))
            meta[name]["periods"] = int(sum(o.size for o in r["overrun"]))
            meta[name]["latency"] = stats(np.concatenate(lat))
    for name, r in rounds_of.items():  # per round, for the slowest steps and their probe
        if r["cpu"]:
            probe = {f: {"run": r[f]} for f in PROBE if r[f]}
            meta[name]["worst_cpu_steps"] = worst_steps(
                {"run": r["cpu"]}, {"run": r["total"]}, probe
            )
            meta[name]["cpu_least_over_rounds"] = least_over_rounds({"run": r["cpu"]})
            # every round's steps: how many had each probe count nonzero, and the CPU
            # time of those with a collection inside
            meta[name]["probe_steps"] = {f: int(sum((a > 0).sum() for a in r[f])) for f in probe}
            if r["gc"]:
                gcs = np.concatenate(r["gc"]) > 0
                meta[name]["probe_steps"]["gc_step_cpu_ms_max"] = float(
                    np.concatenate(r["cpu"])[gcs].max() if gcs.any() else 0.0
                )
    res = {n: {f: np.concatenate(v) for f, v in r.items() if v} for n, r in pooled.items()}
    return {n: {f: v for f, v in r.items() if v.size} for n, r in res.items()}, meta


def print_timing(out: dict, res: dict, caches: dict) -> None:
    """Table of the timing pass and the ratios of this run (fills ``out``)."""
    print(f"{'path':8s} {'part':6s} {'median':>8s} {'p95':>8s} {'p99':>8s} {'max':>8s}  (ms)")
    for name in res:
        out[name] = stats(res[name]["total"])
        for part in ("setup", "solve", "cpu", "idle", "idle_cpu", "again_cpu", "total"):
            if part not in res[name]:
                continue
            s = stats(res[name][part])
            if part != "total":
                out[name][part] = s
            print(
                f"{name:8s} {part:6s} {s['median_ms']:8.3f} {s['p95_ms']:8.3f} "
                f"{s['p99_ms']:8.3f} {s['max_ms']:8.3f}"
            )
        print_paced(name, out[name], caches.get(name, {}))
    for path in ("fast", "prefetch"):
        out[f"speedup_{path}"] = out["naive"]["median_ms"] / out[path]["median_ms"]
        out[f"speedup_p99_{path}"] = out["naive"]["p99_ms"] / out[path]["p99_ms"]
        out[path]["structure_cache"] = caches[path]["structure_cache"]
        out[path]["phase_cache"] = caches[path]["phase_cache"]
        if "prime_ms" in caches[path]:
            out[path]["prime_ms"] = caches[path]["prime_ms"]
        out[path]["worst_cpu_steps"] = caches[path]["worst_cpu_steps"]
        out[path]["probe_steps"] = caches[path]["probe_steps"]
        least = out[path]["cpu_least_over_rounds"] = caches[path]["cpu_least_over_rounds"]
        if least:
            print(
                f"  {path} step CPU, least of the rounds: median {least['median_ms']:.3f}, p99 "
                f"{least['p99_ms']:.3f}, max {least['max_ms']:.3f} ms, {least['over_2ms']} "
                "steps over 2 ms"
            )
        print(f"  {path} steps with (of all rounds): {out[path]['probe_steps']}")
        for r in out[path]["worst_cpu_steps"][:3]:
            print(f"  {path} worst CPU step: " + print_probe(r))
        print(
            f"naive/{path}: median {out[f'speedup_{path}']:.1f}x, p99 "
            f"{out[f'speedup_p99_{path}']:.1f}x; structure cache per run "
            f"{out[path]['structure_cache']}, phase cache {out[path]['phase_cache']}"
        )
    out["speedup"], out["speedup_p99"] = out["speedup_fast"], out["speedup_p99_fast"]
    out["structure_cache"] = out["fast"]["structure_cache"]
    out["phase_cache"] = out["fast"]["phase_cache"]
    if "qpmpc" not in res:
        print(f"qpmpc: {out['qpmpc']['note']}")
        return
    q = out["qpmpc"]
    q.update(caches["qpmpc"], version=qpmpc_version(), model=caches["lipm"])
    out["qpmpc_over_fast"] = q["median_ms"] / out["fast"]["median_ms"]
    out["qpmpc_over_fast_p99"] = q["p99_ms"] / out["fast"]["p99_ms"]
    out["qpmpc_over_prefetch"] = q["median_ms"] / out["prefetch"]["median_ms"]
    out["qpmpc_over_prefetch_p99"] = q["p99_ms"] / out["prefetch"]["p99_ms"]
    print(
        f"qpmpc {q['version']} LIPM ({q['n_variables']} variables, {q['n_rows']} rows, "
        f"{q['failures']} failed solves, ZMP box active in {q['iterations_zmp_bound_active']} "
        f"iterations) / fast: median {out['qpmpc_over_fast']:.2f}x, "
        f"p99 {out['qpmpc_over_fast_p99']:.2f}x; / prefetch: median "
        f"{out['qpmpc_over_prefetch']:.2f}x, p99 {out['qpmpc_over_prefetch_p99']:.2f}x "
        "(> 1: ours faster)"
    )


def print_paced(name: str, entry: dict, meta: dict) -> None:
    """Paced runs: the overruns and latency of ``meta`` (:func:`run_timing`'s) into the path's
    ``entry``, and one line of them."""
    if "overruns" not in meta:
        return
    entry |= {key: meta[key] for key in PACED_KEYS}
    print(f"{name:8s} paced: {paced_text(entry)}")


def print_lockstep(out: dict, lock: dict, info: dict) -> None:
    """The lockstep pass's times and largest fast/naive difference (fills ``out``)."""
    out["fast_vs_naive_max_dev"] = info["fast_vs_naive_max_dev"]
    out["lockstep"] = {name: stats(lock[name]["total"]) for name in ("naive", "fast")}
    out["lockstep"]["speedup"] = (
        out["lockstep"]["naive"]["median_ms"] / out["lockstep"]["fast"]["median_ms"]
    )
    print(
        f"lockstep (interleaved, same states, one process): naive median "
        f"{out['lockstep']['naive']['median_ms']:.3f} ms, fast "
        f"{out['lockstep']['fast']['median_ms']:.3f} ms, ratio "
        f"{out['lockstep']['speedup']:.1f}x; largest CoM/ZMP/foothold difference "
        f"{info['fast_vs_naive_max_dev']:.1e} m"
    )


def print_probe(r: dict) -> str:
    """One line of a ``worst_cpu_steps`` row: round, step, CPU/wall ms and nonzero counts."""
    counts = ", ".join(f"{f} {r[f]}" for f in PROBE if r.get(f))
    return (
        f"round {r['round']} step {r['step']} {r['cpu_ms']:.3f} ms CPU "
        f"(wall {r['wall_ms']:.3f}; {counts or 'no fault/gc/miss/change'})"
    )


def parse_args() -> argparse.Namespace:
    """The command line, checked (argparse's exit 2 and one line on a bad value)."""
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawTextHelpFormatter)
    ap.add_argument("--scenario", default="report")
    ap.add_argument("--json", help="write the figures to this file")
    ap.add_argument("--png", default="fig3_mpc_time.png", help="time per iteration figure")
    ap.add_argument("--every", type=int, default=10, help="QPs of the backend table: every n-th")
    ap.add_argument("--blas-threads", type=int, default=1, help="OpenBLAS threads (set first)")
    ap.add_argument("--no-backends", action="store_true", help="skip the backend table")
    ap.add_argument("--no-qpmpc", action="store_true", help="skip the qpmpc reference line")
    ap.add_argument("--rounds", type=int, default=3, help="whole-run replays per path")
    ap.add_argument("--random", type=int, default=20, help="random walks of the walk set (0: none)")
    ap.add_argument("--seed", type=int, default=11, help="seed of the random walks")
    ap.add_argument("--no-turning", action="store_true", help="skip the turning walk")
    ap.add_argument(
        "--prefetch-command",
        choices=PREFETCH_COMMANDS,
        help=PREFETCH_COMMAND_HELP,
    )
    ap.add_argument("--realtime", action="store_true", help=REALTIME_HELP)
    ap.add_argument("--paced", nargs="?", type=float, const=0.0, metavar="LEAD", help=PACED_HELP)
    ap.add_argument("--duration", type=float, default=np.inf, help="at most S s of each scenario")
    ap.add_argument("--child", choices=PATHS, help=argparse.SUPPRESS)
    ap.add_argument("--child-io", nargs=2, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.prefetch_command:  # children inherit the parent's through the environment
        set_prefetch_command(args.prefetch_command)
    if args.realtime:
        set_realtime()
    if args.child:
        return args
    if not args.duration > 0:
        ap.error("--duration: S must be over 0 s")
    if args.paced is not None:  # the shortest period of the scenarios timed
        dts = [params_of(args.scenario).dt] + ([] if args.no_turning else [params_of(TURNING).dt])
        dts += [sc.make_params().dt for _, sc in random_walks(args.random, args.seed)]
        apply_paced(ap, args.paced, dts)
    return args


def main() -> None:
    args = parse_args()
    if args.child:
        child(args.child, *args.child_io)
        return
    load = uptime()
    lock, info, qps, fast_plans, maps = run_lockstep(args.scenario, args.every, args.duration)
    info["scenario"] = args.scenario
    with_qpmpc = not args.no_qpmpc and qpmpc_version() is not None
    res, caches = run_timing(info, args.rounds, args.blas_threads, with_qpmpc)
    out: dict = {
        "scenario": args.scenario,
        "uptime_before": load,
        "blas_threads": args.blas_threads,
        "rounds": args.rounds,
        "prefetch_command": os.environ.get("CENTAURO_BENCH_PREFETCH_COMMAND", "next"),
        "realtime": caches["prefetch"].get("realtime"),  # what the timing children applied
        "iterations_per_round": info["iterations"],
        "paced": None if args.paced is None else {"lead_s": args.paced},
        "duration_s": None if np.isinf(args.duration) else args.duration,  # None: whole
        "process": "one child process per path and round, alternating " + "/".join(res),
    }
    if not with_qpmpc:
        why = "skipped (--no-qpmpc)" if args.no_qpmpc else "not installed"
        out["qpmpc"] = {"note": f"{why}: pip install 'centauro-gait[bench]'"}
    print(
        f"{args.scenario}: {info['iterations']} iterations x {args.rounds} rounds per path, "
        f"whole runs in child processes alternating {'/'.join(res)}; {load}"
    )
    print_timing(out, res, caches)
    print_lockstep(out, lock, info)
    if not args.no_turning:
        turning = run_turning(args.rounds, args.blas_threads, run_timing, stats, args.duration)
        out["turning"] = turning
        print_turning(out["turning"], out)
    if args.png:
        plot(info["times"], caches["first_round"], args.png)
        print(f"wrote {args.png}")
    if not args.no_backends:
        print_backends(out, backend_table(qps, fast_plans, maps), len(qps), args.every)
    if args.random:
        walks = run_walks(args.random, args.seed, args.rounds, args.blas_threads, args.duration)
        out["random_walks"] = walks
        print_walks(out["random_walks"])
    out["targets"] = targets(out)
    out["uptime_after"] = uptime()
    print(f"after: {out['uptime_after']}")
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)
        print(f"wrote {args.json}")


if __name__ == "__main__":
    main()
