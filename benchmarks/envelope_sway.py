"""The CoM's sway with the stride at low speed, and what it does to a second-half mean.

``python benchmarks/envelope_sway.py --json docs/data/envelope_sway.json`` walks a few cells of
the envelope grid at 0.2 × the envelope (20 s from rest, as ``bench_envelope.py``) and measures,
from the written ``trajectory.npz`` only:

* ``v_strides``: the mean CoM velocity over the whole strides of the second half
  (:func:`envelope_cells.whole_strides_mean`) and ``v_half``: over the plain second half;
* ``sway``: half the peak-to-peak of c(t) - c(t_0) - v_strides (t - t_0) over those strides, per
  world axis (m): the periodic part of the motion, which does not shrink with the speed;
* ``phase_term``: (v_half - v_strides), the part of the second-half mean that is the sway's phase
  at 10 s and 20 s (m/s).
"""

from __future__ import annotations

import argparse
import json
import math
import sys
import tempfile
import warnings
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from envelope_cells import whole_strides_mean  # noqa: E402

#: (partition, α, direction in degrees, rule) of the cells walked. Rule ``"now"``: the defaults;
#: ``"before"``: the across inset of both pairs set to ``Params.inset`` (min(α, 1 - α) for both
#: systems, the rule before ``Params.inset_across``; at 292.5° both pairs are across, so this is
#: that rule exactly: the cell of docs/data/envelope_before.json walked then).
CELLS = (
    ("left-right", 0.5, 270.0, "now"),
    ("left-right", 0.4, 270.0, "now"),
    ("left-right", 0.4, 292.5, "now"),
    ("left-right", 0.4, 292.5, "before"),
    ("left-right", 0.4, 0.0, "now"),
)


def sway_cell(
    partition: str, alpha: float, angle: float, rule: str, duration: float = 20.0
) -> dict:
    from centauro_gait import Params
    from centauro_gait.scenario import Scenario, Segment
    from centauro_gait.walk.output import write_walk
    from centauro_gait.walk.runner import run_scenario

    params = {"partition": partition, "alpha": alpha}
    if rule == "before":
        params["designation_inset"] = Params(**params).inset
    u = np.array([math.cos(math.radians(angle)), math.sin(math.radians(angle))])
    v = 0.2 * Params(**params).max_speed(u) * u
    sc = Scenario("sway", duration, (Segment(0.0, tuple(v)),), params=params)
    with warnings.catch_warnings(), tempfile.TemporaryDirectory() as tmp:
        warnings.simplefilter("ignore")
        write_walk(run_scenario(sc), tmp)
        with np.load(Path(tmp) / "trajectory.npz") as z:
            a = {k: z[k] for k in z.files}
    t = a["t"]
    lands = np.flatnonzero(~a["stance"][:-1, 0] & a["stance"][1:, 0])
    stride = float(np.median(np.diff(t[lands])[-3:]))
    strides = whole_strides_mean(a, stride, duration)
    half = a["com_vel"][t >= 0.5 * duration - 1e-9].mean(axis=0)
    end = t[-1] + float(a["dt"])
    sel = t >= end - math.floor(0.5 * duration / stride + 1e-9) * stride - 1e-9
    r = a["com"][sel] - a["com"][sel][0] - strides * (t[sel] - t[sel][0])[:, None]
    speed = float(np.linalg.norm(v))
    return {
        "config": f"{partition}-{alpha}",
        "angle_deg": angle,
        "rule": rule,
        "v_ref": v.tolist(),
        "stride_time": stride,
        "v_strides": strides.tolist(),
        "v_half": half.tolist(),
        "rel_error_strides": float(np.linalg.norm(strides - v) / speed),
        "rel_error_half": float(np.linalg.norm(half - v) / speed),
        "sway": (0.5 * (r.max(axis=0) - r.min(axis=0))).tolist(),
        "phase_term": (half - strides).tolist(),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", type=Path)
    args = ap.parse_args(argv)
    cells = [sway_cell(*c) for c in CELLS]
    for c in cells:
        print(json.dumps(c))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        command = "python benchmarks/envelope_sway.py " + " ".join(argv or sys.argv[1:])
        args.json.write_text(json.dumps({"command": command, "cells": cells}, indent=1) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
