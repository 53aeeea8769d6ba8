"""Command line of centauro_gait (``centauro-gait --help``; docs/files.md for the files)."""

# Over the ~450-line guide (~475 lines): the parser, the exit statuses and the thin entry
# point of each command (walk, ik, simulate, scenarios), which share the output-directory
# checks and the exit mapping of main(); the commands' work lives in their packages (walk/,
# wholebody/, physics/, studies/, viewer/), their printing in cli_output.py.

from __future__ import annotations

import argparse
import os
import signal
import sys
import warnings
from pathlib import Path

from . import cli_output as _out
from .exceptions import (
    CentauroGaitError,
    IKSolverError,
    InfeasibleQPError,
    ParameterError,
    WbidError,
)

#: The top-level help's description (plain text: argparse shows it as written).
DESCRIPTION = """Walk CENTAURO with the linear MPC of D2.6 and check the walk:

  centauro-gait walk --scenario report --out results/report --ik   plan a walk (+ joints)
  centauro-gait simulate results/report                             MuJoCo physics check
  centauro-gait view results/report                                 3-D viewer in the browser
  centauro-gait scenarios                                           built-in and example walks"""

#: Exit statuses of every command (``--help`` and docs/files.md).
EXIT_OK, EXIT_USER, EXIT_FALL, EXIT_SOLVER, EXIT_INTERRUPTED = 0, 2, 3, 4, 130

EXIT_CODES = """exit status:
  0    done
  1    sweep: some tasks lost (a worker died too often); --resume runs them
  2    user mistake: bad option, scenario, parameter or run file (one line naming it), a
       directory another centauro-gait is writing (DIR/.lock)
  3    fall: the walk (or the simulated robot) would fall; the files hold the motion up to it
  4    solver failure: a QP without solution; the files hold the walk up to it
  130  interrupted (SIGINT)"""


def _check_out(value: str, create: bool = True) -> Path:
    """The ``--out`` directory (created with ``create``); ParameterError unless it is, or its
    nearest existing parent is, a writable directory (checked before anything is created)."""
    if not value.strip():
        raise ParameterError("--out must name a directory, got an empty string")
    out = Path(value)
    base = next(p for p in (out, *out.parents) if p.exists())
    if not base.is_dir():
        what = "is a file, not a directory" if base == out else "cannot create the directory"
        raise ParameterError(f"--out {out}: {what}" + ("" if base == out else ": Not a directory"))
    if not os.access(base, os.W_OK | os.X_OK):
        what = "the directory is not writable" if base == out else "cannot create the directory"
        raise ParameterError(f"--out {out}: {what}")
    if create:
        try:
            out.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            msg = f"--out {out}: cannot create the directory: {exc.strerror}"
            raise ParameterError(msg) from None
    return out


def _run_dir(value: str) -> Path:
    """An existing run directory given to ``ik`` / ``simulate``."""
    out = Path(value)
    if not value.strip() or not out.is_dir():
        raise ParameterError(f"DIR {value!r} must be an existing run directory")
    return out


def _set_aside(out: Path, stage: str) -> None:
    """Move the previous run's files of ``stage`` and after into ``out/.previous/``, said."""
    from .runs.manifest import PREVIOUS_DIR, set_aside

    moved = set_aside(out, stage)
    if moved:
        _out.say(
            f"moved the previous run's {', '.join(moved)} from {out} into {out / PREVIOUS_DIR}/"
        )


def _walk(args: argparse.Namespace) -> int:
    from .planning.solve.backends import resolve_solver
    from .runs.manifest import WALK_FILES, add_files, read_manifest, run_lock
    from .scenario import load_scenario

    _check_out(args.out, create=False)  # before any work; nothing created for a bad input
    resolve_solver(args.solver)
    scenario = load_scenario(args.scenario)
    out = _check_out(args.out)
    with run_lock(out):
        from .walk.output import write_walk
        from .walk.runner import run_scenario

        if args.physics:
            return _walk_physics(args, out, scenario)
        fast = False if args.naive else None
        traj = run_scenario(  # refuses a walk beyond the budget (walk.budget) unless --force
            scenario,
            solver=args.solver,
            progress=not args.quiet,
            planner=args.planner,
            fast=fast,
            force=args.force,
        )
        _set_aside(out, "walk")
        summ = write_walk(traj, out)
        run = read_manifest(out)
        if not args.no_plots and traj.n_knots:
            from .plots.walk import plot_walk

            paths = plot_walk(out)
            assert {p.name for p in paths} <= set(WALK_FILES)
            add_files(out, run.id, [p.name for p in paths])
        if traj.fall is not None:
            _out.print_verdict(summ["verdict"], args.quiet)
            return _stopped(traj.fall, out)
        if not args.quiet and summ["figures"]:
            _out.print_walk(out, summ)
        if getattr(args, "ik", False):
            _run_ik(out, args.quiet, plots=not args.no_plots, csv=args.csv, gif=not args.no_gif)
        _out.print_verdict(summ["verdict"], args.quiet)
    return EXIT_OK


def _walk_physics(args: argparse.Namespace, out: Path, scenario) -> int:
    """``walk --physics``: the closed loop in MuJoCo (MPC + IK + balance controller), the
    files of walk, ik and simulate in one run; the exit status (3: the robot fell)."""
    from .runs.manifest import WALK_FILES, add_files, read_manifest

    try:
        from .physics.sim import walk_physics
    except ImportError as exc:  # the closed loop needs the robot and sim extras
        raise CentauroGaitError(
            f"--physics needs Pinocchio and MuJoCo (pip install 'centauro-gait[sim]'): {exc}"
        ) from exc
    if args.naive:
        raise ParameterError("--physics runs the default MPC path; drop --naive")
    _set_aside(out, "walk")
    res, summ, fig = walk_physics(
        scenario, out, planner=args.planner, solver=args.solver, progress=not args.quiet
    )
    traj = res.trajectory
    run_id = read_manifest(out).id
    if args.csv:
        _write_csv(out, run_id)
    if not args.no_plots and traj.n_knots:
        from .plots.robot import animate_run
        from .plots.sim import plot_sim
        from .plots.walk import plot_walk

        paths = plot_walk(out)
        assert {p.name for p in paths} <= set(WALK_FILES)
        if res.sim.n > 1:  # walk.gif, snapshots.png of joints.npz; the sim's pictures
            paths += list(animate_run(out, gif=not args.no_gif).values())
            paths += [v for k, v in plot_sim(out, gif=not args.no_gif).items() if k != "gif_how"]
        add_files(out, run_id, [p.name for p in paths])
    verdict = _judge(out, fig)
    if res.fall is not None:
        _out.print_verdict(verdict, args.quiet)
        return _stopped(res.fall, out)
    if not args.quiet:
        _out.print_walk(out, summ)
        _out.print_sim(out, "closed loop", fig)
        _out.print_timing(fig["closed_loop"]["timing"])
    _out.print_verdict(verdict, args.quiet)
    return EXIT_OK


def _judge(out: Path, sim_figures: dict) -> dict:
    """The verdict of the walk of ``out`` and its simulation, written into summary.json."""
    from .runs.summary import read_summary, write_verdict
    from .runs.verdict import verdict

    v = verdict(read_summary(out).to_dict(), sim_figures)
    write_verdict(out, v)
    return v


def _write_csv(out: Path, run_id: str) -> None:
    """``--csv``: joints.csv of ``out/joints.npz``, added to the run's manifest."""
    from .runs.joints import CSV_NAME, read_joints, write_csv
    from .runs.manifest import add_files

    write_csv(out, read_joints(out))
    add_files(out, run_id, [CSV_NAME])


def _stopped(fall: dict, out: Path) -> int:
    """Say why the walk stopped early (files: the partial walk, flagged); its exit status."""
    solver = fall.get("kind", "fall") == "solver"
    what = "the MPC found no plan" if solver else "the robot would fall"
    _out.say(
        f"{what} at t = {fall['t']:.2f} s: {fall['reason']} "
        f"({out}: the walk up to there, 'fall' in summary.json)"
    )
    return EXIT_SOLVER if solver else EXIT_FALL


def _run_ik(
    out: Path, quiet: bool, plots: bool = True, csv: bool = False, gif: bool = True
) -> None:
    from .runs.manifest import IK_FILES, add_files

    try:
        from .plots.robot import animate_run
        from .wholebody.pipeline import run_ik_on_dir
    except ImportError as exc:  # the IK needs the robot extra
        raise CentauroGaitError(
            "the IK needs Pinocchio and example-robot-data "
            f"(pip install 'centauro-gait[robot]'): {exc}"
        ) from exc
    res = run_ik_on_dir(out, progress=not quiet)
    if csv:
        _write_csv(out, res.run_id)
    if plots:
        written = animate_run(out, gif=gif)
        assert {p.name for p in written.values()} <= set(IK_FILES)
        add_files(out, res.run_id, [p.name for p in written.values()])
    if not quiet:
        s = res.summary()
        files = "joints.npz and joints.csv" if csv else "joints.npz"
        print(
            f"wrote {out}/{files}: {s['n_steps']} IK steps, CoM error max "
            f"{s['com_err_max'] * 1e3:.3f} mm, feet error max {s['feet_err_max'] * 1e3:.3f} mm, "
            f"step median {s['step_median'] * 1e3:.3f} ms, knee separation min "
            f"{s['knee_min']:.3f} m"
        )


def _ik(args: argparse.Namespace) -> int:
    from .runs.manifest import check_files, run_lock
    from .runs.summary import read_params
    from .runs.trajectory import FILE_NAME, read_trajectory

    out = _run_dir(args.dir)
    with run_lock(out):
        read_trajectory(out)  # RunFileError naming the file before the robot is loaded
        read_params(out)
        check_files(out, [FILE_NAME])
        _set_aside(out, "ik")
        _run_ik(out, args.quiet, plots=not args.no_plots, csv=args.csv, gif=not args.no_gif)
    return EXIT_OK


def _simulate(args: argparse.Namespace) -> int:
    from .runs import joints as joints_file
    from .runs import trajectory as trajectory_file
    from .runs.manifest import check_files, run_lock

    out = _run_dir(args.dir)
    with run_lock(out):
        # RunFileError naming the file before MuJoCo is set up
        joints = joints_file.read_joints(out)
        names = [joints_file.FILE_NAME]
        if trajectory_file.trajectory_path(out).is_file():
            names.append(trajectory_file.FILE_NAME)
        check_files(out, names, derived={joints_file.FILE_NAME: joints.run_id})
        try:
            from .physics.sim import SimParams, simulate_dir
        except ImportError as exc:  # the simulation needs the robot and sim extras
            raise CentauroGaitError(
                "the simulation needs Pinocchio and MuJoCo (pip install 'centauro-gait[sim]'): "
                f"{exc}"
            ) from exc
        params = SimParams(duration=args.duration, controller=args.controller)
        _set_aside(out, "simulate")
        res, fig = simulate_dir(out, params, progress=not args.quiet)
        if not args.no_plots:
            from .plots.sim import plot_sim
            from .runs.manifest import add_files

            pics = plot_sim(out, gif=not args.no_gif)
            how = pics.pop("gif_how", None)
            add_files(out, joints.run_id, [p.name for p in pics.values()])
            if how and not args.quiet:
                print(f"sim.gif drawn by {how}")
        verdict = _judge(out, fig)
    _out.print_sim(out, args.controller, fig, args.quiet)
    _out.print_verdict(verdict, args.quiet)
    if res.fall is not None:
        _out.say(f"the simulated robot falls at t = {res.fall['t']:.2f} s: {res.fall['reason']}")
        return EXIT_FALL
    return EXIT_OK


QUIET_HELP = "print only errors: no progress bar, summary or verdict"


def _add_output_options(p, csv: bool = True) -> None:
    """``--csv`` (joints.csv, on request only) and ``--no-gif`` of walk / ik / simulate."""
    if csv:
        p.add_argument(
            "--csv",
            action="store_true",
            help="also write joints.csv (t and q as text, for other tools; ~0.5 kB per 1 ms)",
        )
    p.add_argument("--no-gif", action="store_true", help="the PNG figures without the GIFs")


def _add_walk_parser(sub, fmt) -> None:
    """The ``walk`` command and its options."""
    from .planning.registry import PLANNERS
    from .planning.solve.backends import DEFAULT_SOLVER, available_solvers

    walk = sub.add_parser(
        "walk",
        help="walk a scenario with the MPC and write results",
        epilog=EXIT_CODES,
        formatter_class=fmt,
    )
    walk.add_argument(
        "--scenario", required=True, help="built-in name (report, report-push) or a TOML file"
    )
    walk.add_argument(
        "--out",
        required=True,
        help="output directory (created; the previous run's files are moved into DIR/.previous)",
    )
    solvers = sorted({*available_solvers(), DEFAULT_SOLVER})
    walk.add_argument(
        "--solver",
        default=DEFAULT_SOLVER,
        choices=solvers,
        metavar="SOLVER",
        help=f"QP solver, one of the installed: {', '.join(solvers)} (default: {DEFAULT_SOLVER})",
    )
    walk.add_argument(
        "--planner",
        choices=PLANNERS,
        default="joint",
        help="joint: the report's QP (default); fixed: heuristic footholds; nlp: exact NLP",
    )
    walk.add_argument("--no-plots", action="store_true", help="no PNG plots or GIFs")
    walk.add_argument(
        "--naive",
        action="store_true",
        help="reference MPC path: rebuild and cold-solve every QP (default: fast path with daqp)",
    )
    walk.add_argument("--ik", action="store_true", help="also run the whole-body IK (joints.npz)")
    _add_output_options(walk)
    walk.add_argument(
        "--physics",
        action="store_true",
        help="closed loop in MuJoCo: the MPC re-plans every dt from the simulated robot's "
        "measured CoM, the IK and the balance controller run at 1 kHz; writes the walk, "
        "joints and sim files (pushes act in the physics only, unknown to the controllers; "
        "extra: sim)",
    )
    walk.add_argument("--quiet", action="store_true", help=QUIET_HELP)
    walk.add_argument(
        "--force",
        action="store_true",
        help="walk even beyond the memory / time budget (centauro_gait.walk.budget)",
    )
    walk.set_defaults(func=_walk)


def build_parser() -> argparse.ArgumentParser:
    from . import __version__

    fmt = argparse.RawDescriptionHelpFormatter
    parser = _out.Parser(
        prog="centauro-gait", description=DESCRIPTION, epilog=EXIT_CODES, formatter_class=fmt
    )
    parser.add_argument("--version", action="version", version=f"centauro-gait {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")
    _add_walk_parser(sub, fmt)
    ik = sub.add_parser(
        "ik",
        help="run the whole-body IK on an existing walk directory",
        epilog=EXIT_CODES,
        formatter_class=fmt,
    )
    ik.add_argument("dir", help="directory written by 'centauro-gait walk'")
    ik.add_argument("--quiet", action="store_true", help=QUIET_HELP)
    ik.add_argument("--no-plots", action="store_true", help="no animation or snapshot strip")
    _add_output_options(ik)
    ik.set_defaults(func=_ik)
    sim = sub.add_parser(
        "simulate",
        help="play joints.npz on CENTAURO in MuJoCo (physics check)",
        epilog=EXIT_CODES,
        formatter_class=fmt,
    )
    sim.add_argument("dir", help="directory with joints.npz ('centauro-gait ik')")
    sim.add_argument("--quiet", action="store_true", help=QUIET_HELP)
    sim.add_argument("--no-plots", action="store_true", help="no sim_com_zmp.png or sim.gif")
    _add_output_options(sim, csv=False)
    sim.add_argument("--duration", type=float, default=None, help="simulate only the first S s")
    sim.add_argument(
        "--controller",
        choices=("wbid", "pd"),
        default="wbid",
        help="wbid: whole-body inverse-dynamics balance QP (default); pd: joint PD + "
        "inverse-dynamics feed-forward (open loop on the base)",
    )
    sim.set_defaults(func=_simulate)
    scen = sub.add_parser(
        "scenarios",
        help="list the built-in and example scenarios, or print one as TOML (--toml NAME)",
    )
    scen.add_argument(
        "--toml",
        metavar="NAME",
        help="print scenario NAME (a name of the list, or a TOML file) as an editable TOML "
        "file: centauro-gait scenarios --toml report > my.toml",
    )
    scen.set_defaults(func=_scenarios)
    from .studies.command import add_parser as add_sweep_parser
    from .viewer.command import add_parser as add_view_parser

    add_view_parser(sub, epilog=EXIT_CODES, formatter_class=fmt)
    add_sweep_parser(sub)
    return parser


def _scenarios(args: argparse.Namespace) -> int:
    return _out.print_scenarios(args.toml)


#: Set by the command line's SIGINT handler (:func:`_on_sigint`).
_interrupted = False


def _on_sigint(signum, frame) -> None:  # noqa: ARG001 - signal handler signature
    """SIGINT of the command line: KeyboardInterrupt, remembered. A KeyboardInterrupt raised
    inside a library can come out as another exception (seen once: a TypeError out of
    ``np.unique``, a traceback and exit 1 instead of 130); :func:`main` then still reports
    the interrupt."""
    global _interrupted
    _interrupted = True
    raise KeyboardInterrupt


def main(argv: list[str] | None = None) -> int:
    """Run the command of ``argv``; return the exit status (:data:`EXIT_CODES`)."""
    try:
        return _main(argv)
    except Exception:
        if _interrupted:  # the interrupt, turned into another error on its way up
            _out.say("interrupted")
            return EXIT_INTERRUPTED
        raise


def _main(argv: list[str] | None) -> int:
    try:
        if getattr(signal.getsignal(signal.SIGINT), "centauro_startup", False):
            signal.signal(signal.SIGINT, _on_sigint)  # start-up is over
        args = build_parser().parse_args(argv)
        from threadpoolctl import threadpool_limits

        with threadpool_limits(limits=1, user_api="blas"):  # small matrices: see runner.py
            with warnings.catch_warnings():
                warnings.showwarning = _out.show_warning
                return args.func(args)
    except (InfeasibleQPError, WbidError, IKSolverError) as exc:  # a solver failure
        _out.say(f"solver failure: {exc}")
        return EXIT_SOLVER
    except CentauroGaitError as exc:
        _out.say(f"error: {exc}")
        return EXIT_USER
    except KeyboardInterrupt:
        _out.say("interrupted")
        return EXIT_INTERRUPTED


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
