"""Benchmark of the whole-body IK: hierarchical (two QPs) vs one weighted QP, same tasks.

Runs a scripted crawl (or a planner run directory) through the 1 kHz IK twice from the
same converged start posture, reports the IK step time (median, p95, p99) and the CoM / feet
tracking errors (max, RMS), and a breakdown of where the step time goes. With
``--conflict`` a second pair of runs uses level-2 targets incompatible with level 1
(waist 1 rad off in yaw with weight 100, every joint 0.8 rad off its posture).

    PYTHONPATH=src python benchmarks/bench_ik.py [--duration 10] [--run-dir DIR]
        [--conflict] [--json FILE]
"""

from __future__ import annotations

import argparse
import json
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from centauro_gait.planning.params import Params
from centauro_gait.runs.summary import read_params
from centauro_gait.runs.trajectory import read_trajectory
from centauro_gait.wholebody.ik import PostureTargets, TaskTargets, WholeBodyIK
from centauro_gait.wholebody.pipeline import prepare, track
from centauro_gait.wholebody.scripted_crawl import scripted_crawl


def breakdown(ik: WholeBodyIK, refs, q_rows: np.ndarray, n: int = 500) -> dict[str, float]:
    """Median time (s) of the pieces of one hierarchical step on recorded configurations."""
    idx = np.linspace(0, len(q_rows) - 2, min(n, len(q_rows) - 1)).astype(int)
    dt = ik.p.dt
    parts: dict[str, list[float]] = {
        "kinematics": [],
        "build_total": [],
        "qp_level1": [],
        "qp_level2": [],
        "qp_weighted": [],
        "integrate": [],
    }
    for i in idx:
        q = q_rows[i]
        tg = TaskTargets(
            refs.com[i],
            (refs.com[i + 1] - refs.com[i]) / dt,
            refs.feet[i],
            (refs.feet[i + 1] - refs.feet[i]) / dt,
        )
        ik.x_prev = None  # isolated samples have no previous step (IKParams.acc_max)
        t0 = time.perf_counter()
        ik._kinematics(q)
        t1 = time.perf_counter()
        A1, b1, A2, b2, w2, lb, ub, G, h, _ = ik.build(q, tg)
        t2 = time.perf_counter()
        P1 = A1.T @ A1 + ik.p.eps1 * ik.eye_n
        x1 = ik._qp(P1, -A1.T @ b1, G, h, None, None, lb, ub)
        t3 = time.perf_counter()
        A2w = A2 * w2[:, None]
        P2 = A2.T @ A2w + ik.p.eps2 * ik.eye_n
        x = ik._qp(P2, -A2w.T @ b2, G, h, A1, A1 @ x1, lb, ub)
        t4 = time.perf_counter()
        w1 = ik.p.w_level1_weighted
        ik._qp(w1 * (A1.T @ A1) + P2, -(w1 * A1.T @ b1 + A2w.T @ b2), G, h, None, None, lb, ub)
        t5 = time.perf_counter()
        ik.integrate(q, x)
        t6 = time.perf_counter()
        for k, v in zip(parts, (t1 - t0, t2 - t1, t3 - t2, t4 - t3, t5 - t4, t6 - t5), strict=True):
            parts[k].append(v)
    return {k: float(np.median(v)) for k, v in parts.items()}


def conflicting(post: PostureTargets) -> PostureTargets:
    import pinocchio as pin

    q = post.q_posture.copy()
    q[7:] += 0.8
    return PostureTargets(q, pin.rpy.rpyToMatrix(0.0, 0.0, 1.0), post.knee_distance)


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--duration", type=float, default=10.0, help="scripted crawl length (s)")
    ap.add_argument("--run-dir", type=Path, default=None, help="use a planner run directory")
    ap.add_argument("--rate", type=float, default=1000.0, help="IK rate (Hz)")
    ap.add_argument("--conflict", action="store_true", help="also run conflicting level-2 targets")
    ap.add_argument("--json", type=Path, default=None, help="write the figures to FILE")
    args = ap.parse_args(argv)

    if args.run_dir is not None:
        traj, params = read_trajectory(args.run_dir), read_params(args.run_dir)
        source = str(args.run_dir)
    else:
        params = Params()
        traj = scripted_crawl(duration=args.duration, v=(0.1, 0.0), sway=0.03)
        source = f"scripted crawl {args.duration:g} s, v=0.1 m/s, sway 0.03 m"
    t0 = time.perf_counter()
    tr = prepare(traj, params, rate=args.rate)
    t_prep = time.perf_counter() - t0
    scenarios = [("nominal", tr.posture, tr.ik.p)]
    if args.conflict:
        scenarios.append(("conflict", conflicting(tr.posture), replace(tr.ik.p, w_waist=100.0)))
    rows = []
    last_h = None
    for name, post, ikp in scenarios:
        for mode in ("hierarchical", "weighted"):
            ik = WholeBodyIK(tr.robot, ikp, post)
            res = track(ik, tr.refs, tr.q0, mode)
            s = res.summary()
            s.update(scenario=name, mode=mode)
            rows.append(s)
            if name == "nominal" and mode == "hierarchical":
                last_h = (ik, res)
    parts = breakdown(last_h[0], tr.refs, last_h[1].q)
    import platform

    out = {
        "source": source,
        "rate": args.rate,
        "n_steps": tr.refs.n,
        "prepare_s": t_prep,
        "stance_check": {
            "length": tr.stance_check.length,
            "width": tr.stance_check.width,
            "h": tr.stance_check.h,
            "reachable": tr.stance_check.reachable,
            "min_margin_legs": tr.stance_check.min_margin_legs,
            "knee_distance": tr.stance_check.knee_distance.tolist(),
        },
        "knee_clearance": tr.ik.p.knee_clearance,
        "rows": rows,
        "breakdown_median_s": parts,
        "machine": platform.processor() or platform.machine(),
        "solver": tr.ik.p.solver,
    }
    print(
        f"IK benchmark: {source}, {tr.refs.n} steps at {args.rate:g} Hz, solver "
        f"{tr.ik.p.solver}; setup (references + initial posture) {t_prep:.2f} s"
    )
    hdr = (
        f"{'scenario':9s} {'mode':13s} {'med ms':>7s} {'p95 ms':>7s} {'p99 ms':>7s} "
        f"{'CoM max mm':>10s} {'CoM rms mm':>10s} {'feet max mm':>11s} {'feet rms mm':>11s} "
        f"{'knee min m':>10s}"
    )
    print(hdr)
    print("-" * len(hdr))
    for r in rows:
        print(
            f"{r['scenario']:9s} {r['mode']:13s} {r['step_median'] * 1e3:7.3f} "
            f"{r['step_p95'] * 1e3:7.3f} {r['step_p99'] * 1e3:7.3f} "
            f"{r['com_err_max'] * 1e3:10.4f} {r['com_err_rms'] * 1e3:10.4f} "
            f"{r['feet_err_max'] * 1e3:11.4f} {r['feet_err_rms'] * 1e3:11.4f} "
            f"{r['knee_min']:10.3f}"
        )
    print(
        "hierarchical step breakdown (median, µs): "
        + ", ".join(f"{k} {v * 1e6:.0f}" for k, v in parts.items())
    )
    if args.json is not None:
        args.json.write_text(json.dumps(out, indent=2))
        print(f"wrote {args.json}")
    return out


if __name__ == "__main__":
    main()
