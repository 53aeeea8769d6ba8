"""Initial posture: from ``homing_balanced`` to the planner's nominal stance, and reachability.

The robot starts at ``homing_balanced`` with the base translated so that its CoM is above
(c₀, ·) and the mean contact height is 0. The hierarchical IK is then iterated with
constant targets (CoM at (c₀, h), feet at c₀ + p̄_j on the ground, zero feed-forward)
until the level-1 error is below ``tol`` and the velocity has died out. During this solve
the waist orientation is held level with a high weight and the leg posture weight is low,
so the legs find their own configuration; the upper body stays at ``homing_balanced``.

A stance (length, width, h) is *reachable* when this converges, every joint keeps at least
``min_margin`` rad from its position limits and the knee clearance holds.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from ..exceptions import IKError, ParameterError
from ..legs import LEG_SIGN_X, LEG_SIGN_Y
from .ik import IKParams, PostureTargets, TaskTargets, WholeBodyIK
from .robot import Robot

#: Weights and gains used while converging to the initial posture.
INIT_OVERRIDES = dict(
    gain_com=300.0,
    gain_feet=300.0,
    gain_posture=50.0,
    gain_waist=50.0,
    w_waist=1.0,
    w_posture_legs=1e-3,
    w_posture_hip_yaw=None,  # the hip yaws with the other leg joints: the legs find their own
)


@dataclass
class StanceCheck:
    """Result of converging to a stance.

    Attributes:
        length, width, h: The stance asked for (m).
        q: Converged configuration (nq,).
        converged: Level-1 error below ``tol`` within the iteration budget.
        iterations: IK iterations used.
        task_error: Largest CoM/foot error (m) at the end.
        min_margin: Smallest distance (rad) of a joint to its position limits.
        min_margin_legs: The same over the leg joints only.
        worst_joint: Name of the joint with the smallest margin.
        knee_distance: (4,) knee separations of the adjacent pairs (m).
        base_tilt: Angle (rad) between the base z axis and the vertical.
        reachable: converged, margins ≥ ``min_margin`` and knees ≥ the clearance.
    """

    length: float
    width: float
    h: float
    q: np.ndarray
    converged: bool
    iterations: int
    task_error: float
    min_margin: float
    min_margin_legs: float
    worst_joint: str
    knee_distance: np.ndarray
    base_tilt: float
    reachable: bool


def stance_targets(com_xy, length: float, width: float, h: float) -> TaskTargets:
    """Constant targets: CoM at (c₀, h), feet at c₀ + (±L/2, ±W/2, 0) in report order."""
    c = np.asarray(com_xy, dtype=float)
    off = np.array(
        [[sx * length / 2, sy * width / 2] for sx, sy in zip(LEG_SIGN_X, LEG_SIGN_Y, strict=True)]
    )
    feet = np.column_stack([c + off, np.zeros(4)])
    return TaskTargets(
        com=np.array([c[0], c[1], h]), com_vel=np.zeros(3), feet=feet, feet_vel=np.zeros((4, 3))
    )


def homing_on_ground(robot: Robot, com_xy=(0.0, 0.0)) -> np.ndarray:
    """``homing_balanced`` with the base moved so the CoM is above ``com_xy``, contacts at z≈0."""
    import pinocchio as pin

    q = robot.q_homing.copy()
    data = robot.create_data()
    com = pin.centerOfMass(robot.model, data, q)
    pin.updateFramePlacements(robot.model, data)
    z_feet = np.mean([data.oMf[f].translation[2] for f in robot.contact_frames])
    q[0] += com_xy[0] - com[0]
    q[1] += com_xy[1] - com[1]
    q[2] -= z_feet
    return q


def converge(
    ik: WholeBodyIK, q: np.ndarray, target: TaskTargets, tol: float = 1e-7, max_iter: int = 4000
) -> tuple[np.ndarray, int, float]:
    """Iterate the IK on constant targets until error < tol and ‖v‖∞ < 1e-4; (q, iters, err)."""
    err = np.inf
    for it in range(1, max_iter + 1):
        q, v, info = ik.step(q, target)
        err = max(np.abs(info.com_error).max(), np.abs(info.feet_error).max())
        if err < tol and np.abs(v).max() < 1e-4:
            return q, it, err
    return q, max_iter, err


def check_stance(
    robot: Robot,
    length: float,
    width: float,
    h: float,
    com_xy=(0.0, 0.0),
    params: IKParams | None = None,
    min_margin: float = 0.1,
    tol: float = 1e-7,
    max_iter: int = 4000,
) -> StanceCheck:
    """Converge from ``homing_balanced`` to the stance and judge its reachability."""
    for name, val, lo, hi in (
        ("length", length, 0.1, 2.0),
        ("width", width, 0.1, 2.0),
        ("h", h, 0.2, 1.2),
    ):
        if not (np.isfinite(val) and lo <= val <= hi):
            raise ParameterError(f"{name} must be in [{lo}, {hi}] m, got {val!r}")
    base = params if params is not None else IKParams()
    # gains capped at 0.5/δt so that a coarser IK rate stays stable
    init = {
        k: (min(v, 0.5 / base.dt) if k.startswith("gain") and v is not None else v)
        for k, v in INIT_OVERRIDES.items()
    }
    ik = WholeBodyIK(robot, replace(base, **init))
    q0 = homing_on_ground(robot, com_xy)
    q, iters, err = converge(ik, q0, stance_targets(com_xy, length, width, h), tol, max_iter)
    converged = err < max(tol, 1e-6)
    jq = ik.jq
    margin = np.minimum(q[jq] - ik.q_lo, ik.q_hi - q[jq])
    names = _joint_names_of_q(robot, jq)
    legs = np.isin(ik.jv, robot.leg_v.reshape(-1))
    _, _, knees, R = ik.measure(q)
    kd = ik.knee_separation(knees, R)
    tilt = float(np.arccos(np.clip(R[2, 2], -1.0, 1.0)))
    reachable = bool(
        converged and margin.min() >= min_margin and np.all(kd >= base.knee_clearances() - 1e-6)
    )
    return StanceCheck(
        length=length,
        width=width,
        h=h,
        q=q,
        converged=bool(converged),
        iterations=iters,
        task_error=float(err),
        min_margin=float(margin.min()),
        min_margin_legs=float(margin[legs].min()),
        worst_joint=names[int(np.argmin(margin))],
        knee_distance=kd,
        base_tilt=tilt,
        reachable=reachable,
    )


def _joint_names_of_q(robot: Robot, q_indices: np.ndarray) -> list[str]:
    by_q = {
        int(robot.model.joints[j].idx_q): robot.model.names[j]
        for j in range(2, robot.model.njoints)
    }
    return [by_q[int(i)] for i in q_indices]


def initial_posture(
    robot: Robot,
    length: float,
    width: float,
    h: float,
    com_xy=(0.0, 0.0),
    params: IKParams | None = None,
    min_margin: float = 0.1,
) -> tuple[np.ndarray, PostureTargets, StanceCheck]:
    """Converged start configuration, the level-2 targets for walking and the check.

    The walking targets are the converged posture itself (joint posture, base orientation and
    knee separations). Raises :class:`IKError` if the stance is not reachable.
    """
    chk = check_stance(robot, length, width, h, com_xy, params, min_margin)
    if not chk.reachable:
        raise IKError(
            f"nominal stance length={length} m, width={width} m, h={h} m is not reachable: "
            f"converged={chk.converged} (error {chk.task_error:.2e} m), smallest joint margin "
            f"{chk.min_margin:.3f} rad ({chk.worst_joint}), knee separations "
            f"{np.round(chk.knee_distance, 3).tolist()} m; see find_reachable_stance()"
        )
    import pinocchio as pin

    data = robot.create_data()
    pin.framesForwardKinematics(robot.model, data, chk.q)
    R = data.oMi[1].rotation.copy()
    posture = PostureTargets(
        q_posture=chk.q.copy(), base_rotation=R, knee_distance=chk.knee_distance.copy()
    )
    return chk.q.copy(), posture, chk


def find_reachable_stance(
    robot: Robot,
    length: float,
    width: float,
    h: float,
    params: IKParams | None = None,
    min_margin: float = 0.1,
    step: float = 0.05,
    max_steps: int = 4,
) -> StanceCheck | None:
    """The reachable stance closest (Euclidean in (L, W, h)) to the requested one on a grid.

    Candidates (L + i·step, W + j·step, h + k·step) with |i|,|j|,|k| ≤ max_steps are tried by
    increasing distance; the first reachable one is returned (None if none is).
    """
    rng = np.arange(-max_steps, max_steps + 1)
    cands = [(i, j, k) for i in rng for j in rng for k in rng]
    cands.sort(key=lambda c: (c[0] ** 2 + c[1] ** 2 + c[2] ** 2, c))
    for i, j, k in cands:
        L, W, H = length + i * step, width + j * step, h + k * step
        if min(L, W) < 0.1 or not 0.2 <= H <= 1.2:
            continue
        chk = check_stance(robot, L, W, H, params=params, min_margin=min_margin)
        if chk.reachable:
            return chk
    return None
