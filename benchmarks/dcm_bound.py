"""The DCM bound of the fall detector (``walk.safety.DCM_BOUND``): healthy walks against falls.

    python benchmarks/dcm_bound.py --json docs/data/dcm_bound.json

Walks with the detector's DCM and speed tests switched off (the ZMP tests stay) and records,
per walk, the largest distance of the divergent component ξ = c + ċ/ω outside the support
polygon of the stance feet (``walk.safety.support_hull``):

* healthy: the ``report`` and ``report-push`` scenarios, six random walks within v_max with
  one push ≤ 80 N (seed 16), 24 random walks with one 100-150 N push (seed 7; those that do not
  fall are survivors);
* falls: the issue's 14 s adaptive walk (T 2.07 s, β 0.759, ...), its point-support walk that
  fell without a push, and 150 N / 1500 N lateral pushes at 4 s. The two issue walks use
  parameter sets that ``planning.feasibility`` now refuses; the script walks them with that
  check off, since it measures the detector, not the planner.

Prints the largest healthy excursion and the excursions of the falls before they fell.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

import centauro_gait.planning.mpc as mpc_module
import centauro_gait.walk.safety as safety
from centauro_gait.scenario import Push, Scenario, Segment, load_scenario
from centauro_gait.walk.runner import run_scenario


def excursions(tr) -> np.ndarray:
    """(K,) distance (m) of ξ outside the stance polygon at every knot (< 0 inside)."""
    p = tr.params
    out = []
    for k in range(len(tr.t)):
        x = np.concatenate([tr.com[k], tr.com_vel[k], tr.com_acc[k]])
        hull = safety.support_hull(tr.feet[k], tr.stance[k], p)
        out.append(-safety.signed_distance(safety.dcm(x, p.omega), hull)[0])
    return np.array(out)


def healthy_walks() -> dict[str, Scenario]:
    walks = {"report": load_scenario("report"), "report-push": load_scenario("report-push")}
    rng = np.random.default_rng(16)
    for i in range(6):
        segs, t = [Segment(0.0, (0.0, 0.0))], 1.0
        for _ in range(2):
            v = (float(rng.uniform(-0.15, 0.15)), float(rng.uniform(-0.1, 0.1)))
            segs.append(Segment(round(t, 2), v))
            t += float(rng.uniform(3, 5))
        f = rng.uniform(-80, 80, 2)
        push = (Push(float(rng.uniform(2, t - 1)), 0.3, tuple(map(float, f))),)
        part = str(rng.choice(["front-back", "left-right", "adaptive"]))
        walks[f"random{i}"] = Scenario(
            f"random{i}", round(t + 1, 2), tuple(segs), push, {"partition": part}
        )
    rng = np.random.default_rng(7)
    for i in range(24):
        F, ang, t0 = rng.uniform(100, 150), rng.uniform(0, 2 * np.pi), rng.uniform(3, 5)
        v = (float(rng.uniform(-0.15, 0.15)), float(rng.uniform(-0.1, 0.1)))
        push = (Push(float(t0), 0.3, (float(F * np.cos(ang)), float(F * np.sin(ang)))),)
        part = ["front-back", "left-right", "adaptive"][i % 3]
        segs = (Segment(0.0, (0.0, 0.0)), Segment(1.0, v))
        walks[f"push{i}"] = Scenario(f"push{i}", 8.0, segs, push, {"partition": part})
    return walks


def fall_walks() -> dict[str, Scenario]:
    issue = dict(partition="adaptive", T=2.07, beta=0.759, zmp_margin=0.0237)
    issue.update(stance_length=0.791, stance_width=0.663)
    segs = (
        Segment(0.0, (0.0, 0.0)),
        Segment(1.0, (-0.087, -0.069)),
        Segment(7.0, (-0.111, -0.035)),
    )
    point = dict(partition="adaptive", T=2.8, beta=0.776, zmp_margin=0.025, support="point")
    point.update(stance_length=0.936, stance_width=0.574)
    fwd = (Segment(0.0, (0.0, 0.0)), Segment(1.0, (0.1, 0.0)))
    return {
        "issue16-1": Scenario("issue16-1", 14.0, segs, (Push(1.15, 0.3, (112.0, 0.0)),), issue),
        "issue16-3": Scenario("issue16-3", 8.0, (Segment(0.0, (0.0, 0.016)),), (), point),
        "push-150": Scenario("push-150", 10.0, fwd, (Push(4.0, 0.3, (0.0, 150.0)),)),
        "push-1500": Scenario("push-1500", 10.0, fwd, (Push(4.0, 0.3, (0.0, -1500.0)),)),
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--json", type=Path, help="write the figures here")
    args = ap.parse_args(argv)
    safety.DCM_BOUND = np.inf  # measure: do not stop on the DCM or the speed
    safety.SPEED_FACTOR = np.inf
    mpc_module.check_walkable = lambda params: None  # the issue's sets are refused now
    res: dict = {"healthy": {}, "falls": {}}
    for group, walks in (("healthy", healthy_walks()), ("falls", fall_walks())):
        for name, sc in walks.items():
            tr = run_scenario(sc)
            e = excursions(tr)
            res[group][name] = {
                "fall": tr.fall,
                "knots": len(tr.t),
                "max_dcm_excursion_m": float(e.max()) if len(e) else None,
            }
            print(group, name, res[group][name], flush=True)
    ok = [r["max_dcm_excursion_m"] for r in res["healthy"].values() if r["fall"] is None]
    res["largest_healthy_excursion_m"] = max(ok)
    res["dcm_bound_m"] = 0.40
    print(f"largest excursion of a walk that did not fall: {max(ok):.3f} m; bound 0.40 m")
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        args.json.write_text(json.dumps(res, indent=1, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
