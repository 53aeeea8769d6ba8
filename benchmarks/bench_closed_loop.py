"""Timing of the closed loop in MuJoCo (issue 19): per control tick and per MPC step.

    python benchmarks/bench_closed_loop.py [--scenario report] [--duration S]
        [--out docs/data/closed_loop.json] [--noise-pos M --noise-vel M/S --delay S]

Runs :func:`centauro_gait.physics.closed_loop.run_closed_loop` once (one process, one BLAS
thread) and prints, from that one run, the median / p99 / max wall time of the IK step, the
balance-controller QP (with its Pinocchio terms), the MuJoCo part (measurement + step), the whole
control tick (the three and the reference update) and the MPC step, the wall-clock to
simulated-time ratio, the walk's outcome (fall, slip, tilt, the mean simulated CoM velocity over
the second half of each segment) and ``uptime`` before and after (the machine is shared). The
same figures go to ``--out`` (JSON), from which docs/sim.md quotes them.
"""

from __future__ import annotations

import argparse
import json
import platform
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def _uptime() -> str:
    try:
        return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    except OSError:  # pragma: no cover
        return ""


def segment_velocities(sim, scenario) -> list[dict]:
    """Mean simulated CoM velocity over the second half of each segment (from sim positions)."""
    out = []
    for a, b, v in scenario.segment_bounds():
        m = (sim.t >= (a + b) / 2) & (sim.t <= b)
        if m.sum() < 2:
            continue
        vm = (sim.com[m][-1, :2] - sim.com[m][0, :2]) / (sim.t[m][-1] - sim.t[m][0])
        axis = int(np.argmax(np.abs(v)))
        err = None if not np.any(v) else float(abs(vm[axis] - v[axis]) / abs(v[axis]))
        out.append(
            {"start": a, "end": b, "v_ref": v.tolist(), "v_mean": vm.tolist(), "rel_error": err}
        )
    return out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", default="report")
    ap.add_argument("--duration", type=float, default=None, help="only the first S s")
    ap.add_argument("--out", default=str(ROOT / "docs" / "data" / "closed_loop.json"))
    ap.add_argument("--noise-pos", type=float, default=0.0, help="CoM position noise (m, 1σ)")
    ap.add_argument("--noise-vel", type=float, default=0.0, help="CoM velocity noise (m/s, 1σ)")
    ap.add_argument("--delay", type=float, default=0.0, help="measurement delay (s)")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "src"))
    from centauro_gait.physics.closed_loop import closed_loop_params, run_closed_loop
    from centauro_gait.physics.evaluation import sim_figures
    from centauro_gait.scenario import Scenario, load_scenario

    sc = load_scenario(args.scenario)
    if args.duration is not None:
        sc = Scenario(sc.name, args.duration, sc.segments, sc.pushes, sc.params)
    extra = {}
    if args.noise_pos or args.noise_vel or args.delay:
        extra = dict(noise_pos=args.noise_pos, noise_vel=args.noise_vel, delay=args.delay)
    sim = closed_loop_params(**extra)
    before = _uptime()
    res = run_closed_loop(sc, sim)
    after = _uptime()
    fig = sim_figures(res.sim)
    tf = res.timing_figures()
    data = {
        "scenario": sc.name,
        "duration": sc.duration,
        "realism": extra,
        "timing_ms": {k: tf[k] for k in ("ik", "wbid", "mujoco", "tick", "mpc")},
        "wall_s": tf["wall_s"],
        "simulated_s": tf["simulated_s"],
        "wall_per_simulated": tf["wall_per_simulated"],
        "fall": res.fall,
        "slip_per_wheel_mm": {k: v * 1e3 for k, v in fig["slip_per_wheel"].items()},
        "sliding_max_mm": fig["sliding_max"] * 1e3,
        "tilt_max_deg": fig["tilt_max_deg"],
        "base_height_drop_mm": float(res.sim.base_pos[0, 2] - res.sim.base_pos[:, 2].min()) * 1e3,
        "com_err_to_plan_max_mm": fig["com_err_max"] * 1e3,
        "segments": segment_velocities(res.sim, sc),
        "uptime_before": before,
        "uptime_after": after,
        "python": platform.python_version(),
        "command": "python benchmarks/bench_closed_loop.py " + " ".join(argv or sys.argv[1:]),
    }
    print(f"uptime before: {before}")
    for k in ("ik", "wbid", "mujoco", "tick", "mpc"):
        t = tf[k]
        print(
            f"{k:7s} median {t['median_ms']:.3f} ms  p99 {t['p99_ms']:.3f} ms  "
            f"max {t['max_ms']:.2f} ms"
        )
    print(
        f"wall / simulated time: {tf['wall_per_simulated']:.2f} "
        f"({tf['wall_s']:.1f} s / {tf['simulated_s']:.1f} s)"
    )
    print(
        f"fall: {res.fall}; slip (mm) {data['slip_per_wheel_mm']}; "
        f"tilt max {fig['tilt_max_deg']:.2f} deg"
    )
    for s in data["segments"]:
        print(
            f"  {s['start']:g}-{s['end']:g} s v_ref {s['v_ref']} "
            f"mean {np.round(s['v_mean'], 4).tolist()} error {s['rel_error']}"
        )
    print(f"uptime after: {after}")
    Path(args.out).write_text(json.dumps(data, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
