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
   contact; pictures in :mod:`centauro_gait.plots.sim`.

Everything leg-indexed follows the report's order (index 0..3 = legs 1 FL, 2 FR, 3 RR,
4 RL, URDF suffix ``legs.URDF_LEG[i]``). Quaternions are stored as Pinocchio's
``(x, y, z, w)``. MuJoCo and Pinocchio are imported lazily (the ``sim`` and ``robot`` extras).

This module re-exports the names the CLI and the tests use.
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path

from ..runs import manifest
from ..runs.sim import FILE_NAME, SUMMARY_NAME, write_sim
from ..wholebody.robot import load_robot
from .evaluation import (
    centre_of_pressure,
    cop_margins,
    planned_forces,
    sim_figures,
    sim_file,
    wheel_sliding,
    wheel_slip,
)
from .feedforward import FeedForward, feedforward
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
    "sim_figures",
    "simulate",
    "simulate_dir",
    "stance_runs",
    "tilt_angle",
    "tilt_error",
    "urdf_for_mujoco",
    "wheel_sliding",
    "wheel_slip",
    "sim_file",
]

#: Where the sim writes its results inside a run directory (runs.manifest.SIM_FILES).
SIM_FILES = {
    "npz": FILE_NAME,
    "summary": SUMMARY_NAME,
    "plot": manifest.SIM_FILES[2],
    "gif": manifest.SIM_FILES[3],
}
assert set(SIM_FILES.values()) == set(manifest.SIM_FILES)


def simulate_dir(
    run_dir: Path | str,
    params: SimParams | None = None,
    progress: bool = False,
) -> tuple[SimResult, dict]:
    """Simulate ``run_dir/joints.npz`` and write sim.npz, sim_summary.json (the pictures,
    sim_com_zmp.png and sim.gif, are :func:`centauro_gait.plots.sim.plot_sim`'s, from these
    files). Returns the result and its figures.

    The files read must be of one run (:func:`load_planned_motion`); the files written store
    its id and replace the run's earlier simulation files in its manifest.
    """
    run_dir = Path(run_dir)
    params = params or SimParams()
    motion = load_planned_motion(run_dir)  # RunFileError before the robot is loaded
    robot = load_robot()
    check_joint_names(robot, motion.joint_names)
    result = simulate(motion, params, robot, progress)
    figures = sim_figures(result)
    manifest.drop_files(run_dir, motion.run_id, manifest.SIM_FILES)
    record = replace(sim_file(result), run_id=motion.run_id)
    result.files.update(write_sim(run_dir, record, figures))
    manifest.add_files(run_dir, motion.run_id, [Path(p).name for p in result.files.values()])
    return result, figures


def walk_physics(
    scenario,
    out: Path | str,
    params: SimParams | None = None,
    planner: str = "joint",
    solver: str | None = None,
    progress: bool = False,
):
    """``centauro-gait walk --physics``: walk ``scenario`` in closed loop in MuJoCo
    (:func:`~.closed_loop.run_closed_loop`) and write the files of a walk, its IK and its
    simulation into ``out`` (one run): ``trajectory.npz`` + ``summary.json``
    (:func:`centauro_gait.walk.output.write_walk`), ``joints.npz``, ``sim.npz`` +
    ``sim_summary.json`` (the figures of :func:`sim_figures` and, under ``closed_loop``, the
    timing of the loop and the landing points); the pictures are
    :func:`centauro_gait.plots.sim.plot_sim`'s. Returns (result, summary dict of the walk,
    sim figures); a fall is in ``result.fall`` and in both summaries (the files hold the
    motion up to it).
    """
    from ..planning.solve.backends import DEFAULT_SOLVER
    from ..runs.joints import write_joints
    from ..walk.output import write_walk
    from .closed_loop import run_closed_loop

    out = Path(out)
    robot = load_robot()
    res = run_closed_loop(
        scenario,
        params,
        planner=planner,
        solver=solver or DEFAULT_SOLVER,
        robot=robot,
        progress=progress,
    )
    summ = write_walk(res.trajectory, out)
    run = manifest.read_manifest(out)
    res.joints.run_id = run.id
    files = write_joints(out, res.joints)
    figures = sim_figures(res.sim)
    figures["closed_loop"] = {
        "timing": res.timing_figures(),
        "pushes_known_to_controller": bool(res.sim.params.wbid.known_push),
        "balance_relaxed_steps": len(res.fallbacks),
        "balance_relaxed_first_t": [float(t) for t, _ in res.fallbacks[:20]],
        "landed": [
            {"leg": int(j), "lift_off": t0, "touchdown": t1, "foothold": [float(x) for x in p]}
            for j, t0, t1, p in res.landed
        ],
    }
    record = replace(sim_file(res.sim), run_id=run.id)
    files.update({f"sim_{k}": v for k, v in write_sim(out, record, figures).items()})
    manifest.add_files(out, run.id, [Path(p).name for p in files.values()])
    return res, summ, figures
