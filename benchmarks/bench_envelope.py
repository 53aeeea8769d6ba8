"""The speed envelope walked: every direction, every speed up to the envelope, every partition.

``python benchmarks/bench_envelope.py --json docs/data/envelope.json --figure
docs/img/envelope_polar.png`` walks, for front-back, left-right (α 0.4/0.5/0.6) and adaptive
(α 0.5, the only one it accepts), 16 directions × 5 speeds: 0.2, 0.4, 0.6, 0.8 of the
envelope ``Params.max_speed(direction)`` and a command 1.25 × the envelope (clipped onto it), 20 s
from rest each. Per cell, from the written ``trajectory.npz`` / ``summary.json``:

* the mean CoM velocity over the second half against the clipped reference ``v_ref`` of the file:
  ``rel_error`` = |mean - v_ref| / |v_ref|, within 10 % (forward, backward, diagonal) or 20 %
  (lateral: ±y). The mean is taken over the whole strides of the second half (the last
  ⌊10 s / T_s⌋ strides, T_s measured in the file, :func:`envelope_cells.whole_strides_mean`): the
  CoM sways with the stride by centimetres at every speed (±3 cm across the walking direction
  with α = 0.4, ±1 cm with α = ½), so the fraction of a stride that 10 s leaves over (a third
  of a 3 s stride) added up to 3 mm/s of that sway's phase to the mean, 14 % of a 0.024 m/s
  reference. The plain second-half mean is kept as ``v_mean_half`` / ``rel_error_half``;
* no violation, checked by ``benchmarks/check_run.py`` (numpy/json/shapely on the files only:
  ZMP in the wheels' polygon at knots, footspan (26), ≥ 3 feet, records, DCM) and between knots
  by :func:`between_knots` here: check_run dates a stance change inside an interval from the
  Table 1 T (events at i T/4 and i T/4 + (β - 3/4)T) and, finding none for a shortened slot,
  drops the leg from the interval's support. In these walks every lift-off and touchdown falls
  on a knot (T/4 and (β - 3/4)T whole multiples of Δt in the file's parameters, slots shortened
  by whole Δt), so over [t_k, t_k+1] exactly the legs standing at t_k stand (a leg lifting off
  leaves at t_k+1, a landing one arrives at t_k+1): the executed ZMP cubic, sampled at 20 instants,
  must lie in the hull of those wheels (1 mm, shapely);
* the clip: ``cmd`` as given, ``v_ref`` on the envelope, ``summary["clipped"]`` for the last speed.

``--limits`` adds what limits the speed with the Table 1 stride (``stride_mode="fixed"``,
``v_max`` lifted): forward, lateral and diagonal at 0.05…0.3 m/s; ``--inset`` the low-speed
walks along the auxiliary pairs with the square-based designation inset of the last release
against the current one. The worst cell is printed; the JSON holds every cell. ``--directions``,
``--fractions``, ``--configs``, ``--duration`` shrink the grid for a quick look.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from envelope_cells import (  # noqa: E402
    CONFIGS,
    FRACTIONS,
    binding_cell,
    binding_tasks,
    constants,
    envelope_tasks,
    inset_tasks,
    limit_tasks,
    summarise,
    walk_cell,
)
from envelope_render import polar_figure, render_doc  # noqa: E402


def _key(c: dict) -> str:
    """What identifies a cell across runs (an appended run replaces the same cells)."""
    fields = ("section", "config", "angle_deg", "fraction", "cmd", "variant", "inset", "walk")
    return json.dumps([c.get(f) for f in fields])


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--json", type=Path)
    ap.add_argument("--figure", type=Path)
    ap.add_argument("--directions", type=int, default=16)
    ap.add_argument("--fractions", type=float, nargs="+", default=list(FRACTIONS))
    ap.add_argument("--configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--duration", type=float, default=20.0)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--limits", action="store_true", help="also the fixed-stride limit walks")
    ap.add_argument("--limit-configs", nargs="+", default=list(CONFIGS), choices=list(CONFIGS))
    ap.add_argument("--inset", action="store_true", help="also the designation-inset walks")
    ap.add_argument("--binding", action="store_true", help="also the active-constraint walks")
    ap.add_argument("--no-grid", action="store_true", help="without the envelope grid")
    ap.add_argument("--odd", action="store_true", help="only the odd directions (with --append)")
    ap.add_argument("--append", action="store_true", help="keep the JSON's other sections")
    ap.add_argument(
        "--render",
        type=Path,
        help="only rewrite the tables of this markdown file from the --json file",
    )
    args = ap.parse_args(argv)
    if args.render:
        render_doc(args.json, args.render)
        if args.figure:
            polar_figure(json.loads(args.json.read_text())["cells"], args.figure)
        return 0
    tasks = [] if args.no_grid else envelope_tasks(args)
    tasks += limit_tasks(args) if args.limits else []
    tasks += inset_tasks(args) if args.inset else []
    binding = binding_tasks(args) if args.binding else []
    t0 = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        cells = list(pool.map(walk_cell, tasks, chunksize=4))
        cells += list(pool.map(binding_cell, binding))
    wall = time.perf_counter() - t0
    for r in (c for c in cells if c["section"] == "binding"):
        print(r["config"], r["walk"], r["variant"], f"{r['along_ratio']:.3f}", r["active_share"])
    command = "python benchmarks/bench_envelope.py " + " ".join(argv or sys.argv[1:])
    runs = [{"command": command, "walks": len(cells), "wall_seconds": wall}]
    if args.append and args.json and args.json.exists():
        old = json.loads(args.json.read_text())
        mine = {_key(c) for c in cells}
        cells = [c for c in old["cells"] if _key(c) not in mine] + cells
        first = {"command": old.get("command"), "walks": len(old["cells"])}
        runs = old.get("runs", [{**first, "wall_seconds": old.get("wall_seconds", 0.0)}]) + runs
    summary = summarise(cells)
    print(f"{len(cells)} walks in {wall:.0f} s ({args.workers} workers)")
    for c in cells:
        if c["section"] != "envelope":
            continue
        flag = "ok  " if c["ok"] else "FAIL"
        print(
            f"{flag} {c['config']:15s} {c['angle_deg']:6.1f}° f={c['fraction']:.2f} "
            f"v_ref={np.round(c['v_ref'], 4).tolist()} err={c['rel_error']:.3f} "
            f"T={c['stride_time']:.2f} s {'; '.join(c['violations'])}"
        )
    print("worst cell:", json.dumps(summary.get("worst")))
    print("forward max:", json.dumps(summary.get("forward_max")))
    if args.json:
        args.json.parent.mkdir(parents=True, exist_ok=True)
        doc = {
            "runs": runs,
            "workers": args.workers,
            "cpu_count": os.cpu_count(),
            "fractions": sorted({c["fraction"] for c in cells if "fraction" in c}),
            "summary": summary,
            "constants": constants(),
            "cells": cells,
        }
        args.json.write_text(json.dumps(doc, indent=1) + "\n")
    if args.figure:
        polar_figure(cells, args.figure)
    return 0 if summary.get("failed", 0) == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
