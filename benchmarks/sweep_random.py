"""Random walks as the study ``examples/studies/random_walks.toml``, each checked from its
files by ``benchmarks/check_run.py``.

``python benchmarks/sweep_random.py --json FILE [--n N] [--seed S] [--table DIR] [--workers W
| --scheduler ADDRESS] [--resume]`` runs the study (N walks drawn from seed S by the
``random_walks`` generator, :mod:`centauro_gait.studies.generators`: 10-14 s; 1-4 velocity
segments inside and beyond ``v_max``, reversals and stops; 0-3 pushes of 20-150 N for 0.1-0.5 s;
for a third of them random valid parameters: T 2-4 s, β 0.75-0.9, zmp_margin 0-3 cm, stance
0.65-1.1 × 0.35-0.65 m, α 0.35-0.65, partition and support; default N = 1000, S = 2026, the
study file's). Each walk is a Dask task: ``run_scenario`` (the walk command's code), its files
written by ``write_walk`` into a temporary directory and checked there by ``check_run``
(:func:`check_walk`, the table's ``metrics`` column); the table's exit class stands for the
walk command's exit code (ok 0, fall 3, solver 4, refused 2, error: a crash). Each walk is
classified:

* ``clean``: exit 0 and the checker sees nothing;
* ``silent_violation``: exit 0 but the checker sees a violation (must be 0);
* ``fall``: exit 3, the checker's first violation at most ``MAX_FALL_DELAY`` before the
  reported fall time; ``late_fall``: more than that; ``fall_unseen``: the checker sees nothing;
* ``refused``: exit 2 (the message is kept); ``solver_failure``: exit 4;
* ``crash``: an exception out of the walk (exit class ``error``; must be 0);
  ``inconsistent``: the exit code disagrees with the checker's ``fall``.

Prints the class counts, the worst cases and the wall time; writes the JSON (seed, N, counts,
one row per walk with its TOML). Workers import this file's :func:`check_walk`: with
``--scheduler``, put ``benchmarks/`` on the workers' ``PYTHONPATH``.
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
import traceback
from pathlib import Path

import numpy as np
import tomllib

sys.path.insert(0, str(Path(__file__).resolve().parent))
from check_run import check_run  # noqa: E402
from study_bench import STUDIES, add_study_args, run  # noqa: E402

#: Largest delay (s) from the checker's first violation to the reported fall.
MAX_FALL_DELAY = 0.1
CLASSES = (
    "clean",
    "silent_violation",
    "fall",
    "late_fall",
    "fall_unseen",
    "refused",
    "solver_failure",
    "crash",
    "inconsistent",
)
STUDY = STUDIES / "random_walks.toml"
METRIC = "sweep_random:check_walk"
#: The walk command's exit code of each exit class of the table (error: a crash, -1).
EXIT = {"ok": 0, "violation": 0, "fall": 3, "diverged": 0, "solver": 4, "refused": 2, "error": -1}


def check_walk(traj) -> dict:
    """The metrics of one walk: its files (``write_walk``, as the walk command writes them)
    checked by ``check_run`` in a temporary directory (removed)."""
    from centauro_gait.walk.output import write_walk

    with tempfile.TemporaryDirectory(prefix="sweep_random_") as tmp:
        write_walk(traj, tmp)
        try:
            out = check_run(Path(tmp)).to_dict()
        except Exception:  # noqa: BLE001 (a checker bug must not hide the other walks)
            out = {"violations": [], "fall": None, "first_time": None}
            out["error"] = traceback.format_exc()
    out["run_dir"] = None
    return out


def to_toml(sc: dict) -> str:
    """The TOML text of a scenario dict (numbers, strings, [x, y] lists)."""

    def val(x):
        if isinstance(x, str):
            return json.dumps(x)
        if isinstance(x, list):
            return "[" + ", ".join(val(y) for y in x) + "]"
        return repr(float(x)) if isinstance(x, float) else repr(x)

    lines = [f"duration = {val(sc['duration'])}"]
    if "params" in sc:
        lines.append("[params]")
        lines += [f"{k} = {val(v)}" for k, v in sc["params"].items()]
    for table in ("segment", "push"):
        for row in sc.get(table, []):
            lines.append(f"[[{table}]]")
            lines += [f"{k} = {val(v)}" for k, v in row.items()]
    return "\n".join(lines) + "\n"


def classify(code: int, stderr: str, check: dict) -> tuple[str, float | None]:
    """(class, fall delay in s or None) of one walk from its exit code, stderr and check."""
    if code == -1 or "Traceback (most recent call last)" in stderr or code not in (0, 2, 3, 4):
        return "crash", None
    if code == 2:
        return "refused", None
    if code == 4:
        return "solver_failure", None
    fall = check["fall"]
    if (code == 3) != (fall is not None) and not any(
        v["kind"] == "file" for v in check["violations"]
    ):
        return "inconsistent", None
    if code == 0:
        return ("clean" if not check["violations"] else "silent_violation"), None
    first = check["first_time"]
    if first is None:  # nothing (or only untimed findings such as an unreadable file)
        return "fall_unseen", None
    delay = float(fall["t"]) - first
    return ("fall" if delay <= MAX_FALL_DELAY + 1e-9 else "late_fall"), delay


def row_of(r: dict) -> dict:
    """The JSON row of one table row."""
    code = EXIT[r["exit_class"]]
    check = json.loads(r["metrics"])[METRIC] if r["metrics"] else None
    stderr = "" if code in (0, 3) else f"centauro-gait: error: {r['reason']}"
    cls, delay = classify(code, stderr, check or _NO_CHECK)
    sc = json.loads(r["scenario"])
    return {
        "id": r["index"],
        "class": cls,
        "exit": code,
        "exit_class": r["exit_class"],
        "stderr": stderr[-2000:],
        "fall_delay": delay,
        "wall_s": round(r["wall_s"], 3),
        "random_params": "params" in sc,
        "toml": to_toml(sc),
        "check": check,
    }


_NO_CHECK = {"violations": [], "fall": None, "first_time": None}


#: The class table of docs/robustness.md.
CLASS_TEXT = {
    "clean": "walked clean (exit 0, the checker sees nothing)",
    "silent_violation": "silent violation (exit 0, the checker sees a violation)",
    "fall": f"fall reported within {MAX_FALL_DELAY:g} s of the checker's first violation",
    "late_fall": "fall reported later",
    "fall_unseen": "fall reported at a knot the files do not hold (the checker sees no "
    "violation in the rows before)",
    "refused": "refused up front (exit 2, one line)",
    "solver_failure": "solver failure (exit 4)",
    "crash": "crash (an exception out of the walk)",
    "inconsistent": "exit code and the checker's fall disagree",
}


def counts_md(counts: dict) -> str:
    lines = ["| class | walks |", "|---|---|"]
    lines += [f"| {CLASS_TEXT[c]} | {counts[c]} |" for c in CLASSES]
    return "\n".join(lines) + "\n"


def study_text(n: int | None, seed: int | None) -> str:
    """The study file's text, with ``n`` and ``seed`` in place of its own when given."""
    out = []
    for line in STUDY.read_text().splitlines():
        key = line.split("=", 1)[0].strip()
        if key == "n" and n is not None:
            line = f"n = {n}"
        elif key == "seed" and seed is not None:
            line = f"seed = {seed}"
        out.append(line)
    return "\n".join(out) + "\n"


def _summary_line(r: dict) -> str:
    c = r["check"] or {}
    kinds = ", ".join(v["detail"] if v["detail"] else v["kind"] for v in c.get("violations", []))
    fall = c.get("fall")
    fall = f" fall {fall['t']:.2f} s ({fall['reason']})" if fall else ""
    delay = "" if r["fall_delay"] is None else f" delay {r['fall_delay']:.2f} s"
    msg = "" if r["class"] not in ("refused", "crash", "solver_failure") else r["stderr"][-300:]
    return f"  #{r['id']} exit {r['exit']}{fall}{delay}: {kinds}{msg}"


def report(rows: list[dict], wall: float, workers: int) -> dict:
    """Print the counts, the worst cases and the wall time; the JSON's counts."""
    counts = {c: sum(r["class"] == c for r in rows) for c in CLASSES}
    print(
        f"{len(rows)} walks in {wall:.1f} s wall on {workers} workers "
        f"({wall / max(len(rows), 1):.2f} s per walk)"
    )
    for c in CLASSES:
        print(f"  {c:17s} {counts[c]}")
    for c in (
        "silent_violation",
        "late_fall",
        "fall_unseen",
        "crash",
        "inconsistent",
        "solver_failure",
        "refused",
    ):
        bad = [r for r in rows if r["class"] == c]
        if bad:
            print(f"{c} ({len(bad)}):")
            for r in bad[:10]:
                print(_summary_line(r))
    delays = [r["fall_delay"] for r in rows if r["fall_delay"] is not None]
    if delays:
        print(
            f"fall delay (reported - checker's first): max {max(delays):.3f} s, "
            f"median {float(np.median(delays)):.3f} s over {len(delays)} falls"
        )
    return counts


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--n", type=int, default=None, help="random walks (default: the study's)")
    ap.add_argument("--seed", type=int, default=None, help="seed (default: the study's)")
    ap.add_argument("--json", required=True, help="output JSON file")
    ap.add_argument("--md", help="write the class table (markdown) to this file")
    add_study_args(ap, "sweep_random")
    args = ap.parse_args(argv)
    text = study_text(args.n, args.seed)
    t0 = time.perf_counter()
    table = run(text, str(STUDY), args)
    wall = time.perf_counter() - t0
    rows = [row_of(r) for r in table]
    study = tomllib.loads(text)
    workers = len({r["worker"] for r in table})
    counts = report(rows, wall, workers)
    delays = [r["fall_delay"] for r in rows if r["fall_delay"] is not None]
    data = {
        "seed": study["study"]["seed"],
        "n": study["random"]["n"],
        "workers": workers,
        "mode": "study (Dask tasks, files checked by check_run)",
        "study": STUDY.name,
        "table": str(Path(args.table) / "study.parquet"),
        "wall_s": round(wall, 1),
        "max_fall_delay_s": MAX_FALL_DELAY,
        "counts": counts,
        "max_fall_delay_observed_s": max(delays, default=None),
        "rows": rows,
    }
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    if args.md:
        Path(args.md).write_text(counts_md(counts), encoding="utf-8")
    bad = counts["silent_violation"] + counts["late_fall"] + counts["crash"]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
