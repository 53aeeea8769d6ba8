"""centauro_gait: joint CoM and footstep linear MPC and whole-body IK for CENTAURO.

Layers, imports pointing down only::

    cli -> io, plotting -> runner, metrics -> scenario -> mpc -> plan, solver -> qp
        -> gait, model -> params -> legs, exceptions

The whole-body IK (``ik``, ``robot``) needs the ``robot`` extra (Pinocchio).
"""

from .exceptions import CentauroGaitError, InfeasibleQPError, ParameterError, ScenarioError
from .gait import CrawlGait, GaitPhase, build_phase, leg_sequence
from .legs import LEG_NAMES, PARTITIONS, URDF_LEG
from .model import build_prediction, discretize, zmp_matrix
from .mpc import WalkingMPC
from .params import Params
from .plan import Plan
from .qp import QP, build_maps, build_qp
from .runner import Trajectory, run_scenario
from .scenario import Push, Scenario, Segment, load_scenario
from .solver import available_solvers, solve

__version__ = "0.1.0"

__all__ = [
    "CentauroGaitError",
    "InfeasibleQPError",
    "ParameterError",
    "ScenarioError",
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
