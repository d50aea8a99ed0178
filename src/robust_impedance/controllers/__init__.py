"""Controllers: the contract every controller implements, the paper's VSMRC robust impedance
controller and a nominal baseline.
"""

from .base import Controller, ControllerInfo, Diagnostics, TaskInverse, task_inverse
from .nominal import NominalImpedanceController
from .vsmrc import VSMRCController

__all__ = [
    "Controller",
    "ControllerInfo",
    "Diagnostics",
    "NominalImpedanceController",
    "TaskInverse",
    "VSMRCController",
    "task_inverse",
]
