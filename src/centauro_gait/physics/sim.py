"""Physics check: play a planned walk (``joints.npz``) on CENTAURO in MuJoCo.

Pipeline of :func:`simulate_dir`, one module per step:

1. **Model** (:mod:`.mjcf`): the CENTAURO URDF edited into an MJCF on a floor, with a PD and
   a torque actuator per joint, and its index maps to the Pinocchio model.
2. **Planned motion** (:mod:`.motion`): the IK's ``joints.npz``, the scenario's pushes and
   the MPC's ZMP, read from the run directory.
3. **Feed-forward** (:mod:`.feedforward`, ``"pd"`` controller only): inverse dynamics of the
   plan with a weighted least-norm distribution of the floor forces.
4. **Control and recording** (:mod:`.loop`, :mod:`.balance`): the ``"wbid"`` whole-body
   inverse-dynamics QP on the measured state, or the joint PD + feed-forward ``"pd"``.
5. **Measures** (:mod:`.evaluation`): fall (base height / tilt / a non-wheel body on the
   floor), wheel slip during planned stance (displacement of the ground point ``contact_i``,
   and sliding of the wheel's material point at the contact), CoM error to the plan, centre
   of pressure of the measured contact forces and its margin in the polygon of the wheels in
   contact; pictures in :mod:`.figures`.

Everything leg-indexed follows the report's order (index 0..3 = legs 1 FL, 2 FR, 3 RR,
4 RL, URDF suffix ``legs.URDF_LEG[i]``). Quaternions are stored as Pinocchio's
``(x, y, z, w)``. MuJoCo and Pinocchio are imported lazily (the ``sim`` and ``robot`` extras).

This module re-exports the names the CLI and the tests use.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np

from ..wholebody.robot import load_robot
from .evaluation import (
    centre_of_pressure,
    cop_margins,
    planned_forces,
    sim_figures,
    wheel_sliding,
    wheel_slip,
)
from .feedforward import FeedForward, feedforward
from .figures import plot_com_zmp, write_gif
from .loop import SimResult, simulate, tilt_angle, tilt_error
from .mjcf import SimModel, build_model, mj_to_pin, mjcf_string, pin_to_mj, urdf_for_mujoco
from .motion import (
    PlannedMotion,
    check_joint_names,
    load_planned_motion,
    load_weights,
    planned_zmp,
    stance_runs,
)
from .params import SimParams

__all__ = [
    "SIM_FILES",
    "FeedForward",
    "PlannedMotion",
    "SimModel",
    "SimParams",
    "SimResult",
    "build_model",
    "centre_of_pressure",
    "check_joint_names",
    "cop_margins",
    "feedforward",
    "load_planned_motion",
    "load_weights",
    "mj_to_pin",
    "mjcf_string",
    "pin_to_mj",
    "planned_forces",
    "planned_zmp",
    "plot_com_zmp",
    "sim_figures",
    "simulate",
    "simulate_dir",
    "stance_runs",
    "tilt_angle",
    "tilt_error",
    "urdf_for_mujoco",
    "wheel_sliding",
    "wheel_slip",
    "write_gif",
    "write_sim",
]

#: Where the sim writes its results inside a run directory.
SIM_FILES = {
    "npz": "sim.npz",
    "summary": "sim_summary.json",
    "plot": "sim_com_zmp.png",
    "gif": "sim.gif",
}


def write_sim(run_dir: Path | str, result: SimResult, figures: dict) -> dict[str, Path]:
    """Write ``sim.npz`` and ``sim_summary.json`` into ``run_dir``; returns their paths.

    ``sim.npz``: t (N,), base_pos (N, 3), base_quat (N, 4) (x y z w), com (N, 3),
    contact_forces (N, 4, 3) (world, report leg order), contact (N, 4), plus q (N, nq),
    contact_pos (N, 4, 3), wheel_pos (N, 4, 3), tau (N, nv-6), cop (N, 2), com_ref (N, 3),
    planned_forces (N, 4, 3) (feed-forward distribution; zeros without feed-forward).
    """
    run_dir = Path(run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    npz = run_dir / SIM_FILES["npz"]
    n = result.n
    np.savez_compressed(
        npz,
        t=result.t,
        base_pos=result.base_pos,
        base_quat=result.base_quat,
        com=result.com,
        contact_forces=result.contact_forces,
        contact=result.contact,
        q=result.q,
        contact_pos=result.contact_pos,
        wheel_pos=result.wheel_pos,
        tau=result.tau,
        cop=centre_of_pressure(result),
        com_ref=result.plan.com_ref[:n],
        planned_forces=planned_forces(result),
        slide_vel=result.slide_vel,
    )
    js = run_dir / SIM_FILES["summary"]
    from ..runs.summary import _jsonable

    js.write_text(json.dumps(figures, indent=2, default=_jsonable))
    result.files.update({"npz": npz, "summary": js})
    return {"npz": npz, "summary": js}


def simulate_dir(
    run_dir: Path | str,
    params: SimParams | None = None,
    plots: bool = True,
    progress: bool = False,
) -> tuple[SimResult, dict]:
    """Simulate ``run_dir/joints.npz`` and write sim.npz, sim_summary.json (and, with
    ``plots``, sim_com_zmp.png and sim.gif). Returns the result and its figures."""
    run_dir = Path(run_dir)
    params = params or SimParams()
    robot = load_robot()
    motion = load_planned_motion(run_dir)
    check_joint_names(robot, motion.joint_names)
    result = simulate(motion, params, robot, progress)
    figures = sim_figures(result)
    if plots:
        plot_com_zmp(result, run_dir / SIM_FILES["plot"], run_dir.name)
        _, how = write_gif(result, run_dir / SIM_FILES["gif"], robot=robot)
        figures["gif"] = how
    write_sim(run_dir, result, figures)
    return result, figures
