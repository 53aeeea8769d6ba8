"""Records of the closed loop (:mod:`.closed_loop`): the result, the IK's preallocated output
and the balance controller's reference, filled one row per control tick."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ..runs.joints import JointTrajectory
from ..walk.runner import Trajectory
from .loop import SimResult
from .reference import WbidReference


@dataclass
class ClosedLoopResult:
    """A closed-loop walk in MuJoCo.

    Attributes:
        trajectory: One row per MPC step (the walk's ``trajectory.npz``); ``fall`` set when the
            simulated robot fell or the MPC found no plan.
        joints: The IK's 1 kHz joint trajectory (``joints.npz``).
        sim: The simulation record (``sim.npz``); its ``plan`` holds the online references.
        timing: Wall times (s) per control tick: ``ik``, ``wbid``, ``mujoco`` (measure + step),
            ``measure`` (its share that reads the state and the contacts into the record),
            ``tick`` (the loop iteration: the three, the references, the sensing and the fall
            check); per MPC step: ``mpc``; and the ``wall``/``simulated`` totals.
        landed: (leg, lift-off (s), touchdown (s), landing point (2,) m) of every swing.
        fallbacks: (time (s), daqp exit flag) of every control step whose balance QP had no
            solution and was replaced by the relaxed one (:meth:`.balance.WholeBodyID.control`).
    """

    trajectory: Trajectory
    joints: JointTrajectory
    sim: SimResult
    timing: dict[str, np.ndarray | float]
    landed: list = field(default_factory=list)
    fallbacks: list = field(default_factory=list)

    @property
    def fall(self) -> dict | None:
        return self.trajectory.fall

    def control_times(self) -> np.ndarray:
        """(n,) per control tick, the wall time (s) of issue 19's control tick: IK + balance QP
        + MuJoCo step (``mujoco`` without ``measure``; ticks timed in all three parts)."""
        parts = [np.asarray(self.timing[k]) for k in ("ik", "wbid", "mujoco")]
        meas = np.asarray(self.timing.get("measure", ()))
        n = min(len(a) for a in parts)
        if len(meas) < n:  # a record without the measurement's share: none of it is known
            return np.array([])
        return parts[0][:n] + parts[1][:n] + parts[2][:n] - meas[:n]

    def timing_figures(self) -> dict:
        """Median / p99 / max (ms) of every timed part, ``control`` (:meth:`control_times`)
        included, and the wall-clock / simulated-time ratio."""
        out = {}
        keys = ("ik", "wbid", "mujoco", "measure", "tick", "mpc")
        series = {k: np.asarray(self.timing.get(k, ())) for k in keys}
        series["control"] = self.control_times()
        for k, a in series.items():
            out[k] = {
                "median_ms": float(np.median(a) * 1e3) if a.size else None,
                "p99_ms": float(np.percentile(a, 99) * 1e3) if a.size else None,
                "max_ms": float(a.max() * 1e3) if a.size else None,
            }
        sim_t = float(self.timing["simulated"])
        out["wall_s"] = float(self.timing["wall"])
        out["simulated_s"] = sim_t
        out["wall_per_simulated"] = float(self.timing["wall"]) / sim_t if sim_t > 0 else None
        return out


class JointRecord:
    """Preallocated arrays of the IK's output (the content of ``joints.npz``)."""

    def __init__(self, N: int, nq: int, nv: int) -> None:
        self.q = np.zeros((N, nq))
        self.v = np.zeros((N, nv))
        self.com_ref = np.zeros((N, 3))
        self.feet_ref = np.zeros((N, 4, 3))
        self.com = np.zeros((N, 3))
        self.feet = np.zeros((N, 4, 3))
        self.stance = np.zeros((N, 4), dtype=bool)
        self.knee = np.zeros((N, 4))
        self.step_time = np.zeros(N)

    def result(self, n: int, tick: float, names: tuple[str, ...]) -> JointTrajectory:
        return JointTrajectory(
            t=np.arange(n) * tick,
            q=self.q[:n],
            v=self.v[:n],
            joint_names=names,
            com_ref=self.com_ref[:n],
            feet_ref=self.feet_ref[:n],
            com=self.com[:n],
            feet=self.feet[:n],
            stance=self.stance[:n],
            knee_distance=self.knee[:n],
            step_time=self.step_time[:n],
        )


def empty_reference(N: int, nj: int) -> WbidReference:
    z3, z43 = np.zeros((N, 3)), np.zeros((N, 4, 3))
    return WbidReference(
        com=z3.copy(),
        dcom=z3.copy(),
        ddcom=z3.copy(),
        feet=z43.copy(),
        dfeet=z43.copy(),
        ddfeet=z43.copy(),
        rot=np.tile(np.eye(3), (N, 1, 1)),
        omega=z3.copy(),
        domega=z3.copy(),
        qj=np.zeros((N, nj)),
        vj=np.zeros((N, nj)),
        aj=np.zeros((N, nj)),
    )
