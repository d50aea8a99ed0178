"""The project's exception types.

Every error a user can provoke with bad input is one of these, with a message that names the
bad value and, where there is a finite set of valid choices, lists them. All derive from
:class:`RobustImpedanceError`, so ``except RobustImpedanceError`` catches everything the
library raises on purpose.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


class RobustImpedanceError(Exception):
    """Base class of every error raised by robust_impedance.

    Attributes:
        run: The record of the run this error stopped, up to then (a
            :class:`~robust_impedance.loop.record.Run`), or None when no run was going or
            no tick ran.
    """

    run: Any = None  # a loop.record.Run: errors sit below every layer and import none of them


class RobotLoadError(RobustImpedanceError):
    """A robot description could not be found or parsed (missing file, malformed URDF)."""


class UnknownNameError(RobustImpedanceError, KeyError):
    """A frame, joint, body or robot name that does not exist.

    Attributes:
        kind: What was looked up ("frame", "joint", ...).
        name: The name asked for.
        valid: The names that do exist.
    """

    def __init__(self, kind: str, name: str, valid: Iterable[str]):
        self.kind = kind
        self.name = name
        self.valid = sorted(set(valid))
        shown = ", ".join(repr(v) for v in self.valid[:60])
        more = "" if len(self.valid) <= 60 else f", ... ({len(self.valid)} in all)"
        plural = kind[:-1] + "ies" if kind.endswith("y") and kind[-2:-1] not in "aeiou" else kind + "s"
        super().__init__(f"unknown {kind} {name!r}; valid {plural}: {shown}{more}")

    def __str__(self) -> str:  # KeyError would otherwise quote the message
        return self.args[0]


class ShapeError(RobustImpedanceError, ValueError):
    """An array argument has the wrong shape.

    Attributes:
        name: The argument's name.
        expected: The expected shape.
        got: The shape received.
    """

    def __init__(self, name: str, expected: tuple, got: tuple):
        self.name = name
        self.expected = tuple(expected)
        self.got = tuple(got)
        super().__init__(f"{name} must have shape {self.expected}, got {self.got}")


class NonFiniteError(RobustImpedanceError, ValueError):
    """An input holds NaN or infinity."""


class TaskSpaceError(RobustImpedanceError, ValueError):
    """A task-space selection the robot cannot provide (unknown axis, too many coordinates)."""


class InertialParameterError(RobustImpedanceError, ValueError):
    """A non-physical inertial parameter (negative mass, inertia violating the triangle
    inequality) or an ill-formed uncertainty interval.
    """


class SingularJacobianError(RobustImpedanceError, ArithmeticError):
    """The task Jacobian is singular (or too close to it) at the current configuration."""


class ConfigurationError(RobustImpedanceError, ValueError):
    """A controller, impedance, environment or scenario parameter is invalid."""


class SimulationDiverged(RobustImpedanceError, ArithmeticError):
    """A simulation produced non-finite or runaway state; the run record up to then is kept.

    Attributes:
        run: The partial :class:`~robust_impedance.loop.simulation.Run` recorded before divergence.
    """

    def __init__(self, message: str, run=None):
        super().__init__(message)
        self.run = run


class RunStopped(RobustImpedanceError, RuntimeError):
    """An exception that is not the library's stopped a run: a user's callback, controller,
    plant or disturbance raised. The original is chained (``__cause__``) and named in the
    message; the record up to then is kept.

    Attributes:
        run: The partial :class:`~robust_impedance.loop.record.Run` (status ``"failed"``).
    """

    def __init__(self, message: str, run=None):
        super().__init__(message)
        self.run = run


class TimingError(RobustImpedanceError, ValueError):
    """A controller tick at a time that cannot be: before the previous one, or at the same time
    with other inputs (the message names the times).
    """


class RunFileError(RobustImpedanceError, OSError):
    """A run file that cannot be written or read: missing, damaged, truncated, or of another
    format version (the message says which).
    """


class OutputError(RunFileError):
    """Writing an output failed once begun (a full disk, an I/O error): the message names the
    path; what was written before stays readable. Not bad input: the CLI exits 1.
    """


class RobotError(RobustImpedanceError, RuntimeError):
    """A real robot (or the seam's simulated one) stopped the motion: a reflex, a lost
    connection, a command it refused (:mod:`robust_impedance.robot`).

    Attributes:
        kind: ``"reflex"`` (the robot's own safety stop: a collision, a limit, a torque
            discontinuity), ``"communication"`` (cycles lost: the network or the host's timing),
            ``"network"`` (the connection itself), or ``"command"`` (a command the robot refused).
        reason: The robot's own words (libfranka's error names, say).
    """

    def __init__(self, kind: str, reason: str):
        self.kind = kind
        self.reason = reason
        super().__init__(f"the robot stopped the motion ({kind}): {reason}")


class RobustImpedanceWarning(UserWarning):
    """Base class of the library's warnings."""


class RobustImpedanceDeprecationWarning(RobustImpedanceWarning, DeprecationWarning):
    """A deprecated form that still works for one release (see the CHANGELOG)."""


class MissingExtraError(RobustImpedanceError, ImportError):
    """An optional dependency is missing; the message names the extra to install."""

    def __init__(self, package: str, extra: str):
        self.package = package
        self.extra = extra
        super().__init__(f"{package} is needed for this; install it with pip install 'robust_impedance[{extra}]'")
