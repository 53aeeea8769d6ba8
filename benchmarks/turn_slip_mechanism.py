"""Why the 0.2 rad/s turn in place slips in closed loop (issue 18 item 6): measured figures.

    python benchmarks/turn_slip_mechanism.py [--out docs/data/closed_loop_turn02_mechanism.json]

Walks ``turn02`` of ``bench_closed_loop.py --turn`` once in closed loop (the loop's defaults) and
writes, from that one run:

* the stance-wheel slip and sliding (:func:`centauro_gait.physics.evaluation.sim_figures`);
* the base tilt the IK commands (``joints.npz`` ``q``, to the vertical): its largest value, its
  largest rise within 0.3 s and the largest base angular acceleration the IK commands
  (finite difference of ``v``);
* each leg's signed distance s·x of its wheel ground point from the plane of the leg through
  the hip-yaw axis (x: the point's coordinate along the hip-yaw joint frame's x axis, plain
  Pinocchio placements; s the sign it has in the first configuration): the smallest value
  (negative: the leg went through the plane, where it cannot move its foot toward or away
  from the hip-yaw axis, the thigh's offset along the pitch axes) and the time;
* the share of the stance-wheel sliding path (``slide_vel``, from 50 ms after each touchdown)
  within ±50 ms of an IK base angular acceleration above 20 rad/s², and the share of time;
* the largest horizontal force the balance QP planned on a stance wheel, with the QP's net
  horizontal force at that tick (internal forces: the wheels pushing against each other).

``uptime`` before and after (the machine is shared).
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
ACC = 20.0  # rad/s², the IK base angular acceleration counted as a transient
WINDOW = 50  # ticks either side


def _uptime() -> str:
    return subprocess.run(["uptime"], capture_output=True, text=True).stdout.strip()


def hip_plane_distance(robot, q: np.ndarray) -> np.ndarray:
    """(N, 4) x of each wheel ground point in its hip-yaw joint frame (report order)."""
    import pinocchio as pin

    from centauro_gait.legs import URDF_LEG

    m = robot.model
    d = m.createData()
    hy = [m.getJointId(f"hip_yaw_{u}") for u in URDF_LEG]
    out = np.zeros((len(q), 4))
    for i, qi in enumerate(q):
        pin.framesForwardKinematics(m, d, qi)
        for j, (jid, f) in enumerate(zip(hy, robot.contact_frames, strict=True)):
            out[i, j] = d.oMi[jid].actInv(d.oMf[f].translation)[0]
    return out


def figures(res, robot) -> dict:
    from scipy.ndimage import maximum_filter1d
    from scipy.spatial.transform import Rotation

    from centauro_gait.legs import LEG_NAMES
    from centauro_gait.physics.evaluation import sim_figures
    from centauro_gait.physics.motion import stance_runs

    S, J = res.sim, res.joints
    n = S.n
    fig = sim_figures(S)
    q, v, t = J.q[:n], J.v[:n], J.t[:n]
    z = Rotation.from_quat(q[:, 3:7]).apply([0.0, 0.0, 1.0])
    tilt = np.degrees(np.arccos(np.clip(z[:, 2], -1.0, 1.0)))
    w = int(round(0.3 / (t[1] - t[0])))
    rise = tilt[w:] - tilt[:-w]
    k = int(rise.argmax())
    acc = np.linalg.norm(np.diff(v[:, 3:6], axis=0), axis=1) / (t[1] - t[0])
    acc = np.r_[acc, 0.0]
    x = hip_plane_distance(robot, q[::10])
    sx = x * np.sign(x[0])
    mask = np.zeros((n, 4), dtype=bool)
    for j, a, b in stance_runs(S.plan.stance[:n]):
        mask[a + WINDOW : b, j] = True
    u = np.linalg.norm(S.slide_vel[:, :, :2], axis=2) * (t[1] - t[0]) * mask
    hi = maximum_filter1d(acc, 2 * WINDOW + 1) > ACC
    fq = S.controller_forces
    ft = np.linalg.norm(fq[:, :, :2], axis=2) * mask
    i, j = np.unravel_index(int(ft.argmax()), ft.shape)
    return {
        "slip_per_wheel_mm": {k_: s * 1e3 for k_, s in fig["slip_per_wheel"].items()},
        "sliding_max_mm": fig["sliding_max"] * 1e3,
        "fall": res.fall,
        "ik_tilt_max_deg": float(tilt.max()),
        "ik_tilt_rise_0p3s": {
            "deg": float(rise[k]),
            "from_deg": float(tilt[k]),
            "t": float(t[k]),
        },
        "ik_base_ang_acc_max": float(acc.max()),
        "hip_plane_signed_min_m": {name: float(sx[:, c].min()) for c, name in enumerate(LEG_NAMES)},
        "hip_plane_signed_start_m": {name: float(sx[0, c]) for c, name in enumerate(LEG_NAMES)},
        "hip_plane_signed_min_t": {
            name: float(t[::10][int(sx[:, c].argmin())]) for c, name in enumerate(LEG_NAMES)
        },
        "sliding_share_in_transients": float(u[hi].sum() / u.sum()),
        "time_share_in_transients": float(hi.mean()),
        "sliding_path_total_mm": float(u.sum() * 1e3),
        "qp_tangential_max": {
            "t": float(t[i]),
            "wheel": LEG_NAMES[j],
            "force": float(ft[i, j]),
            "normal": float(fq[i, j, 2]),
            "net_horizontal": float(np.linalg.norm(fq[i, :, :2].sum(axis=0))),
            "mujoco_tangential": float(np.linalg.norm(S.contact_forces[i, j, :2])),
        },
        "transient_threshold_rad_s2": ACC,
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--out", default=str(ROOT / "docs" / "data" / "closed_loop_turn02_mechanism.json")
    )
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "src"))
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_closed_loop import turn_scenarios
    from centauro_gait.physics.closed_loop import run_closed_loop
    from centauro_gait.wholebody.robot import load_robot

    robot = load_robot()
    before = _uptime()
    res = run_closed_loop(turn_scenarios()["turn02"], robot=robot)
    after = _uptime()
    data = figures(res, robot)
    data |= {
        "uptime_before": before,
        "uptime_after": after,
        "python": platform.python_version(),
        "command": "python benchmarks/turn_slip_mechanism.py " + " ".join(argv or sys.argv[1:]),
    }
    Path(args.out).write_text(json.dumps(data, indent=2) + "\n")
    print(json.dumps(data, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
