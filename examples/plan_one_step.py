"""One MPC iteration from rest: build and solve the QP once, print the plan.

    python examples/plan_one_step.py [--vx 0.1] [--vy 0.0] [--support hybrid] [--fast]

``--fast`` is accepted for symmetry with the other examples (one step is always fast).
"""

from __future__ import annotations

import argparse

import numpy as np

from centauro_gait import LEG_NAMES, Params, WalkingMPC


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vx", type=float, default=0.1, help="forward reference (m/s)")
    ap.add_argument("--vy", type=float, default=0.0, help="lateral reference (m/s)")
    ap.add_argument("--support", default="hybrid", choices=("hybrid", "point", "report"))
    ap.add_argument("--fast", action="store_true", help="no effect (one step is fast)")
    args = ap.parse_args(argv)

    mpc = WalkingMPC(Params(support=args.support))
    plan = mpc.step(np.zeros(6), v_ref=np.array([args.vx, args.vy]))  # state x = [c, ċ, c̈]
    qp = mpc.last_qp
    print(
        f"QP: {qp.n_variables} variables, {qp.n_inequalities} one-sided inequality rows "
        f"({qp.n_active_inequalities} with finite bounds), {qp.n_equalities} equalities"
    )
    print(
        f"solver {plan.solver}: {plan.status}, setup {plan.setup_time * 1e3:.1f} ms, "
        f"solve {plan.solve_time * 1e3:.1f} ms, objective {plan.objective:.4g}"
    )
    print("\n   t [s]   CoM x    CoM y   ZMP x    ZMP y   (every 4th knot of the horizon)")
    for k in range(0, len(plan.t), 4):
        print(
            f"  {plan.t[k]:5.2f}  {plan.com[k, 0]:+.4f} {plan.com[k, 1]:+.4f} "
            f"{plan.zmp[k, 0]:+.4f} {plan.zmp[k, 1]:+.4f}"
        )
    print("\nfootholds (current, then predicted) per leg:")
    for j, name in enumerate(LEG_NAMES):
        pts = "  ".join(f"({x:+.3f}, {y:+.3f})" for x, y in plan.footholds[j])
        print(f"  leg {j + 1} {name}: {pts}")
    swings = [(s.leg + 1, round(s.lift_off, 2), round(s.touchdown, 2)) for s in plan.phase.swings]
    print(f"\nswings scheduled (leg, lift-off, touchdown) [s]: {swings}")


if __name__ == "__main__":
    main()
