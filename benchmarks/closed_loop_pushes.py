"""Unknown pushes in the closed loop (issue 19, items 2 and 5): survival, footstep adaptation
and the commanded joint accelerations, on the first 11 s of ``report`` (or ``report-margin4``).

    python benchmarks/closed_loop_pushes.py [--zmp-margin 0.04] [--directions=+x,+y,-x,-y]
        [--open-loop] [--out docs/data/closed_loop_pushes.json]

One undisturbed closed-loop walk (stand 3 s, then 0.1 m/s forward; ZMP margin ``--zmp-margin``,
4 cm by default: ``report-margin4``; 0.01: ``report``'s own), a second one (the run-to-run
difference of the footholds, ``undisturbed_repeat``), then the same walk with a 60 N x 0.3 s push
at each of the three gait instants of the undisturbed walk's first lift-off after 8 s
(four-stance, just after the lift-off, mid-swing; :func:`centauro_gait.walk.instants.gait_instants`)
in each direction of ``--directions`` (the report's push is -y). The pushes act in MuJoCo only:
the planner and the controllers do not know them (``closed_loop_params``). Per run: fall, the
largest stance-wheel slip, the largest |q̈| of the IK's commanded joint velocities (1 kHz
backward differences, the figure of ``bench_closed_loop.joint_acc_max``) against
``wholebody.ik.JOINT_ACC_BOUND``; the footholds landed after the push minus the undisturbed
walk's of the same leg and touchdown time (each, the first and the largest: the footstep
adaptation); what the push did to the robot: the largest deviation of the simulated CoM
(``sim.npz``) and of the measured CoM velocity the MPC planned from (``trajectory.npz``, its
knots) from the undisturbed walk's after the push start. With ``--open-loop`` the same push on the
cart-table walk of the same scenario (:func:`centauro_gait.walk.runner.run_scenario`: the push
is in the planner's own model, no physics): its footholds at the touchdowns and its CoM
deviations, the planner's own answer to the push. About 14 walks of 11 s with the four
directions: ~5 min on an idle core.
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


def _scenario(margin: float, push: tuple[float, tuple[float, float]] | None = None):
    """The walk of the module doc; ``push``: (start (s), force (N, world x/y)) of 0.3 s."""
    from centauro_gait.scenario import scenario_from_dict

    data = {
        "duration": 11.0,
        "params": {"zmp_margin": margin},
        "segment": [{"start": 0.0, "v": [0.0, 0.0]}, {"start": 3.0, "v": [0.1, 0.0]}],
    }
    if push is not None:
        data["push"] = [{"start": push[0], "duration": 0.3, "force": list(push[1])}]
    return scenario_from_dict(data, f"report-{margin * 100:g}cm-11s")


def _touchdowns(traj) -> dict:
    """{(leg, touchdown (s)): foothold (2,) m} of a trajectory's knots (stance 0 -> 1)."""
    st = np.asarray(traj.stance, dtype=bool)
    out = {}
    for j in range(4):
        for k in np.flatnonzero(~st[:-1, j] & st[1:, j]) + 1:
            out[j, round(float(traj.t[k]), 6)] = np.asarray(traj.footholds[k, j])
    return out


def _shifts(landed: dict, free: dict, push_start: float) -> list[dict]:
    """The footholds landed after ``push_start`` minus the undisturbed ones, by touchdown."""
    out = []
    for (j, t1), p in sorted(landed.items(), key=lambda kv: kv[0][1]):
        if t1 > push_start and (j, t1) in free:
            d = (p - free[j, t1]) * 1e3
            out.append(
                {"leg": j, "touchdown_s": t1, "d_mm": d.tolist(), "norm_mm": float(np.hypot(*d))}
            )
    return out


def _deviation(t, x, t_free, x_free, push_start: float) -> dict:
    """Largest |x - x_free| (per axis, x 1e3) after ``push_start`` on the common samples."""
    n = min(len(t), len(t_free))
    m = np.asarray(t_free[:n]) >= push_start - 1e-9
    d = (np.asarray(x[:n])[m, :2] - np.asarray(x_free[:n])[m, :2]) * 1e3
    i = np.argmax(np.abs(d), axis=0)
    return {"max": [float(d[i[a], a]) for a in range(2)], "t": [float(t_free[:n][m][k]) for k in i]}


def _adaptation(shifts: list[dict]) -> dict:
    return {
        "foothold_shifts": shifts,
        "footholds_after_push": len(shifts),
        "first_foothold_shift_mm": shifts[0]["d_mm"] if shifts else None,
        "foothold_shift_max_mm": max(s["norm_mm"] for s in shifts) if shifts else None,
    }


def _figures(res, free=None, push_start: float | None = None) -> dict:
    """The figures of one closed-loop run (module doc); ``free``: the undisturbed run."""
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
    if free is not None:
        out |= _adaptation(_shifts(_landed(res), _landed(free), push_start))
        out["com_deviation_mm"] = _deviation(
            res.sim.t, res.sim.com, free.sim.t, free.sim.com, push_start
        )
        tr, tf = res.trajectory, free.trajectory
        out["knot_velocity_deviation_mm_s"] = _deviation(
            tr.t, tr.com_vel, tf.t, tf.com_vel, push_start
        )
    return out


def _landed(res) -> dict:
    return {(j, round(t1, 6)): np.asarray(p) for j, _, t1, p in res.landed}


def _open_loop(margin: float, start: float, force, free) -> dict:
    """The cart-table walk with the same push (module doc) against ``free``, its undisturbed."""
    from centauro_gait.walk.runner import run_scenario

    tr = run_scenario(_scenario(margin, (start, force)))
    out = _adaptation(_shifts(_touchdowns(tr), _touchdowns(free), start))
    out["com_deviation_mm"] = _deviation(tr.t, tr.com, free.t, free.com, start)
    out["knot_velocity_deviation_mm_s"] = _deviation(tr.t, tr.com_vel, free.t, free.com_vel, start)
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "data" / "closed_loop_pushes.json"))
    ap.add_argument("--zmp-margin", type=float, default=0.04, help="planner ZMP margin (m)")
    ap.add_argument(
        "--directions",
        default=",".join(DIRECTIONS),
        help="comma-separated, of +x,+y,-x,-y (write --directions=-y: a leading '-')",
    )
    ap.add_argument("--open-loop", action="store_true", help="also the cart-table walk's answer")
    args = ap.parse_args(argv)
    directions = args.directions.split(",")
    if not directions or any(d not in DIRECTIONS for d in directions):
        ap.error(
            f"--directions: comma-separated of {','.join(DIRECTIONS)}, got {args.directions!r}"
        )
    from centauro_gait.physics.closed_loop import run_closed_loop
    from centauro_gait.walk.instants import gait_instants
    from centauro_gait.walk.runner import run_scenario
    from centauro_gait.wholebody.robot import load_robot

    robot, margin = load_robot(), args.zmp_margin
    before = _uptime()
    t0 = time.perf_counter()
    free = run_closed_loop(_scenario(margin), robot=robot)
    again = run_closed_loop(_scenario(margin), robot=robot)
    ol_free = run_scenario(_scenario(margin)) if args.open_loop else None
    instants = gait_instants(free.joints.t, free.joints.stance, after=8.0)
    runs = {"undisturbed": _figures(free)}
    repeat = _shifts(_landed(again), _landed(free), 0.0)
    runs["undisturbed_repeat"] = _figures(again) | {
        "foothold_diff_max_mm": max(s["norm_mm"] for s in repeat),
        "com_diff_max_mm": float(np.abs(again.sim.com - free.sim.com).max() * 1e3),
    }
    print(f"undisturbed: {runs['undisturbed']}; instants {instants}", flush=True)
    for kind, start in instants.items():
        for name in directions:
            start, force = round(float(start), 3), DIRECTIONS[name]
            res = run_closed_loop(_scenario(margin, (start, force)), robot=robot)
            d = {"instant": kind, "push_start_s": start, "force_n": list(force)}
            d |= _figures(res, free, start)
            if ol_free is not None:
                d["open_loop"] = _open_loop(margin, start, force, ol_free)
            runs[f"{kind} {name}"] = d
            print(f"{kind} {name}: {d}", flush=True)
    pushed = [d for k, d in runs.items() if not k.startswith("undisturbed")]
    data = {
        "scenario": f"report, first 11 s (stand 3 s, 0.1 m/s forward), ZMP margin {margin:g} m",
        "push": "60 N x 0.3 s, unknown to the planner and the controllers",
        "zmp_margin_m": margin,
        "instants": instants,
        "runs": runs,
        "falls": sum(d["fall"] is not None for d in pushed),
        "joint_acc_max_rad_s2": max(d["joint_acc_max_rad_s2"] for d in pushed),
        "slip_max_mm": max(d["slip_max_mm"] for d in pushed),
        "foothold_shift_min_mm": min(d["foothold_shift_max_mm"] or 0.0 for d in pushed),
        "run_to_run_foothold_diff_mm": runs["undisturbed_repeat"]["foothold_diff_max_mm"],
        "wall_s": time.perf_counter() - t0,
        "uptime_before": before,
        "uptime_after": _uptime(),
        "python": platform.python_version(),
        "command": "python benchmarks/closed_loop_pushes.py " + " ".join(argv or sys.argv[1:]),
    }
    Path(args.out).write_text(json.dumps(data, indent=2) + "\n")
    print(
        f"falls {data['falls']}/{len(pushed)}; max |q̈| {data['joint_acc_max_rad_s2']:.0f} rad/s²; "
        f"slip max {data['slip_max_mm']:.1f} mm; wrote {args.out}"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
