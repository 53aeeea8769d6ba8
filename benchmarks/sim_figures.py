"""The open-loop MuJoCo figures of docs/sim.md: ``walk --ik`` runs played by ``simulate``.

    python benchmarks/sim_figures.py [--work DIR] [--out docs/data/sim_figures.json]
        [--only NAME ...] [--walks-only]

Makes the walks the page quotes (``report``, ``report-push`` with the planner's 1 cm ZMP margin,
``examples/scenarios/report-margin4.toml`` with 4 cm), each with
``centauro-gait walk --scenario S --out DIR --ik --quiet --no-plots``, plays them with
``centauro-gait simulate DIR --quiet --no-plots [--controller pd]`` (``report`` with both
controllers, the others with ``wbid``), one process at a time, and writes to ``--out`` the figures
of each run's ``sim_summary.json`` that the page quotes (lengths in mm, fractions as fractions),
the CoM error to the plan per walking segment (from ``sim.npz``), the walk's planned mean
velocity per segment (its ``summary.json``), the wall time of each command and ``uptime``
before and after; and the page's table of them next to it (``sim_figures.md``).
``--only`` re-runs some simulations and keeps the others of an existing file; ``--walks-only``
only re-reads the walks' ``summary.json`` into an existing file (no simulation).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from load import uptime as _uptime

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"

#: walk name -> scenario argument of ``walk --scenario``
WALKS = {
    "report": "report",
    "report-push": "report-push",
    "report-margin4": str(ROOT / "examples" / "scenarios" / "report-margin4.toml"),
}
#: simulation name -> (walk, controller)
SIMS = {
    "report_wbid": ("report", "wbid"),
    "report_push_wbid": ("report-push", "wbid"),
    "report_margin4_wbid": ("report-margin4", "wbid"),
    "report_pd": ("report", "pd"),
}
LEGS = ("FL", "FR", "RR", "RL")


def _cli(args: list[str]) -> tuple[int, float]:
    """``centauro-gait ARGS`` in a child process (this checkout's ``src``): exit status, wall s."""
    env = {**os.environ, "PYTHONPATH": str(SRC), "OPENBLAS_NUM_THREADS": "1"}
    env.setdefault("OMP_NUM_THREADS", "1")
    t0 = time.perf_counter()
    r = subprocess.run([sys.executable, "-m", "centauro_gait.cli", *args], env=env)
    return r.returncode, time.perf_counter() - t0


def segment_com_error(run_dir: Path, scenario) -> list[dict]:
    """Max |c_sim − c_ref| (mm) over each segment of the scenario, from ``sim.npz``."""
    from centauro_gait.runs.sim import read_sim

    s = read_sim(run_dir)
    err = np.linalg.norm(s.com - s.com_ref, axis=1)
    out = []
    for a, b, v in scenario.segment_bounds():
        m = (s.t >= a) & (s.t <= b)
        out.append(
            {
                "start": a,
                "end": b,
                "v_ref": np.asarray(v).tolist(),
                "com_err_max_mm": float(err[m].max() * 1e3) if m.any() else None,
            }
        )
    return out


def figures(summary: dict) -> dict:
    """The figures of one ``sim_summary.json`` that docs/sim.md quotes (mm, fractions)."""
    mm = 1e3
    return {
        "falls": summary["falls"],
        "fall": summary["fall"],
        "tilt_error_max_deg": summary["tilt_error_max_deg"],
        "tilt_plan_max_deg": summary["tilt_plan_max_deg"],
        "base_height_error_max_mm": summary["base_height_error_max"] * mm,
        "slip_mm": {k: summary["slip_per_wheel"][k] * mm for k in LEGS},
        "slip_max_mm": summary["slip_max"] * mm,
        "sliding_mm": {k: summary["sliding_per_wheel"][k] * mm for k in LEGS},
        "sliding_max_mm": summary["sliding_max"] * mm,
        "com_err_max_mm": summary["com_err_max"] * mm,
        "com_err_rms_mm": summary["com_err_rms"] * mm,
        "com_err_final_mm": summary["com_err_final"] * mm,
        "cop_on_edge_fraction": summary["cop_on_edge_fraction"],
        "lost_contact_fraction": summary["lost_contact_fraction"],
        "unplanned_contact_fraction": summary["unplanned_contact_fraction"],
        "torque_max": summary["torque_max"],
        "ff_unmatched_fraction": summary.get("ff_unmatched_fraction"),
        "duration_simulated": summary["duration_simulated"],
    }


#: column heads of the page's table, per simulation
HEADS = {
    "report_wbid": "report, 1 cm, wbid",
    "report_push_wbid": "report-push, 1 cm, wbid",
    "report_margin4_wbid": "report, 4 cm, wbid",
    "report_pd": "report, 1 cm, pd",
}


def _per_wheel(d: dict) -> str:
    return " / ".join(f"{d[k]:.1f}" for k in LEGS)


ROWS = (
    ("falls", lambda f: "no" if not f["falls"] else f"at {f['fall']['t']:.2f} s"),
    ("tilt off plan max (°)", lambda f: f"{f['tilt_error_max_deg']:.2f}"),
    ("base height error max (mm)", lambda f: f"{f['base_height_error_max_mm']:.1f}"),
    ("ground-point slip FL / FR / RR / RL (mm)", lambda f: _per_wheel(f["slip_mm"])),
    ("sliding (mm)", lambda f: _per_wheel(f["sliding_mm"])),
    (
        "CoM error max / RMS / final (mm)",
        lambda f: (
            f"{f['com_err_max_mm']:.1f} / {f['com_err_rms_mm']:.1f} / {f['com_err_final_mm']:.1f}"
        ),
    ),
    ("CoP on a support edge", lambda f: f"{f['cop_on_edge_fraction']:.2%}"),
    ("stance wheel lost", lambda f: f"{f['lost_contact_fraction']:.2%}"),
    ("swing wheel in contact", lambda f: f"{f['unplanned_contact_fraction']:.2%}"),
    ("torque max (N·m)", lambda f: f"{f['torque_max']:.0f}"),
    ("wall time / simulated time", lambda f: f"{f['wall_per_simulated']:.2f}"),
)


def table(data: dict) -> str:
    """The page's table (docs/data/sim_figures.md) from the figures of each simulation."""
    names = [n for n in HEADS if n in data["sims"]]
    lines = ["| figure | " + " | ".join(HEADS[n] for n in names) + " |"]
    lines.append("|" + "---|" * (len(names) + 1))
    for head, cell in ROWS:
        lines.append(f"| {head} | " + " | ".join(cell(data["sims"][n]) for n in names) + " |")
    return "\n".join(lines) + "\n"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", default="/tmp/sim_figures", help="directory of the run dirs")
    ap.add_argument("--out", default=str(ROOT / "docs" / "data" / "sim_figures.json"))
    ap.add_argument("--only", nargs="*", choices=sorted(SIMS), help="re-run only these")
    ap.add_argument(
        "--walks-only",
        action="store_true",
        help="no simulation: refresh the walks' figures of an existing --out from the run dirs",
    )
    args = ap.parse_args(argv)
    if args.walks_only and args.only is None:
        args.only = []
    sys.path.insert(0, str(SRC))
    from centauro_gait.scenario import load_scenario

    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    out = Path(args.out)
    keep = args.only is not None and out.is_file()
    data = json.loads(out.read_text()) if keep else {"walks": {}, "sims": {}}
    names = args.only if args.only is not None else list(SIMS)
    if not args.walks_only:
        data["uptime_before"] = _uptime()
    walks = list(WALKS) if args.walks_only else [SIMS[n][0] for n in names]
    for walk in dict.fromkeys(walks):
        d = work / walk
        if not (d / "joints.npz").is_file():
            cmd = ["walk", "--scenario", WALKS[walk], "--out", str(d), "--ik"]
            rc, wall = _cli([*cmd, "--quiet", "--no-plots"])
            if rc != 0:
                print(f"walk {walk}: exit {rc}", file=sys.stderr)
                return rc
            data["walks"][walk] = {"wall_s": wall}
        summ = json.loads((d / "summary.json").read_text())
        data["walks"].setdefault(walk, {})["tracking"] = summ["figures"]["tracking"]
    if args.walks_only:
        out.write_text(json.dumps(data, indent=2) + "\n")
        print(f"wrote the walks of {out}")
        return 0
    for name in names:
        walk, ctrl = SIMS[name]
        d = work / walk
        print(f"simulate {walk} --controller {ctrl}", flush=True)
        rc, wall = _cli(["simulate", str(d), "--quiet", "--no-plots", "--controller", ctrl])
        summary = json.loads((d / "sim_summary.json").read_text())
        fig = figures(summary)
        fig.update(
            exit=rc,
            wall_s=wall,
            wall_per_simulated=wall / summary["duration_simulated"],
            segments=segment_com_error(d, load_scenario(WALKS[walk])),
        )
        data["sims"][name] = fig
    data["uptime_after"] = _uptime()
    data["python"] = platform.python_version()
    data["command"] = "python benchmarks/sim_figures.py " + " ".join(argv or sys.argv[1:])
    out.write_text(json.dumps(data, indent=2) + "\n")
    md = out.with_suffix(".md")
    md.write_text(table(data))
    print(f"wrote {out} and {md}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
