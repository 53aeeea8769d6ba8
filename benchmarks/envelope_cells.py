"""The cells of ``benchmarks/bench_envelope.py``: the grid's tasks, one walk per cell checked on its
written files, the active-constraint walks, the acceptance of a cell and the summary.

What a cell measures and checks is described in ``bench_envelope.py``.
"""

from __future__ import annotations

import json
import math
import sys
import tempfile
import time
import warnings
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


def whole_strides_mean(a: dict, stride: float, duration: float) -> np.ndarray:
    """Mean CoM velocity (m/s) of the file over the last n = ⌊(duration / 2) / stride⌋ whole
    strides (``stride`` in s, measured in the file), ending at the end of the walk: the second
    half without the fraction of a stride at its start (module docstring). Without a measured
    stride (a walk that did not step), the whole second half."""
    t = a["t"]
    if not len(t):
        return np.full(2, np.nan)
    end = t[-1] + float(a["dt"])
    n = int(np.floor(0.5 * duration / stride + 1e-9)) if np.isfinite(stride) and stride > 0 else 0
    start = end - n * stride if n > 0 else 0.5 * duration
    return a["com_vel"][t >= start - 1e-9].mean(axis=0)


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
    half = a["com_vel"][sel].mean(axis=0) if sel.any() else np.full(2, np.nan)
    speed = float(np.linalg.norm(v_ref))
    lands = np.flatnonzero(~a["stance"][:-1, 0] & a["stance"][1:, 0])
    stride = np.diff(t[lands])[-3:] if lands.size > 3 else np.array([np.nan])
    mean = whole_strides_mean(a, float(np.median(stride)), task["duration"])
    out = dict(task)
    out.update(
        v_ref=v_ref.tolist(),
        v_mean=mean.tolist(),
        rel_error=float(np.linalg.norm(mean - v_ref) / speed) if speed > 0 else None,
        v_mean_half=half.tolist(),
        rel_error_half=float(np.linalg.norm(half - v_ref) / speed) if speed > 0 else None,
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


def constants() -> dict:
    """The default parameters and envelope figures docs/envelope.md quotes (s, m, m/s)."""
    from centauro_gait import Params
    from centauro_gait.planning.envelope import (
        four_stance,
        sequence_for,
        shortenings,
        stride_bound,
        stride_time,
    )

    p = Params()
    fixed = p.replace(stride_mode="fixed", v_max=(1.0, 1.0))
    out = {"T": p.T, "T_min": p.T_min, "beta": p.beta, "four_stance": four_stance(p)}
    out["swing_time"] = p.swing_time
    out["v_max"] = list(p.v_max)
    out["shortest_stride"] = stride_time(p, shortenings(p)[-1])
    out["beta_at_shortest"] = 0.75 + four_stance(p) / out["shortest_stride"]
    out["swing_at_shortest"] = out["shortest_stride"] / 4 - four_stance(p)
    for name, u in (("forward", (1.0, 0.0)), ("lateral", (0.0, 1.0))):
        out[f"stride_bound_{name}"] = stride_bound(p, sequence_for(p, u), u)
        out[f"fixed_envelope_{name}"] = fixed.max_speed(u)
        out[f"envelope_{name}"] = p.max_speed(u)
    return out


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
    lim = [c for c in cells if c["section"] == "limits"]
    if lim:
        out["limits_worst"] = max(c["rel_error"] for c in lim)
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
        out["violations"] = sum(bool(c["violations"]) for c in env)
        out["falls"] = sum(c["fall"] is not None for c in env)
        report = [c for c in fwd if c["config"] == "front-back-0.5"]
        if report:
            out["forward_report"] = out["forward_max"][fwd.index(report[0])]
        half = [c for c in env if c.get("rel_error_half") is not None]
        if half:  # the plain second-half mean, for comparison (not the acceptance)
            tol = {c["klass"]: 0.2 if c["klass"] == "lateral" else 0.1 for c in half}
            out["failed_half"] = sum(c["rel_error_half"] > tol[c["klass"]] for c in half)
            out["worst_by_class_half"] = {
                k: max(c["rel_error_half"] for c in half if c["klass"] == k) for k in sorted(tol)
            }
    return out
