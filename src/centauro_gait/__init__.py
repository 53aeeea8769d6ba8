"""centauro_gait: joint CoM and footstep linear MPC and whole-body IK for CENTAURO.

The packages follow the data flow, and imports point only downward (a package imports the ones
above it in this list, never the ones below)::

    exceptions, legs          errors, the leg mapping table
    planning/                 params -> cart_table -> gait -> phase -> qp/ (one module per cost and
                              constraint family) -> solve/ (backends, strategies) -> plan -> mpc,
                              planner (Planner protocol), baselines/, registry
    scenario                  velocity references and pushes
    runs/                     one module per file format (trajectory, summary, joints, sim);
                              imports planning.params only
    walk/                     closed-loop runner on the cart-table model, metrics, plots, output
    wholebody/                whole-body IK (extra ``robot``: Pinocchio)
    physics/                  MuJoCo check (extra ``sim``)
    cli                       the ``centauro-gait`` command
"""

from . import _startup  # noqa: F401  (first: SIGINT during the CLI start-up)
from .exceptions import (
    CentauroGaitError,
    InfeasibleQPError,
    ParameterError,
    RunFileError,
    ScenarioError,
)
from .legs import LEG_NAMES, PARTITIONS, URDF_LEG
from .planning.cart_table import build_prediction, discretize, zmp_matrix
from .planning.gait import CrawlGait, leg_sequence
from .planning.mpc import WalkingMPC
from .planning.params import Params
from .planning.phase import GaitPhase, build_phase
from .planning.plan import Plan
from .planning.planner import Planner
from .planning.qp.build import build_qp
from .planning.qp.layout import build_maps
from .planning.qp.problem import QP
from .planning.solve.backends import available_solvers, solve
from .scenario import Push, Scenario, Segment, load_scenario
from .walk.runner import Trajectory, run_scenario

__version__ = "0.1.0"

__all__ = [
    "CentauroGaitError",
    "InfeasibleQPError",
    "ParameterError",
    "ScenarioError",
    "RunFileError",
    "Planner",
    "CrawlGait",
    "GaitPhase",
    "build_phase",
    "leg_sequence",
    "LEG_NAMES",
    "PARTITIONS",
    "URDF_LEG",
    "build_prediction",
    "discretize",
    "zmp_matrix",
    "WalkingMPC",
    "Params",
    "Plan",
    "QP",
    "build_maps",
    "build_qp",
    "Trajectory",
    "run_scenario",
    "Push",
    "Scenario",
    "Segment",
    "load_scenario",
    "available_solvers",
    "solve",
]
