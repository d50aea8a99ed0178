"""The public names of :mod:`robust_impedance`, imported together.

The package's ``__init__`` loads this module the first time one of its names is used (PEP 562),
so that ``import robust_impedance`` alone, and the command line's ``--help`` and ``--version``,
import none of the numeric stack (Pinocchio, numba, scipy). Import the names from the package
(``ri.load_robot``, ``from robust_impedance import simulate``), not from here.
"""

# The layers are in docs/architecture.md; __all__ groups the names as the README presents them.
from robust_impedance import viz
from robust_impedance.analysis.design import DesignConfig
from robust_impedance.analysis.loop_rate import CheckReport
from robust_impedance.arm.bounds import PayloadUncertainty, Rel, Uncertainty, paper_uncertainty
from robust_impedance.arm.inertia import BodyInertia, Payload, inertials, perturbed, write_urdf
from robust_impedance.arm.robot import EXAMPLE_ROBOTS, Robot, TaskSpace, Terms, load_robot, paper_arm, surface_position
from robust_impedance.arm.set_membership import ReadingErrors, SetMembership
from robust_impedance.controllers.base import Controller, ControllerInfo, ControllerState, Diagnostics
from robust_impedance.controllers.contact_task import ContactTask
from robust_impedance.controllers.impedance import (
    DesiredImpedance,
    compensator_gains,
    constrained_impedance,
    hybrid_impedance,
)
from robust_impedance.controllers.narrowing import NarrowingConfig, NarrowingController
from robust_impedance.controllers.nominal import NominalImpedanceController
from robust_impedance.controllers.references import Constant, MinimumJerk
from robust_impedance.controllers.vsmrc import LoopSpec, VSMRCController, VSMRCState
from robust_impedance.controllers.vsmrc_config import VSMRCConfig
from robust_impedance.errors import (
    ConfigurationError,
    InertialParameterError,
    MissingExtraError,
    NonFiniteError,
    RobotError,
    RobotLoadError,
    RobustImpedanceError,
    RunFileError,
    RunStopped,
    ShapeError,
    SimulationDiverged,
    SingularJacobianError,
    TaskSpaceError,
    UnknownNameError,
)
from robust_impedance.hardware.franka import CollisionThresholds, FrankaLink
from robust_impedance.hardware.link import RobotLink, RobotReading
from robust_impedance.hardware.robot_run import run_on_robot
from robust_impedance.hardware.runner import RobotRunOptions, run_controller
from robust_impedance.hardware.simulated import SimulatedLink
from robust_impedance.loop.environments import ElasticWall, FreeSpace, RigidWall
from robust_impedance.loop.faults import Faults
from robust_impedance.loop.plants import Measurement, PinocchioPlant, Plant, TrueState
from robust_impedance.loop.record import PlantInfo, Recorder, Run, RunInfo, ScenarioInfo
from robust_impedance.loop.simulation import Envelope, Integration, RunOptions, simulate
from robust_impedance.studies import scenarios
from robust_impedance.studies.designed import designed_controller
from robust_impedance.studies.narrowing import NarrowingHistory, history_of_run, narrowing_of_run
from robust_impedance.studies.scenario_check import certify_scenario, check_scenario
from robust_impedance.studies.scenarios import build, load_scenario, run_scenario
from robust_impedance.studies.sweeps import SweepOptions, sweep

__all__ = [
    # the arm and what is unknown about it
    "BodyInertia",
    "EXAMPLE_ROBOTS",
    "Payload",
    "PayloadUncertainty",
    "ReadingErrors",
    "Rel",
    "Robot",
    "SetMembership",
    "TaskSpace",
    "Terms",
    "Uncertainty",
    "inertials",
    "load_robot",
    "paper_arm",
    "paper_uncertainty",
    "perturbed",
    "surface_position",
    "write_urdf",
    # the desired impedance and the controllers
    "Constant",
    "ContactTask",
    "Controller",
    "ControllerInfo",
    "ControllerState",
    "DesiredImpedance",
    "Diagnostics",
    "LoopSpec",
    "MinimumJerk",
    "NominalImpedanceController",
    "VSMRCConfig",
    "VSMRCController",
    "VSMRCState",
    "compensator_gains",
    "constrained_impedance",
    "hybrid_impedance",
    # the loop: environments, plants, faults, the record, simulate
    "ElasticWall",
    "Envelope",
    "Faults",
    "FreeSpace",
    "Integration",
    "Measurement",
    "PinocchioPlant",
    "Plant",
    "PlantInfo",
    "Recorder",
    "RigidWall",
    "Run",
    "RunInfo",
    "RunOptions",
    "ScenarioInfo",
    "TrueState",
    "simulate",
    # the studies: the loop-rate check and design, scenarios, sweeps
    "CheckReport",
    "DesignConfig",
    "NarrowingConfig",
    "NarrowingController",
    "NarrowingHistory",
    "SweepOptions",
    "build",
    "certify_scenario",
    "check_scenario",
    "designed_controller",
    "history_of_run",
    "load_scenario",
    "narrowing_of_run",
    "run_scenario",
    "scenarios",
    "sweep",
    # on a real robot: the robot seam, the FR3 through libfranka, the real-time loop
    "CollisionThresholds",
    "FrankaLink",
    "RobotLink",
    "RobotReading",
    "RobotRunOptions",
    "SimulatedLink",
    "run_controller",
    "run_on_robot",
    # looking at runs: figures and replays (the [viz] extra, imported when used)
    "viz",
    # errors
    "ConfigurationError",
    "InertialParameterError",
    "MissingExtraError",
    "NonFiniteError",
    "RobotError",
    "RobotLoadError",
    "RobustImpedanceError",
    "RunFileError",
    "RunStopped",
    "ShapeError",
    "SimulationDiverged",
    "SingularJacobianError",
    "TaskSpaceError",
    "UnknownNameError",
]
