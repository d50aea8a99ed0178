"""Controllers: the paper's VSMRC robust impedance controller and a nominal baseline."""

from .base import Controller, TaskInverse, task_inverse
from .nominal import NominalImpedanceController
from .vsmrc import Diagnostics, VSMRCController

__all__ = ["Controller", "Diagnostics", "NominalImpedanceController", "TaskInverse", "VSMRCController", "task_inverse"]
