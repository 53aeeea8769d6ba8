"""Joint accelerations commanded by the IK (issue 19, item 5): with and without the axle-task ramp.

    python examples/joint_acceleration.py [--out docs/data/closed_loop_joint_acc.json] [--fast]

Walks two scenarios with the MPC on the cart-table model (a plain 14 s forward walk at 0.1 m/s
and ``report``), transfers each with the whole-body IK twice — the axle task switched on and off
at touchdown and lift-off without the joints' acceleration bound (``IKParams(axle_ramp=0,
acc_max=None)``, the behaviour before issue 19) and the defaults (the faded ``axle_ramp`` and
``acc_max``) — and measures on the joint velocities the IK commands (the ``v`` of
``joints.npz``) |q̈| = |v_{i+1} − v_i| / δt: the largest, its joint and time, the largest within
±2 ms of a lift-off, the p99 of the per-step maxima, and the number of steps above
``JOINT_ACC_BOUND``. Writes the figures as JSON. ``--fast`` (the example test): a 6 s forward walk
only.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]


def joint_acc_figures(res, bound: float) -> dict:
    """Figures of |q̈| of an IKResult's joint velocities (rad/s²)."""
    dt = float(res.t[1] - res.t[0])
    acc = np.abs(np.diff(res.v[:, 6:], axis=0)) / dt
    i, c = np.unravel_index(int(np.argmax(acc)), acc.shape)
    st = res.stance
    lift = np.flatnonzero((st[:-1] & ~st[1:]).any(axis=1))
    near = max((acc[max(k - 2, 0) : k + 3].max() for k in lift), default=0.0)
    return {
        "max": float(acc[i, c]),
        "max_joint": res.joint_names[1 + c],
        "max_t": float(res.t[i + 1]),
        "max_near_lift_off": float(near),
        "lift_offs": int(len(lift)),
        "p99_of_step_max": float(np.percentile(acc.max(axis=1), 99)),
        "steps_above_bound": int((acc.max(axis=1) > bound).sum()),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "data" / "closed_loop_joint_acc.json"))
    ap.add_argument("--fast", action="store_true", help="a 6 s forward walk only (a smoke test)")
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "src"))
    from centauro_gait.scenario import Scenario, Segment, load_scenario
    from centauro_gait.walk.runner import run_scenario
    from centauro_gait.wholebody.ik import JOINT_ACC_BOUND, IKParams
    from centauro_gait.wholebody.pipeline import run_ik

    duration = 6.0 if args.fast else 14.0
    segments = (Segment(0.0, (0.0, 0.0)), Segment(2.0, (0.1, 0.0)))
    forward = Scenario(f"forward-{duration:g}s", duration, segments)
    out = {"bound_rad_s2": JOINT_ACC_BOUND, "scenarios": {}}
    for sc in (forward,) if args.fast else (forward, load_scenario("report")):
        traj = run_scenario(sc)
        entry = {}
        for name, ramp in (("switched (axle_ramp = 0)", 0.0), ("faded (default)", None)):
            ikp = IKParams() if ramp is None else IKParams(axle_ramp=ramp, acc_max=None)
            entry[name] = joint_acc_figures(
                run_ik(traj, traj.params, ik_params=ikp), JOINT_ACC_BOUND
            )
            print(sc.name, name, entry[name])
        out["scenarios"][sc.name] = entry
    out["command"] = "python examples/joint_acceleration.py"
    Path(args.out).write_text(json.dumps(out, indent=2) + "\n")
    print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
