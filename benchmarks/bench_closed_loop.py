"""Timing of the closed loop in MuJoCo (issue 19): per control tick and per MPC step.

    python benchmarks/bench_closed_loop.py [--scenario report] [--duration S]
        [--out docs/data/closed_loop.json] [--noise-pos M --noise-vel M/S --delay S]
    python benchmarks/bench_closed_loop.py --md docs/data/closed_loop.json ...
    python benchmarks/bench_closed_loop.py --turn [turn01 turn02 circle] | --turn-cart-table
        [--out docs/data/closed_loop_turn.json]

Runs :func:`centauro_gait.physics.closed_loop.run_closed_loop` once (one process, one BLAS
thread) and prints, from that one run, the median / p99 / max wall time of the IK step, the
balance-controller QP (with its Pinocchio terms), the MuJoCo part (measurement + step) and the
measurement's share of it, issue 19's control tick (IK + balance QP + MuJoCo step, summed per
tick), the whole loop iteration (those, the references, the sensing, the measurement into the
record and the fall check) and the MPC step, the wall-clock to
simulated-time ratio, the walk's outcome (fall, slip, tilt, the mean simulated CoM velocity over
the second half of each segment) and ``uptime`` before and after (the machine is shared). The
same figures go to ``--out`` (JSON), from which docs/sim.md quotes them; ``--md FILE ...``
writes the page's two tables (``docs/data/closed_loop_table.md``, ``closed_loop_timing.md``)
from such files without running anything.

``--turn NAME ...`` (issue 18 item 6, issue 19 item 5) runs the turning walks of
tests/walk/test_turning.py in closed loop instead, one after the other: ``turn01`` / ``turn02``
(a turn in place at 0.1 / 0.2 rad/s, 90° and back), ``circle`` (radius 1 m at 0.1 m/s, 30 s).
Measured on the simulated base and CoM (``sim.npz``'s arrays), not the plan: the fall, the
base height drop, the tilt, the stance-wheel slip, the base yaw's rate (least-squares slope of
the unwrapped yaw of the base quaternion, scipy) over the second half of each constant
command with wz ≠ 0 and its error to the commanded wz, the largest error of the base yaw to
the planned heading (``trajectory.npz`` ``yaw`` interpolated), the mean CoM velocity in the
frame of the simulated base yaw over the same half (forward, lateral), the circle's radius
(algebraic least-squares circle through the simulated CoM over the second half of the circle
command) against |v|/|wz|, and the largest commanded |q̈|. Each run goes into one JSON
(``--out``, default docs/data/closed_loop_turn.json, key ``runs.NAME``, with its own ``uptime``
and command; runs not named keep their entries) and the table of all of them next to it
(closed_loop_turn.md). ``--turn-cart-table`` (no MuJoCo) walks the circle's command on the
MPC's own cart-table model without and with zero-mean velocity kicks after every MPC step (the
closed loop's state errors, crudely) and writes the mean CoM velocity in the planned heading's
frame into the same JSON (``cart_table_circle``).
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


def tilt_off_commanded(res) -> float:
    """Largest angle (deg) between the simulated base z axis and the IK's commanded one (the
    tilt bound of tests/physics/test_closed_loop.py)."""
    from scipy.spatial.transform import Rotation

    n = min(len(res.sim.t), len(res.joints.t))
    z_sim = Rotation.from_quat(res.sim.base_quat[:n]).apply([0.0, 0.0, 1.0])
    z_ik = Rotation.from_quat(res.joints.q[:n, 3:7]).apply([0.0, 0.0, 1.0])
    cos = np.clip(np.sum(z_sim * z_ik, axis=1), -1.0, 1.0)
    return float(np.degrees(np.arccos(cos).max()))


def joint_acc_max(joints) -> float:
    """Largest |q̈| (rad/s²) of the IK's commanded joint velocities (backward differences, the
    figure of tests/physics/test_closed_loop.py against wholebody.ik.JOINT_ACC_BOUND)."""
    acc = np.abs(np.diff(joints.v[:, 6:], axis=0)) / float(joints.t[1] - joints.t[0])
    return float(acc.max())


def _label(d: dict) -> str:
    r = d.get("realism") or {}
    name = f"`{d['scenario']}`"
    if not r:
        return name
    return (
        f"{name}, noise {r['noise_pos'] * 1e3:g} mm / {r['noise_vel'] * 1e2:g} cm/s, "
        f"{r['delay'] * 1e3:g} ms delay"
    )


def _velocities(d: dict) -> str:
    cells = []
    for s in d["segments"]:
        if s["rel_error"] is None:
            continue
        axis = int(np.argmax(np.abs(s["v_ref"])))
        cells.append(f"{s['v_mean'][axis]:.4f} ({s['rel_error']:.1%})")
    return " / ".join(cells)


def outcome_table(runs: list[dict]) -> str:
    """Markdown table of the outcome of each run (docs/data/closed_loop_table.md)."""
    head = (
        "| run | fall | slip FL / FR / RR / RL (mm) | tilt max (°) | tilt off commanded max (°) "
        "| base height drop (mm) | CoM error to plan max (mm) "
        "| walking segments: mean v (m/s) (error) | max \\|q̈\\| (rad/s²) "
        "| relaxed balance QP steps |"
    )
    lines = [head, "|" + "---|" * 10]
    for d in runs:
        fall = "no" if d["fall"] is None else f"at {d['fall']['t']:.2f} s ({d['fall']['reason']})"
        slip = " / ".join(f"{d['slip_per_wheel_mm'][k]:.1f}" for k in ("FL", "FR", "RR", "RL"))
        lines.append(
            f"| {_label(d)} | {fall} | {slip} | {d['tilt_max_deg']:.2f} "
            f"| {d['tilt_off_commanded_max_deg']:.2f} | {d['base_height_drop_mm']:.1f} "
            f"| {d['com_err_to_plan_max_mm']:.1f} | {_velocities(d)} "
            f"| {d['joint_acc_max_rad_s2']:.0f} | {d.get('balance_relaxed_steps', '-')} |"
        )
    return "\n".join(lines) + "\n"


#: The timed parts written to ``timing_ms`` (:meth:`ClosedLoopResult.timing_figures`).
TIMED = ("ik", "wbid", "mujoco", "measure", "control", "tick", "mpc")


def _timing_cell(t: dict | None) -> str:
    """``median / p99`` (ms) of one part; "–" for a file written before the part was timed."""
    return (
        "–" if t is None or t["median_ms"] is None else f"{t['median_ms']:.3f} / {t['p99_ms']:.3f}"
    )


def timing_table(runs: list[dict]) -> str:
    """Markdown table of the timing per part of each run (docs/data/closed_loop_timing.md)."""
    parts = {
        "ik": "IK step (2 QPs)",
        "wbid": "balance QP + Pinocchio terms",
        "mujoco": "MuJoCo measure + step",
        "measure": "of which the measurement into the record",
        "control": "control tick: IK + balance QP + MuJoCo step",
        "tick": "loop iteration (all)",
        "mpc": "MPC step (every 50 ms)",
    }
    head = "| part | " + " | ".join(f"{_label(d)} median / p99 (ms)" for d in runs) + " |"
    lines = [head, "|" + "---|" * (len(runs) + 1)]
    for k, name in parts.items():
        cells = [_timing_cell(d["timing_ms"].get(k)) for d in runs]
        lines.append(f"| {name} | " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_tables(files: list[str]) -> None:
    runs = [json.loads(Path(f).read_text()) for f in files]
    data = ROOT / "docs" / "data"
    (data / "closed_loop_table.md").write_text(outcome_table(runs))
    (data / "closed_loop_timing.md").write_text(timing_table(runs))
    print(f"wrote {data / 'closed_loop_table.md'} and {data / 'closed_loop_timing.md'}")


def joint_acc_argmax(joints) -> dict:
    """Where the largest |q̈| of :func:`joint_acc_max` is: time (s) and joint index (in v[6:])."""
    acc = np.abs(np.diff(joints.v[:, 6:], axis=0)) / float(joints.t[1] - joints.t[0])
    i, j = np.unravel_index(int(np.argmax(acc)), acc.shape)
    top = np.sort(acc.max(axis=1))[::-1]
    return {
        "t": float(joints.t[i + 1]),
        "joint_index": int(j),
        "steps_above_300": int(np.sum(acc.max(axis=1) > 300.0)),
        "p99_of_step_max": float(np.percentile(acc.max(axis=1), 99)),
        "second_largest_step": float(top[1]) if len(top) > 1 else None,
    }


def turn_scenarios():
    """The closed-loop turning walks (the scenarios of tests/walk/test_turning.py)."""
    import math

    from centauro_gait.scenario import Scenario, Segment

    def in_place(name: str, wz: float) -> Scenario:
        t90 = math.pi / 2 / wz
        segs = (
            Segment(0.0, (0.0, 0.0)),
            Segment(2.0, (0.0, 0.0), wz),
            Segment(2.0 + t90, (0.0, 0.0), -wz),
            Segment(2.0 + 2 * t90, (0.0, 0.0)),
        )
        return Scenario(name, round(2 + 2 * t90 + 4, 2), segs, (), {})

    circle = Scenario(
        "circle", 30.0, (Segment(0.0, (0.0, 0.0)), Segment(2.0, (0.1, 0.0), 0.1)), (), {}
    )
    return {"turn01": in_place("turn01", 0.1), "turn02": in_place("turn02", 0.2), "circle": circle}


def base_yaw(quat_xyzw: np.ndarray) -> np.ndarray:
    """Unwrapped yaw (rad) of the base quaternions (x, y, z, w): atan2(R₁₀, R₀₀) (scipy)."""
    from scipy.spatial.transform import Rotation

    R = Rotation.from_quat(quat_xyzw).as_matrix()
    return np.unwrap(np.arctan2(R[:, 1, 0], R[:, 0, 0]))


def fit_circle(xy: np.ndarray) -> tuple[np.ndarray, float]:
    """(centre (2,), radius) of the algebraic least-squares circle through the points (Kåsa)."""
    A = np.column_stack([2 * xy, np.ones(len(xy))])
    b = (xy**2).sum(axis=1)
    (cx, cy, k), *_ = np.linalg.lstsq(A, b, rcond=None)
    return np.array([cx, cy]), float(np.sqrt(k + cx * cx + cy * cy))


def turn_figures(res, sc) -> dict:
    """Turning figures of one closed-loop run (module doc), from the simulated arrays."""
    sim, traj = res.sim, res.trajectory
    yaw = base_yaw(sim.base_quat)
    planned = np.interp(sim.t, traj.t, traj.yaw)
    segs = []
    for s in sc.segments:
        end = next((n.start for n in sc.segments if n.start > s.start), sc.duration)
        if s.wz == 0.0:
            continue
        m = (sim.t >= (s.start + end) / 2) & (sim.t <= end)
        if m.sum() < 2:
            continue
        rate = float(np.polyfit(sim.t[m], yaw[m], 1)[0])
        seg = {"start": s.start, "end": end, "cmd": [*s.v, s.wz], "yaw_rate": rate}
        seg["yaw_rate_rel_error"] = abs(rate - s.wz) / abs(s.wz)
        v = np.gradient(sim.com[m, :2], sim.t[m], axis=0)  # world, then heading frame (base yaw)
        c, sn = np.cos(yaw[m]), np.sin(yaw[m])
        fwd, lat = c * v[:, 0] + sn * v[:, 1], -sn * v[:, 0] + c * v[:, 1]
        seg["v_heading_mean"] = [float(fwd.mean()), float(lat.mean())]
        if np.any(s.v):
            centre, radius = fit_circle(sim.com[m, :2])
            r_cmd = float(np.hypot(*s.v) / abs(s.wz))
            seg.update(
                radius=radius, radius_cmd=r_cmd, radius_rel_error=abs(radius - r_cmd) / r_cmd
            )
            seg["centre"] = centre.tolist()
        segs.append(seg)
    return {
        "yaw_end_planned": float(traj.yaw[-1]),
        "yaw_end_sim": float(yaw[-1] - yaw[0]),
        "yaw_err_to_plan_max_rad": float(np.abs(yaw - yaw[0] - planned).max()),
        "turning_segments": segs,
    }


def turn_table(runs: dict) -> str:
    """Markdown table of the turning runs (docs/data/closed_loop_turn.md)."""
    head = (
        "| run | fall | base height drop (mm) | tilt max (°) | slip max (mm) "
        "| yaw rate, 2nd half of each turn (rad/s) (error) | radius (m) (error) "
        "| base yaw to plan max (rad) | max \\|q̈\\| (rad/s²) |"
    )
    lines = [head, "|" + "---|" * 9]
    for name, d in runs.items():
        fall = "no" if d["fall"] is None else f"at {d['fall']['t']:.2f} s ({d['fall']['reason']})"
        rates = " / ".join(
            f"{s['yaw_rate']:.4f} ({s['yaw_rate_rel_error']:.1%})" for s in d["turning_segments"]
        )
        radii = " / ".join(
            f"{s['radius']:.3f} ({s['radius_rel_error']:.1%})"
            for s in d["turning_segments"]
            if "radius" in s
        )
        lines.append(
            f"| `{name}` | {fall} | {d['base_height_drop_mm']:.1f} | {d['tilt_max_deg']:.2f} "
            f"| {max(d['slip_per_wheel_mm'].values()):.1f} | {rates} | {radii or '-'} "
            f"| {d['yaw_err_to_plan_max_rad']:.4f} | {d['joint_acc_max_rad_s2']:.0f} |"
        )
    return "\n".join(lines) + "\n"


def cart_table_circle(kick: float, seeds: int) -> dict:
    """The circle's command walked by the MPC on its own cart-table model (no MuJoCo), with
    zero-mean Gaussian kicks of ``kick`` m/s (1σ, per axis) on the CoM velocity after every MPC
    step (seed 0..seeds-1; kick 0: one run): the mean CoM velocity in the planned heading's frame
    over the second half, for telling the planner's answer to state errors from the physics."""
    sys.path.insert(0, str(ROOT / "src"))
    from centauro_gait.planning.cart_table import discretize
    from centauro_gait.planning.mpc import WalkingMPC
    from centauro_gait.planning.params import Params

    p = Params()
    A, B = discretize(p.dt)
    sc = turn_scenarios()["circle"]
    out = []
    for seed in range(seeds if kick > 0 else 1):
        mpc, x, rng = WalkingMPC(p), np.zeros(6), np.random.default_rng(seed)
        rows = []
        for k in range(int(round(sc.duration / p.dt))):
            t = k * p.dt
            psi = mpc.heading.psi
            plan = mpc.step(x, sc.command(t))
            rows.append((t, x[2], x[3], psi))
            x = A @ x + B @ plan.jerk[0]
            x[2:4] += rng.normal(0.0, kick, 2) if kick > 0 else 0.0
        t, vx, vy, psi = np.array(rows).T
        m = t >= (sc.segments[1].start + sc.duration) / 2
        c, sn = np.cos(psi[m]), np.sin(psi[m])
        fwd, lat = c * vx[m] + sn * vy[m], -sn * vx[m] + c * vy[m]
        out.append({"seed": seed, "v_heading_mean": [float(fwd.mean()), float(lat.mean())]})
    lat = [e["v_heading_mean"][1] for e in out]
    return {"kick_m_s": kick, "runs": out, "lateral_min": min(lat), "lateral_max": max(lat)}


def run_cart_table(out: str, argv) -> int:
    """``--turn-cart-table``: :func:`cart_table_circle` without and with kicks of 1 and 2 cm/s,
    into the ``cart_table_circle`` entry of the turning JSON."""
    res = [cart_table_circle(0.0, 1), cart_table_circle(0.01, 6), cart_table_circle(0.02, 6)]
    for r in res:
        lat = [e["v_heading_mean"][1] for e in r["runs"]]
        print(f"kick {r['kick_m_s']} m/s: lateral (heading frame) {np.round(lat, 4).tolist()}")
    print(f"uptime: {_uptime()}")
    path = Path(out)
    data = json.loads(path.read_text()) if path.exists() else {"runs": {}}
    data["cart_table_circle"] = {
        "cases": res,
        "command": "python benchmarks/bench_closed_loop.py " + " ".join(argv or sys.argv[1:]),
    }
    path.write_text(json.dumps(data, indent=2) + "\n")
    print(f"wrote {out}")
    return 0


def run_turns(names: list[str], out: str, argv) -> int:
    """The ``--turn`` runs of the module doc: one JSON and one table for all of them."""
    sys.path.insert(0, str(ROOT / "src"))
    from centauro_gait.physics.closed_loop import run_closed_loop
    from centauro_gait.physics.evaluation import sim_figures

    all_sc = turn_scenarios()
    unknown = [n for n in names if n not in all_sc]
    if unknown:
        print(f"--turn: unknown {unknown}, allowed {sorted(all_sc)}", file=sys.stderr)
        return 2
    runs = {}
    for name in names:
        sc = all_sc[name]
        before = _uptime()
        res = run_closed_loop(sc)
        after = _uptime()
        fig = sim_figures(res.sim)
        tf = res.timing_figures()
        d = {
            "duration": sc.duration,
            "segments": [[s.start, [*s.v, s.wz]] for s in sc.segments],
            "fall": res.fall,
            "base_height_drop_mm": float(res.sim.base_pos[0, 2] - res.sim.base_pos[:, 2].min())
            * 1e3,
            "tilt_max_deg": fig["tilt_max_deg"],
            "tilt_off_commanded_max_deg": tilt_off_commanded(res),
            "slip_per_wheel_mm": {k: v * 1e3 for k, v in fig["slip_per_wheel"].items()},
            "slip_max_mm": max(fig["slip_per_wheel"].values()) * 1e3,
            "sliding_max_mm": fig["sliding_max"] * 1e3,
            "joint_acc_max_rad_s2": joint_acc_max(res.joints),
            "joint_acc_argmax": joint_acc_argmax(res.joints),
            **turn_figures(res, sc),
            "timing_ms": {k: tf[k] for k in ("tick", "mpc")},
            "wall_per_simulated": tf["wall_per_simulated"],
            "uptime_before": before,
            "uptime_after": after,
        }
        runs[name] = d
        print(
            f"{name}: fall {d['fall']}; drop {d['base_height_drop_mm']:.1f} mm; tilt "
            f"{d['tilt_max_deg']:.2f} deg; slip (mm) {d['slip_per_wheel_mm']}"
        )
        for s in d["turning_segments"]:
            print(f"  {s}")
        print(
            f"  yaw to plan max {d['yaw_err_to_plan_max_rad']:.4f} rad; max |q̈| "
            f"{d['joint_acc_max_rad_s2']:.0f} rad/s²; wall/sim {d['wall_per_simulated']:.2f}; "
            f"uptime after: {after}"
        )
        d["python"] = platform.python_version()
        d["command"] = "python benchmarks/bench_closed_loop.py " + " ".join(argv or sys.argv[1:])
    path = Path(out)
    data = json.loads(path.read_text()) if path.exists() else {"runs": {}}
    data["runs"].update(runs)  # the runs not named keep the figures of their own command
    path.write_text(json.dumps(data, indent=2) + "\n")
    table = path.with_suffix(".md")
    table.write_text(turn_table(data["runs"]))
    print(f"wrote {out} and {table}")
    return 0


def measured_com_error(res) -> dict:
    """The planar CoM the MPC planned from (``trajectory.npz`` ``com``, the loop's measurement
    or estimate) against MuJoCo's at the same instants: median and max (mm)."""
    traj, S = res.trajectory, res.sim
    idx = np.clip(np.round((traj.t - S.t[0]) / (S.t[1] - S.t[0])).astype(int), 0, S.n - 1)
    err = np.linalg.norm(traj.com[:, :2] - S.com[idx, :2], axis=1) * 1e3
    return {"median": float(np.median(err)), "max": float(err.max())}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--md",
        nargs="+",
        metavar="JSON",
        help="no run: write docs/data/closed_loop_table.md and closed_loop_timing.md from these "
        "files (written by earlier runs)",
    )
    ap.add_argument("--scenario", default="report")
    ap.add_argument("--duration", type=float, default=None, help="only the first S s")
    ap.add_argument(
        "--out",
        default=None,
        help="JSON (default docs/data/closed_loop.json, with --turn closed_loop_turn.json)",
    )
    ap.add_argument(
        "--turn-cart-table",
        action="store_true",
        help="no MuJoCo: the circle on the MPC's cart-table model with velocity kicks "
        "(cart_table_circle of the turning JSON)",
    )
    ap.add_argument(
        "--turn",
        nargs="*",
        metavar="NAME",
        default=None,
        help="the closed-loop turning walks (module doc; none named: all)",
    )
    ap.add_argument("--noise-pos", type=float, default=0.0, help="CoM position noise (m, 1σ)")
    ap.add_argument("--noise-vel", type=float, default=0.0, help="CoM velocity noise (m/s, 1σ)")
    ap.add_argument("--delay", type=float, default=0.0, help="measurement delay (s)")
    ap.add_argument(
        "--estimator",
        choices=("exact", "legs"),
        default="exact",
        help="the state the loop gets: MuJoCo's, or leg odometry's (SimParams.estimator)",
    )
    ap.add_argument(
        "--planner-feedback",
        choices=("state", "measured"),
        default="state",
        help="what the MPC gets: the CoM state, or also the measured time, contacts and "
        "footholds (SimParams.planner_feedback)",
    )
    args = ap.parse_args(argv)
    if args.md:
        write_tables(args.md)
        return 0
    data_dir = ROOT / "docs" / "data"
    if args.turn_cart_table:
        return run_cart_table(args.out or str(data_dir / "closed_loop_turn.json"), argv)
    if args.turn is not None:
        names = args.turn or ["turn01", "turn02", "circle"]
        return run_turns(names, args.out or str(data_dir / "closed_loop_turn.json"), argv)
    args.out = args.out or str(data_dir / "closed_loop.json")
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
    if args.estimator != "exact":
        extra["estimator"] = args.estimator
    if args.planner_feedback != "state":
        extra["planner_feedback"] = args.planner_feedback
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
        "timing_ms": {k: tf[k] for k in TIMED},
        "wall_s": tf["wall_s"],
        "simulated_s": tf["simulated_s"],
        "wall_per_simulated": tf["wall_per_simulated"],
        "fall": res.fall,
        "balance_relaxed_steps": len(res.fallbacks),
        "balance_relaxed_first_t": [float(t) for t, _ in res.fallbacks[:20]],
        "slip_per_wheel_mm": {k: v * 1e3 for k, v in fig["slip_per_wheel"].items()},
        "sliding_max_mm": fig["sliding_max"] * 1e3,
        "tilt_max_deg": fig["tilt_max_deg"],
        "base_height_drop_mm": float(res.sim.base_pos[0, 2] - res.sim.base_pos[:, 2].min()) * 1e3,
        "com_err_to_plan_max_mm": fig["com_err_max"] * 1e3,
        "tilt_off_commanded_max_deg": tilt_off_commanded(res),
        "joint_acc_max_rad_s2": joint_acc_max(res.joints),
        "joint_acc_argmax": joint_acc_argmax(res.joints),
        "segments": segment_velocities(res.sim, sc),
        "measured_com_err_mm": measured_com_error(res),
        "uptime_before": before,
        "uptime_after": after,
        "python": platform.python_version(),
        "command": "python benchmarks/bench_closed_loop.py " + " ".join(argv or sys.argv[1:]),
    }
    print(f"uptime before: {before}")
    for k in TIMED:
        t = tf[k]
        print(
            f"{k:7s} median {t['median_ms']:.3f} ms  p99 {t['p99_ms']:.3f} ms  "
            f"max {t['max_ms']:.2f} ms"
        )
    print(
        f"wall / simulated time: {tf['wall_per_simulated']:.2f} "
        f"({tf['wall_s']:.1f} s / {tf['simulated_s']:.1f} s)"
    )
    print(f"relaxed balance QP steps: {len(res.fallbacks)}")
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
