"""Unknown pushes in the closed loop (issue 19, items 2 and 5): survival, footstep adaptation
and the commanded joint accelerations, on the first 11 s of ``report-margin4``.

    python benchmarks/closed_loop_pushes.py [--out docs/data/closed_loop_pushes.json]

One undisturbed closed-loop walk (stand 3 s, then 0.1 m/s forward, 4 cm ZMP margin, the setting
of tests/physics/test_closed_loop.py), then the same walk with a 60 N x 0.3 s push at each of the
three gait instants of the undisturbed walk's first lift-off after 8 s (four-stance, just after
the lift-off, mid-swing; :func:`centauro_gait.walk.instants.gait_instants`) in each of the four
directions +x, +y, -x, -y (the report's push is -y). The pushes act in MuJoCo only: the planner
and the controllers do not know them (``closed_loop_params``). Per run: fall, the largest
stance-wheel slip, the largest |q̈| of the IK's commanded joint velocities (1 kHz backward
differences, the figure of ``bench_closed_loop.joint_acc_max``) against
``wholebody.ik.JOINT_ACC_BOUND``, and the largest distance between a foothold landed after the
push and the undisturbed walk's foothold of the same leg and touchdown time (the footstep
adaptation). About 13 walks of 11 s: ~5 min on an idle core.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

from load import uptime as _uptime

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

DIRECTIONS = {"+x": (60.0, 0.0), "+y": (0.0, 60.0), "-x": (-60.0, 0.0), "-y": (0.0, -60.0)}


def _scenario(push: tuple[float, tuple[float, float]] | None = None):
    """The walk of the module doc; ``push``: (start (s), force (N, world x/y)) of 0.3 s."""
    from centauro_gait.scenario import scenario_from_dict

    data = {
        "duration": 11.0,
        "params": {"zmp_margin": 0.04},
        "segment": [{"start": 0.0, "v": [0.0, 0.0]}, {"start": 3.0, "v": [0.1, 0.0]}],
    }
    if push is not None:
        data["push"] = [{"start": push[0], "duration": 0.3, "force": list(push[1])}]
    return scenario_from_dict(data, "report-margin4-11s")


def _figures(res, robot_free: dict | None, push_start: float | None) -> dict:
    """The figures of one run (module doc); ``robot_free``: the undisturbed footholds."""
    from bench_closed_loop import joint_acc_argmax, joint_acc_max
    from centauro_gait.physics.evaluation import sim_figures
    from centauro_gait.wholebody.ik import JOINT_ACC_BOUND

    fig = sim_figures(res.sim)
    acc = joint_acc_argmax(res.joints)
    out = {
        "fall": res.fall,
        "slip_max_mm": max(fig["slip_per_wheel"].values()) * 1e3,
        "tilt_max_deg": fig["tilt_max_deg"],
        "joint_acc_max_rad_s2": joint_acc_max(res.joints),
        "joint_acc_at_s": acc["t"],
        "joint_acc_bound_rad_s2": JOINT_ACC_BOUND,
        "simulated_s": float(res.sim.t[-1]),
    }
    if robot_free is not None:
        after = [(j, round(t1, 6), np.asarray(p)) for j, _, t1, p in res.landed if t1 > push_start]
        diffs = [
            float(np.linalg.norm(p - robot_free[j, t1]))
            for j, t1, p in after
            if (j, t1) in robot_free
        ]
        out["footholds_after_push"] = len(after)
        out["foothold_shift_max_mm"] = max(diffs) * 1e3 if diffs else None
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "data" / "closed_loop_pushes.json"))
    args = ap.parse_args(argv)
    from centauro_gait.physics.closed_loop import run_closed_loop
    from centauro_gait.walk.instants import gait_instants
    from centauro_gait.wholebody.robot import load_robot

    robot = load_robot()
    before = _uptime()
    t0 = time.perf_counter()
    free = run_closed_loop(_scenario(), robot=robot)
    landed = {(j, round(t1, 6)): np.asarray(p) for j, _, t1, p in free.landed}
    instants = gait_instants(free.joints.t, free.joints.stance, after=8.0)
    runs = {"undisturbed": _figures(free, None, None)}
    print(f"undisturbed: {runs['undisturbed']}; instants {instants}", flush=True)
    for kind, start in instants.items():
        for name, force in DIRECTIONS.items():
            start = round(float(start), 3)
            res = run_closed_loop(_scenario((start, force)), robot=robot)
            d = {"instant": kind, "push_start_s": start, "force_n": list(force)}
            d |= _figures(res, landed, start)
            runs[f"{kind} {name}"] = d
            print(f"{kind} {name}: {d}", flush=True)
    pushed = [d for k, d in runs.items() if k != "undisturbed"]
    data = {
        "scenario": "report-margin4, first 11 s (stand 3 s, 0.1 m/s forward)",
        "push": "60 N x 0.3 s, unknown to the planner and the controllers",
        "instants": instants,
        "runs": runs,
        "falls": sum(d["fall"] is not None for d in pushed),
        "joint_acc_max_rad_s2": max(d["joint_acc_max_rad_s2"] for d in pushed),
        "slip_max_mm": max(d["slip_max_mm"] for d in pushed),
        "foothold_shift_min_mm": min(d["foothold_shift_max_mm"] or 0.0 for d in pushed),
        "wall_s": time.perf_counter() - t0,
        "uptime_before": before,
        "uptime_after": _uptime(),
        "python": platform.python_version(),
        "command": "python benchmarks/closed_loop_pushes.py",
    }
    Path(args.out).write_text(json.dumps(data, indent=2) + "\n")
    print(
        f"falls {data['falls']}/{len(pushed)}; max |q̈| {data['joint_acc_max_rad_s2']:.0f} rad/s²; "
        f"slip max {data['slip_max_mm']:.1f} mm; wrote {args.out}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
