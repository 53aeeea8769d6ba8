"""centauro_gait: joint CoM and footstep linear MPC and whole-body IK for CENTAURO.

Layers, imports pointing down only::

    cli -> io, plotting -> runner, metrics -> scenario -> mpc -> plan, solver -> qp
        -> gait, model -> params -> legs, exceptions

The whole-body IK (``ik``, ``robot``) needs the ``robot`` extra (Pinocchio).
"""

from .exceptions import CentauroGaitError, InfeasibleQPError, ParameterError, ScenarioError
from .legs import LEG_NAMES, PARTITIONS, URDF_LEG
from .planning.cart_table import build_prediction, discretize, zmp_matrix
from .planning.gait import CrawlGait, leg_sequence
from .planning.mpc import WalkingMPC
from .planning.params import Params
from .planning.phase import GaitPhase, build_phase
from .planning.plan import Plan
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
