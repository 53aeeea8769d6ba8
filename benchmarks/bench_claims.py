"""Test the report's claims against two baselines (issue 7): speed, local minima, pushes, cost.

    PYTHONPATH=src python benchmarks/bench_claims.py --json claims.json --out bench_out
    PYTHONPATH=src python benchmarks/bench_claims.py --quick --json /tmp/q.json --out /tmp/q

(1) speed: the joint QP (``WalkingMPC``) walks the ``report`` scenario; on every state it
    met, the NLP (:mod:`centauro_gait.planning.baselines.nlp`, SLSQP, warm-started from its
    own previous solution shifted) is solved too. Time per iteration (setup + solve) and
    solve alone.
(2) local minima: the NLP from many random initial points on instances sampled from that
    walk (and from states just after a push): final costs against the QP's and the best.
(3) push recovery: largest force for 0.3 s (-y lateral, +x sagittal) each planner survives
    while walking at 0.1 m/s, by bisection: the study ``examples/studies/claims_push.toml``
    on Dask (``--table DIR``, ``--resume``, ``--workers``/``--scheduler``), its figures from
    the table (a walk survives when the runner's fall detector did not stop it and its CoM
    velocity settled within 0.3 m/s of the reference over its last 2 s, 10 s after the push).
(4) conservativeness: the common objective J
    (:mod:`centauro_gait.planning.baselines.global_problem`) of the QP's solution against the
    NLP's on the same states.

BLAS threads are pinned to 1 before numpy is imported (for every planner alike): with the
default OpenBLAS threading on a 2-core machine every planner here is ~10x slower.
"""

from __future__ import annotations

import os

for _var in ("OPENBLAS_NUM_THREADS", "OMP_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

import argparse  # noqa: E402
import json  # noqa: E402
import sys  # noqa: E402
import time  # noqa: E402
from pathlib import Path  # noqa: E402

import numpy as np  # noqa: E402

from centauro_gait.exceptions import CentauroGaitError  # noqa: E402
from centauro_gait.planning.baselines.global_problem import build_global_problem, global_from_qp  # noqa: E402
from centauro_gait.planning.baselines.nlp_problem import (  # noqa: E402
    NLPProblem,
    random_guess,
    shifted_guess,
)
from centauro_gait.planning.cart_table import discretize, push_increment  # noqa: E402
from centauro_gait.planning.mpc import WalkingMPC  # noqa: E402
from centauro_gait.planning.qp.build import build_qp  # noqa: E402
from centauro_gait.planning.registry import PLANNERS  # noqa: E402
from centauro_gait.planning.solve.backends import solve  # noqa: E402
from centauro_gait.scenario import load_scenario  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parent))
from study_bench import STUDIES, add_study_args  # noqa: E402
from study_bench import run as run_study_rows  # noqa: E402

#: Largest accepted NLP violation (m) and the tolerance of "same minimum" (relative).
VIOL_TOL = 1e-6
SAME_MIN_RTOL = 1e-5
#: Weight of the auxiliary jerks in the "joint-min" QP (aux. centring off): the least J
#: over the joint QP's feasible set, to within this regularisation.
JOINT_MIN_AUX_JERK = 1e-4


def _stats(a) -> dict:
    a = np.asarray(a, dtype=float)
    return {
        "median_ms": float(np.median(a) * 1e3),
        "p95_ms": float(np.percentile(a, 95) * 1e3),
        "max_ms": float(a.max() * 1e3),
        "n": int(a.size),
    }


# --------------------------------------------------------------------------- (1) + (4)
def joint_walk_states(duration: float):
    """Closed-loop walk of ``report`` with the joint QP; every state and the QP's answer."""
    sc = load_scenario("report")
    p = sc.make_params()
    mpc = WalkingMPC(p)
    A, B = discretize(p.dt)
    x = np.zeros(6)
    out = []
    for k in range(int(round(duration / p.dt))):
        plan = mpc.step(x, sc.v_ref(k * p.dt))
        out.append(
            {
                "x": x.copy(),
                "phase": plan.phase,
                "v": plan.v_ref,
                "feet": plan.footholds[:, 0].copy(),
                "v_qp": plan.x.copy(),
                "time": plan.setup_time + plan.solve_time,
                "solve_time": plan.solve_time,
            }
        )
        x = A @ x + B @ plan.jerk[0]
    return p, mpc.maps, out


def speed_and_cost(duration: float, plain_every: int) -> tuple[dict, dict, list]:
    p, maps, states = joint_walk_states(duration)
    t_nlp, s_nlp, t_sq, s_plain, fails = [], [], [], [], {"point": 0, "square": 0}
    prev = {"point": (None, None), "square": (None, None)}
    rows = []
    for i, st in enumerate(states):
        t0 = time.perf_counter()
        pb = build_global_problem(p, st["phase"], st["x"], st["v"], st["feet"], maps)
        row = {"t": float(st["phase"].t0)}
        w_qp = global_from_qp(st["v_qp"], maps)
        row["qp_excess"] = pb.excess(w_qp)
        row["qp_viol_point_m"] = pb.zmp_violation(w_qp)
        row["qp_viol_square_m"] = pb.zmp_violation(w_qp, tuple(0.5 * np.array(p.delta_p)))
        setup_common = time.perf_counter() - t0
        for support in ("point", "square"):
            t1 = time.perf_counter()
            nlp = NLPProblem(pb, support)
            w0 = shifted_guess(*prev[support], nlp)
            setup = setup_common + time.perf_counter() - t1
            res = nlp.solve(w0)
            ok = res.ok
            if not ok:  # the QP's own solution is a feasible start for the square support
                fails[support] += 1
                res = nlp.solve(nlp.from_global(w_qp))
            prev[support] = (nlp, res.w) if res.ok else (None, None)
            row[f"nlp_{support}_ok"] = bool(ok)
            row[f"nlp_{support}_excess"] = pb.excess(res.w) if res.ok else None
            if support == "point":
                t_nlp.append(setup + res.solve_time)
                s_nlp.append(res.solve_time)
                if plain_every and i % plain_every == 0:
                    r2 = nlp.solve(w0, precondition=False)
                    s_plain.append(r2.solve_time)
            else:
                t_sq.append(setup + res.solve_time)
        qp_min = build_qp(
            p.replace(w_zmp_aux=0.0, w_aux_jerk=JOINT_MIN_AUX_JERK),
            st["phase"],
            st["x"],
            st["v"],
            st["feet"],
            maps,
        )
        try:
            row["qp_min_excess"] = pb.excess(global_from_qp(solve(qp_min, "daqp").x, maps))
        except CentauroGaitError:
            row["qp_min_excess"] = None
        rows.append(row)
    t_qp = [s["time"] for s in states]
    s_qp = [s["solve_time"] for s in states]
    speed = {
        "states": len(states),
        "joint_qp": {"iteration": _stats(t_qp), "solve": _stats(s_qp)},
        "nlp_point_slsqp": {"iteration": _stats(t_nlp), "solve": _stats(s_nlp)},
        "nlp_square_slsqp": {"iteration": _stats(t_sq)},
        "nlp_point_slsqp_unpreconditioned": {"solve": _stats(s_plain)} if s_plain else None,
        "nlp_warm_start_failures": fails,
    }
    speed["ratio_nlp_over_qp_median"] = float(np.median(t_nlp) / np.median(t_qp))
    speed["ratio_nlp_over_qp_p95"] = float(np.percentile(t_nlp, 95) / np.percentile(t_qp, 95))
    speed["ratio_solve_nlp_over_qp_median"] = float(np.median(s_nlp) / np.median(s_qp))
    if s_plain:
        speed["ratio_unpreconditioned_solve_over_qp_solve_median"] = float(
            np.median(s_plain) / np.median(s_qp)
        )
    cons = _conservativeness(rows)
    speed["_qp_raw"], speed["_nlp_raw"] = t_qp, t_nlp
    return speed, cons, rows


def _conservativeness(rows: list[dict]) -> dict:
    out = {"states": len(rows)}
    qp = np.array([r["qp_excess"] for r in rows])
    out["qp_zmp_outside_point_polygon_states"] = int(
        sum(r["qp_viol_point_m"] > VIOL_TOL for r in rows)
    )
    out["qp_zmp_outside_point_polygon_max_mm"] = float(
        max(r["qp_viol_point_m"] for r in rows) * 1e3
    )
    out["qp_zmp_outside_square_hull_max_mm"] = float(max(r["qp_viol_square_m"] for r in rows) * 1e3)
    for ref in ("square", "point"):
        sel = [i for i, r in enumerate(rows) if r[f"nlp_{ref}_excess"] is not None]
        nl = np.array([rows[i][f"nlp_{ref}_excess"] for i in sel])
        q = qp[sel]
        lost = q - nl
        out[f"vs_nlp_{ref}"] = {
            "states_both_ok": len(sel),
            "cost_lost_median": float(np.median(lost)),
            "cost_lost_p95": float(np.percentile(lost, 95)),
            "qp_excess_median": float(np.median(q)),
            "nlp_excess_median": float(np.median(nl)),
            "fraction_of_qp_excess_lost_median": float(np.median(lost[q > 1e-9] / q[q > 1e-9]))
            if np.any(q > 1e-9)
            else None,
            "states_nlp_better": int((lost > 1e-6 * (1 + np.abs(q))).sum()),
            "states_qp_better": int((lost < -1e-6 * (1 + np.abs(q))).sum()),
        }
    qm = [r["qp_min_excess"] for r in rows if r["qp_min_excess"] is not None]
    out["qp_min_excess_median"] = float(np.median(qm)) if qm else None
    out["note"] = (
        "excess = J - min_w J (the common objective above its unconstrained minimum). "
        "cost_lost = excess(QP) - excess(NLP) on the same state; qp_min = the joint QP with "
        "the auxiliary terms off (least J over the QP's feasible set)."
    )
    return out


# --------------------------------------------------------------------------- (2)
def local_minima(n_inits: int, instance_times: list[float], push_times: list[float]) -> dict:
    sc = load_scenario("report")
    p = sc.make_params()
    A, B = discretize(p.dt)
    wanted = sorted(set(instance_times) | set(push_times))
    push = (8.0, 0.3, np.array([0.0, -60.0]))  # the report's push (Fig 4)
    insts = []
    for pushed in (False, True):
        mpc = WalkingMPC(p)
        x = np.zeros(6)
        times = push_times if pushed else instance_times
        for k in range(int(round(max(wanted) / p.dt)) + 1):
            t = k * p.dt
            plan = mpc.step(x, sc.v_ref(t))
            if any(abs(t - tt) < 1e-9 for tt in times):
                pb = build_global_problem(
                    p, plan.phase, x, plan.v_ref, plan.footholds[:, 0], mpc.maps
                )
                insts.append((f"{'push' if pushed else 'walk'}@{t:.2f}", pb, plan.x.copy()))
            acc = (
                push[2] / p.mass
                if pushed and push[0] - 1e-9 <= t < push[0] + push[1] - 1e-9
                else np.zeros(2)
            )
            x = A @ x + B @ plan.jerk[0] + push_increment(acc, p.dt)
        maps = mpc.maps
    out = {"n_inits": n_inits, "instances": {}}
    totals = {s: {"runs": 0, "failed": 0, "worse": 0, "worse_than_qp": 0} for s in SUPPORTS_ALL}
    for name, pb, v_qp in insts:
        w_qp = global_from_qp(v_qp, maps)
        ent = {"qp_excess": pb.excess(w_qp)}
        for support in SUPPORTS_ALL:
            nlp = NLPProblem(pb, support.split("-")[0])
            wide = support.endswith("wide")
            rng = np.random.default_rng(abs(hash((name, support))) % 2**32)
            res = []
            for _ in range(n_inits):
                w0 = (
                    random_guess(nlp, rng, jerk_std=10.0, foot_half_width=0.4)
                    if wide
                    else random_guess(nlp, rng)
                )
                r = nlp.solve(w0)
                res.append((r.ok, pb.excess(r.w), r.violation, r.iterations, r.solve_time))
            warm = nlp.solve(nlp.heuristic_guess())
            oks = [e for ok, e, *_ in res if ok]
            best = min(oks + ([pb.excess(warm.w)] if warm.ok else []), default=np.nan)
            tol = SAME_MIN_RTOL * (1 + abs(best))
            n_fail = sum(not ok for ok, *_ in res)
            n_worse = sum(ok and e > best + tol for ok, e, *_ in res)
            n_wqp = sum(ok and e > ent["qp_excess"] + tol for ok, e, *_ in res)
            ent[support] = {
                "best_excess": float(best),
                "heuristic_start_excess": pb.excess(warm.w) if warm.ok else None,
                "failed": n_fail,
                "worse_local_minima": n_worse,
                "worse_than_qp": n_wqp,
                "excess": [float(e) if ok else None for ok, e, *_ in res],
                "max_violation_ok_runs": float(max((v for ok, _, v, *_ in res if ok), default=0)),
                "median_solve_ms": float(np.median([r[4] for r in res]) * 1e3),
                "median_iterations": float(np.median([r[3] for r in res])),
            }
            tt = totals[support]
            tt["runs"] += n_inits
            tt["failed"] += n_fail
            tt["worse"] += n_worse
            tt["worse_than_qp"] += n_wqp
        out["instances"][name] = ent
    for tt in totals.values():
        r = max(tt["runs"], 1)
        tt["failure_rate"] = tt["failed"] / r
        tt["worse_minimum_rate"] = tt["worse"] / r
        tt["worse_than_qp_rate"] = tt["worse_than_qp"] / r
    out["totals"] = totals
    return out


SUPPORTS_ALL = ("point", "point-wide", "square", "square-wide")


# --------------------------------------------------------------------------- (3)
STUDY = STUDIES / "claims_push.toml"
DIRECTIONS = {270.0: "lateral", 0.0: "sagittal"}


def quick_study(text: str) -> str:
    """The --quick variant of the push study: one instant (8.0 s), cap 200 N, to 25 N,
    observed 3 s after the push."""
    changes = {"instants": "[8.0]", "cap": "200.0", "resolution": "25.0", "settle": "3.0"}
    out = []
    for line in text.splitlines():
        key = line.split("=", 1)[0].strip()
        out.append(f"{key} = {changes[key]}" if key in changes and "=" in line else line)
    return "\n".join(out) + "\n"


def push_recovery(rows: list[dict], study) -> dict:
    """Part (3) from the push study's table (``examples/studies/claims_push.toml``): per planner
    the largest push survived at the main instant and per instant, the least over the instants,
    each search's probes (force -> survived) and walk time."""
    from centauro_gait.studies.figures import push_map

    cfg = study.search
    main = cfg.instants[0]
    out = {n: {} for n in PLANNERS}
    for e in push_map(rows, cfg.cap):
        mine = [r for r in rows if r["search_key"] == e["search_key"]]
        name, direction = mine[0]["planner"], DIRECTIONS[e["angle"]]
        ent = out[name]
        key = f"{direction}_N"
        if e["instant"] == main:
            ent[key] = e["largest"]
        ent.setdefault("per_phase", {}).setdefault(f"{e['instant']:.2f}", {})[key] = e["largest"]
        ent.setdefault("trials", []).append(
            {
                "planner": name,
                "direction": direction,
                "t_push": e["instant"],
                "largest_survived_N": e["largest"],
                "trials": {
                    str(r["push_magnitude"]): bool(r["survived"])
                    for r in sorted(mine, key=lambda r: r["push_magnitude"])
                },
                "exit_classes": e["exit_classes"],
                "time_s": sum(r["wall_s"] for r in mine),
            }
        )
    for n in PLANNERS:
        for key in ("lateral_N", "sagittal_N"):
            vals = [v[key] for v in out[n]["per_phase"].values()]
            out[n][key.replace("_N", "_min_over_phases_N")] = min(vals, default=None)
    out["settings"] = {
        "study": study.name,
        "main_phase_t_push_s": main,
        "phases_s": list(cfg.instants),
        "duration_s": cfg.duration,
        "v_ref": [0.1, 0.0],
        "cap_N": cfg.cap,
        "resolution_N": cfg.resolution,
        "observed_after_push_s": cfg.settle,
        "survived_if": "no fall by the runner's detector and |v - v_ref| < "
        f"{cfg.speed_tol} m/s over the last 2 s (studies.tasks.outcome)",
        "note": "0: the smallest force tried (cap/2^k) already failed",
    }
    for j, jn in (("fixed", "joint"), ("nlp", "joint")):
        for key in ("lateral_N", "sagittal_N"):
            a, b = out[jn].get(key), out[j].get(key)
            out.setdefault("ratios", {})[f"{jn}/{j} {key}"] = (
                None if not a or not b else float(a / b)
            )
    return out


# --------------------------------------------------------------------------- plots
def plots(outdir: Path, rows: list[dict], speed_raw: dict, minima: dict, push: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    outdir.mkdir(parents=True, exist_ok=True)
    fig, ax = plt.subplots(figsize=(7, 3.5))
    for key, lab in (("qp", "joint QP"), ("nlp", "NLP (SLSQP, point)")):
        ax.plot(speed_raw["t"], np.array(speed_raw[key]) * 1e3, ".", ms=2, label=lab)
    ax.set_xlabel("t (s)")
    ax.set_ylabel("time per iteration (ms)")
    ax.set_yscale("log")
    ax.legend()
    ax.set_title("(1) same states of the report walk")
    fig.tight_layout()
    fig.savefig(outdir / "speed.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(8, 3.8))
    names = list(minima["instances"])
    for i, name in enumerate(names):
        ent = minima["instances"][name]
        for s, (support, mk) in enumerate(
            (("point", "o"), ("point-wide", "^"), ("square", "s"), ("square-wide", "v"))
        ):
            ex = [e for e in ent[support]["excess"] if e is not None]
            xs = i + 0.15 * (s - 1.5) + np.zeros(len(ex))
            ax.plot(xs, np.array(ex) + 1e-3, mk, ms=3, alpha=0.5, label=support if i == 0 else None)
        ax.plot(
            [i - 0.35, i + 0.35],
            [ent["qp_excess"] + 1e-3] * 2,
            "k-",
            lw=2,
            label="joint QP" if i == 0 else None,
        )
    ax.set_xticks(range(len(names)), names, rotation=20, fontsize=7)
    ax.set_yscale("log")
    ax.set_ylabel("J - min J  (+1e-3)")
    ax.set_title("(2) NLP from random starts vs the joint QP")
    ax.legend(fontsize=7, ncol=3)
    fig.tight_layout()
    fig.savefig(outdir / "local_minima.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(6, 3.5))
    xs = np.arange(len(PLANNERS))
    for off, key in ((-0.2, "lateral_N"), (0.2, "sagittal_N")):
        vals = [push[n].get(key) or 0 for n in PLANNERS]
        ax.bar(xs + off, vals, 0.4, label=key.replace("_N", " (N)"))
    ax.set_xticks(xs, PLANNERS)
    ax.set_ylabel(f"largest push survived (N), 0.3 s, cap {push['settings']['cap_N']}")
    ax.set_title(f"(3) push at t = {push['settings']['main_phase_t_push_s']} s")
    ax.legend()
    fig.tight_layout()
    fig.savefig(outdir / "push.png", dpi=120)
    plt.close(fig)

    fig, ax = plt.subplots(figsize=(7, 3.5))
    t = [r["t"] for r in rows]
    ax.plot(t, [r["qp_excess"] for r in rows], "-", lw=1, label="joint QP")
    for ref in ("square", "point"):
        ax.plot(
            t,
            [np.nan if r[f"nlp_{ref}_excess"] is None else r[f"nlp_{ref}_excess"] for r in rows],
            "-",
            lw=1,
            label=f"NLP ({ref})",
        )
    ax.set_xlabel("t (s)")
    ax.set_ylabel("J - min J")
    ax.set_yscale("symlog", linthresh=1e-2)
    ax.legend()
    ax.set_title("(4) common objective on the same states")
    fig.tight_layout()
    fig.savefig(outdir / "cost.png", dpi=120)
    plt.close(fig)


def _push_part(args, quick: bool) -> dict:
    """Part (3): run the push study (or reuse its table) and read its figures."""
    from centauro_gait.studies.study import study_from_text

    text = quick_study(STUDY.read_text()) if quick else STUDY.read_text()
    study = study_from_text(text, str(STUDY), default_name="claims_push")
    return push_recovery(run_study_rows(text, str(STUDY), args), study)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--json", help="write the results to this JSON file")
    ap.add_argument("--out", default="bench_claims_out", help="directory for the PNG plots")
    ap.add_argument("--quick", action="store_true", help="small sizes (smoke run)")
    ap.add_argument(
        "--push-only", action="store_true", help="only part (3): the push study, its JSON"
    )
    add_study_args(ap, "claims_push")
    args = ap.parse_args()
    q = args.quick
    t_all = time.perf_counter()
    if args.push_only:
        push = _push_part(args, q)
        if args.json:
            Path(args.json).parent.mkdir(parents=True, exist_ok=True)
            Path(args.json).write_text(json.dumps({"push": push, "quick": q}, indent=1))
        return
    duration = 12.0 if q else 60.0
    speed, cons, rows = speed_and_cost(duration, plain_every=10 if q else 4)
    speed_raw = {"t": [r["t"] for r in rows]}
    speed_raw["qp"] = speed.pop("_qp_raw")
    speed_raw["nlp"] = speed.pop("_nlp_raw")
    print(f"(1) speed done ({time.perf_counter() - t_all:.0f} s)", flush=True)
    minima = local_minima(
        n_inits=5 if q else 50,
        instance_times=[6.0, 10.0] if q else [6.0, 12.5, 25.0, 33.5, 45.0],
        push_times=[8.3] if q else [8.15, 8.3, 8.6],
    )
    print(f"(2) local minima done ({time.perf_counter() - t_all:.0f} s)", flush=True)
    push = _push_part(args, q)
    print(f"(3) push done ({time.perf_counter() - t_all:.0f} s)", flush=True)
    result = {
        "speed": speed,
        "local_minima": {k: v for k, v in minima.items()},
        "push": push,
        "conservativeness": cons,
        "quick": q,
        "wall_time_s": time.perf_counter() - t_all,
    }
    _table(result)
    if args.json:
        Path(args.json).parent.mkdir(parents=True, exist_ok=True)
        Path(args.json).write_text(json.dumps(result, indent=1, default=float))
    plots(Path(args.out), rows, speed_raw, minima, push)


def _table(r: dict) -> None:
    s = r["speed"]
    print("\n(1) time per iteration, same states (ms)     median    p95")
    for key, lab in (("joint_qp", "joint QP"), ("nlp_point_slsqp", "NLP point (SLSQP)")):
        for part in ("iteration", "solve"):
            st = s[key][part]
            print(f"    {lab:20s} {part:9s}          {st['median_ms']:7.2f} {st['p95_ms']:7.2f}")
    st = s["nlp_square_slsqp"]["iteration"]
    lab = "NLP square (SLSQP)"
    print(f"    {lab:20s} iteration          {st['median_ms']:7.2f} {st['p95_ms']:7.2f}")
    if s.get("nlp_point_slsqp_unpreconditioned"):
        st = s["nlp_point_slsqp_unpreconditioned"]["solve"]
        print(
            f"    {'NLP point, no precond':20s} solve              "
            f"{st['median_ms']:7.2f} {st['p95_ms']:7.2f}"
        )
    print(
        f"    ratio NLP/QP per iteration: median {s['ratio_nlp_over_qp_median']:.2f}, "
        f"p95 {s['ratio_nlp_over_qp_p95']:.2f}"
    )
    print("\n(2) NLP from random starts      runs  failed  worse-min  worse-than-QP")
    for sup, tt in r["local_minima"]["totals"].items():
        print(
            f"    {sup:12s}              {tt['runs']:5d}  {tt['failed']:6d}  {tt['worse']:9d}"
            f"  {tt['worse_than_qp']:13d}"
        )
    print("\n(3) largest push survived (N)   lateral(-y)  sagittal(+x)   [min over phases]")
    for n in PLANNERS:
        e = r["push"][n]
        print(
            f"    {n:8s}                    {e.get('lateral_N')!s:>8}  {e.get('sagittal_N')!s:>10}"
            f"     [{e['lateral_min_over_phases_N']}, {e['sagittal_min_over_phases_N']}]"
        )
    c = r["conservativeness"]
    print("\n(4) cost lost by the QP (excess J - min J)   median QP   median NLP   median lost")
    for ref in ("square", "point"):
        e = c[f"vs_nlp_{ref}"]
        print(
            f"    vs NLP {ref:6s} ({e['states_both_ok']} states)       {e['qp_excess_median']:9.3f}"
            f"   {e['nlp_excess_median']:10.3f}   {e['cost_lost_median']:11.3f}"
        )


if __name__ == "__main__":
    main()
