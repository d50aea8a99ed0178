"""The tick: the contract every controller implements (:mod:`~robust_impedance.controllers.base`),
the paper's VSMRC robust impedance controller and a nominal baseline, the desired impedance
and its references, and the actuator limits.

Above the arm, below the analysis: a controller imports the arm's model and bounds, nothing
of the loop or the studies.
"""

from robust_impedance.controllers.base import (
    Controller,
    ControllerInfo,
    ControllerState,
    Diagnostics,
    TaskInverse,
    task_inverse,
)
from robust_impedance.controllers.nominal import NominalImpedanceController, NominalState
from robust_impedance.controllers.vsmrc import LoopSpec, VSMRCController, VSMRCState
from robust_impedance.controllers.vsmrc_config import VSMRCConfig

__all__ = [
    "Controller",
    "ControllerInfo",
    "ControllerState",
    "Diagnostics",
    "LoopSpec",
    "NominalImpedanceController",
    "NominalState",
    "TaskInverse",
    "VSMRCConfig",
    "VSMRCController",
    "VSMRCState",
    "task_inverse",
]
