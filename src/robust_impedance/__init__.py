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

# The layers are in docs/architecture.md; __all__ groups the names as the README presents them.
from robust_impedance import compat as _compat
from robust_impedance import viz
from robust_impedance._version import __version__ as __version__
from robust_impedance.analysis.design import DesignConfig
from robust_impedance.analysis.loop_rate import CheckReport
from robust_impedance.arm.bounds import PayloadUncertainty, Rel, Uncertainty, paper_uncertainty
from robust_impedance.arm.inertia import BodyInertia, Payload, inertials, perturbed, write_urdf
from robust_impedance.arm.robot import EXAMPLE_ROBOTS, Robot, TaskSpace, Terms, load_robot, paper_arm, surface_position
from robust_impedance.controllers.base import Controller, ControllerInfo, ControllerState, Diagnostics
from robust_impedance.controllers.contact_task import ContactTask
from robust_impedance.controllers.impedance import (
    DesiredImpedance,
    compensator_gains,
    constrained_impedance,
    hybrid_impedance,
)
from robust_impedance.controllers.nominal import NominalImpedanceController
from robust_impedance.controllers.references import Constant, MinimumJerk
from robust_impedance.controllers.vsmrc import LoopSpec, VSMRCController, VSMRCState
from robust_impedance.controllers.vsmrc_config import VSMRCConfig
from robust_impedance.errors import (
    ConfigurationError,
    InertialParameterError,
    MissingExtraError,
    NonFiniteError,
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
from robust_impedance.loop.environments import ElasticWall, FreeSpace, RigidWall
from robust_impedance.loop.faults import Faults
from robust_impedance.loop.plants import Measurement, PinocchioPlant, Plant, TrueState
from robust_impedance.loop.record import PlantInfo, Recorder, Run, RunInfo, ScenarioInfo
from robust_impedance.loop.simulation import Envelope, Integration, RunOptions, simulate
from robust_impedance.studies import scenarios
from robust_impedance.studies.designed import designed_controller
from robust_impedance.studies.scenario_check import certify_scenario, check_scenario
from robust_impedance.studies.scenarios import build, load_scenario, run_scenario
from robust_impedance.studies.sweeps import SweepOptions, sweep

_compat.install()


def __getattr__(name: str) -> object:
    """0.1's submodules as attributes (``ri.bounds``, ...): deprecated, see :mod:`robust_impedance.compat`."""
    return _compat.old_attribute(name)


__all__ = [
    # the arm and what is unknown about it
    "BodyInertia",
    "EXAMPLE_ROBOTS",
    "Payload",
    "PayloadUncertainty",
    "Rel",
    "Robot",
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
    "SweepOptions",
    "build",
    "certify_scenario",
    "check_scenario",
    "designed_controller",
    "load_scenario",
    "run_scenario",
    "scenarios",
    "sweep",
    # looking at runs: figures and replays (the [viz] extra, imported when used)
    "viz",
    # errors
    "ConfigurationError",
    "InertialParameterError",
    "MissingExtraError",
    "NonFiniteError",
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
