"""What the commands print: the walk's and the simulation's figures, the verdict, and the
``scenarios`` table of the built-in and example scenarios (``--toml NAME``: one of them as an
editable scenario file, :func:`centauro_gait.scenario.scenario_toml`).
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path


def print_walk(out: Path, summ: dict) -> None:
    """The walk's QP size, ZMP margins, MPC time and tracking per segment."""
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
    missed = [(k, w) for k, w in enumerate(summ.get("waypoints", []), 1) if w["reached_at"] is None]
    for k, w in missed:
        near = "" if w["closest"] is None else f", closest {w['closest']:.3f} m"
        print(
            f"  waypoint {k} of {len(summ['waypoints'])} at ({w['x']:.2f}, {w['y']:.2f}) m "
            f"not reached by the end of the walk ({summ['duration']:g} s{near})"
        )


def print_sim(out: Path, controller: str, fig: dict, quiet: bool = False) -> None:
    """The simulation's figures (slip, sliding, CoM error, tilt, CoP on an edge)."""
    if not quiet:
        slip = ", ".join(f"{k} {v * 1e3:.1f}" for k, v in fig["slip_per_wheel"].items())
        slide = ", ".join(f"{k} {v * 1e3:.1f}" for k, v in fig["sliding_per_wheel"].items())
        edge = fig["cop_on_edge_fraction"]
        print(
            f"wrote {out}/sim.npz and sim_summary.json ({controller}): "
            f"{fig['duration_simulated']:.2f} s simulated; ground-point slip (mm) {slip}; "
            f"sliding (mm) {slide}; CoM error max {fig['com_err_max'] * 1e3:.1f} mm, "
            f"RMS {fig['com_err_rms'] * 1e3:.1f} mm; tilt off plan max "
            f"{fig['tilt_error_max_deg']:.2f} deg; CoP on a support edge "
            f"{'n/a' if edge is None else f'{100 * edge:.1f} %'}"
        )


def print_timing(tf: dict) -> None:
    """The closed loop's timing (``walk --physics``)."""
    c, it = tf["control"], tf["tick"]
    print(
        f"  control tick (IK + balance QP + MuJoCo step) median {c['median_ms']:.2f} ms "
        f"(p99 {c['p99_ms']:.2f}); loop iteration median {it['median_ms']:.2f} ms (p99 "
        f"{it['p99_ms']:.2f}); MPC step median {tf['mpc']['median_ms']:.2f} ms; "
        f"wall / simulated time {tf['wall_per_simulated']:.2f}"
    )


def print_verdict(verdict: dict, quiet: bool) -> None:
    """The verdict (runs.verdict) on stdout, unless ``quiet``."""
    if not quiet:
        from .runs.verdict import format_verdict

        print(format_verdict(verdict))


#: Where ``scenarios`` looks for example scenario files: the source checkout this package is
#: installed from in place (``pip install -e``), else the current directory's (a checkout the
#: user runs from; a plain ``pip install`` does not ship examples/).
EXAMPLES_SUBDIR = Path("examples") / "scenarios"


def examples_dir() -> Path | None:
    """The first existing examples/scenarios folder of :data:`EXAMPLES_SUBDIR`'s doc, or None."""
    for root in (Path(__file__).resolve().parents[2], Path.cwd()):
        if (root / EXAMPLES_SUBDIR).is_dir():
            return root / EXAMPLES_SUBDIR
    return None


def _catalogue() -> dict[str, str]:
    """Name → what ``load_scenario`` takes: the built-ins, then the example files by stem."""
    from .scenario import BUILTIN

    ex = examples_dir()
    files = sorted(ex.glob("*.toml")) if ex is not None else []
    return {**{n: n for n in BUILTIN}, **{p.stem: str(p) for p in files if p.stem not in BUILTIN}}


def _describe(sc) -> tuple[str, str, str]:
    """(commands, pushes, parameter overrides) of a scenario, short."""

    def num(x: float) -> str:
        return f"{x:g}"

    if sc.waypoints:
        cmds = f"path of {len(sc.waypoints)} waypoints"
    else:
        cmds = " ".join(
            f"{num(s.start)}:[{num(s.v[0])},{num(s.v[1])}" + (f",{num(s.wz)}]" if s.wz else "]")
            for s in sc.segments
        )
    pushes = " ".join(
        f"{num(p.start)}+{num(p.duration)}:[{num(p.force[0])},{num(p.force[1])}]N"
        for p in sc.pushes
    )
    params = " ".join(f"{k}={v}" for k, v in sc.params.items())
    return cmds, pushes or "-", params or "-"


def print_scenarios(toml: str | None = None) -> int:
    """``scenarios``: a table of the built-in and example scenarios (start s: [vx, vy(, wz)]
    segments; start+duration: force pushes); ``--toml NAME``: one as a scenario file."""
    from .scenario import load_scenario, scenario_toml

    cat = _catalogue()
    if toml is not None:
        spec = cat.get(toml, toml)
        sc = load_scenario(spec)
        print(f"# scenario {toml!r} ({'built-in' if spec == toml else spec}); edit it and walk it")
        print("# with: centauro-gait walk --scenario THIS_FILE.toml --out DIR")
        print(scenario_toml(sc), end="")
        return 0
    rows = [("name", "source", "duration", "segments start:[vx,vy(,wz)]", "pushes", "params")]
    for name, spec in cat.items():
        source = "built-in" if spec == name else os.path.relpath(spec)
        rows.append(
            (name, source, f"{load_scenario(spec).duration:g} s", *_describe(load_scenario(spec)))
        )
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]) - 1)]
    for r in rows:
        print("  ".join(c.ljust(w) for c, w in zip(r[:-1], widths, strict=True)) + "  " + r[-1])
    print(
        "\nwalk one: centauro-gait walk --scenario NAME_OR_FILE --out DIR; edit one: "
        "centauro-gait scenarios --toml NAME > my.toml"
    )
    return 0


def say(message: str) -> None:
    """One line on stderr: ``centauro-gait: MESSAGE``."""
    print(f"centauro-gait: {message}", file=sys.stderr)


def show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A warning as one line on stderr, above any progress bar: ``centauro-gait: warning: ...``."""
    from tqdm import tqdm

    tqdm.write(f"centauro-gait: warning: {message}", file=sys.stderr)


class Parser(argparse.ArgumentParser):
    """argparse with the CLI's one-line errors (no usage block before them), exit status 2."""

    def error(self, message: str):
        self.exit(2, f"centauro-gait: error: {message} (see '{self.prog} --help')\n")
