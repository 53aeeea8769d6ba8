"""Inward drift of the kicked cart-table circle (issue 18): the mean lateral CoM velocity in
the planned heading's frame (second half of the walk, + = toward the centre) per variant.

The circle's command (0.1 m/s, wz rad/s) walked by the MPC on its own cart-table model, with
zero-mean Gaussian kicks of ``--kick`` m/s (1σ per axis) on the CoM velocity after every step
(seeds 0..N-1, as ``cart_table_circle`` of bench_closed_loop.py). Variants:

* ``none``: no kick; ``fast`` / ``reference``: the cached / the reference strategy;
* ``antithetic``: the same kicks with the opposite sign (a planner linear in the state gives
  the undisturbed mean for both signs);
* ``pos``: the kick on the position (``kick·Δt``) instead of the velocity;
* ``cw``: the clockwise circle (wz = -0.1; lateral sign flipped so + is still inward);
* ``straight``: wz = 0 (no centre: + is left); ``wz:VALUE``: the circle at that yaw rate;
* ``param:NAME=VALUE``: with that Params field (e.g. ``param:zmp_margin=0.02``);
* ``relax:FAMILY[+FAMILY]``: the reference strategy with those constraint families of the QP
  (``zmp_A``, ``zmp_B``, ``zmp_point``, ``footspan``) unbounded.

``--margins``: undisturbed, per swinging leg (three-stance knot 1 bounded by the point-contact
polygon (12), after 9 s): the mean slack of the planned ZMP to the nearest edge of the stance
polygon shrunk by ``zmp_margin``, split into the CoM's slack and N·(c - z), for the circle and
the straight walk (``relax:zmp_point`` in ``--variants`` style via ``--margins-relax``).

``--fan``: undisturbed circle, per swinging leg and stance foot: the foot's offset from the CoM
minus p̄_j in the heading frame of now, next to R(w_z Δt) p̄_j - p̄_j + (v Δt, v w_z Δt²/2) with
Δt the time to the foot's mid-stance (its nominal offset is turned to that heading by (24)).

``--active``: kicked (``--kick``, ``--seeds``), the point-polygon edges active (slack < 1e-6 m)
at the first knot it bounds, counted by the sign of their outward normal's lateral component in
the heading frame (inner edge: the normal points toward the centre), circle vs straight.

    python benchmarks/drift_circle.py [--seeds 4] [--kick 0.01] [--duration 16] [--variants ...]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

VARIANTS = "none,fast,reference,antithetic,pos,cw,straight,relax:zmp_point,relax:zmp_A+zmp_B"


def run(
    kick: float,
    seed: int,
    fast: bool = True,
    sign: float = 1.0,
    mode: str = "vel",
    duration: float = 30.0,
    wz: float = 0.1,
    params=None,
) -> tuple[float, float]:
    """(mean forward, mean lateral) CoM velocity (m/s) in the planned heading's frame."""
    from centauro_gait.planning.cart_table import discretize
    from centauro_gait.planning.mpc import WalkingMPC
    from centauro_gait.planning.params import Params
    from centauro_gait.scenario import Scenario, Segment

    p = params or Params()
    A, B = discretize(p.dt)
    sc = Scenario("c", duration, (Segment(0.0, (0.0, 0.0)), Segment(2.0, (0.1, 0.0), wz)), (), {})
    mpc, x, rng = WalkingMPC(p, fast=fast), np.zeros(6), np.random.default_rng(seed)
    rows = []
    for k in range(int(round(duration / p.dt))):
        t = k * p.dt
        psi = mpc.heading.psi
        plan = mpc.step(x, sc.command(t))
        rows.append((t, x[2], x[3], psi))
        x = A @ x + B @ plan.jerk[0]
        if kick > 0:
            d = sign * rng.normal(0.0, kick, 2)
            if mode == "vel":
                x[2:4] += d
            else:
                x[0:2] += d * p.dt
    t, vx, vy, psi = np.array(rows).T
    m = t >= (2.0 + duration) / 2
    c, sn = np.cos(psi[m]), np.sin(psi[m])
    fwd, lat = c * vx[m] + sn * vy[m], -sn * vx[m] + c * vy[m]
    return float(fwd.mean()), float(lat.mean()) * (-1.0 if wz < 0 else 1.0)


def margins(wz: float, duration: float = 16.0, relax: bool = False) -> dict[int, np.ndarray]:
    """Swinging leg -> mean (CoM slack, N·(c - z), ZMP slack) (m) of the module doc."""
    from centauro_gait.planning.cart_table import discretize
    from centauro_gait.planning.mpc import WalkingMPC
    from centauro_gait.planning.params import Params
    from centauro_gait.planning.qp.point_polygon import polygon_halfplanes
    from centauro_gait.scenario import Scenario, Segment

    p = Params()
    A, B = discretize(p.dt)
    sc = Scenario("c", duration, (Segment(0.0, (0.0, 0.0)), Segment(2.0, (0.1, 0.0), wz)), (), {})
    undo = relaxed(["zmp_point"]) if relax else None
    try:
        mpc, x, rows = WalkingMPC(p, fast=not relax), np.zeros(6), {}
        for k in range(int(round(duration / p.dt))):
            plan = mpc.step(x, sc.command(k * p.dt))
            st = plan.phase.stance[1]
            if k * p.dt > 9 and st.sum() == 3 and np.all(plan.phase.foothold[1][st] == 0):
                N, d = polygon_halfplanes(plan.footholds[st, 0], p.zmp_margin)
                i = int(np.argmin(d - N @ plan.zmp[1]))
                c, z = plan.com[1], plan.zmp[1]
                sw = int(np.flatnonzero(~st)[0])
                rows.setdefault(sw, []).append((d[i] - N[i] @ c, N[i] @ (c - z), d[i] - N[i] @ z))
            x = A @ x + B @ plan.jerk[0]
    finally:
        if undo:
            undo()
    return {j: np.mean(r, axis=0) for j, r in sorted(rows.items())}


def active_edges(wz: float, kick: float, seeds: int, duration: float) -> tuple[int, int, int]:
    """(active edges, inner edges (lateral normal > 0.1 toward the centre), outer (< -0.1))."""
    from centauro_gait.planning.cart_table import discretize
    from centauro_gait.planning.mpc import WalkingMPC
    from centauro_gait.planning.params import Params
    from centauro_gait.planning.qp.point_polygon import polygon_halfplanes
    from centauro_gait.scenario import Scenario, Segment

    p = Params()
    A, B = discretize(p.dt)
    sc = Scenario("c", duration, (Segment(0.0, (0.0, 0.0)), Segment(2.0, (0.1, 0.0), wz)), (), {})
    lat = []
    for seed in range(seeds):
        mpc, x, rng = WalkingMPC(p), np.zeros(6), np.random.default_rng(seed)
        for k in range(int(round(duration / p.dt))):
            psi = mpc.heading.psi
            plan = mpc.step(x, sc.command(k * p.dt))
            known = [
                kk
                for kk in range(1, p.M + 1)
                if np.all(plan.phase.foothold[kk][plan.phase.stance[kk]] == 0)
            ]
            if k * p.dt > 9 and known:
                kk = known[0]
                st = plan.phase.stance[kk]
                N, d = polygon_halfplanes(plan.footholds[st, 0], p.zmp_margin)
                ny = -np.sin(psi) * N[:, 0] + np.cos(psi) * N[:, 1]  # heading frame
                on = d - N @ plan.zmp[kk] < 1e-6
                lat.extend((ny[on] * (-1.0 if wz < 0 else 1.0)).tolist())
            x = A @ x + B @ plan.jerk[0]
            x[2:4] += rng.normal(0.0, kick, 2)
    lat = np.array(lat)
    return len(lat), int(np.sum(lat > 0.1)), int(np.sum(lat < -0.1))


def fan(wz: float = 0.1, v: float = 0.1, duration: float = 16.0) -> dict:
    """(swinging leg, stance leg) -> mean [measured (2), fan prediction (2), Δt_mid] (m, s)."""
    from centauro_gait.planning.cart_table import discretize
    from centauro_gait.planning.mpc import WalkingMPC
    from centauro_gait.planning.params import Params
    from centauro_gait.scenario import Scenario, Segment

    p = Params()
    A, B = discretize(p.dt)
    sc = Scenario("c", duration, (Segment(0.0, (0.0, 0.0)), Segment(2.0, (v, 0.0), wz)), (), {})
    mpc, x, res = WalkingMPC(p), np.zeros(6), {}
    for k in range(int(round(duration / p.dt))):
        t, psi = k * p.dt, mpc.heading.psi
        plan = mpc.step(x, sc.command(t))
        st = plan.phase.stance[1]
        if t > 9 and st.sum() == 3:
            sw = int(np.flatnonzero(~st)[0])
            R = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
            for j in np.flatnonzero(st):
                pbar = p.nominal_offsets[j]
                meas = (plan.footholds[j, 0] - x[:2]) @ R - pbar
                dtm = plan.phase.mid_stance[j, 0] - t
                th = wz * dtm
                Rm = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
                pred = Rm @ pbar - pbar + np.array([v * dtm, v * wz * dtm**2 / 2])
                res.setdefault((sw, int(j)), []).append(np.r_[meas, pred, dtm])
        x = A @ x + B @ plan.jerk[0]
    return {key: np.mean(r, axis=0) for key, r in sorted(res.items())}


def relaxed(families: list[str]):
    """Patch the reference strategy's QP builder: ``families`` unbounded. Returns the undo."""
    import centauro_gait.planning.solve.strategies as st

    orig = st.build_qp

    def build(*a, **k):
        qp = orig(*a, **k)
        for f in families:
            if f in qp.families:
                qp.l[qp.families[f]], qp.u[qp.families[f]] = -np.inf, np.inf
        return qp

    st.build_qp = build
    return lambda: setattr(st, "build_qp", orig)


def variant(name: str, kick: float, seeds: int, duration: float) -> list[tuple[float, float]]:
    """The (forward, lateral) means of ``name`` for every seed."""
    if name == "none":
        return [run(0.0, 0, duration=duration)]
    if name.startswith("param:"):  # param:NAME=VALUE (a Params field, Python literal)
        import ast

        from centauro_gait.planning.params import Params

        key, val = name.split(":", 1)[1].split("=", 1)
        p = Params(**{key: ast.literal_eval(val)})
        return [run(kick, s, duration=duration, params=p) for s in range(seeds)]
    if name.startswith("wz:"):
        wz = float(name.split(":", 1)[1])
        return [run(kick, s, duration=duration, wz=wz) for s in range(seeds)]
    if name.startswith("relax:"):
        undo = relaxed(name.split(":", 1)[1].split("+"))
        try:
            return [run(kick, s, False, duration=duration) for s in range(seeds)]
        finally:
            undo()
    kw = {
        "fast": {},
        "reference": {"fast": False},
        "antithetic": {"sign": -1.0},
        "pos": {"mode": "pos"},
        "cw": {"wz": -0.1},
        "straight": {"wz": 0.0},
    }[name]
    return [run(kick, s, duration=duration, **kw) for s in range(seeds)]


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=4)
    ap.add_argument("--kick", type=float, default=0.01, help="m/s, 1σ per axis")
    ap.add_argument("--duration", type=float, default=16.0, help="s (the circle: 30)")
    ap.add_argument("--variants", default=VARIANTS)
    ap.add_argument("--margins", action="store_true", help="the support margins instead")
    ap.add_argument("--margins-relax", action="store_true", help="...without zmp_point rows")
    ap.add_argument("--active", action="store_true", help="the active point-polygon edges")
    ap.add_argument("--fan", action="store_true", help="the turned stance pattern")
    a = ap.parse_args(argv)
    if a.fan:
        for (sw, j), m in fan(duration=a.duration).items():
            print(
                f"swing {sw} stance {j}: foot - CoM - p̄ {np.round(m[:2] * 1e3, 1).tolist()} mm, "
                f"fan {np.round(m[2:4] * 1e3, 1).tolist()} mm (Δt_mid {m[4]:+.2f} s)"
            )
        return 0
    if a.active:
        for wz in (0.1, 0.0):
            n, inner, outer = active_edges(wz, a.kick, a.seeds, a.duration)
            side = "inner (centre side)" if wz else "left"
            print(f"wz {wz:4.1f} kick {a.kick}: {n} active edges, {inner} {side}, {outer} other")
        return 0
    if a.margins:
        for wz in (0.1, 0.0):
            for j, (cs, dz, zs) in margins(wz, a.duration, a.margins_relax).items():
                print(
                    f"wz {wz:4.1f} swing leg {j}: ZMP slack {zs * 1e3:5.1f} mm = CoM slack "
                    f"{cs * 1e3:5.1f} mm + N·(c - z) {dz * 1e3:4.1f} mm"
                )
        return 0
    for name in a.variants.split(","):
        t0 = time.perf_counter()
        res = variant(name, a.kick, a.seeds, a.duration)
        lat, fwd = [r[1] for r in res], [r[0] for r in res]
        print(
            f"{name:28s} kick {a.kick}: inward {np.round(lat, 4).tolist()} "
            f"forward {np.round(fwd, 4).tolist()} ({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    sys.exit(main())
