"""How far the real centre of pressure is from the MPC's cart-table ZMP in closed loop (issue 19).

    python benchmarks/zmp_model_error.py [--scenario report examples/scenarios/report-margin4.toml]
        [--zmp-model cart_table swing_legs] [--fit report-margin4]
        [--out docs/data/zmp_model_error.json] [--cache DIR] [--window 0.05] [--stride 1]

Runs each scenario once in closed loop (:class:`centauro_gait.physics.closed_loop.ClosedLoop`
with :func:`closed_loop_params`, the runner of benchmarks/bench_closed_loop.py; one process, one
BLAS thread) and records at every 1 ms tick the running plan (``RefSample.plan_com``) and the
planned stance. ``--cache DIR`` keeps each run's arrays in DIR/<name>.npz and reuses them.
From one run it measures, at every tick:

(a) the real CoP (MuJoCo's wheel forces, ``evaluation.centre_of_pressure``)
    and its signed distance (shapely; > 0 inside) to the hull of the wheels in contact
    (``contact_pos`` of the wheels whose normal force is above the contact threshold);
(b) the plan's cart-table ZMP z = c − h c̈ / g (D2.6 eq. 3) of the running plan;
(c) the whole-body ZMP of the IK's commanded motion (``joints.npz`` q, v; q̈ by backward
    differences of v): with Pinocchio's centroidal momentum h_G = (M ċ, L) and its rate
    (``pin.computeCentroidalMomentumTimeVariation``),
        x = c_x − c_z c̈_x / (g + c̈_z) − L̇_y / (M (g + c̈_z)),
        y = c_y − c_z c̈_y / (g + c̈_z) + L̇_x / (M (g + c̈_z)),
    c_z the CoM height above the floor (the IK's wheel ground points are at z = 0);

and the model error (c) − (b), split into the CoM-tracking part (the cart-table ZMP of the IK's
CoM minus the plan's), the vertical part (c_z ≠ h, c̈_z ≠ 0) and the angular-momentum part; its
peak per swing leg and swing phase (tenths of the swing), and the margin it eats: the signed
distance of (b) and of (c) to the planned stance polygon (the wheels' ground points of the IK),
(b) − (c) where (b) is inside. ``--zmp-model``: the planner's ``Params.zmp_model`` of the runs
(each scenario with each; a ``swing_legs`` run is named ``<scenario>-swing_legs``). ``--fit``:
the least-squares m_xy, m_z of the swing-leg shift (S) of :mod:`centauro_gait.planning.multibody`
on that run (the defaults of ``Params.swing_leg_moment`` / ``swing_leg_mass``). Writes the
figures with ``uptime`` before and after to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

from load import uptime as _uptime

ROOT = Path(__file__).resolve().parents[1]
LEGS = ("FL", "FR", "RR", "RL")


def collect(spec: str, zmp_model: str = "cart_table") -> dict:
    """Run ``spec`` in closed loop, the planner on ``zmp_model`` (``Params.zmp_model``); the
    arrays of the analysis (one row per tick)."""
    from threadpoolctl import threadpool_limits

    from centauro_gait.physics import closed_loop as cl
    from centauro_gait.physics.evaluation import centre_of_pressure
    from centauro_gait.scenario import load_scenario
    from centauro_gait.wholebody.robot import load_robot

    sc = load_scenario(spec)
    p = sc.make_params().replace(zmp_model=zmp_model)
    sim = cl.closed_loop_params()
    loop = cl.ClosedLoop(sc, sim, p, "joint", cl.DEFAULT_SOLVER, load_robot(), None, 0.1)
    plan = np.full((loop.N, 3, 3), np.nan)
    stance = np.zeros((loop.N, 4), dtype=bool)
    at = loop.refs.at

    def recorded(i):
        r = at(i)
        plan[i], stance[i] = r.plan_com, r.stance
        return r

    loop.refs.at = recorded
    t0 = time.perf_counter()
    with threadpool_limits(limits=1, user_api="blas"):
        fall = loop.run(False)
    res = loop.result(fall, time.perf_counter() - t0)
    s, j = res.sim, res.joints
    n = len(j.t)
    landed = [(int(a), float(b), float(c)) for a, b, c, _ in res.landed]
    return {
        "name": sc.name,
        "t": j.t,
        "cop": centre_of_pressure(s)[:n],
        "contact": s.contact[:n],
        "contact_pos": s.contact_pos[:n],
        "wheel_pos": s.wheel_pos[:n],
        "q": j.q,
        "v": j.v,
        "feet": j.feet,
        "feet_ref": j.feet_ref,
        "plan": plan[:n],
        "stance": stance[:n],
        "h": p.h,
        "g": p.g,
        "zmp_margin": p.zmp_margin,
        "fall": json.dumps(fall),
        "landed": np.array(landed).reshape(-1, 3),
        "wall": time.perf_counter() - t0,
    }


def whole_body_zmp(robot, q: np.ndarray, v: np.ndarray, dt: float, g: float, window: float) -> dict:
    """(c) of the module doc at every tick: the whole-body ZMP and its parts (N, 2) each.

    The centroidal momentum h_G = A_G(q) v = (M ċ, L) at each tick (``pin.computeCentroidalMap``
    at q_i, v the mean of the velocities before and after q_i), its rate by central differences
    over ``window`` s (the IK's 1 kHz velocities step by up to IKParams.acc_max δt per tick, a
    motion the robot's dynamics filter; the window is that filter, stated). ``groups``: the ZMP
    shift −(L̇_y, −L̇_x)/(M g) of the angular momentum of the columns of A_G of each group of
    velocities (the base's 6, each leg's 5 joints, the upper body's; they sum to the total)."""
    import pinocchio as pin

    model = robot.model
    data = model.createData()
    M = pin.computeTotalMass(model)
    cols = {"base": np.arange(6), "upper": np.asarray(robot.upper_body_v)}
    cols |= {name: np.asarray(robot.leg_v[j]) for j, name in enumerate(LEGS)}
    n = len(q)
    c = np.zeros((n, 3))
    hg = np.zeros((n, 6))
    Lg = {k: np.zeros((n, 3)) for k in cols}
    for i in range(n):
        vi = 0.5 * (v[i - 1] + v[i]) if i > 0 else v[i]
        Ag = pin.computeCentroidalMap(model, data, q[i])
        c[i] = data.com[0]
        hg[i] = Ag @ vi
        for k, cc in cols.items():
            Lg[k][i] = Ag[3:, cc] @ vi[cc]
    w = max(1, int(round(window / dt / 2)))

    def rate(x):
        out = np.full_like(x, np.nan)
        out[w:-w] = (x[2 * w :] - x[: -2 * w]) / (2 * w * dt)
        return out

    dhg = rate(hg)
    ddc = dhg[:, :3] / M
    dL = dhg[:, 3:]
    den = g + ddc[:, 2]
    ct = c[:, :2] - c[:, 2:3] * ddc[:, :2] / den[:, None]
    ang = np.column_stack([-dL[:, 1], dL[:, 0]]) / (M * den)[:, None]
    groups = {}
    for k, L in Lg.items():
        dLk = rate(L)
        groups[k] = np.column_stack([-dLk[:, 1], dLk[:, 0]]) / (M * den)[:, None]
    return {
        "zmp": ct + ang,
        "ct_part": ct,
        "ang_part": ang,
        "com": c,
        "ddcom": ddc,
        "mass": M,
        "groups": groups,
    }


def signed_distance(point: np.ndarray, poly_pts: np.ndarray) -> float:
    """Signed distance (m, > 0 inside) of a point to the hull of ``poly_pts`` (shapely); NaN
    for a point that is not finite."""
    from shapely.geometry import MultiPoint, Point

    if not np.all(np.isfinite(point)):
        return float("nan")
    hull = MultiPoint([tuple(p) for p in poly_pts]).convex_hull
    pt = Point(*point)
    if hull.geom_type != "Polygon":
        return -float(hull.distance(pt))
    d = float(hull.exterior.distance(pt))
    return d if hull.contains(pt) else -d


def swing_of(t: np.ndarray, landed: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(leg (N,) int, −1 outside a swing; phase (N,) in [0, 1)) from the swings' times."""
    leg = np.full(len(t), -1)
    phase = np.full(len(t), np.nan)
    for j, t0, t1 in landed:
        m = (t >= t0) & (t < t1)
        leg[m] = int(j)
        phase[m] = (t[m] - t0) / (t1 - t0)
    return leg, phase


def margins(d: dict, z_plan: np.ndarray, z_wb: np.ndarray, idx: np.ndarray) -> dict:
    """Signed distances (N,) (NaN where not computed) at the ticks ``idx`` with ≥ 3 planned
    stance legs: the real CoP to the planned support in MuJoCo (the stance wheels' contact
    points; a wheel off the floor: its ground-point frame), (b) and (c) to the planned support
    of the IK (its wheel ground points); and the ticks where a stance wheel is off the floor."""
    n = len(d["t"])
    out = {k: np.full(n, np.nan) for k in ("cop", "plan", "wb")}
    lifted = np.zeros(n, dtype=bool)
    for i in idx:
        st = d["stance"][i]
        if st.sum() < 3:
            continue
        # the real CoP lies in the hull of the wheels in contact (unilateral forces): its
        # distance to the planned support is 0 when a stance wheel unloads
        on = d["contact"][i]
        pts = np.where(on[:, None], d["contact_pos"][i, :, :2], d["wheel_pos"][i, :, :2])
        lifted[i] = bool(np.any(st & ~on))
        out["cop"][i] = signed_distance(d["cop"][i], pts[st])
        feet = d["feet"][i, st, :2]
        out["plan"][i] = signed_distance(z_plan[i], feet)
        out["wb"][i] = signed_distance(z_wb[i], feet)
    out["lifted"] = lifted
    return out


def phase_bins(err, eaten, eaten_cop, own, mask, phase) -> list[dict]:
    """Per tenth of a swing: the largest model error, the largest margin it eats ((b) − (c),
    and (b) − real CoP) and the largest shift of the swing leg's own momentum (m)."""
    bins = []
    for b in range(10):
        mb = mask & (phase >= b / 10) & (phase < (b + 1) / 10)
        bins.append(
            {
                "phase": [b / 10, (b + 1) / 10],
                "error_max_m": _nanmax(np.linalg.norm(err[mb], axis=1)),
                "margin_eaten_max_m": _nanmax(eaten[mb]),
                "margin_eaten_by_cop_max_m": _nanmax(eaten_cop[mb]),
                "own_leg_shift_max_m": _nanmax(np.linalg.norm(own[mb], axis=1)),
                "own_leg_shift_mean_m": _nanmean(np.linalg.norm(own[mb], axis=1)),
            }
        )
    return bins


def near_events(stance: np.ndarray, n_grace: int) -> np.ndarray:
    """(N,) bool: a planned lift-off or touchdown lies within ``n_grace`` ticks."""
    change = np.r_[False, np.any(stance[1:] != stance[:-1], axis=1)]
    near = np.zeros(len(stance), dtype=bool)
    for i in np.nonzero(change)[0]:
        near[max(0, i - n_grace) : i + n_grace + 1] = True
    return near


def analyse(
    d: dict, robot, stride: int = 1, window: float = 0.05, skip: float = 0.5, grace: float = 0.025
) -> dict:
    """The figures of the module doc for one run (ticks after ``skip`` s: the placement on
    the floor settles before). The polygon margins leave out the ticks within ``grace`` s of a
    planned lift-off or touchdown: a real touchdown a few ms off the planned one puts the real
    CoP outside the planned polygon (or on a wheel not yet down) by the timing alone."""
    t, dt = d["t"], float(d["t"][1] - d["t"][0])
    h, g, margin = float(d["h"]), float(d["g"]), float(d["zmp_margin"])
    plan = d["plan"]
    z_plan = plan[:, 0, :2] - h / g * plan[:, 2, :2]
    wb = whole_body_zmp(robot, d["q"], d["v"], dt, g, window)
    z_ik_ct = wb["com"][:, :2] - h / g * wb["ddcom"][:, :2]  # the IK's CoM, cart-table
    err = wb["zmp"] - z_plan
    parts = {
        "com_tracking": z_ik_ct - z_plan,
        "vertical": wb["ct_part"] - z_ik_ct,
        "angular_momentum": wb["ang_part"],
    }
    ok = (t >= skip) & np.all(np.isfinite(err), axis=1)
    away = ok & ~near_events(d["stance"], int(round(grace / dt)))
    idx = np.nonzero(away)[0][::stride]
    m = margins(d, z_plan, wb["zmp"], idx)
    leg, phase = swing_of(t, d["landed"])
    eaten = m["plan"] - m["wb"]  # > 0: the whole-body ZMP is closer to the edge than the plan's
    eaten_cop = m["plan"] - m["cop"]
    own = np.full((len(t), 2), np.nan)
    for j, name in enumerate(LEGS):
        own[leg == j] = wb["groups"][name][leg == j]

    def norm_stats(x, mask=ok):
        return _stats(np.linalg.norm(x, axis=1), t, mask)

    out = {
        "name": d["name"],
        "fall": json.loads(str(d["fall"])),
        "ticks": int(len(t)),
        "ticks_used": int(ok.sum()),
        "margin_ticks_every": stride,
        "margin_event_grace_s": grace,
        "margin_ticks": int(len(idx)),
        "window_s": window,
        "zmp_margin_m": margin,
        "mass_kg": wb["mass"],
        "cop_margin_min_m": _nanmin_at(m["cop"], t),
        "plan_zmp_margin_min_m": _nanmin_at(m["plan"], t),
        "wholebody_zmp_margin_min_m": _nanmin_at(m["wb"], t),
        "cop_outside_ticks": int(np.sum(m["cop"] < 0)),
        "cop_margin_below_1mm_ticks": int(np.sum(m["cop"] < 1e-3)),
        "stance_wheel_lifted_ticks": int(m["lifted"].sum()),
        "stance_wheel_lifted_t": _runs(t, m["lifted"]),
        "wholebody_outside_ticks": int(np.sum(m["wb"] < 0)),
        "error_norm": norm_stats(err),
        "error_norm_in_swing": norm_stats(err, ok & (leg >= 0)),
        "error_part_norm": {k: norm_stats(v) for k, v in parts.items()},
        "momentum_group_shift_norm": {k: norm_stats(v) for k, v in wb["groups"].items()},
        "own_swing_leg_shift_norm": norm_stats(own, ok & (leg >= 0)),
        "cop_minus_wholebody_norm": norm_stats(d["cop"] - wb["zmp"]),
        "cop_minus_plan_norm": norm_stats(d["cop"] - z_plan),
        "margin_eaten_m": _nanmax_at(eaten, t),
        "margin_eaten_by_cop_m": _nanmax_at(eaten_cop, t),
        "per_leg": {},
    }
    for j, name in enumerate(LEGS):
        mj = ok & (leg == j)
        if not mj.any():
            continue
        out["per_leg"][name] = {
            "error_max_m": _nanmax(np.linalg.norm(err[mj], axis=1)),
            "margin_eaten_max_m": _nanmax(eaten[mj]),
            "margin_eaten_by_cop_max_m": _nanmax(eaten_cop[mj]),
            "phases": phase_bins(err, eaten, eaten_cop, own, mj, phase),
        }
    fall = out["fall"]
    if fall is not None:  # the last second before the fall
        mf = t >= fall["t"] - 1.0
        out["before_fall"] = {
            "window_s": [float(t[mf][0]), float(t[mf][-1])],
            "cop_margin_min_m": _nanmin_at(np.where(mf, m["cop"], np.nan), t),
            "cop_at_edge_first_t": _first(t, mf & (m["cop"] < 1e-3)),
            "stance_wheel_lifted_first_t": _first(t, mf & m["lifted"]),
            "wholebody_margin_min_m": _nanmin_at(np.where(mf, m["wb"], np.nan), t),
            "plan_margin_min_m": _nanmin_at(np.where(mf, m["plan"], np.nan), t),
            "swings": [
                [LEGS[int(j)], float(a), float(b)]
                for j, a, b in d["landed"]
                if b >= fall["t"] - 1.5
            ],
        }
    return out


def _runs(t, mask) -> list[list[float]]:
    """[start, end] (s) of the runs of ``mask`` (at most 20)."""
    x = np.diff(np.r_[0, mask.astype(int), 0])
    a, b = np.nonzero(x == 1)[0], np.nonzero(x == -1)[0] - 1
    return [[float(t[i]), float(t[k])] for i, k in zip(a[:20], b[:20], strict=True)]


def _nanmax(x) -> float | None:
    x = np.asarray(x)
    return float(np.nanmax(x)) if np.isfinite(x).any() else None


def _nanmean(x) -> float | None:
    x = np.asarray(x)
    return float(np.nanmean(x)) if np.isfinite(x).any() else None


def _first(t, mask) -> float | None:
    return float(t[np.argmax(mask)]) if mask.any() else None


def _nanmin_at(x, t) -> dict:
    if not np.isfinite(x).any():
        return {"value": None, "t": None}
    i = int(np.nanargmin(x))
    return {"value": float(x[i]), "t": float(t[i])}


def _nanmax_at(x, t) -> dict:
    if not np.isfinite(x).any():
        return {"value": None, "t": None}
    i = int(np.nanargmax(x))
    return {"value": float(x[i]), "t": float(t[i])}


def _stats(x, t, mask) -> dict:
    x1 = x[mask]
    i = int(np.argmax(np.where(mask, x, -np.inf)))
    return {
        "median": float(np.median(x1)),
        "p99": float(np.percentile(x1, 99)),
        "max": float(x1.max()),
        "t_max": float(t[i]),
    }


def fit_swing_model(d: dict, robot, window: float = 0.05) -> dict:
    """Least-squares m_xy (kg·m), m_z (kg) of the swing-leg shift (S) of
    :mod:`centauro_gait.planning.multibody`, d = [m_xy a_xy + m_z (p_xy − c_xy) a_z] / (M g),
    to the angular-momentum part of the whole-body ZMP (c) while a leg swings; a, p the swing
    foot's reference (``joints.npz`` ``feet_ref``, a by central differences over ``window``),
    c the IK's CoM. With the rms of the target and of the residual (m)."""
    t, dt, g = d["t"], float(d["t"][1] - d["t"][0]), float(d["g"])
    wb = whole_body_zmp(robot, d["q"], d["v"], dt, g, window)
    M = wb["mass"]
    leg, _ = swing_of(t, d["landed"])
    w = max(1, int(round(window / dt / 2)))
    F = d["feet_ref"].reshape(len(t), -1)
    vF = np.full_like(F, np.nan)
    vF[w:-w] = (F[2 * w :] - F[: -2 * w]) / (2 * w * dt)
    aF = np.full_like(F, np.nan)
    aF[w:-w] = (vF[2 * w :] - vF[: -2 * w]) / (2 * w * dt)
    aF = aF.reshape(d["feet_ref"].shape)
    idx = np.nonzero((t >= 1.0) & (leg >= 0))[0]
    af, pf = aF[idx, leg[idx]], d["feet_ref"][idx, leg[idx]]
    X1 = af[:, :2] / (M * g)
    X2 = (pf[:, :2] - wb["com"][idx, :2]) * af[:, 2:3] / (M * g)
    y = wb["ang_part"][idx]
    good = np.all(np.isfinite(np.c_[X1, X2, y]), axis=1)
    A = np.column_stack([X1[good].reshape(-1), X2[good].reshape(-1)])
    b = y[good].reshape(-1)
    coef = np.linalg.lstsq(A, b, rcond=None)[0]
    r = b - A @ coef
    return {
        "scenario": d["name"],
        "swing_leg_moment_kg_m": float(coef[0]),
        "swing_leg_mass_kg": float(coef[1]),
        "target_rms_m": float(np.sqrt(np.mean(b**2))),
        "residual_rms_m": float(np.sqrt(np.mean(r**2))),
        "samples": int(good.sum()),
    }


def load_or_collect(spec: str, cache: Path | None, zmp_model: str = "cart_table") -> dict:
    name = Path(spec).stem + ("" if zmp_model == "cart_table" else f"-{zmp_model}")
    path = None if cache is None else cache / f"{name}.npz"
    if path is not None and path.exists():
        z = np.load(path)
        d = {k: z[k] for k in z.files}
        d["name"] = str(d["name"])
        return d
    d = collect(spec, zmp_model)
    d["name"] = name
    if path is not None:
        cache.mkdir(parents=True, exist_ok=True)
        np.savez(path, **d)
    return d


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument(
        "--scenario", nargs="+", default=["report", "examples/scenarios/report-margin4.toml"]
    )
    ap.add_argument("--out", default=str(ROOT / "docs" / "data" / "zmp_model_error.json"))
    ap.add_argument("--cache", type=Path, default=None, help="keep / reuse runs' arrays here")
    ap.add_argument("--stride", type=int, default=1, help="polygon margins every S ticks")
    ap.add_argument("--window", type=float, default=0.05, help="momentum rate window (s)")
    ap.add_argument(
        "--zmp-model",
        nargs="+",
        default=["cart_table"],
        help="the planner's Params.zmp_model of the runs (each scenario with each)",
    )
    ap.add_argument(
        "--fit",
        default="report-margin4",
        help="fit the swing-leg model (S) on this run's cart-table data (name; '' none)",
    )
    args = ap.parse_args(argv)
    sys.path.insert(0, str(ROOT / "src"))
    from centauro_gait.wholebody.robot import load_robot

    robot = load_robot()
    before = _uptime()
    runs, fit = {}, None
    for spec in args.scenario:
        for model in args.zmp_model:
            d = load_or_collect(spec, args.cache, model)
            if args.fit and d["name"] == args.fit:
                fit = fit_swing_model(d, robot, args.window)
                print("fit", json.dumps(fit))
            runs[d["name"]] = fig = analyse(d, robot, args.stride, args.window)
            fig["zmp_model"] = model
            print(json.dumps({k: v for k, v in fig.items() if k != "per_leg"}, indent=1))
            for leg, f in fig["per_leg"].items():
                print(
                    f"  {leg}: error max {f['error_max_m'] * 1e3:.1f} mm, margin eaten max "
                    f"{f['margin_eaten_max_m'] * 1e3:.1f} mm; per tenth of the swing (mm): "
                    + " ".join(
                        "-" if b["error_max_m"] is None else f"{b['error_max_m'] * 1e3:.0f}"
                        for b in f["phases"]
                    )
                )
    after = _uptime()
    data = {
        "runs": runs,
        "fit": fit,
        "uptime_before": before,
        "uptime_after": after,
        "command": "python benchmarks/zmp_model_error.py " + " ".join(argv or sys.argv[1:]),
    }
    Path(args.out).write_text(json.dumps(data, indent=2) + "\n")
    print(f"uptime before: {before}\nuptime after: {after}\nwrote {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
