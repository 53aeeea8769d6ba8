"""Random study of the feasibility check: refused parameter sets versus walks that fall.

Draws ``--n`` random valid parameter sets (T 2-4 s, β 0.75-0.9, zmp_margin 0-3 cm, stance
0.8-1.0 × 0.4-0.6 m, α 0.3-0.7 (0.5 for "adaptive"), every partition and support; one in
three with the gait events on the knots: T/4 and (β - 3/4)T whole multiples of Δt), asks
:func:`centauro_gait.planning.feasibility.refusal` whether each is walkable, and walks every one
of them anyway (the check bypassed for the study) on three short scenarios without pushes at
small speeds (a mixed 14 s walk forward, lateral, diagonal and stop; 8 s at a random speed of
1-8 cm/s in a random direction; 6 s at 1.6 cm/s lateral), stopping at the first fall.

A walk *falls* when the runner reports a fall or when this script's own checker, written from
the executed trajectory only (shapely, not the planner's matrices), sees

* the ZMP more than 1 mm outside the support at a knot or at 1/4, 1/2, 3/4 of an interval (the
  cubic ZMP of the executed jerk; the stance of the interval's first knot): the wheels' point
  polygon for ``support="point"``/``"hybrid"``, the hull of the δp-squares for ``"report"``;
* a CoM speed above 1 m/s (5 × v_max: the CoM runs away), or a non-finite state.

Writes the confusion matrix (refused/accepted × fell/walked) and every draw to ``--json``
(default ``docs/data/feasibility.json``)::

    python benchmarks/feasibility_study.py --n 200 --seed 0 --json docs/data/feasibility.json
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path
from unittest import mock

import numpy as np
import shapely
from shapely.geometry import MultiPoint, Point, box

from centauro_gait import Params, Scenario, Segment, run_scenario
from centauro_gait.planning.feasibility import FOUR_STANCE_MIN, four_stance_time, refusal

#: ZMP excursion (m) beyond which a knot counts as a fall.
TOL = 1e-3
#: CoM speed (m/s) beyond which the CoM runs away.
SPEED_MAX = 1.0
#: Points per interval at which the executed cubic ZMP is checked.
N_SUB = 4


def draw(rng: np.random.Generator, dt: float = 0.05) -> dict:
    """One random valid parameter set (the ranges of issue 16's sweep); one in three with T/4
    and (β - 3/4)T rounded to whole multiples of Δt (gait events on the knots)."""
    partition = str(rng.choice(["front-back", "left-right", "adaptive"]))
    alpha = 0.5 if partition == "adaptive" else float(rng.uniform(0.3, 0.7))
    T, beta = float(rng.uniform(2.0, 4.0)), float(rng.uniform(0.75, 0.9))
    if rng.uniform() < 1.0 / 3.0:
        T = round(T / (4 * dt)) * 4 * dt
        beta = 0.75 + round((beta - 0.75) * T / dt) * dt / T
    return {
        "T": T,
        "beta": beta,
        "zmp_margin": float(rng.uniform(0.0, 0.03)),
        "stance_length": float(rng.uniform(0.8, 1.0)),
        "stance_width": float(rng.uniform(0.4, 0.6)),
        "alpha": alpha,
        "partition": partition,
        "support": str(rng.choice(["hybrid", "point", "report"])),
    }


def scenarios(rng: np.random.Generator) -> list[Scenario]:
    """The three short walks without pushes (the second at a random small velocity)."""
    ang, speed = rng.uniform(0.0, 2.0 * np.pi), rng.uniform(0.01, 0.08)
    v = (float(speed * np.cos(ang)), float(speed * np.sin(ang)))
    mixed = (
        Segment(0.0, (0.0, 0.0)),
        Segment(0.5, (0.1, 0.0)),
        Segment(4.5, (0.0, 0.05)),
        Segment(8.5, (-0.06, 0.03)),
        Segment(12.0, (0.0, 0.0)),
    )
    return [
        Scenario(name="mixed", duration=14.0, segments=mixed),
        Scenario(name="random", duration=8.0, segments=(Segment(0.0, v),)),
        Scenario(name="slow-lateral", duration=6.0, segments=(Segment(0.0, (0.0, 0.016)),)),
    ]


def _support(feet: np.ndarray, p: Params) -> shapely.Geometry:
    if p.support == "report":
        hx, hy = 0.5 * p.delta_p[0], 0.5 * p.delta_p[1]
        squares = [box(x - hx, y - hy, x + hx, y + hy) for x, y in feet]
        return shapely.union_all(squares).convex_hull
    return MultiPoint([tuple(map(float, f)) for f in feet]).convex_hull


def _margin(z: np.ndarray, poly: shapely.Geometry) -> float:
    pt = Point(float(z[0]), float(z[1]))
    d = poly.exterior.distance(pt) if poly.geom_type == "Polygon" else poly.distance(pt)
    return d if poly.covers(pt) else -d


def first_fall(tr, p: Params) -> dict | None:
    """The first sign of a fall in the executed trajectory ``tr`` (None: it walked)."""
    w2 = p.omega**2
    for k in range(len(tr.t)):
        c, v, a, j = tr.com[k], tr.com_vel[k], tr.com_acc[k], tr.jerk[k]
        if not (np.all(np.isfinite(c)) and np.all(np.isfinite(v)) and np.all(np.isfinite(a))):
            return {"t": float(tr.t[k]), "reason": "non-finite state"}
        if np.linalg.norm(v) > SPEED_MAX:
            return {"t": float(tr.t[k]), "reason": f"CoM speed above {SPEED_MAX} m/s"}
        poly = _support(tr.feet[k][tr.stance[k]], p)
        for i in range(N_SUB):
            tau = i * p.dt / N_SUB
            z = c + v * tau + a * tau**2 / 2 + j * tau**3 / 6 - (a + j * tau) / w2
            m = _margin(z, poly)
            if m < -TOL:
                where = "at a knot" if i == 0 else "between knots"
                return {"t": float(tr.t[k] + tau), "reason": f"ZMP {-m * 1e3:.1f} mm out {where}"}
    return None


def walk_all(p: Params, rng: np.random.Generator) -> dict:
    """Walk the three scenarios (the check bypassed); the first fall, if any."""
    t0 = time.perf_counter()
    with mock.patch("centauro_gait.planning.mpc.check_walkable", lambda params: None):
        for sc in scenarios(rng):
            tr = run_scenario(sc, params=p)
            fall = tr.fall and {"t": float(tr.fall["t"]), "reason": "runner: " + tr.fall["reason"]}
            fall = fall or first_fall(tr, p)
            if fall:
                return {"fell": True, "scenario": sc.name, **fall, "time": time.perf_counter() - t0}
    return {"fell": False, "time": time.perf_counter() - t0}


def _rule(msg: str | None) -> str | None:
    if msg is None:
        return None
    if "four-stance" in msg:
        return "four-stance"
    if "support='report'" in msg:
        return "report-grid"
    return "other"


def study(n: int, seed: int) -> dict:
    rng = np.random.default_rng(seed)
    draws = []
    for i in range(n):
        d = draw(rng)
        p = Params(**d)
        msg = refusal(p)
        res = walk_all(p, rng)
        draws.append({"params": d, "four_stance_s": four_stance_time(p), "refused": msg,
                      "rule": _rule(msg), **res})  # fmt: skip
        tag = ("refused" if msg else "accepted") + ("&fell" if res["fell"] else "&walked")
        print(f"{i:4d} {tag:16s} {d['support']:6s} {d['partition']:10s} "
              f"4s={four_stance_time(p):.3f} {res.get('reason', '')}", flush=True)  # fmt: skip
    return summarise(draws, n, seed)


def summarise(draws: list[dict], n: int, seed: int) -> dict:
    def count(refused: bool, fell: bool, **where) -> int:
        return sum(
            (d["refused"] is not None) == refused
            and d["fell"] == fell
            and all(d["params"][k] == v for k, v in where.items())
            for d in draws
        )

    matrix = {
        f"{'refused' if r else 'accepted'}&{'fell' if f else 'walked'}": count(r, f)
        for r in (True, False)
        for f in (True, False)
    }
    per_support = {
        s: {
            f"{'refused' if r else 'accepted'}&{'fell' if f else 'walked'}": count(r, f, support=s)
            for r in (True, False)
            for f in (True, False)
        }
        for s in ("hybrid", "point", "report")
    }
    rules = {}
    for d in draws:
        if d["rule"]:
            rules.setdefault(d["rule"], {"fell": 0, "walked": 0})
            rules[d["rule"]]["fell" if d["fell"] else "walked"] += 1
    return {
        "command": f"python benchmarks/feasibility_study.py --n {n} --seed {seed}",
        "n": n,
        "seed": seed,
        "four_stance_min_s": FOUR_STANCE_MIN,
        "zmp_tolerance_m": TOL,
        "speed_max_m_s": SPEED_MAX,
        "confusion": matrix,
        "confusion_per_support": per_support,
        "refused_by_rule": rules,
        "walk_time_s": {
            "median": float(np.median([d["time"] for d in draws])),
            "max": float(np.max([d["time"] for d in draws])),
        },  # fmt: skip
        "draws": draws,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=200, help="number of random parameter sets")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--json", type=Path, default=Path("docs/data/feasibility.json"))
    args = ap.parse_args(argv)
    out = study(args.n, args.seed)
    args.json.parent.mkdir(parents=True, exist_ok=True)
    tmp = args.json.with_suffix(".json.tmp")
    tmp.write_text(json.dumps(out, indent=1) + "\n")
    tmp.replace(args.json)
    print(json.dumps(out["confusion"]), file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
