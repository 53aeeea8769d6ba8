"""The speed envelope walked: every direction, every speed up to the envelope, every partition.

``python benchmarks/bench_envelope.py --json docs/data/envelope.json --figure
docs/img/envelope_polar.png`` walks, for front-back, left-right (α 0.4/0.5/0.6) and adaptive
(α 0.5, the only one it accepts), 16 directions × 5 speeds: 0.2, 0.4, 0.6, 0.8 of the
envelope ``Params.max_speed(direction)`` and a command 1.25 × the envelope (clipped onto it), 20 s
from rest each. Per cell, from the written ``trajectory.npz`` / ``summary.json``:

* the mean CoM velocity over the second half against the clipped reference ``v_ref`` of the file:
  ``rel_error`` = |mean - v_ref| / |v_ref|, within 10 % (forward, backward, diagonal) or 20 %
  (lateral: ±y);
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
import math
import os
import sys
import tempfile
import time
import warnings
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from check_run import check_run  # noqa: E402

CONFIGS = {
    "front-back-0.4": ("front-back", 0.4),
    "front-back-0.5": ("front-back", 0.5),
    "front-back-0.6": ("front-back", 0.6),
    "left-right-0.4": ("left-right", 0.4),
    "left-right-0.5": ("left-right", 0.5),
    "left-right-0.6": ("left-right", 0.6),
    "adaptive-0.5": ("adaptive", 0.5),
}
FRACTIONS = (0.2, 0.4, 0.6, 0.8, 1.25)
FAMILIES = ("footspan", "zmp_point", "zmp_A", "zmp_B")
LIMIT_SPEEDS = (0.05, 0.1, 0.15, 0.2, 0.3)
LIMIT_DIRS = {"forward": 0.0, "lateral": 90.0, "diagonal": 45.0}


def _class(angle_deg: float) -> str:
    a = angle_deg % 360.0
    if min(abs(a - 90.0), abs(a - 270.0)) < 22.5 - 1e-9:
        return "lateral"
    if min(a, 360.0 - a, abs(a - 180.0)) < 1e-9:
        return "forward" if a < 90 or a > 270 else "backward"
    return "diagonal"


def _square_inset(alpha: float) -> float:
    """The designation inset of the last release (the δp-square inside the triangle)."""
    L, W, dp, margin = 0.9, 0.5, 0.05, 0.01
    diag = math.hypot(L, W)
    need = 0.5 * (dp * W + dp * L) / diag + margin
    return min(need / (min(alpha, 1 - alpha) * L * W / diag), 0.5)


def between_knots(arr: dict, p: dict, substeps: int = 20) -> float:
    """Largest distance (m) of the executed ZMP outside the wheels' hull of the legs standing at
    the start of its interval, on ``substeps`` instants of every interval (module docstring)."""
    import shapely

    dt, omega2 = float(arr["dt"]), p["g"] / p["h"]
    s = dt * np.arange(1, substeps + 1) / substeps
    worst = 0.0
    for k in range(len(arr["t"])):
        c, v, a = arr["com"][k], arr["com_vel"][k], arr["com_acc"][k]
        u, f = arr["jerk"][k], arr["push_acc"][k]
        ss = s[:, None]
        pos = c + v * ss + (a + f) * ss**2 / 2 + u * ss**3 / 6
        z = pos - (a + u * ss) / omega2
        hull = shapely.MultiPoint(arr["feet"][k][arr["stance"][k]]).convex_hull
        pts = shapely.points(z)
        out = np.where(shapely.covers(hull, pts), 0.0, shapely.distance(hull, pts))
        worst = max(worst, float(out.max()))
    return worst


def _on_grid(p: dict) -> bool:
    n1, n2 = p["T"] / 4 / p["dt"], (p["beta"] - 0.75) * p["T"] / p["dt"]
    return abs(n1 - round(n1)) < 1e-6 and abs(n2 - round(n2)) < 1e-6


def walk_cell(task: dict) -> dict:
    """One walk: run, write, check the files independently, measure the second half."""
    from centauro_gait.scenario import Scenario, Segment
    from centauro_gait.walk.output import write_walk
    from centauro_gait.walk.runner import run_scenario

    cmd = np.asarray(task["cmd"], dtype=float)
    sc = Scenario("envelope", task["duration"], (Segment(0.0, tuple(cmd)),), params=task["params"])
    t0 = time.perf_counter()
    with warnings.catch_warnings(record=True) as caught, tempfile.TemporaryDirectory() as tmp:
        warnings.simplefilter("always")
        traj = run_scenario(sc)
        summary = write_walk(traj, tmp)
        chk = check_run(tmp, substeps=4)  # its between-knot class is replaced below
        npz = np.load(Path(tmp) / "trajectory.npz")
        a = {k: npz[k] for k in npz.files}
        on_disk = json.loads((Path(tmp) / "summary.json").read_text())
        clipped, fp = on_disk["clipped"], on_disk["params"]
    violations = [v for v in chk.violations if not (v.kind == "zmp_between" and _on_grid(fp))]
    violations = [f"{v.kind}: {v.detail} (worst {v.worst:.3g})" for v in violations]
    between = between_knots(a, fp) if _on_grid(fp) else None
    if between is not None and between > 1e-3:
        violations.append(f"zmp_between (events on knots): {between:.3g} m outside the wheels")
    t = a["t"]
    v_ref = a["v_ref"][-1] if len(t) else cmd
    sel = t >= 0.5 * task["duration"] - 1e-9
    mean = a["com_vel"][sel].mean(axis=0) if sel.any() else np.full(2, np.nan)
    speed = float(np.linalg.norm(v_ref))
    lands = np.flatnonzero(~a["stance"][:-1, 0] & a["stance"][1:, 0])
    stride = np.diff(t[lands])[-3:] if lands.size > 3 else np.array([np.nan])
    out = dict(task)
    out.update(
        v_ref=v_ref.tolist(),
        v_mean=mean.tolist(),
        rel_error=float(np.linalg.norm(mean - v_ref) / speed) if speed > 0 else None,
        along_ratio=float(mean @ v_ref / speed**2) if speed > 0 else None,
        stride_time=float(np.median(stride)),
        fall=traj.fall,
        violations=violations,
        zmp_between_max=between,
        check_run_zmp_between=[v.detail for v in chk.violations if v.kind == "zmp_between"],
        clipped=clipped,
        cmd_stored=bool(np.allclose(a["cmd"][:, :2], cmd)) if len(t) else False,
        warned=sum("outside the envelope" in str(w.message) for w in caught),
        min_stance=int(a["stance"].sum(axis=1).min()) if len(t) else 0,
        mpc_median_ms=summary["figures"]["mpc_time_median_ms"] if len(t) else None,
        seconds=time.perf_counter() - t0,
    )
    return out


def binding_cell(task: dict) -> dict:
    """A fixed-stride walk on the reference path: per knot, the constraint rows of the QP active
    at the solution (|C x - bound| ≤ 1e-7 m), per family; the second half's mean speed."""
    from centauro_gait import Params, WalkingMPC
    from centauro_gait.planning.cart_table import discretize

    p = Params(**task["params"])
    mpc = WalkingMPC(p, fast=False)
    A, B = discretize(p.dt)
    x, K = np.zeros(6), int(round(task["duration"] / p.dt))
    vel, active = [], {}
    for _ in range(K):
        plan = mpc.step(x, np.asarray(task["cmd"]))
        qp = mpc.last_qp
        Cx = qp.C @ plan.x
        for fam, sl in qp.families.items():
            lo, hi = qp.l[sl], qp.u[sl]
            hit = (np.isfinite(lo) & (np.abs(Cx[sl] - lo) <= 1e-7)) | (
                np.isfinite(hi) & (np.abs(Cx[sl] - hi) <= 1e-7)
            )
            active.setdefault(fam, []).append(int(hit.sum()))
        vel.append(x[2:4].copy())
        x = A @ x + B @ plan.jerk[0]
    half = np.array(vel[K // 2 :])
    u = np.asarray(task["cmd"]) / np.linalg.norm(task["cmd"])
    out = dict(task)
    out["along_ratio"] = float(half.mean(axis=0) @ u / np.linalg.norm(task["cmd"]))
    out["active_share"] = {f: float(np.mean(np.array(a[K // 2 :]) > 0)) for f, a in active.items()}
    out["active_mean"] = {f: float(np.mean(a[K // 2 :])) for f, a in active.items()}
    return out


def binding_tasks(args) -> list[dict]:
    tasks = []
    walks = {
        "forward 0.10": (0.1, 0.0),
        "forward 0.20": (0.2, 0.0),
        "lateral 0.08": (0.0, 0.08),
        "lateral 0.133": (0.0, 0.4 / 3),
    }
    variants = {
        "default": {},
        "w_vel x10": {"w_vel": (1000.0, 10000.0)},
        "w_terminal 0": {"w_terminal": 0.0},
        "w_footstep 100": {"w_footstep": 100.0},
    }
    for part in ("front-back", "left-right"):
        for wname, cmd in walks.items():
            for vname, extra in variants.items():
                if vname != "default" and (part != "front-back" or wname != "forward 0.20"):
                    continue
                params = {"partition": part, "stride_mode": "fixed", "v_max": (1.0, 1.0), **extra}
                tasks.append(
                    dict(
                        section="binding",
                        config=part,
                        walk=wname,
                        variant=vname,
                        params=params,
                        cmd=list(cmd),
                        duration=args.duration,
                    )
                )
    return tasks


def envelope_tasks(args) -> list[dict]:
    from centauro_gait import Params

    tasks = []
    for name in args.configs:
        partition, alpha = CONFIGS[name]
        params = {"partition": partition, "alpha": alpha}
        p = Params(**params)
        for i in range(args.directions):
            if args.odd and i % 2 == 0:
                continue
            ang = 360.0 * i / args.directions
            u = np.array([math.cos(math.radians(ang)), math.sin(math.radians(ang))])
            vmax = p.max_speed(u)
            for f in args.fractions:
                tasks.append(
                    dict(
                        section="envelope",
                        config=name,
                        params=params,
                        angle_deg=ang,
                        fraction=f,
                        envelope=vmax,
                        cmd=(f * vmax * u).tolist(),
                        klass=_class(ang),
                        duration=args.duration,
                    )
                )
    return tasks


def limit_tasks(args) -> list[dict]:
    tasks = []
    for name in args.limit_configs:
        partition, alpha = CONFIGS[name]
        params = {"partition": partition, "alpha": alpha, "stride_mode": "fixed"}
        params["v_max"] = [1.0, 1.0]
        for dname, ang in LIMIT_DIRS.items():
            u = np.array([math.cos(math.radians(ang)), math.sin(math.radians(ang))])
            for s in LIMIT_SPEEDS:
                tasks.append(
                    dict(
                        section="limits",
                        config=name,
                        params=params,
                        direction=dname,
                        angle_deg=ang,
                        cmd=(s * u).tolist(),
                        duration=args.duration,
                    )
                )
    return tasks


def inset_tasks(args) -> list[dict]:
    tasks = []
    for partition, ang in (("left-right", 0.0), ("front-back", 90.0)):
        u = np.array([math.cos(math.radians(ang)), math.sin(math.radians(ang))])
        for alpha in (0.4, 0.5, 0.6):
            for label, inset in (("square (last release)", _square_inset(alpha)), ("now", None)):
                params = {"partition": partition, "alpha": alpha}
                if inset is not None:
                    params["designation_inset"] = inset
                tasks.append(
                    dict(
                        section="inset",
                        config=f"{partition}-{alpha}",
                        params=params,
                        inset=label,
                        angle_deg=ang,
                        cmd=(0.05 * u).tolist(),
                        duration=args.duration,
                    )
                )
    return tasks


def cell_ok(c: dict) -> bool:
    tol = 0.2 if c["klass"] == "lateral" else 0.1
    clip_ok = c["fraction"] <= 1.0 or (len(c["clipped"]) == 1 and c["warned"] == 1)
    return bool(
        c["fall"] is None
        and not c["violations"]
        and c["rel_error"] is not None
        and c["rel_error"] <= tol
        and c["cmd_stored"]
        and clip_ok
        and c["min_stance"] >= 3
    )


def summarise(cells: list[dict]) -> dict:
    env = [c for c in cells if c["section"] == "envelope"]
    for c in env:
        c["ok"] = cell_ok(c)
    out: dict = {"cells": len(env), "failed": sum(not c["ok"] for c in env)}
    if env:
        worst = max(env, key=lambda c: (not c["ok"], c["rel_error"] or math.inf))
        out["worst"] = {
            k: worst[k]
            for k in (
                "config",
                "angle_deg",
                "fraction",
                "v_ref",
                "v_mean",
                "rel_error",
                "violations",
                "fall",
            )
        }
        fwd = [c for c in env if c["angle_deg"] == 0.0 and c["fraction"] >= 1.0]
        out["forward_max"] = [
            {k: c[k] for k in ("config", "envelope", "v_ref", "v_mean", "rel_error", "stride_time")}
            for c in fwd
        ]
        out["worst_by_class"] = {
            k: max(c["rel_error"] for c in env if c["klass"] == k)
            for k in sorted({c["klass"] for c in env})
        }
    return out


def polar_figure(cells: list[dict], path: Path) -> None:
    import matplotlib.pyplot as plt

    env = [c for c in cells if c["section"] == "envelope"]
    parts = [
        p
        for p in ("front-back", "left-right", "adaptive")
        if any(c["config"].startswith(p) for c in env)
    ]
    fig, axes = plt.subplots(
        1,
        len(parts),
        subplot_kw={"projection": "polar"},
        figsize=(5 * len(parts), 5.2),
        squeeze=False,
    )
    for ax, part in zip(axes[0], parts, strict=True):
        mine = [c for c in env if c["config"].startswith(part)]
        ref = [c for c in mine if c["config"].endswith("0.5")]
        ang = sorted({c["angle_deg"] for c in ref})
        vmax = [next(c["envelope"] for c in ref if c["angle_deg"] == a) for a in ang]
        th = np.radians(ang + ang[:1])
        ax.plot(th, vmax + vmax[:1], "k-", lw=1.5, label="envelope (commanded max)")
        for cfg, mk in (("0.4", "v"), ("0.5", "o"), ("0.6", "^")):
            sel = [c for c in mine if c["config"].endswith(cfg)]
            if not sel:
                continue
            th_c = np.radians([c["angle_deg"] for c in sel])
            r = [float(np.dot(c["v_mean"], c["v_ref"]) / np.linalg.norm(c["v_ref"])) for c in sel]
            ax.scatter(th_c, r, s=10, marker=mk, alpha=0.7, label=f"achieved, α = {cfg}")
            ax.scatter(
                th_c, [np.linalg.norm(c["v_ref"]) for c in sel], s=6, marker="+", color="0.5"
            )
        ax.set_title(part, pad=14)
        ax.set_rlabel_position(100)
    handles, labels = axes[0][0].get_legend_handles_labels()
    fig.legend(handles, labels, loc="upper right", fontsize=8)
    fig.suptitle(
        "Commanded (+, grey; line: envelope) vs achieved mean speed along the "
        "reference (m/s), second half of 20 s walks"
    )
    fig.tight_layout(rect=(0, 0, 0.93, 0.93))
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)


def _ratio_table(rows: list[dict], key, cols, label) -> list[str]:
    out = [f"| {label} | " + " | ".join(str(c) for c in cols) + " |"]
    out.append("|" + "---|" * (len(cols) + 1))
    for name in sorted({key(r) for r in rows}, key=str):
        cells = []
        for c in cols:
            hit = [r for r in rows if key(r) == name and r["_col"] == c]
            cells.append(hit[0]["_val"] if hit else "")
        out.append(f"| {name} | " + " | ".join(cells) + " |")
    return out


def render(doc: dict) -> str:
    """The markdown tables of docs/envelope.md, from the JSON only."""
    cells = doc["cells"]
    lines = [
        f"Generated by `{r['command']}` ({r['walks']} walks, {r['wall_seconds']:.0f} s on "
        f"{doc['workers']} workers)."
        for r in doc["runs"]
    ]
    lines += [
        "",
        '**What limits the speed (Table 1 T = 3 s, `stride_mode="fixed"`, `v_max` lifted):** '
        "speed reached along the reference over the second half (m/s) / the reference (m/s): "
        "the command, scaled back onto the fixed-stride envelope (stride bound / T) when beyond.",
        "",
    ]
    lim = [c for c in cells if c["section"] == "limits"]
    for c in lim:
        c["_col"] = f"{np.linalg.norm(c['cmd']):.2f} m/s"
        ref = float(np.linalg.norm(c["v_ref"]))
        c["_val"] = f"{c['along_ratio'] * ref:.4f} / {ref:.4f}"
    cols = [f"{s:.2f} m/s" for s in LIMIT_SPEEDS]
    lines += _ratio_table(lim, lambda r: f"{r['config']} {r['direction']}", cols, "walk")
    bnd = [c for c in cells if c["section"] == "binding"]
    if bnd:
        lines += [
            "",
            "**Binding** (reference path, Table 1 T, second half; the command is scaled back "
            "onto the fixed-stride envelope when beyond it): speed reached along the command "
            "(m/s), and the share of knots with at least one row of the family at its bound.",
            "",
            "| walk | variant | reached (m/s) | " + " | ".join(FAMILIES) + " |",
            "|---|---|---|" + "---|" * len(FAMILIES),
        ]
        for c in bnd:
            share = [f"{c['active_share'].get(f, 0.0):.2f}" for f in FAMILIES]
            reached = c["along_ratio"] * float(np.linalg.norm(c["cmd"]))
            lines.append(
                f"| {c['config']} {c['walk']} | {c['variant']} | {reached:.4f} | "
                + " | ".join(share)
                + " |"
            )
    env = [c for c in cells if c["section"] == "envelope"]
    lines += [
        "",
        '**The envelope walked** (`stride_mode="speed"`, default): per configuration '
        "and class of direction, the largest `rel_error` = \\|mean − v_ref\\| / \\|v_ref\\| "
        "over its cells (limit: 10 %, lateral 20 %), failed cells, and the forward cell at "
        "the envelope (commanded 1.25 × the envelope, clipped).",
        "",
    ]
    lines.append(
        "| config | cells | failed | forward/backward | diagonal | lateral "
        "| forward v_ref (m/s) | achieved (m/s) | stride T (s) |"
    )
    lines.append("|---|---|---|---|---|---|---|---|---|")
    for name in CONFIGS:
        mine = [c for c in env if c["config"] == name]
        if not mine:
            continue

        def worst(k, mine=mine):
            e = [c["rel_error"] for c in mine if c["klass"] in k]
            return f"{100 * max(e):.1f} %" if e else ""

        fw = [c for c in mine if c["angle_deg"] == 0.0 and c["fraction"] == max(doc["fractions"])]
        f = fw[0] if fw else None
        lines.append(
            f"| {name} | {len(mine)} | {sum(not c['ok'] for c in mine)} | "
            f"{worst(('forward', 'backward'))} | {worst(('diagonal',))} | {worst(('lateral',))} | "
            + (
                f"{f['v_ref'][0]:.3f} | {f['v_mean'][0]:.4f} | {f['stride_time']:.2f} |"
                if f
                else " | | |"
            )
        )
    top = [c for c in env if c["fraction"] == max(doc["fractions"])]
    for c in top:
        c["_col"] = c["config"]
        c["_val"] = f"{np.linalg.norm(c['v_ref']):.3f} / {c['along_ratio']:.3f}"
    lines += [
        "",
        "**Per direction, at the envelope** (command 1.25 × the envelope): envelope "
        "speed (m/s) / achieved along it ÷ envelope.",
        "",
    ]
    lines += _ratio_table(top, lambda r: f"{r['angle_deg']:5.1f}°", list(CONFIGS), "direction")
    ins = [c for c in cells if c["section"] == "inset"]
    for c in ins:
        c["_col"], c["_val"] = c["inset"], f"{c['along_ratio']:.3f}"
    if ins:
        lines += [
            "",
            "**Walking along the auxiliary pairs at 0.05 m/s** (left-right forward, "
            "front-back sideways): mean speed / commanded with the square-based inset of "
            "the last release and with `Params.inset_along` now.",
            "",
        ]
        lines += _ratio_table(ins, lambda r: r["config"], ["square (last release)", "now"], "walk")
    w = doc["summary"].get("worst")
    if w:
        lines += [
            "",
            f"Worst cell: {w['config']} at {w['angle_deg']:.1f}°, fraction "
            f"{w['fraction']}, v_ref {np.round(w['v_ref'], 4).tolist()} m/s, achieved "
            f"{np.round(w['v_mean'], 4).tolist()} m/s, rel_error {100 * w['rel_error']:.1f} %, "
            f"violations: {w['violations'] or 'none'}.",
        ]
    return "\n".join(lines) + "\n"


def render_doc(json_path: Path, md_path: Path) -> None:
    """Replace the text between the ``envelope-tables`` markers of ``md_path``."""
    doc = json.loads(json_path.read_text())
    text = md_path.read_text()
    a, b = "<!-- envelope-tables:start -->", "<!-- envelope-tables:end -->"
    head, rest = text.split(a)
    _, tail = rest.split(b)
    md_path.write_text(head + a + "\n" + render(doc) + b + tail)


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
            "fractions": list(args.fractions),
            "summary": summary,
            "cells": cells,
        }
        args.json.write_text(json.dumps(doc, indent=1) + "\n")
    if args.figure:
        polar_figure(cells, args.figure)
    return 0 if summary.get("failed", 0) == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
