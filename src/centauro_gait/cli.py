"""Command line: ``centauro-gait walk --scenario {report|report-push|PATH.toml} --out DIR``."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

from .exceptions import CentauroGaitError
from .planning.registry import PLANNERS
from .planning.solve.backends import DEFAULT_SOLVER


def _walk(args: argparse.Namespace) -> int:
    from .planning.solve.backends import resolve_solver
    from .scenario import load_scenario
    from .walk.output import write_walk
    from .walk.runner import run_scenario

    resolve_solver(args.solver)
    scenario = load_scenario(args.scenario)
    fast = False if args.naive else None
    traj = run_scenario(
        scenario, solver=args.solver, progress=not args.quiet, planner=args.planner, fast=fast
    )
    out = Path(args.out)
    summ = write_walk(traj, out)
    if not args.no_plots:
        from .walk.plots import plot_walk

        plot_walk(traj.arrays(), traj.params.dt, out, scenario.name)
    if traj.fall is not None:
        print(
            f"centauro-gait: the robot would fall at t = {traj.fall['t']:.2f} s: "
            f"{traj.fall['reason']}",
            file=sys.stderr,
        )
        return 3
    if not args.quiet and summ["figures"]:
        fig = summ["figures"]
        print(
            f"wrote {out}/trajectory.npz and summary.json: {summ['n_variables']} variables, "
            f"{summ['n_inequalities']} inequalities; min ZMP margin: "
            f"{fig['min_zmp_margin_square_hull'] * 1e3:.1f} mm (δp-square hull), "
            f"{fig['min_zmp_margin_point_polygon'] * 1e3:.1f} mm (wheels' point polygon); "
            f"MPC median {fig['mpc_time_median_ms']:.2f} ms"
        )
        for s in fig["tracking"]:
            err = "" if s["rel_error"] is None else f" (error {100 * s['rel_error']:.1f} %)"
            print(
                f"  {s['start']:5.1f}-{s['end']:5.1f} s  v_ref {s['v_ref']}  mean "
                f"[{s['v_mean'][0]:.4f}, {s['v_mean'][1]:.4f}]{err}"
            )
    if getattr(args, "ik", False):
        _run_ik(out, quiet=args.quiet, plots=not args.no_plots)
    return 0


def _run_ik(out: Path, quiet: bool, plots: bool = True) -> None:
    try:
        from .wholebody.animation import animate_run
        from .wholebody.pipeline import run_ik_on_dir
    except ImportError as exc:  # the IK needs the robot extra
        raise CentauroGaitError(
            "the IK needs Pinocchio and example-robot-data "
            f"(pip install 'centauro-gait[robot]'): {exc}"
        ) from exc
    res = run_ik_on_dir(out, progress=not quiet)
    if plots:
        animate_run(out)
    if not quiet:
        s = res.summary()
        print(
            f"wrote {out}/joints.npz and joints.csv: {s['n_steps']} IK steps, CoM error max "
            f"{s['com_err_max'] * 1e3:.3f} mm, feet error max {s['feet_err_max'] * 1e3:.3f} mm, "
            f"step median {s['step_median'] * 1e3:.3f} ms, knee separation min "
            f"{s['knee_min']:.3f} m"
        )


def _ik(args: argparse.Namespace) -> int:
    from .runs.summary import read_params
    from .runs.trajectory import read_trajectory

    out = Path(args.dir)
    read_trajectory(out)  # RunFileError naming the file before the robot is loaded
    read_params(out)
    _run_ik(out, quiet=args.quiet, plots=not args.no_plots)
    return 0


def _simulate(args: argparse.Namespace) -> int:
    from .runs.joints import read_joints

    out = Path(args.dir)
    read_joints(out)  # RunFileError naming the file before MuJoCo is set up
    try:
        from .physics.sim import SimParams, simulate_dir
    except ImportError as exc:  # the simulation needs the robot and sim extras
        raise CentauroGaitError(
            f"the simulation needs Pinocchio and MuJoCo (pip install 'centauro-gait[sim]'): {exc}"
        ) from exc
    params = SimParams(duration=args.duration, controller=args.controller)
    res, fig = simulate_dir(out, params, plots=not args.no_plots, progress=not args.quiet)
    if not args.quiet:
        slip = ", ".join(f"{k} {v * 1e3:.1f}" for k, v in fig["slip_per_wheel"].items())
        slide = ", ".join(f"{k} {v * 1e3:.1f}" for k, v in fig["sliding_per_wheel"].items())
        edge = fig["cop_on_edge_fraction"]
        print(
            f"wrote {out}/sim.npz and sim_summary.json ({args.controller}): "
            f"{fig['duration_simulated']:.2f} s simulated; ground-point slip (mm) {slip}; "
            f"sliding (mm) {slide}; CoM error max {fig['com_err_max'] * 1e3:.1f} mm, "
            f"RMS {fig['com_err_rms'] * 1e3:.1f} mm; tilt off plan max "
            f"{fig['tilt_error_max_deg']:.2f} deg; CoP on a support edge "
            f"{'n/a' if edge is None else f'{100 * edge:.1f} %'}"
        )
    if res.fall is not None:
        print(
            f"centauro-gait: the simulated robot falls at t = {res.fall['t']:.2f} s: "
            f"{res.fall['reason']}",
            file=sys.stderr,
        )
        return 3
    return 0


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="centauro-gait", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    walk = sub.add_parser("walk", help="walk a scenario with the MPC and write results")
    walk.add_argument(
        "--scenario", required=True, help="built-in name (report, report-push) or a TOML file"
    )
    walk.add_argument("--out", required=True, help="output directory")
    walk.add_argument("--solver", default=DEFAULT_SOLVER, help="qpsolvers backend name")
    walk.add_argument(
        "--planner",
        choices=PLANNERS,
        default="joint",
        help="joint: the report's QP (default); fixed: heuristic footholds; nlp: exact NLP",
    )
    walk.add_argument("--no-plots", action="store_true", help="do not write PNG plots")
    walk.add_argument(
        "--naive",
        action="store_true",
        help="reference MPC path: rebuild and cold-solve every QP (default: fast path with daqp)",
    )
    walk.add_argument("--ik", action="store_true", help="also run the whole-body IK (joints.npz)")
    walk.add_argument("--quiet", action="store_true", help="no progress bar or summary")
    walk.set_defaults(func=_walk)
    ik = sub.add_parser("ik", help="run the whole-body IK on an existing walk directory")
    ik.add_argument("dir", help="directory written by 'centauro-gait walk'")
    ik.add_argument("--quiet", action="store_true")
    ik.add_argument("--no-plots", action="store_true", help="no animation or snapshot strip")
    ik.set_defaults(func=_ik)
    sim = sub.add_parser("simulate", help="play joints.npz on CENTAURO in MuJoCo (physics check)")
    sim.add_argument("dir", help="directory with joints.npz ('centauro-gait ik')")
    sim.add_argument("--quiet", action="store_true")
    sim.add_argument("--no-plots", action="store_true", help="no sim_com_zmp.png or sim.gif")
    sim.add_argument("--duration", type=float, default=None, help="simulate only the first S s")
    sim.add_argument(
        "--controller",
        choices=("wbid", "pd"),
        default="wbid",
        help="wbid: whole-body inverse-dynamics balance QP (default); pd: joint PD + "
        "inverse-dynamics feed-forward (open loop on the base)",
    )
    sim.set_defaults(func=_simulate)
    scen = sub.add_parser("scenarios", help="list the built-in scenarios")
    scen.set_defaults(func=_scenarios)
    return parser


def _scenarios(args: argparse.Namespace) -> int:
    from .scenario import BUILTIN

    for name, make in BUILTIN.items():
        s = make()
        print(
            json.dumps(
                {
                    "name": name,
                    "duration": s.duration,
                    "segments": [[x.start, list(x.v)] for x in s.segments],
                    "pushes": [[p.start, p.duration, list(p.force)] for p in s.pushes],
                }
            )
        )
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    from threadpoolctl import threadpool_limits

    try:
        with threadpool_limits(limits=1, user_api="blas"):  # small matrices: see runner.py
            return args.func(args)
    except CentauroGaitError as exc:
        print(f"centauro-gait: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("centauro-gait: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
