"""robust_impedance: robust impedance control (VSMRC) of robot arms, on Pinocchio.

Implements Chan, Yao, Gao and Cheng, "Robust Impedance Control of Robot Manipulators":
a dynamic compensator z shapes the switching function s = ė + F1 e + F2 z so that the
sliding mode s = 0 is the desired impedance M_m ë + B_m ė + K_m e = -K_f (F - F_d), and a
switching term sized by element-wise bounds on the modelling errors drives s to zero in
finite time.

Start with :func:`load_robot` (any URDF arm) or :func:`paper_arm` (the paper's two-link),
state what is unknown with :class:`Uncertainty`, attach a :class:`VSMRCController`, and
:func:`simulate` it against an :class:`ElasticWall` or a :class:`RigidWall`; or run a shipped
scenario with :func:`run_scenario` (``robust-impedance list``).
"""

from .bounds import PayloadUncertainty, Rel, Uncertainty, paper_uncertainty
from .controllers import Controller, ControllerInfo, Diagnostics, NominalImpedanceController, VSMRCController
from .environments import ElasticWall, FreeSpace, RigidWall
from .errors import (
    ConfigurationError,
    InertialParameterError,
    MissingExtraError,
    NonFiniteError,
    RobotLoadError,
    RobustImpedanceError,
    RunFileError,
    ShapeError,
    SimulationDiverged,
    SingularJacobianError,
    TaskSpaceError,
    UnknownNameError,
)
from .faults import Faults
from .impedance import DesiredImpedance, compensator_gains, constrained_impedance, hybrid_impedance
from .inertia import BodyInertia, Payload, inertials, perturbed, write_urdf
from .plants import Measurement, PinocchioPlant, Plant, TrueState
from .record import PlantInfo, Recorder, Run, RunInfo, ScenarioInfo
from .references import Constant, MinimumJerk
from .robot import EXAMPLE_ROBOTS, Robot, TaskSpace, Terms, load_robot, paper_arm, surface_position
from .sampled import CheckReport, check_scenario, designed_controller
from .scenarios import build, load_scenario, run_scenario
from .simulation import Envelope, simulate
from .sweeps import SweepOptions, sweep

__version__ = "0.1.0"

__all__ = [
    "Envelope",
    "Faults",
    "sweep",
    "SweepOptions",
    "BodyInertia",
    "CheckReport",
    "check_scenario",
    "designed_controller",
    "Controller",
    "ControllerInfo",
    "Diagnostics",
    "Measurement",
    "PinocchioPlant",
    "Plant",
    "PlantInfo",
    "Recorder",
    "RunFileError",
    "RunInfo",
    "ScenarioInfo",
    "TrueState",
    "ConfigurationError",
    "Constant",
    "DesiredImpedance",
    "EXAMPLE_ROBOTS",
    "ElasticWall",
    "FreeSpace",
    "MinimumJerk",
    "NominalImpedanceController",
    "PayloadUncertainty",
    "Rel",
    "RigidWall",
    "Run",
    "Uncertainty",
    "VSMRCController",
    "build",
    "compensator_gains",
    "constrained_impedance",
    "hybrid_impedance",
    "load_scenario",
    "paper_uncertainty",
    "run_scenario",
    "simulate",
    "InertialParameterError",
    "MissingExtraError",
    "NonFiniteError",
    "Payload",
    "Robot",
    "RobotLoadError",
    "RobustImpedanceError",
    "ShapeError",
    "SimulationDiverged",
    "SingularJacobianError",
    "TaskSpace",
    "TaskSpaceError",
    "Terms",
    "UnknownNameError",
    "inertials",
    "load_robot",
    "paper_arm",
    "perturbed",
    "surface_position",
    "write_urdf",
]
