"""The benchmark loops ported to studies against their former serial loops, on the same code.

    python benchmarks/study_port_check.py support --table DIR [--forms hybrid,report] --json OUT
    python benchmarks/study_port_check.py claims --table DIR --json OUT
    python benchmarks/study_port_check.py random --table DIR --n N --json OUT

Each subcommand runs the former serial loop (kept here as the reference: the bisection of
``bench_support.largest_push``, the ``push_task`` of ``bench_claims`` part (3), the walk
command path of ``sweep_random``) on the inputs of a study table already computed (``DIR``,
``DIR/study.parquet``) and writes, per search or walk, the former figure, the study's and
whether they agree.
"""

from __future__ import annotations

import argparse
import contextlib
import copy
import io
import json
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))

from centauro_gait.studies.figures import push_map  # noqa: E402
from centauro_gait.studies.table import read_rows  # noqa: E402


def _entries(table: str) -> tuple[list[dict], list[dict]]:
    from centauro_gait.studies.study import study_from_text

    rows, meta = read_rows(Path(table) / "study.parquet")
    study = study_from_text(meta["study"])
    return rows, push_map(rows, study.search.cap)


# ------------------------------------------------------------ bench_support's bisection
def _support_survives(form: str, force, t_push: float, recovery: str) -> bool:
    """Former ``bench_support.survives``: no failure and |v - v_ref| < 0.3 m/s for t > t+6."""
    from centauro_gait.exceptions import InfeasibleQPError
    from centauro_gait.scenario import Push, Scenario, Segment
    from centauro_gait.walk.runner import run_scenario

    sc = Scenario(
        "push",
        t_push + 8.0,
        (Segment(0.0, (0.0, 0.0)), Segment(2.0, (0.1, 0.0))),
        (Push(t_push, 0.3, tuple(force)),),
        {"support": form, "recovery": recovery},
    )
    try:
        tr = run_scenario(sc)
    except InfeasibleQPError:
        return False
    if tr.fall is not None:
        return False
    after = tr.t > t_push + 6.0
    return bool(np.all(np.isfinite(tr.com)) and np.abs(tr.com_vel[after] - [0.1, 0.0]).max() < 0.3)


def _support_largest(form, direction, t_push, recovery="off", cap=400.0) -> float:
    """Former ``bench_support.largest_push``: bisection to 5 N."""
    lo, hi = 0.0, cap
    if _support_survives(form, (cap * direction[0], cap * direction[1]), t_push, recovery):
        return cap
    while hi - lo > 5.0:
        mid = 0.5 * (lo + hi)
        if _support_survives(form, (mid * direction[0], mid * direction[1]), t_push, recovery):
            lo = mid
        else:
            hi = mid
    return lo


def check_support(args) -> dict:
    rows, entries = _entries(args.table)
    units = {0.0: (1.0, 0.0), 270.0: (0.0, -1.0)}
    out = []
    for e in entries:
        first = next(r for r in rows if r["search_key"] == e["search_key"])
        form, rec = first["params.support"], first["params.recovery"]
        if form not in args.forms.split(",") or rec != "off":
            continue
        t0 = time.perf_counter()
        old = _support_largest(form, units[e["angle"]], e["instant"], rec)
        out.append(
            {
                "form": form,
                "recovery": rec,
                "instant": e["instant"],
                "angle": e["angle"],
                "former": old,
                "study": e["largest"],
                "agree_within_0.01_N": abs(old - e["largest"]) <= 0.01,
                "former_s": time.perf_counter() - t0,
            }
        )
        print(out[-1], flush=True)
    return {"searches": out, "agree": sum(o["agree_within_0.01_N"] for o in out), "n": len(out)}


# ------------------------------------------------------------ bench_claims part (3)
DIVERGED_M = 1.0


def _claims_v_ref(t: float) -> np.ndarray:
    return np.array([0.1, 0.0]) if t >= 1.0 else np.zeros(2)


def _claims_survives(planner, x, k0: int, force, after: float) -> bool:
    from centauro_gait.exceptions import CentauroGaitError
    from centauro_gait.planning.cart_table import discretize, push_increment

    p = planner.params
    A, B = discretize(p.dt)
    t_push = k0 * p.dt
    for k in range(k0, k0 + int(round((0.3 + after) / p.dt))):
        t = k * p.dt
        try:
            plan = planner.step(x, _claims_v_ref(t))
        except CentauroGaitError:
            return False
        feet, stance = planner.foot_positions(plan, t)
        if np.linalg.norm(x[0:2] - feet[stance].mean(axis=0)) > DIVERGED_M:
            return False
        acc = force / p.mass if t_push - 1e-9 <= t < t_push + 0.3 - 1e-9 else np.zeros(2)
        x = A @ x + B @ plan.jerk[0] + push_increment(acc, p.dt)
    return True


def _claims_push_task(name, direction, t_push, cap=400.0, res_N=5.0, after=10.0):
    """Former ``bench_claims.push_task`` (planner state copied at the push, CoM within 1 m of
    the stance centroid, no fall detector, bisection on a 5 N grid)."""
    from centauro_gait.planning.cart_table import discretize
    from centauro_gait.planning.params import Params
    from centauro_gait.planning.registry import make_planner

    p = Params()
    A, B = discretize(p.dt)
    planner = make_planner(name, p)
    x = np.zeros(6)
    k0 = int(round(t_push / p.dt))
    for k in range(k0):
        plan = planner.step(x, _claims_v_ref(k * p.dt))
        x = A @ x + B @ plan.jerk[0]
    unit = np.array([0.0, -1.0]) if direction == 270.0 else np.array([1.0, 0.0])
    trials: dict = {}

    def ok(F: float) -> bool:
        if F not in trials:
            trials[F] = _claims_survives(copy.deepcopy(planner), x.copy(), k0, F * unit, after)
        return trials[F]

    if ok(cap):
        return cap
    if not ok(0.0):
        return None
    lo, hi = 0.0, float(cap)
    while hi - lo > res_N:
        mid = res_N * round(0.5 * (lo + hi) / res_N)
        if mid <= lo or mid >= hi:
            break
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def check_claims(args) -> dict:
    """The former loop on every search of ``examples/studies/claims_push.toml`` first (so it
    can run while the study does), then the table's figures."""
    from centauro_gait.studies.study import load_study
    from study_bench import STUDIES

    study = load_study(STUDIES / "claims_push.toml")
    former = {}
    for case in study.cases:
        if args.planners and case.planner not in args.planners.split(","):
            continue
        for t in study.search.instants:
            for a in study.search.directions:
                former[(case.planner, t, a)] = _claims_push_task(case.planner, a, t)
                print(case.planner, t, a, former[(case.planner, t, a)], flush=True)
    rows, entries = _entries(args.table)
    out = []
    for e in entries:
        planner = next(r for r in rows if r["search_key"] == e["search_key"])["planner"]
        if (planner, e["instant"], e["angle"]) not in former:
            continue
        out.append(
            {
                "planner": planner,
                "instant": e["instant"],
                "angle": e["angle"],
                "former": former[(planner, e["instant"], e["angle"])],
                "study": e["largest"],
                "study_exit_classes": e["exit_classes"],
            }
        )
    return {"searches": out, "n": len(out)}


# ------------------------------------------------------------ sweep_random's CLI path
def check_random(args) -> dict:
    import sweep_random as sr
    from centauro_gait.cli import main as cli
    from check_run import check_run

    rows, _ = read_rows(Path(args.table) / "study.parquet")
    out = []
    with tempfile.TemporaryDirectory(prefix="port_check_") as tmp:
        for r in sorted(rows, key=lambda r: r["index"])[: args.n]:
            sc = json.loads(r["scenario"])
            toml = Path(tmp) / f"s{r['index']}.toml"
            toml.write_text(sr.to_toml(sc))
            run = Path(tmp) / f"r{r['index']}"
            err = io.StringIO()
            argv = ["walk", "--scenario", str(toml), "--out", str(run), "--no-plots", "--quiet"]
            with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
                try:
                    code = cli(argv)
                except Exception:  # noqa: BLE001 (a crash is a finding)
                    code = -1
            check = check_run(run).to_dict() if code in (0, 3) else sr._NO_CHECK
            former, _ = sr.classify(code, err.getvalue(), check)
            study = sr.row_of(r)["class"]
            out.append({"id": r["index"], "former": former, "study": study, "exit": code})
            print(out[-1], flush=True)
    return {"walks": out, "agree": sum(o["former"] == o["study"] for o in out), "n": len(out)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("what", choices=("support", "claims", "random"))
    ap.add_argument("--table", required=True, metavar="DIR")
    ap.add_argument("--json", required=True)
    ap.add_argument("--forms", default="hybrid,report")
    ap.add_argument("--planners", default="")
    ap.add_argument("--n", type=int, default=20)
    args = ap.parse_args()
    res = {"support": check_support, "claims": check_claims, "random": check_random}[args.what](
        args
    )
    res["table"] = args.table
    Path(args.json).write_text(json.dumps(res, indent=1) + "\n")


if __name__ == "__main__":
    main()
