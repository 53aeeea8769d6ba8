"""Record per-tick inputs and outputs of the closed loop's IK and balance controller (issue 19).

    python benchmarks/record_tick_reference.py [--out tests/physics/data/tick_reference.npz]

The reference of tests/physics/test_tick_equivalence.py, recorded on the commit before the
control tick was made cheaper (3aafee3; re-recorded on e17a083, the same code with the IK's
acceleration bound, whose previous velocities ``x_prev`` are part of the IK's state; the
``turn02__`` arrays alone re-recorded on a7eee4e, the swing's hip-yaw posture weight on turning
walks, and copied into the e17a083 file with the key ``turn02_commit``): two
short closed-loop runs (the first 6 s of ``examples/scenarios/report-margin4.toml``, standing
then walking forward, and the first 5 s of the ``turn02`` turn in place of
benchmarks/bench_closed_loop.py ``--turn``, standing then
turning at 0.2 rad/s) with, at a sample of ticks (every ``--stride`` th and the ticks around
every change of the planned stance), what :meth:`WholeBodyIK.solve` / ``integrate`` and
:meth:`WholeBodyID.control` were given (their inputs and their internal state before the call:
the axle task's touchdown axles and ramp, the wheel anchors) and what they returned. The test
feeds the same inputs and state to the current code and compares the outputs. Also, for an
end-to-end check of the rest of the tick (measurement, references, records), the simulated
configuration, the IK's q and the balance torques every 10 ticks of the first 1.5 s of
``report-margin4``.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))
sys.path.insert(0, str(ROOT / "benchmarks"))

SCENARIO = "examples/scenarios/report-margin4.toml"


def _loop(sc):
    from centauro_gait.physics.closed_loop import ClosedLoop, closed_loop_params
    from centauro_gait.wholebody.robot import load_robot

    return ClosedLoop(
        sc, closed_loop_params(), sc.make_params(), "joint", _solver(), load_robot(), None, 0.1
    )


def _solver():
    from centauro_gait.planning.solve.backends import DEFAULT_SOLVER

    return DEFAULT_SOLVER


def record_ticks(sc, stride: int) -> dict:
    """Run the loop on ``sc``; the sampled inputs and outputs of the module doc."""
    from threadpoolctl import threadpool_limits

    loop = _loop(sc)
    ik, wb = loop.ik, loop.wb
    rows: dict[str, list] = {}
    keep = set()
    prev_stance = [None]

    def put(key, value):
        rows.setdefault(key, []).append(np.array(value, dtype=float))  # a copy: state mutates

    def want(i: int, stance) -> bool:
        s = np.asarray(stance, dtype=bool)
        if prev_stance[0] is not None and not np.array_equal(s, prev_stance[0]):
            keep.update(range(i - 2, i + 3))
        prev_stance[0] = s
        return i % stride == 0 or i in keep

    solve, integrate, control = ik.solve, ik.integrate, wb.control
    state = {"i": -1, "take": False}

    def ik_solve(q, target, mode="hierarchical"):
        state["i"] += 1
        i = state["i"]
        state["take"] = want(i, target.stance)
        if state["take"]:
            put("tick", i)
            put("ik_q", q)
            put("ik_com", target.com)
            put("ik_com_vel", target.com_vel)
            put("ik_feet", target.feet)
            put("ik_feet_vel", target.feet_vel)
            put("ik_stance", target.stance)
            put("ik_yaw", np.nan if target.yaw is None else target.yaw)
            put("ik_yaw_rate", target.yaw_rate)
            put("ik_axle_ref", [np.full(3, np.nan) if a is None else a for a in ik._axle_ref])
            put("ik_axle_s", np.full(4, np.nan) if ik._axle_s is None else ik._axle_s)
            put("ik_was_stance", ik._was_stance)
            xp = getattr(ik, "x_prev", None)  # the acceleration bound's state (acc_max)
            put("ik_x_prev", np.full(ik.n, np.nan) if xp is None else xp)
        x, info = solve(q, target, mode)
        if state["take"]:
            put("ik_x", x)
            put("ik_com_error", info.com_error)
            put("ik_feet_error", info.feet_error)
            put("ik_knee", info.knee_distance)
            put("ik_l1res", info.level1_residual)
            put("ik_status_ok", info.status == "ok")
        return x, info

    def ik_integrate(q, x):
        q_next, v = integrate(q, x)
        if state["take"]:
            put("ik_q_next", q_next)
            put("ik_v", v)
        return q_next, v

    def wb_control(inp):
        take = state["take"]
        if take:
            i = inp.i
            put("wb_q", inp.q)
            put("wb_v", inp.v)
            put("wb_i", i)
            for k in (
                "com",
                "dcom",
                "ddcom",
                "feet",
                "dfeet",
                "ddfeet",
                "rot",
                "omega",
                "domega",
                "qj",
                "vj",
                "aj",
            ):
                put(f"wb_ref_{k}", getattr(inp.ref, k)[i])
            put("wb_stance", inp.stance)
            put("wb_load", inp.load)
            put("wb_anchor_on", inp.anchor_on)
            put("wb_f_push", inp.f_push)
            put("wb_anchor", wb.anchor)
        tau, f = control(inp)
        if take:
            put("wb_tau", tau)
            put("wb_f", f)
            put("wb_acc", wb.last_acc)
            put("wb_relaxed", wb.relaxed)
        return tau, f

    ik.solve, ik.integrate, wb.control = ik_solve, ik_integrate, wb_control
    with threadpool_limits(limits=1, user_api="blas"):
        fall = loop.run()
    assert fall is None, fall
    post = loop.ik.posture
    out = {k: np.array(v) for k, v in rows.items()}
    out["posture_q"] = np.asarray(post.q_posture, dtype=float)
    out["posture_R"] = np.asarray(post.base_rotation, dtype=float)
    out["posture_knee"] = np.asarray(post.knee_distance, dtype=float)
    return out


def record_run(sc, every: int) -> dict:
    """The end-to-end record: sim q, IK q and balance torques every ``every`` ticks."""
    from centauro_gait.physics.closed_loop import run_closed_loop

    res = run_closed_loop(sc)
    assert res.fall is None, res.fall
    return {
        "run_sim_q": res.sim.q[::every],
        "run_ik_q": res.joints.q[::every],
        "run_tau": res.sim.tau[::every],
        "run_forces": res.sim.controller_forces[::every],
        "run_every": np.array(every),
        "run_duration": np.array(sc.duration),
    }


def main(argv=None) -> int:
    from bench_closed_loop import turn_scenarios
    from centauro_gait.scenario import Scenario, load_scenario

    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--out", default=str(ROOT / "tests/physics/data/tick_reference.npz"))
    ap.add_argument("--stride", type=int, default=50)
    args = ap.parse_args(argv)
    base = load_scenario(str(ROOT / SCENARIO))
    cases = {
        "margin4": Scenario(base.name, 6.0, base.segments, base.pushes, base.params),
        "turn02": None,
    }
    t2 = turn_scenarios()["turn02"]
    cases["turn02"] = Scenario(t2.name, 5.0, t2.segments, t2.pushes, t2.params)
    data = {}
    for name, sc in cases.items():
        rec = record_ticks(sc, args.stride)
        data |= {f"{name}__{k}": v for k, v in rec.items()}
        print(f"{name}: {len(rec['tick'])} ticks sampled")
    short = Scenario(base.name, 1.5, base.segments, base.pushes, base.params)
    data |= record_run(short, 10)
    commit = subprocess.run(
        ["git", "rev-parse", "--short", "HEAD"], capture_output=True, text=True, cwd=ROOT
    ).stdout.strip()
    data["commit"] = np.array(commit)
    Path(args.out).parent.mkdir(parents=True, exist_ok=True)
    np.savez_compressed(args.out, **data)
    print(f"wrote {args.out} ({Path(args.out).stat().st_size / 1e3:.0f} kB) from {commit}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
