"""Sensitivity of the MPC's turning walks to state errors, on its own cart-table model.

For each command (straight and turning, forward, lateral and backward) the MPC walks 16 s; after
every step the CoM velocity gets a zero-mean Gaussian kick of ``--kick`` m/s (1σ per axis, seeds
0..N-1), as a closed loop's state errors do. Printed per command and seed: the mean CoM velocity
in the planned heading's frame over the second half, its error to the command, and the largest
|ċ| after the command starts (in m/s); ``diagonal_after_turn`` walks the diagonal command
after a turn in place. Without kicks every command is tracked (the first row of
each command); a planner that is robust to state errors stays close to it with them.

The finding this was written for (closed-loop MuJoCo runs of ``walk --physics`` on lateral and
backward turning walks tracked the command 27-78 % off, a straight walk's few %): the turning
walks with a lateral or backward command depart from their command under 1 cm/s kicks, the
straight walks do not.

    python benchmarks/turn_sensitivity.py [--kick 0.01] [--seeds 4]
        [--json docs/data/turn_sensitivity.json]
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
sys.path.insert(0, str(ROOT / "src"))

#: name -> [vx, vy, wz] in the heading frame (m/s, m/s, rad/s) from 2 s on.
COMMANDS = {
    "forward": (0.1, 0.0, 0.0),
    "lateral": (0.0, -0.04, 0.0),
    "backward": (-0.06, 0.0, 0.0),
    "diagonal": (0.1, -0.03, 0.0),
    "circle": (0.1, 0.0, 0.1),
    "lateral_turn": (0.0, -0.04, -0.1),
    "backward_turn": (-0.06, 0.0, 0.08),
}
#: name -> a turn in place at this yaw rate (rad/s) from 1 s to 5 s before the command of
#: COMMANDS (the straight walk after a turn: its feet start from where the turn left them).
AFTER_TURN = {"diagonal_after_turn": ("diagonal", -0.1)}


def walk(
    cmd: tuple[float, float, float],
    kick: float,
    seed: int,
    duration: float,
    turn: float | None = None,
) -> dict:
    """The figures of one kicked walk (module doc); ``turn``: after a turn in place."""
    from centauro_gait.planning.cart_table import discretize
    from centauro_gait.planning.mpc import WalkingMPC
    from centauro_gait.planning.params import Params
    from centauro_gait.scenario import Scenario, Segment
    from centauro_gait.walk.metrics import heading_frame

    p = Params()
    A, B = discretize(p.dt)
    segments = (Segment(0.0, (0.0, 0.0)), Segment(2.0, cmd[:2], cmd[2]))
    if turn is not None:
        segments = (Segment(0.0, (0.0, 0.0)), Segment(1.0, (0.0, 0.0), turn))
        segments += (Segment(5.0, cmd[:2], cmd[2]),)
    sc = Scenario("s", duration, segments)
    mpc, x, rng = WalkingMPC(p), np.zeros(6), np.random.default_rng(seed)
    t, vel, yaw = [], [], []
    for k in range(int(round(duration / p.dt))):
        plan = mpc.step(x, sc.command(k * p.dt))
        x = A @ x + B @ plan.jerk[0]
        if kick > 0:
            x[2:4] += rng.normal(0.0, kick, 2)
        t.append(k * p.dt), vel.append(x[2:4].copy()), yaw.append(float(plan.yaw[0]))
    t, vel, yaw = np.array(t), np.array(vel), np.array(yaw)
    half = t >= (2.0 + duration) / 2
    mean = heading_frame(vel[half], yaw[half]).mean(axis=0)
    err = float(np.hypot(*(mean - np.asarray(cmd[:2]))))
    return {
        "seed": seed,
        "v_heading_mean": mean.tolist(),
        "error": err,
        "rel_error": err / float(np.hypot(*cmd[:2])),
        "speed_max": float(np.linalg.norm(vel[t >= (2.0 if turn is None else 5.0)], axis=1).max()),
    }


def _cell(r: dict) -> str:
    v = r["v_heading_mean"]
    return f"[{v[0]:+.3f} {v[1]:+.3f}] {100 * r['rel_error']:4.0f} %"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--kick", type=float, default=0.01, help="1σ velocity kick per step (m/s)")
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--duration", type=float, default=16.0)
    ap.add_argument("--json", default=None, help="write the figures there")
    args = ap.parse_args(argv)
    up = subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()
    out = {"kick": args.kick, "duration": args.duration, "commands": {}}
    cases = {n: (c, None) for n, c in COMMANDS.items()}
    cases.update({n: (COMMANDS[c], wz) for n, (c, wz) in AFTER_TURN.items()})
    for name, (cmd, turn) in cases.items():
        rows = [walk(cmd, 0.0, 0, args.duration, turn)]
        rows += [walk(cmd, args.kick, s, args.duration, turn) for s in range(args.seeds)]
        kicked = rows[1:]
        out["commands"][name] = {
            "cmd": list(cmd),
            "undisturbed": rows[0],
            "kicked": kicked,
            "rel_error_max": max(r["rel_error"] for r in kicked),
            "speed_max": max(r["speed_max"] for r in kicked),
        }
        cells = "  ".join(_cell(r) for r in rows)
        print(f"{name:19s} {cmd}: undisturbed, then kicked: {cells}", flush=True)
    out.update(
        uptime=up,
        python=platform.python_version(),
        command="python benchmarks/turn_sensitivity.py " + " ".join(argv or sys.argv[1:]),
    )
    if args.json:
        Path(args.json).write_text(json.dumps(out, indent=1) + "\n")
        print(f"wrote {args.json}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
