"""The turning walk of bench_mpc.py (issue 18 item 5): MPC time per iteration while turning.

    python benchmarks/bench_mpc.py ...            # prints it next to the straight-line figure
    python benchmarks/bench_mpc_turning.py [--rounds 3] [--json FILE]    # this pass alone

The walk (Table 1 parameters, ``Params()``): rest, a circle of radius 1 m (0.1 m/s at
0.1 rad/s), a turn in place at -0.1 rad/s, a forward turn [0.12, 0.02, -0.15], a stop; 60 s,
1200 iterations, a 60 N × 0.3 s push in the circle. As for the straight line, the measured
states come from one closed loop of the reference path (``fast=False``), and each path
replays them (with the same commands, so the same heading plans) with a fresh planner in its
own child process per round (``bench_mpc.run_timing``), naive, fast and prefetch
(``WalkingMPC.prefetch`` after every step, the idle work timed apart) alternating. The
lockstep pass gives the largest difference of the fast plans from the reference ones.
"""

from __future__ import annotations

import numpy as np

#: The name the timing children know the turning walk by.
TURNING = "turning"
#: (start time s, [vx, vy, wz]) of the walk's segments.
SEGMENTS = (
    (0.0, (0.0, 0.0, 0.0)),
    (1.5, (0.1, 0.0, 0.1)),
    (22.0, (0.0, 0.0, -0.1)),
    (38.0, (0.12, 0.02, -0.15)),
    (55.0, (0.0, 0.0, 0.0)),
)
DURATION = 60.0
#: (start s, duration s, force (N, world frame)) of the push.
PUSH = (12.0, 0.3, (0.0, 60.0))


def params_of(scenario: str):
    """The planner parameters of a bench walk (the turning walk or a named scenario)."""
    from centauro_gait import Params
    from centauro_gait.scenario import load_scenario

    return Params() if scenario == TURNING else load_scenario(scenario).make_params()


def command(t: float) -> np.ndarray:
    """[vx, vy, wz] of the walk at ``t`` (s)."""
    cmd = SEGMENTS[0][1]
    for start, c in SEGMENTS:
        if t >= start - 1e-9:
            cmd = c
    return np.array(cmd, dtype=float)


def run_lockstep_turning(duration: float = DURATION) -> dict:
    """The reference closed loop (measured states and commands) and the fast path on the same
    states, at most ``duration`` s of the walk: {"states": [(x, cmd)], "max_dev": m,
    "turned_rad": total heading change, "recovered": soft-recovery plans}."""
    from bench_mpc_random import command_time
    from centauro_gait import WalkingMPC
    from centauro_gait.planning.cart_table import discretize, push_increment

    p = params_of(TURNING)
    naive, fast = WalkingMPC(p, fast=False), WalkingMPC(p, fast=True)
    A, B = discretize(p.dt)
    x, states, dev, turned, recovered = np.zeros(6), [], 0.0, 0.0, 0
    for k in range(int(round(min(DURATION, duration) / p.dt))):
        t = k * p.dt
        cmd = command(command_time(k, p.dt))  # --prefetch-command latched: one period late
        states.append((x.copy(), cmd))
        pa, pb = naive.step(x, cmd), fast.step(x, cmd)
        dev = max(dev, float(np.abs(pa.com - pb.com).max()))
        dev = max(dev, float(np.abs(pa.footholds - pb.footholds).max()))
        turned += abs(float(pa.yaw[1] - pa.yaw[0]))
        recovered += bool(pa.recovered)
        force = np.array(PUSH[2]) if PUSH[0] <= t < PUSH[0] + PUSH[1] - 1e-9 else np.zeros(2)
        x = A @ x + B @ pa.jerk[0] + push_increment(force / p.mass, p.dt)
    return {"states": states, "max_dev": dev, "turned_rad": turned, "recovered": recovered}


def run_turning(rounds: int, blas: int, run_timing, stats, duration: float = DURATION) -> dict:
    """The turning pass (at most ``duration`` s of the walk): lockstep, then the timing of
    naive and fast (``run_timing`` of bench_mpc.py, ``stats`` of bench_mpc_random.py); the
    figures of the ``turning`` entry."""
    from bench_mpc_random import PACED_KEYS

    lock = run_lockstep_turning(duration)
    info = {"scenario": TURNING, "states": lock["states"], "params": params_of(TURNING)}
    res, meta = run_timing(info, rounds, blas, False, paths=("naive", "fast", "prefetch"))
    out: dict = {
        "scenario": "circle r = 1 m, turn in place, forward turn, push (bench_mpc_turning.py)",
        "iterations_per_round": len(lock["states"]),
        "rounds": rounds,
        "heading_change_rad": lock["turned_rad"],
        "recovered_plans": lock["recovered"],
        "fast_vs_naive_max_dev": lock["max_dev"],
    }
    for name in res:
        out[name] = stats(res[name]["total"])
        for part in ("setup", "solve", "cpu", "idle", "idle_cpu", "again_cpu"):
            if part in res[name]:
                out[name][part] = stats(res[name][part])
        for key in PACED_KEYS:  # paced runs (bench_mpc.run_timing's)
            if key in meta.get(name, {}):
                out[name][key] = meta[name][key]
    for path in ("fast", "prefetch"):
        out[path]["structure_cache"] = meta[path].get("structure_cache")
        for key in ("worst_cpu_steps", "cpu_least_over_rounds"):  # bench_mpc.run_timing's
            out[path][key] = meta[path].get(key)
    out["speedup"] = out["naive"]["median_ms"] / out["fast"]["median_ms"]
    out["speedup_prefetch"] = out["naive"]["median_ms"] / out["prefetch"]["median_ms"]
    return out


def print_turning(turning: dict, straight: dict | None = None) -> None:
    """The turning figures, next to the straight-line fast path's when given."""
    f, n = turning["fast"], turning["naive"]
    print(
        f"turning ({turning['iterations_per_round']} iterations x {turning['rounds']} rounds, "
        f"{turning['heading_change_rad']:.1f} rad turned): fast median {f['median_ms']:.3f} ms, "
        f"p99 {f['p99_ms']:.3f} ms (cpu median {f['cpu']['median_ms']:.3f} ms); naive median "
        f"{n['median_ms']:.3f} ms, p99 {n['p99_ms']:.3f} ms; {turning['speedup']:.1f}x; "
        f"largest fast/naive difference {turning['fast_vs_naive_max_dev']:.1e} m"
    )
    if "prefetch" in turning:
        q = turning["prefetch"]
        print(
            f"turning with prefetch: step median {q['median_ms']:.3f} ms, p99 {q['p99_ms']:.3f} "
            f"ms, max {q['max_ms']:.3f} ms (cpu median {q['cpu']['median_ms']:.3f} ms); "
            f"{turning['speedup_prefetch']:.1f}x; structure cache {q['structure_cache']}"
        )
    from bench_mpc_random import paced_text

    for path, r in turning.items():  # paced runs
        if isinstance(r, dict) and "overruns" in r:
            print(f"turning {path} paced: {paced_text(r)}")
    if straight is not None:
        for path in ("fast", "prefetch"):
            if path not in turning:
                continue
            f, s = turning[path], straight[path]
            met = "met" if f["median_ms"] <= 1.0 else "NOT met"
            print(
                f"{path}, turning vs straight line: median {f['median_ms']:.3f} vs "
                f"{s['median_ms']:.3f} ms, p99 {f['p99_ms']:.3f} vs {s['p99_ms']:.3f} ms "
                f"(target: turning median <= 1 ms: {met})"
            )


def main() -> None:
    import argparse
    import json
    import os
    import sys

    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    from bench_mpc import run_timing
    from bench_mpc_random import stats
    from load import uptime

    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--blas-threads", type=int, default=1)
    ap.add_argument("--json", help="write the turning entry to this file")
    args = ap.parse_args()
    load = uptime()
    out = run_turning(args.rounds, args.blas_threads, run_timing, stats)
    out["uptime_before"] = load
    print_turning(out)
    if args.json:
        with open(args.json, "w") as fh:
            json.dump(out, fh, indent=2)


if __name__ == "__main__":
    main()
