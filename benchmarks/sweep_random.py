"""Random walks through the CLI, each checked from its files by ``benchmarks/check_run.py``.

``python benchmarks/sweep_random.py --n N --seed S --json FILE [--workers W]`` draws N
scenarios (10-14 s; 1-4 velocity segments inside and beyond ``v_max``, reversals and stops;
0-3 pushes of 20-150 N for 0.1-0.5 s; for a third of them random valid parameters: T 2-4 s,
β 0.75-0.9, zmp_margin 0-3 cm, stance 0.65-1.1 × 0.35-0.65 m, α 0.35-0.65, partition and
support), writes each as a TOML scenario file, walks it with the CLI code path
(``centauro_gait.cli.main(["walk", "--scenario", toml, "--out", dir, "--no-plots", "--quiet"])``
in a process pool; ``--subprocess`` runs ``python -m centauro_gait.cli`` instead), keeps the
exit code and stderr, checks the written files and classifies each walk:

* ``clean``: exit 0 and the checker sees nothing;
* ``silent_violation``: exit 0 but the checker sees a violation (must be 0);
* ``fall``: exit 3, the checker's first violation at most ``MAX_FALL_DELAY`` before the
  reported fall time; ``late_fall``: more than that; ``fall_unseen``: the checker sees nothing;
* ``refused``: exit 2 (the message is kept); ``solver_failure``: exit 4;
* ``crash``: any other exit code, an exception out of ``main`` or a traceback on stderr (must
  be 0); ``inconsistent``: the exit code disagrees with ``summary["fall"]``.

Prints the class counts, the worst cases and the wall time; writes the JSON (seed, N, counts,
one row per walk with its TOML).
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import subprocess
import sys
import tempfile
import time
import traceback
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from check_run import check_run  # noqa: E402

#: Largest delay (s) from the checker's first violation to the reported fall.
MAX_FALL_DELAY = 0.1
V_MAX = (0.2, 0.12)  # Params.v_max default (m/s), to draw references inside and beyond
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


def _velocity(rng: np.random.Generator, prev: list[float] | None) -> list[float]:
    kind = rng.choice(
        ["inside", "beyond", "reverse", "stop", "axis"], p=[0.4, 0.2, 0.15, 0.1, 0.15]
    )
    if kind == "reverse" and prev is not None:
        return [-prev[0], -prev[1]]
    if kind == "stop":
        return [0.0, 0.0]
    scale = rng.uniform(1.0, 4.0) if kind == "beyond" else 1.0
    v = [rng.uniform(-1, 1) * V_MAX[0] * scale, rng.uniform(-1, 1) * V_MAX[1] * scale]
    if kind == "axis":
        v[int(rng.integers(2))] = 0.0
    return [round(x, 4) for x in v]


def _params(rng: np.random.Generator) -> dict:
    partition = str(rng.choice(["front-back", "left-right", "adaptive"]))
    return {
        "T": round(rng.uniform(2.0, 4.0), 3),
        "beta": round(rng.uniform(0.75, 0.9), 3),
        "zmp_margin": round(rng.uniform(0.0, 0.03), 4),
        "stance_length": round(rng.uniform(0.65, 1.1), 3),
        "stance_width": round(rng.uniform(0.35, 0.65), 3),
        "alpha": 0.5 if partition == "adaptive" else round(rng.uniform(0.35, 0.65), 3),
        "partition": partition,
        "support": str(rng.choice(["hybrid", "point", "report"])),
    }


def draw_scenario(rng: np.random.Generator, random_params: bool) -> dict:
    """One scenario as a dict of the TOML layout (see ``centauro_gait.scenario``)."""
    duration = round(rng.uniform(10.0, 14.0), 2)
    n_seg = int(rng.integers(1, 5))
    starts = [0.0] + sorted(round(x, 2) for x in rng.uniform(1.0, duration - 1.0, n_seg - 1))
    starts = [s for i, s in enumerate(starts) if i == 0 or s > starts[i - 1]]
    segs, prev = [], None
    for s in starts:
        prev = _velocity(rng, prev)
        segs.append({"start": s, "v": prev})
    pushes = []
    for _ in range(int(rng.integers(0, 4))):
        f, ang = rng.uniform(20.0, 150.0), rng.uniform(0, 2 * math.pi)
        pushes.append(
            {
                "start": round(rng.uniform(0.5, duration - 1.0), 2),
                "duration": round(rng.uniform(0.1, 0.5), 2),
                "force": [round(f * math.cos(ang), 1), round(f * math.sin(ang), 1)],
            }
        )
    out = {"duration": duration, "segment": segs, "push": pushes}
    if random_params:
        out["params"] = _params(rng)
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


def _walk_inprocess(toml: Path, out: Path) -> tuple[int, str]:
    os.environ.setdefault("MPLBACKEND", "Agg")
    from centauro_gait.cli import main

    err = io.StringIO()
    argv = ["walk", "--scenario", str(toml), "--out", str(out), "--no-plots", "--quiet"]
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main(argv)
        except SystemExit as exc:  # argparse
            code = exc.code if isinstance(exc.code, int) else 1
        except BaseException:  # noqa: BLE001 (a traceback is a finding: class "crash")
            traceback.print_exc()
            code = -1
    return code, err.getvalue()


def _walk_subprocess(toml: Path, out: Path) -> tuple[int, str]:
    argv = ["walk", "--scenario", str(toml), "--out", str(out), "--no-plots", "--quiet"]
    env = dict(os.environ, MPLBACKEND="Agg")
    r = subprocess.run(
        [sys.executable, "-m", "centauro_gait.cli", *argv], capture_output=True, text=True, env=env
    )
    return r.returncode, r.stderr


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


def run_one(job: tuple[int, dict, str, bool]) -> dict:
    """Write, walk and check scenario ``i``; the row of the JSON."""
    i, sc, workdir, use_subprocess = job
    toml = Path(workdir) / f"scenario_{i:05d}.toml"
    out = Path(workdir) / f"run_{i:05d}"
    text = to_toml(sc)
    toml.write_text(text, encoding="utf-8")
    t0 = time.perf_counter()
    code, stderr = (_walk_subprocess if use_subprocess else _walk_inprocess)(toml, out)
    wall = time.perf_counter() - t0
    try:
        check = check_run(out).to_dict() if code in (0, 3) else None
    except Exception:  # noqa: BLE001 (a checker bug must not hide the other walks)
        check = {
            "violations": [],
            "fall": None,
            "first_time": None,
            "error": traceback.format_exc(),
        }
    cls, delay = classify(code, stderr, check) if check else classify(code, stderr, _NO_CHECK)
    return {
        "id": i,
        "class": cls,
        "exit": code,
        "stderr": stderr.strip()[-2000:],
        "fall_delay": delay,
        "wall_s": round(wall, 3),
        "random_params": "params" in sc,
        "toml": text,
        "check": check,
    }


_NO_CHECK = {"violations": [], "fall": None, "first_time": None}


def draw_all(n: int, seed: int) -> list[dict]:
    """N scenarios from ``seed``; scenarios i with i % 3 == 2 get random parameters."""
    rng = np.random.default_rng(seed)
    return [draw_scenario(rng, random_params=(i % 3 == 2)) for i in range(n)]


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
    ap.add_argument("--n", type=int, required=True, help="number of random scenarios")
    ap.add_argument("--seed", type=int, required=True)
    ap.add_argument("--json", required=True, help="output JSON file")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--workdir", default=None, help="where TOML files and runs go (default: tmp)")
    ap.add_argument("--subprocess", action="store_true", help="one python process per walk")
    args = ap.parse_args(argv)
    workdir = args.workdir or tempfile.mkdtemp(prefix="sweep_random_")
    Path(workdir).mkdir(parents=True, exist_ok=True)
    jobs = [(i, sc, workdir, args.subprocess) for i, sc in enumerate(draw_all(args.n, args.seed))]
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        rows = list(pool.map(run_one, jobs, chunksize=1))
    wall = time.perf_counter() - t0
    counts = report(rows, wall, args.workers)
    print(f"runs and TOML files in {workdir}")
    data = {
        "seed": args.seed,
        "n": args.n,
        "workers": args.workers,
        "mode": "subprocess" if args.subprocess else "in-process",
        "wall_s": round(wall, 1),
        "max_fall_delay_s": MAX_FALL_DELAY,
        "counts": counts,
        "rows": rows,
    }
    Path(args.json).parent.mkdir(parents=True, exist_ok=True)
    Path(args.json).write_text(json.dumps(data, indent=1) + "\n", encoding="utf-8")
    bad = counts["silent_violation"] + counts["late_fall"] + counts["crash"]
    return 1 if bad else 0


if __name__ == "__main__":
    sys.exit(main())
