"""The numbers that docs/figures.md quotes next to Figs 2-5, measured on the full walks.

    python benchmarks/figure_numbers.py --json docs/data/figures.json

Same computations as the notebooks of ``examples/`` (which draw the figures at docs build
time): Fig 2 the mean velocity over the second half of each ``report`` segment and the raw
peak-to-peak velocity; Fig 3 how many distinct Hessians the naive path builds (the report calls
the Hessian constant; here it changes with the gait phase); Fig 4 the deviation that the push
of ``report-push`` causes against ``report``; Fig 5 the ZMP margins of the forward segment with
the default support and with the report's form; Fig 6 the IK tracking errors (``--no-ik``:
not). One run, load quoted.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import time

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

import centauro_gait as cg  # noqa: E402
from centauro_gait.walk.metrics import segment_tracking, zmp_margins  # noqa: E402


def fig2(traj, scenario) -> dict:
    t, v = traj.t, traj.com_vel
    segments = []
    for seg in segment_tracking(t, v, scenario, v_ref=traj.v_ref):
        sel = (t >= 0.5 * (seg["start"] + seg["end"])) & (t < seg["end"])
        segments.append(
            {
                **{k: seg[k] for k in ("start", "end", "v_ref", "v_mean", "rel_error")},
                "ptp_x": float(np.ptp(v[sel, 0])),
                "ptp_y": float(np.ptp(v[sel, 1])),
            }
        )
    return {"segments": segments}


def fig3(scenario, iterations: int) -> dict:
    """Distinct Hessians of the naive path (bytes hash) over the first walking iterations."""
    params = scenario.make_params()
    mpc = cg.WalkingMPC(params, fast=False)
    from centauro_gait.planning.cart_table import discretize

    A_d, B_d = discretize(params.dt)
    x, seen, n = np.zeros(6), set(), 0
    k = int(round(3.0 / params.dt))  # `report` stands still for its first 3 s
    for i in range(k + iterations):
        plan = mpc.step(x, scenario.v_ref(i * params.dt))
        x = A_d @ x + B_d @ plan.jerk[0]
        if i >= k:
            seen.add(hashlib.sha1(np.ascontiguousarray(mpc.last_qp.H).tobytes()).hexdigest())
            n += 1
    return {"iterations": n, "from_t": 3.0, "distinct_hessians": len(seen)}


def fig4(nom, push) -> dict:
    (pu,) = push.scenario.pushes
    n = min(len(nom.t), len(push.t))
    dy = push.com[:n, 1] - nom.com[:n, 1]
    after = nom.t[:n] >= pu.start
    df = push.footholds[:n] - nom.footholds[:n]
    return {
        "push_start": pu.start,
        "com_dev_max_y": float(np.abs(dy).max()),
        "foothold_dev_min_y": float(df[after, :, 1].min()),
        "foothold_dev_max_abs": float(np.abs(df[after, :, :2]).max()),
        "recovered_plans": int(np.sum(push.recovered)),
        "com_dev_end_y": float(dy[-1]),
    }


def fig5(t_start: float = 3.0, t_end: float = 21.0) -> dict:
    out = {"t_start": t_start, "t_end": t_end}
    for support in ("hybrid", "report"):
        sc = dataclasses.replace(
            cg.load_scenario("report"), duration=t_end, params={"support": support}
        )
        traj = cg.run_scenario(sc)
        sel = (traj.t >= t_start) & (traj.t < t_end)
        m_sq, m_pt = zmp_margins(
            traj.zmp[sel], traj.feet[sel], traj.stance[sel], traj.params.delta_p
        )
        out[support] = {
            "knots": int(sel.sum()),
            "point_margin_min": float(m_pt.min()),
            "knots_outside_point": int((m_pt < 0).sum()),
            "square_margin_min": float(m_sq.min()),
        }
    return out


def fig6(seconds: float = 39.0, rate: float = 1000.0) -> dict:
    """The IK of the first ``seconds`` of ``report`` (the walk Fig 6 draws): its summary."""
    import tempfile
    from pathlib import Path

    from centauro_gait.walk.output import write_walk
    from centauro_gait.wholebody.pipeline import run_ik_on_dir

    with tempfile.TemporaryDirectory() as tmp:
        traj = cg.run_scenario(dataclasses.replace(cg.load_scenario("report"), duration=seconds))
        write_walk(traj, Path(tmp))
        ik = run_ik_on_dir(Path(tmp), rate=rate, progress=False)
        return {"seconds": seconds, "rate_hz": rate, **ik.summary()}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", default="docs/data/figures.json")
    ap.add_argument("--hessian-iterations", type=int, default=120)
    ap.add_argument("--no-ik", action="store_true", help="leave Fig 6 (the 1 kHz IK) out")
    args = ap.parse_args()
    t0 = time.perf_counter()
    out = {"uptime_before": os.popen("uptime").read().strip()}
    report = cg.load_scenario("report")
    nom = cg.run_scenario(report)
    push = cg.run_scenario(cg.load_scenario("report-push"))
    assert nom.fall is None and push.fall is None
    out["fig2"] = fig2(nom, report)
    out["fig3"] = fig3(report, args.hessian_iterations)
    out["fig4"] = fig4(nom, push)
    out["fig5"] = fig5()
    if not args.no_ik:
        out["fig6"] = fig6()
    out["uptime_after"] = os.popen("uptime").read().strip()
    out["seconds"] = time.perf_counter() - t0
    with open(args.json, "w") as fh:
        json.dump(out, fh, indent=2)
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
