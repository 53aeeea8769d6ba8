"""Exceptions raised by centauro_gait.

All exceptions derive from :class:`CentauroGaitError`, so a caller can catch
every error of this library with one clause.
"""

from __future__ import annotations

from dataclasses import dataclass, field


class CentauroGaitError(Exception):
    """Base class of every exception of this library."""


class ParameterError(CentauroGaitError, ValueError):
    """A parameter or input is out of its allowed range.

    The message always names the parameter and the allowed range.
    """


class ScenarioError(CentauroGaitError, ValueError):
    """A scenario file or scenario description is malformed."""


class RunFileError(CentauroGaitError):
    """A run file (``trajectory.npz``, ``summary.json``, ``joints.npz``, ``sim.npz``) is missing,
    unreadable, corrupt, of another format version, or belongs to another run.

    Distinct from :class:`ParameterError` (a bad value given by the caller): the message names
    the file and what is wrong with it.

    Attributes:
        path: The file concerned.
    """

    def __init__(self, path, message: str):
        super().__init__(f"{path}: {message}")
        self.path = path


@dataclass
class QPDiagnostics:
    """What is known about a failed QP solve."""

    solver: str
    status: str
    iteration: int | None = None
    solve_time: float | None = None
    n_variables: int = 0
    n_inequalities: int = 0
    n_equalities: int = 0
    violated_families: dict[str, float] = field(default_factory=dict)

    def __str__(self) -> str:
        fam = ", ".join(f"{k}: {v:.3g}" for k, v in self.violated_families.items()) or "none known"
        return (
            f"solver={self.solver} status={self.status} mpc_iteration={self.iteration} "
            f"time={self.solve_time} n_V={self.n_variables} n_ineq={self.n_inequalities} "
            f"n_eq={self.n_equalities}; largest violation per constraint family: {fam}"
        )


class InfeasibleQPError(CentauroGaitError):
    """The MPC QP has no solution or the solver failed to find one."""

    def __init__(self, message: str, diagnostics: QPDiagnostics):
        super().__init__(f"{message} ({diagnostics})")
        self.diagnostics = diagnostics


class IKError(CentauroGaitError):
    """The whole-body inverse kinematics cannot run or failed (unreachable target, missing
    model, or its QP failed: :class:`IKSolverError`)."""


class IKSolverError(IKError):
    """A QP of the whole-body IK has no solution (a solver failure: CLI exit status 4)."""


class SimError(CentauroGaitError):
    """The MuJoCo simulation cannot be set up (missing package, bad input files)."""


class WbidError(CentauroGaitError):
    """The whole-body inverse-dynamics QP of the balance controller failed (no solution found)."""
