"""The result of one MPC iteration: a plan over the horizon."""

from __future__ import annotations

from dataclasses import dataclass, replace

import numpy as np

from .phase import GaitPhase
from .qp.layout import Layout, Maps


@dataclass(frozen=True)
class Plan:
    """Planned CoM, ZMP and footholds over the horizon t_0..t_M.

    Attributes:
        t: (M+1,) knot times (s).
        com, com_vel, com_acc: (M+1, 2) planned global CoM state (eq. 19).
        zmp: (M+1, 2) planned global ZMP (eq. 21).
        zmp_A, zmp_B: (M+1, 2) auxiliary ZMPs.
        jerk: (M, 2) global CoM jerk u_0..u_{M-1} (eq. 15).
        footholds: (4, 1 + M_P, 2) current (index 0) and predicted footholds, report order.
        phase: the gait phase the plan was made for.
        v_ref: (2,) velocity reference used (after clipping).
        x: decision vector of the QP.
        solver, status, iterations: what the QP backend reported.
        setup_time, solve_time: seconds spent building and solving the QP.
        objective: QP objective at the solution.
        recovered: the hard QP was infeasible and this plan comes from the soft QP
            (:mod:`centauro_gait.planning.qp.recovery`).
        slack: largest support-constraint violation of the plan (m), 0 unless recovered.
        yaw: (M+1,) planned heading ψ_k (rad, world frame; :mod:`.heading`), or None for a
            plan made without one (the baselines: heading 0).
    """

    t: np.ndarray
    com: np.ndarray
    com_vel: np.ndarray
    com_acc: np.ndarray
    zmp: np.ndarray
    zmp_A: np.ndarray
    zmp_B: np.ndarray
    jerk: np.ndarray
    footholds: np.ndarray
    phase: GaitPhase
    v_ref: np.ndarray
    x: np.ndarray
    solver: str
    status: str
    iterations: int | None
    setup_time: float
    solve_time: float
    objective: float
    recovered: bool = False
    slack: float = 0.0
    yaw: np.ndarray | None = None

    @property
    def state(self) -> np.ndarray:
        """(M+1, 6) planned global states."""
        return np.hstack([self.com, self.com_vel, self.com_acc])

    def rotated(self, psi: float, yaw: np.ndarray) -> Plan:
        """This plan, made in the frame rotated by ``psi`` (rad), in the world frame.

        Every planar quantity (positions about the world origin, velocities, accelerations,
        jerks, footholds, the reference) is turned by R(ψ); ``x`` stays the QP's decision vector
        in the frame it was solved in. ``yaw`` (M+1,) is the heading plan (rad, world).
        """
        Rt = np.array([[np.cos(psi), np.sin(psi)], [-np.sin(psi), np.cos(psi)]])  # R(ψ)ᵀ

        def turn(a: np.ndarray) -> np.ndarray:
            return a @ Rt  # rows a_i ↦ R(ψ) a_i

        return replace(
            self,
            com=turn(self.com),
            com_vel=turn(self.com_vel),
            com_acc=turn(self.com_acc),
            zmp=turn(self.zmp),
            zmp_A=turn(self.zmp_A),
            zmp_B=turn(self.zmp_B),
            jerk=turn(self.jerk),
            footholds=turn(self.footholds),
            v_ref=turn(self.v_ref),
            yaw=np.asarray(yaw, dtype=float).copy(),
        )

    def with_yaw(self, yaw: np.ndarray) -> Plan:
        """This plan with the heading plan ``yaw`` (M+1,) (rad, world; copied): what
        ``dataclasses.replace(self, yaw=...)`` gives (a Plan has no ``__post_init__``), without
        its per-field cost, as every MPC step adds the heading."""
        new = object.__new__(type(self))
        new.__dict__.update(self.__dict__)
        new.__dict__["yaw"] = np.asarray(yaw, dtype=float).copy()
        return new

    def feet_at(self, k: int) -> np.ndarray:
        """(4, 2) foothold each leg stands on (or last stood on) at knot k."""
        idx = self.phase.foothold[k]
        return self.footholds[np.arange(4), idx]


def make_plan(
    x: np.ndarray,
    maps: Maps,
    phase: GaitPhase,
    feet: np.ndarray,
    v_ref: np.ndarray,
    **info,
) -> Plan:
    """Evaluate the trajectories of decision vector ``x``."""
    lay: Layout = maps.layout
    K = lay.M + 1
    y = maps.traj @ x  # X, Z, ZA, ZB, U stacked: one product
    X = y[: 6 * K].reshape(K, 6)
    zmp = y[6 * K : 12 * K].reshape(3, K, 2)
    footholds = np.empty((4, 1 + lay.M_P, 2))
    footholds[:, 0] = feet
    footholds[:, 1:] = x[lay.P].reshape(4, lay.M_P, 2)
    return Plan(
        t=phase.times.copy(),
        com=X[:, 0:2],
        com_vel=X[:, 2:4],
        com_acc=X[:, 4:6],
        zmp=zmp[0],
        zmp_A=zmp[1],
        zmp_B=zmp[2],
        jerk=y[12 * K :].reshape(lay.M, 2),
        footholds=footholds,
        phase=phase,
        v_ref=np.asarray(v_ref, dtype=float).copy(),
        x=x,
        **info,
    )
