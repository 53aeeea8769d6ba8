"""Closed-loop scenario runner: the MPC walks a simulated cart-table robot.

The simulated robot integrates the first jerk of every plan exactly over Δt; a push F
adds the acceleration F / mass to the CoM (see :func:`centauro_gait.model.push_increment`),
so it enters the measured state of the next MPC iterations.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .model import discretize, push_increment, zmp_matrix
from .mpc import WalkingMPC
from .params import Params
from .scenario import Scenario
from .solver import DEFAULT_SOLVER


@dataclass
class Trajectory:
    """Executed motion, one row per MPC knot (the arrays of ``trajectory.npz``)."""

    t: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    zmp: np.ndarray
    v_ref: np.ndarray
    feet: np.ndarray
    stance: np.ndarray
    mpc_time: np.ndarray
    jerk: np.ndarray
    push_acc: np.ndarray
    footholds: np.ndarray  # (K, 4, 2) foothold of each leg (lift-off point while swinging)
    params: Params
    scenario: Scenario
    solver: str
    n_variables: int = 0
    n_inequalities: int = 0
    n_equalities: int = 0
    extra: dict = field(default_factory=dict)

    KEYS = (
        "t",
        "com",
        "com_vel",
        "com_acc",
        "zmp",
        "v_ref",
        "feet",
        "stance",
        "mpc_time",
        "jerk",
        "push_acc",
        "footholds",
    )

    def arrays(self) -> dict[str, np.ndarray]:
        return {k: getattr(self, k) for k in self.KEYS}


def run_scenario(
    scenario: Scenario,
    solver: str = DEFAULT_SOLVER,
    params: Params | None = None,
    progress: bool = False,
    fast: bool | None = None,
) -> Trajectory:
    """Walk ``scenario`` in closed loop and return the executed trajectory.

    ``fast`` selects the MPC path (see :class:`~centauro_gait.mpc.WalkingMPC`; ``False``:
    the reference path that rebuilds and cold-solves every QP).
    """
    p = params if params is not None else scenario.make_params()
    mpc = WalkingMPC(p, solver=solver, fast=fast)
    A_d, B_d = discretize(p.dt)
    Cz = zmp_matrix(p.omega)
    K = int(round(scenario.duration / p.dt))
    rows: dict[str, list] = {k: [] for k in Trajectory.KEYS}
    x = np.zeros(6)
    x[0:2] = 0.0
    it = range(K)
    if progress:
        from tqdm import tqdm

        it = tqdm(it, desc=f"walk {scenario.name}", unit="knot", leave=False)
    qp_size = (0, 0, 0)
    for k in it:
        t = k * p.dt
        v = scenario.v_ref(t)
        plan = mpc.step(x, v)
        feet, stance = mpc.foot_positions(plan, t)
        acc = scenario.push_force(t, t + p.dt) / p.mass
        rows["t"].append(t)
        rows["com"].append(x[0:2])
        rows["com_vel"].append(x[2:4])
        rows["com_acc"].append(x[4:6])
        rows["zmp"].append(Cz @ x)
        rows["v_ref"].append(v)
        rows["feet"].append(feet)
        rows["stance"].append(stance)
        rows["mpc_time"].append(plan.setup_time + plan.solve_time)
        rows["jerk"].append(plan.jerk[0])
        rows["push_acc"].append(acc)
        rows["footholds"].append(plan.footholds[:, 0])
        if k == 0:
            qp_size = mpc.qp_size
        x = A_d @ x + B_d @ plan.jerk[0] + push_increment(acc, p.dt)
    arr = {k: np.array(v) for k, v in rows.items()}
    return Trajectory(
        **arr,
        params=p,
        scenario=scenario,
        solver=solver,
        n_variables=qp_size[0],
        n_inequalities=qp_size[1],
        n_equalities=qp_size[2],
    )
