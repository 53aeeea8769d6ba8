"""Front-back vs left-right vs adaptive partition over forward, lateral, diagonal and
direction-changing walks (issue 8).

    python benchmarks/bench_lateral.py [--json FILE] [--out DIR]

Per walk and mode, per axis: RMS tracking error of the zero-phase 0.2 Hz low-pass filtered CoM
velocity (as in the report's Fig 2) and peak-to-peak oscillation of the raw velocity, both over
the second half of every walking segment (6 strides long, so the half holds whole strides);
the mean speed along the reference relative to it (signed, the worst segment); the largest ZMP
jump between consecutive knots; constraint violations (ZMP outside the
δp-square hull or the point-contact polygon, footspan). A Fig 2-like plot per mode.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

from centauro_gait.legs import FOOTSPAN_PAIRS
from centauro_gait.plots.walk import lowpass, save_figure, velocity_figure
from centauro_gait.scenario import Scenario, Segment
from centauro_gait.walk.metrics import zmp_margins
from centauro_gait.walk.runner import run_scenario

SEG = 18.0
WALKS = {
    "forward": [(0.1, 0.0)],
    "lateral": [(0.0, 0.08)],
    "diagonal": [(0.07, 0.05)],
    "changing": [(0.1, 0.0), (0.0, -0.08), (-0.08, 0.0), (0.0, 0.08)],
}
#: partition modes compared; "adaptive-<rule>" is partition="adaptive", adaptive_rule=<rule>
MODES = ("front-back", "left-right", "adaptive-cost", "adaptive-direction")
EXTRA: dict = {}


def scenario(name: str, mode: str) -> Scenario:
    segs, t = [Segment(0.0, (0.0, 0.0))], 2.0
    for v in WALKS[name]:
        segs.append(Segment(t, v))
        t += SEG
    params = {"partition": mode}
    if mode.startswith("adaptive-"):
        params = {"partition": "adaptive", "adaptive_rule": mode.split("-", 1)[1]}
    return Scenario(f"{name}-{mode}", t, tuple(segs), (), {**params, **EXTRA})


def figures(tr) -> dict:
    p = tr.params
    vf = lowpass(tr.com_vel, p.dt)
    err, osc, bias = np.zeros(2), np.zeros(2), 0.0
    for start, end, v in tr.scenario.segment_bounds():
        if not np.any(v):
            continue
        sel = (tr.t >= 0.5 * (start + end)) & (tr.t < end)
        if not np.any(sel):  # the walk fell before this segment's second half
            continue
        err = np.maximum(err, np.sqrt(np.mean((vf[sel] - v) ** 2, axis=0)))
        osc = np.maximum(osc, np.ptp(tr.com_vel[sel], axis=0))
        # mean speed along the reference, relative to it (steady-state error, signed)
        along = float(np.mean(tr.com_vel[sel] @ v) / (v @ v)) - 1.0
        bias = along if abs(along) > abs(bias) else bias
    m_sq, m_pt = zmp_margins(tr.zmp, tr.feet, tr.stance, p.delta_p)
    fs = 0.0
    for idx, (i, j) in enumerate(FOOTSPAN_PAIRS):
        lo, hi = p.footspan_bounds(idx)
        d = tr.footholds[:, i] - tr.footholds[:, j]
        fs = max(fs, float(np.max(lo - d)), float(np.max(d - hi)))
    return {
        "filtered_rms_error": err.tolist(),
        "oscillation_p2p": osc.tolist(),
        "mean_speed_error": bias,
        "max_zmp_jump": float(np.linalg.norm(np.diff(tr.zmp, axis=0), axis=1).max()),
        "square_hull_violations": int((m_sq < -1e-6).sum()),
        "point_polygon_violations": int((m_pt < -1e-6).sum()),
        "footspan_violation": max(fs, 0.0),
        "recovered_knots": int(np.sum(tr.recovered)),
        "fall": tr.fall,
        "partitions": tr.extra.get("partitions", []),
        "mpc_median_ms": float(np.median(tr.mpc_time) * 1e3),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--json")
    ap.add_argument("--out", default="bench_lateral")
    ap.add_argument("--support", default=None, help="Params.support (default: the default)")
    ap.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a Params field for every run (VALUE in JSON, e.g. stance_length=0.8)",
    )
    ap.add_argument("--walks", default=",".join(WALKS), help="comma-separated subset of walks")
    ap.add_argument("--modes", default=",".join(MODES), help="comma-separated subset of modes")
    args = ap.parse_args()
    if args.support:
        EXTRA["support"] = args.support
    for item in args.set:
        name, _, value = item.partition("=")
        EXTRA[name] = json.loads(value)
    walks, modes = args.walks.split(","), args.modes.split(",")
    for name in walks:
        if name not in WALKS:
            ap.error(f"--walks: unknown walk {name!r}, choose from {list(WALKS)}")
    for mode in modes:
        if mode not in MODES:
            ap.error(f"--modes: unknown mode {mode!r}, choose from {list(MODES)}")
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    res: dict = {}
    for name in walks:
        for mode in modes:
            tr = run_scenario(scenario(name, mode))
            res.setdefault(name, {})[mode] = f = figures(tr)
            if name == "changing":
                title = f"direction changes, partition {mode}"
                save_figure(velocity_figure(tr, [], title), out / f"fig2_{mode}.png")
            used = sorted({q for _, q in f["partitions"]})
            print(
                f"{name:>9} {mode:>18}  filtered err x/y "
                f"{f['filtered_rms_error'][0] * 1e3:6.2f}/{f['filtered_rms_error'][1] * 1e3:6.2f}"
                f" mm/s  p2p x/y {f['oscillation_p2p'][0] * 1e3:6.1f}/"
                f"{f['oscillation_p2p'][1] * 1e3:6.1f} mm/s  mean speed "
                f"{f['mean_speed_error'] * 100:+5.1f} %  zmp jump "
                f"{f['max_zmp_jump'] * 1e3:5.1f} mm  viol sq/pt/fs {f['square_hull_violations']}/"
                f"{f['point_polygon_violations']}/{f['footspan_violation']:.1e}"
                + f"  partitions {'+'.join(used)} ({len(f['partitions']) - 1} switches)"
                + (f"  FELL at {f['fall']['t']:.2f} s" if f["fall"] else "")
            )
    if args.json:
        Path(args.json).write_text(json.dumps(res, indent=2))


if __name__ == "__main__":
    main()
