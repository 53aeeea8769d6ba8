"""Why the 0.2 rad/s turn in place slips in closed loop (issue 18 item 6): measured figures.

    python benchmarks/turn_slip_mechanism.py [--out docs/data/closed_loop_turn02_mechanism.json]
    python benchmarks/turn_slip_mechanism.py --report-fall
        [--out docs/data/closed_loop_report_fall_mechanism.json]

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
* each wheel ground point's distance r from its hip-yaw axis
  (:mod:`centauro_gait.wholebody.hip_yaw`: r ≥ o = 0.0974 m, the point's offset from the
  leg's plane, and x = ±√(r² − o²), so the leg folds through its plane only where r reaches
  o): the smallest r the IK commands and the time within 5 mm of o, per leg; for comparison
  the smallest r of the same wheel targets from a *nominal* base, the posture's base placed
  at the CoM reference with the planned heading (``trajectory.npz`` ``yaw``: what the plan
  asks of the legs if the base kept its posture pose over the CoM); and the largest
  horizontal distance (heading frame) and tilt of the IK's base from that nominal base;
* the share of the stance-wheel sliding path (``slide_vel``, from 50 ms after each touchdown)
  within ±50 ms of an IK base angular acceleration above 20 rad/s², and the share of time;
* the largest horizontal force the balance QP planned on a stance wheel, with the QP's net
  horizontal force at that tick (internal forces: the wheels pushing against each other);
* how much of the commanded tilt the loop's IK could have avoided (:class:`LeastTiltRate`, as
  for ``--open-loop`` below).

``--report-fall`` walks ``report`` (the planner's 1 cm margin) in closed loop instead, to its
fall (issue 19 item 1), and writes: the fall, the first control step solved by the relaxed balance
QP, the last touchdown before it (leg, time) and that leg's distance from its hip-pitch joint to
its wheel ground point at the touchdown next to its largest value before that swing, the
straightest knee the IK commands from that swing's lift-off to the relaxed step (leg, angle,
time, its angle at the lift-off, that leg's hip-pitch-to-ground-point distance then and its
largest before the lift-off), the smallest position margin of any joint the IK commands from
that swing's lift-off to the relaxed step (joint, time) and that joint's margin at the lift-off,
the largest
joint acceleration the IK commands over the walk (joint, time) and the largest IK base angular
acceleration (time).

``--open-loop`` runs the IK alone on the open-loop plan of ``turn02`` (the 1 kHz transfer with the
closed loop's IK parameters, :func:`~centauro_gait.physics.closed_loop.closed_loop_ik`; about 10 s
instead of 2 min) and writes the figures that need the IK's joints only (tilt, base angular
acceleration, hip-plane x, hip-axis distances): the same fold happens there. It also writes
how much of the tilt level 2 could have avoided (:class:`LeastTiltRate`, every 10 ms): the
smallest base roll/pitch rate the level-1 tasks (CoM, wheels) allow under the joint velocity
and position limits and with no limits, at the peak of the commanded rate (with the joint that
turns fastest in the unlimited solution, and its velocity limit), and the first integrated over
the 0.3 s window of the largest tilt rise next to the commanded rate's integral.

``uptime`` before and after (the machine is shared).
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
from pathlib import Path

import numpy as np

from load import uptime as _uptime

ROOT = Path(__file__).resolve().parents[1]
ACC = 20.0  # rad/s², the IK base angular acceleration counted as a transient
WINDOW = 50  # ticks either side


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


def hip_axis_figures(robot, q, feet_ref, com_ref, yaw, t, posture) -> dict:
    """The hip-axis figures of the module doc from the IK's configurations ``q`` (N, nq), its
    wheel and CoM targets, the planned heading ``yaw`` (N,) and the posture
    (:class:`~centauro_gait.wholebody.ik.PostureTargets`)."""
    import pinocchio as pin

    from centauro_gait.legs import LEG_NAMES
    from centauro_gait.wholebody.hip_yaw import LEG_PLANE_OFFSET, HipAxisGeometry
    from centauro_gait.wholebody.robot import center_of_mass

    m = robot.model
    d = m.createData()
    geo = HipAxisGeometry(robot)
    pin.framesForwardKinematics(m, d, posture.q_posture)
    B0 = d.oMi[1].copy()
    off = B0.translation - center_of_mass(robot, posture.q_posture)
    idx = np.arange(0, len(q), 10)
    r_ik, r_nom = np.zeros((len(idx), 4)), np.zeros((len(idx), 4))
    shift, tilt = np.zeros(len(idx)), np.zeros(len(idx))
    for a, i in enumerate(idx):
        pin.framesForwardKinematics(m, d, q[i])
        w = np.array([d.oMf[f].translation for f in robot.contact_frames])
        r_ik[a] = geo.distances(d.oMi[1], w)
        Rz = pin.rpy.rpyToMatrix(0.0, 0.0, float(yaw[i]))
        nominal = pin.SE3(Rz @ B0.rotation, com_ref[i] + Rz @ off)
        r_nom[a] = geo.distances(nominal, feet_ref[i])
        shift[a] = np.linalg.norm((Rz.T @ (d.oMi[1].translation - nominal.translation))[:2])
        rel = nominal.rotation.T @ d.oMi[1].rotation
        tilt[a] = np.degrees(np.arccos(np.clip(rel[2, 2], -1.0, 1.0)))
    o = LEG_PLANE_OFFSET
    dt = float(t[idx[1]] - t[idx[0]])
    return {
        "leg_plane_offset_m": o,
        "hip_axis_distance_min_m": {n: float(r_ik[:, c].min()) for c, n in enumerate(LEG_NAMES)},
        "hip_axis_distance_min_t": {
            n: float(t[idx[int(r_ik[:, c].argmin())]]) for c, n in enumerate(LEG_NAMES)
        },
        "hip_axis_within_5mm_of_offset_s": {
            n: float(np.sum(r_ik[:, c] < o + 0.005) * dt) for c, n in enumerate(LEG_NAMES)
        },
        "nominal_base_hip_axis_distance_min_m": {
            n: float(r_nom[:, c].min()) for c, n in enumerate(LEG_NAMES)
        },
        "ik_base_from_nominal_max_mm": float(shift.max() * 1e3),
        "ik_base_tilt_from_nominal_max_deg": float(tilt.max()),
    }


def ik_figures(robot, q, v, t) -> dict:
    """Commanded tilt, its largest rise within 0.3 s, the base angular acceleration and the
    hip-plane x of the module doc, from the IK's ``q``, ``v`` at the times ``t``."""
    from scipy.spatial.transform import Rotation

    from centauro_gait.legs import LEG_NAMES

    z = Rotation.from_quat(q[:, 3:7]).apply([0.0, 0.0, 1.0])
    tilt = np.degrees(np.arccos(np.clip(z[:, 2], -1.0, 1.0)))
    w = int(round(0.3 / (t[1] - t[0])))
    rise = tilt[w:] - tilt[:-w]
    k = int(rise.argmax())
    acc = np.linalg.norm(np.diff(v[:, 3:6], axis=0), axis=1) / (t[1] - t[0])
    x = hip_plane_distance(robot, q[::10])
    sx = x * np.sign(x[0])
    return {
        "ik_tilt_max_deg": float(tilt.max()),
        "ik_tilt_rise_0p3s": {
            "deg": float(rise[k]),
            "from_deg": float(tilt[k]),
            "t": float(t[k]),
        },
        "ik_base_ang_acc_max": float(acc.max()),
        "ik_joint_acc_max": float((np.abs(np.diff(v[:, 6:], axis=0)) / (t[1] - t[0])).max()),
        "hip_plane_signed_min_m": {name: float(sx[:, c].min()) for c, name in enumerate(LEG_NAMES)},
        "hip_plane_signed_start_m": {name: float(sx[0, c]) for c, name in enumerate(LEG_NAMES)},
        "hip_plane_signed_min_t": {
            name: float(t[::10][int(sx[:, c].argmin())]) for c, name in enumerate(LEG_NAMES)
        },
    }


def figures(res, robot, posture, least=None) -> dict:
    """The turn02 figures of the module doc from one closed-loop run (``least``: its IK's
    :class:`LeastTiltRate`, or None)."""
    from scipy.ndimage import maximum_filter1d

    from centauro_gait.legs import LEG_NAMES
    from centauro_gait.physics.evaluation import sim_figures
    from centauro_gait.physics.motion import stance_runs

    S, J, traj = res.sim, res.joints, res.trajectory
    n = S.n
    fig = sim_figures(S)
    q, v, t = J.q[:n], J.v[:n], J.t[:n]
    acc = np.linalg.norm(np.diff(v[:, 3:6], axis=0), axis=1) / (t[1] - t[0])
    acc = np.r_[acc, 0.0]
    mask = np.zeros((n, 4), dtype=bool)
    for j, a, b in stance_runs(S.plan.stance[:n]):
        mask[a + WINDOW : b, j] = True
    u = np.linalg.norm(S.slide_vel[:, :, :2], axis=2) * (t[1] - t[0]) * mask
    hi = maximum_filter1d(acc, 2 * WINDOW + 1) > ACC
    fq = S.controller_forces
    ft = np.linalg.norm(fq[:, :, :2], axis=2) * mask
    i, j = np.unravel_index(int(ft.argmax()), ft.shape)
    yaw = np.interp(t, traj.t, traj.yaw)
    fig_ik = ik_figures(robot, q, v, t)
    extra = {}
    if least is not None:
        names = {robot.model.idx_vs[j]: robot.model.names[j] for j in range(1, robot.model.njoints)}
        least.rows = [r for r in least.rows if r[0] < n]
        extra = least.figures(v, t, fig_ik["ik_tilt_rise_0p3s"], names)
    return {
        "slip_per_wheel_mm": {k_: s * 1e3 for k_, s in fig["slip_per_wheel"].items()},
        "sliding_max_mm": fig["sliding_max"] * 1e3,
        "fall": res.fall,
        **fig_ik,
        **hip_axis_figures(robot, q, J.feet_ref[:n], J.com_ref[:n], yaw, t, posture),
        **extra,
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


class LeastTiltRate:
    """Wraps ``ik.build`` (:class:`~centauro_gait.wholebody.ik.WholeBodyIK`) to record, every
    ``every`` steps, the smallest base roll/pitch rate ‖(ω_x, ω_y)‖ (body frame) that level 1
    allows at that configuration, min ‖ω_xy‖² + 10⁻⁶‖x‖² s.t. A₁x = b₁ and: the joint velocity
    and position limits and the knee clearance (``limits``; not the acceleration bound, which is
    relative to the IK's previous velocity and so only says how far one step can move from it),
    or nothing (``free``, with the joint that turns fastest in that solution). Level 2 could
    only have avoided the commanded rate above ``limits``."""

    def __init__(self, ik, every: int = 10):
        self.ik, self.every, self.k = ik, every, 0
        self.rows: list[tuple] = []
        self._build = ik.build
        ik.build = self

    def __call__(self, q, target):
        out = self._build(q, target)
        if self.k % self.every == 0:
            self.rows.append((self.k, *self._least(q, out)))
        self.k += 1
        return out

    def _least(self, q, out):
        from centauro_gait.wholebody.ik_qp import solve_qp

        ik = self.ik
        A1, b1, _, _, _, _, _, G, h, _ = out
        P = np.diag(np.where(np.isin(np.arange(ik.n), (3, 4)), 1.0, 1e-6))
        g = np.zeros(ik.n)
        kl = ik.p.limit_gain / ik.p.dt
        lo, hi = -ik.v_lim.copy(), ik.v_lim.copy()
        lo[6:] = np.maximum(lo[6:], kl * (ik.q_lo - q[ik.jq]))
        hi[6:] = np.minimum(hi[6:], kl * (ik.q_hi - q[ik.jq]))
        lo = np.minimum(lo, hi)
        xl = solve_qp(P, g, G, h, A1, b1, lo, hi, ik.p.solver)
        m = A1.shape[0]
        xf = np.linalg.solve(np.block([[P, A1.T], [A1, np.zeros((m, m))]]), np.r_[g, b1])[: ik.n]
        limited = np.nan if xl is None else float(np.linalg.norm(xl[3:5]))
        j = 6 + int(np.abs(xf[6:]).argmax())
        return limited, float(np.linalg.norm(xf[3:5])), j, float(xf[j]), float(ik.v_lim[j])

    def figures(self, v: np.ndarray, t: np.ndarray, rise: dict, names) -> dict:
        """The figures at the commanded roll/pitch rate's peak and over the 0.3 s window of the
        largest tilt rise (``rise`` of :func:`ik_figures`); ``v`` (N, nv) the IK's velocities."""
        k, limited, free, j, vj, vlim = np.array(self.rows, dtype=float).T
        k = k.astype(int)
        cmd = np.linalg.norm(v[k][:, 3:5], axis=1)
        i = int(cmd.argmax())
        win = (t[k] >= rise["t"]) & (t[k] <= rise["t"] + 0.3)
        dt = float(t[k[1]] - t[k[0]])
        return {
            "tilt_rate_commanded_max": float(cmd[i]),
            "tilt_rate_commanded_max_t": float(t[k[i]]),
            "least_tilt_rate_there": {
                "velocity_position_limits": float(limited[i]),
                "unbounded": float(free[i]),
                "unbounded_fastest_joint": names[int(self.ik.act[int(j[i])])],
                "unbounded_fastest_joint_speed": float(abs(vj[i])),
                "its_velocity_limit": float(vlim[i]),
            },
            "tilt_rise_window": {
                "commanded_rate_integral_deg": float(np.degrees(cmd[win].sum() * dt)),
                "least_under_limits_integral_deg": float(np.degrees(np.nansum(limited[win]) * dt)),
            },
            "least_tilt_rate_limits_max": float(np.nanmax(limited)),
            "least_tilt_rate_limits_max_t": float(t[k[int(np.nanargmax(limited))]]),
        }


def open_loop_figures(sc, robot) -> dict:
    """``--open-loop``: the IK alone on the open-loop plan of ``sc`` (module doc)."""
    from centauro_gait.physics.closed_loop import closed_loop_ik
    from centauro_gait.walk.runner import run_scenario
    from centauro_gait.wholebody.pipeline import prepare, track

    p = sc.make_params()
    traj = run_scenario(sc, params=p)
    tr = prepare(traj, p, ik_params=closed_loop_ik(), robot=robot)
    least = LeastTiltRate(tr.ik)
    res = track(tr.ik, tr.refs, tr.q0, "hierarchical")
    yaw = tr.refs.yaw if tr.refs.yaw is not None else np.zeros(len(res.t))
    fig = ik_figures(robot, res.q, res.v, res.t)
    names = {robot.model.idx_vs[j]: robot.model.names[j] for j in range(1, robot.model.njoints)}
    return {
        **fig,
        **hip_axis_figures(robot, res.q, res.feet_ref, res.com_ref, yaw, res.t, tr.posture),
        "feet_error_max_mm": float(res.feet_error.max() * 1e3),
        **least.figures(res.v, res.t, fig["ik_tilt_rise_0p3s"], names),
    }


def reach(robot, q: np.ndarray, leg: int) -> np.ndarray:
    """(N,) distance (m) from the hip-pitch joint of ``leg`` (report order) to its ground point."""
    import pinocchio as pin

    from centauro_gait.legs import URDF_LEG

    m = robot.model
    d = m.createData()
    hp = m.getJointId(f"hip_pitch_{URDF_LEG[leg]}")
    out = np.zeros(len(q))
    for i, qi in enumerate(q):
        pin.framesForwardKinematics(m, d, qi)
        out[i] = np.linalg.norm(
            d.oMf[robot.contact_frames[leg]].translation - d.oMi[hp].translation
        )
    return out


def fall_figures(res, robot) -> dict:
    """The ``--report-fall`` figures (module doc)."""
    from centauro_gait.legs import LEG_NAMES

    J = res.joints
    n = len(J.t)
    dt = float(J.t[1] - J.t[0])
    t_relax = float(res.fallbacks[0][0]) if res.fallbacks else float(J.t[-1])
    i_relax = int(round(t_relax / dt))
    st = J.stance[:n]
    td = [(i, j) for i in range(1, i_relax + 1) for j in range(4) if st[i, j] and not st[i - 1, j]]
    i_td, leg = td[-1]
    lift = max(i for i in range(1, i_td) if st[i - 1, leg] and not st[i, leg])
    r = reach(robot, J.q[: i_td + 1], leg)
    acc = np.abs(np.diff(J.v[:, 6:], axis=0)) / dt
    k, jj = np.unravel_index(int(acc.argmax()), acc.shape)
    wacc = np.linalg.norm(np.diff(J.v[:, 3:6], axis=0), axis=1) / dt
    m = robot.model
    lo, hi = m.lowerPositionLimit[7:], m.upperPositionLimit[7:]  # 1-dof joints after the base
    marg = np.minimum(J.q[: i_relax + 1, 7:] - lo, hi - J.q[: i_relax + 1, 7:])
    marg[:, np.isin(np.arange(m.nv - 6) + 6, robot.wheel_v)] = np.inf  # locked at 0
    ki, kj = np.unravel_index(int(marg[lift:].argmin()), marg[lift:].shape)
    from centauro_gait.legs import URDF_LEG

    kq = [m.joints[m.getJointId(f"knee_pitch_{u}")].idx_q for u in URDF_LEG]
    knee = np.abs(J.q[lift : i_relax + 1][:, kq])
    ni, nl = np.unravel_index(int(knee.argmin()), knee.shape)
    r_st = reach(robot, J.q[: i_relax + 1 : 10], nl)
    return {
        "straightest_knee": {
            "leg": LEG_NAMES[nl],
            "rad": float(knee[ni, nl]),
            "t": float(J.t[lift + ni]),
            "at_lift_off_rad": float(knee[0, nl]),
            "reach_m": float(reach(robot, J.q[lift + ni : lift + ni + 1], nl)[0]),
            "reach_max_before_lift_off_m": float(r_st[: lift // 10].max()),
        },
        "fall": res.fall,
        "relaxed_steps": len(res.fallbacks),
        "relaxed_first_t": t_relax,
        "last_touchdown": {
            "leg": LEG_NAMES[leg],
            "t": float(J.t[i_td]),
            "lift_off_t": float(J.t[lift]),
        },
        "reach_at_touchdown_m": float(r[i_td]),
        "reach_max_before_swing_m": float(r[:lift].max()),
        "ik_joint_acc_max": {
            "rad_s2": float(acc[k, jj]),
            "t": float(J.t[k + 1]),
            "joint": J.joint_names[1 + jj],
        },
        "joint_limit_margin_at_lift_off": {
            "rad": float(marg[lift, kj]),
            "joint": J.joint_names[1 + kj],
        },
        "joint_limit_margin_min_after_lift_off": {
            "rad": float(marg[lift + ki, kj]),
            "t": float(J.t[lift + ki]),
            "joint": J.joint_names[1 + kj],
        },
        "ik_base_ang_acc_max": {
            "rad_s2": float(wacc.max()),
            "t": float(J.t[int(wacc.argmax()) + 1]),
        },
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=None, help="JSON (default under docs/data/, module doc)")
    ap.add_argument("--report-fall", action="store_true", help="the report walk to its fall")
    ap.add_argument("--open-loop", action="store_true", help="turn02's IK on the open-loop plan")
    args = ap.parse_args(argv)
    name = "report_fall" if args.report_fall else "turn02"
    name += "_open_loop" if args.open_loop else ""
    args.out = args.out or str(ROOT / "docs" / "data" / f"closed_loop_{name}_mechanism.json")
    sys.path.insert(0, str(ROOT / "src"))
    sys.path.insert(0, str(ROOT / "benchmarks"))
    from bench_closed_loop import turn_scenarios
    from centauro_gait.physics.closed_loop import (
        closed_loop_ik,
        closed_loop_params,
        run_closed_loop,
    )
    from centauro_gait.scenario import load_scenario
    from centauro_gait.wholebody.posture import initial_posture
    from centauro_gait.wholebody.robot import load_robot

    robot = load_robot()
    sc = load_scenario("report") if args.report_fall else turn_scenarios()["turn02"]
    before = _uptime()
    if args.open_loop:
        data = open_loop_figures(sc, robot)
    else:
        least = None
        if not args.report_fall:  # the loop's IK records the least tilt rate (LeastTiltRate)
            import centauro_gait.physics.closed_loop as cl

            base = cl.WholeBodyIK

            class RecordingIK(base):
                def __init__(self, *a, **k):
                    nonlocal least
                    super().__init__(*a, **k)
                    least = LeastTiltRate(self)

            cl.WholeBodyIK = RecordingIK
        try:
            res = run_closed_loop(sc, robot=robot)
        finally:
            if not args.report_fall:
                cl.WholeBodyIK = base
        if args.report_fall:
            data = fall_figures(res, robot)
        else:
            p = sc.make_params()
            ikp = closed_loop_ik(dt=closed_loop_params().timestep)  # the loop's posture
            _, posture, _ = initial_posture(robot, p.stance_length, p.stance_width, p.h, params=ikp)
            data = figures(res, robot, posture, least)
    after = _uptime()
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
