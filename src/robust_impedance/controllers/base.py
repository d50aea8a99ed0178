"""What every controller shares: one ``compute`` call per control tick, state passed in.

A controller holds its configuration and its own internal state (the VSMRC compensator z)
and nothing of the robot's state: each tick gets the time, q, q̇ and the measured force F and
returns the joint torque. The kinematic inversion both controllers need, a right inverse of
the task Jacobian with its null-space projector, lives here.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from .._checks import as_vector
from ..errors import SingularJacobianError
from ..impedance import DesiredImpedance
from ..robot import Robot


class TaskInverse(NamedTuple):
    """J⁺ = Jᵀ (J Jᵀ)⁻¹ (n, m), (J Jᵀ)⁻¹ (m, m), N = I - J⁺ J (n, n; None when J is square),
    and σ_min(J)."""

    Jp: np.ndarray
    AAinv: np.ndarray
    N: np.ndarray | None
    sigma_min: float


def task_inverse(J: np.ndarray, min_singular_value: float, q=None) -> TaskInverse:
    """Right inverse of a full-row-rank task Jacobian (the inverse when square).

    Raises:
        SingularJacobianError: σ_min(J) < ``min_singular_value`` (near a singularity the
            paper's law, which needs J⁻¹, would blow up; this says so instead).
    """
    A = J @ J.T
    lam, U = np.linalg.eigh(A)
    if not lam[0] >= min_singular_value * min_singular_value:
        smin = float(np.sqrt(max(lam[0], 0.0))) if np.isfinite(lam[0]) else float("nan")
        where = "" if q is None else f" at q = {np.round(q, 4).tolist()}"
        raise SingularJacobianError(
            f"task Jacobian is (near) singular{where}: smallest singular value {smin:.3g} < "
            f"min_singular_value = {min_singular_value:g}; keep the arm away from singular "
            f"configurations or lower min_singular_value")
    AAinv = (U / lam) @ U.T
    Jp = J.T @ AAinv
    m, n = J.shape
    N = None if m == n else np.eye(n) - Jp @ J
    return TaskInverse(Jp, AAinv, N, float(np.sqrt(lam[0])))


class Controller(ABC):
    """Base class: a torque controller for a :class:`Robot` holding a desired impedance.

    Args:
        robot: The controller's model of the arm (the nominal parameters).
        impedance: The desired impedance (its dimension must be the robot's task dimension).
        min_singular_value: Smallest σ(J) accepted before :class:`SingularJacobianError`.
    """

    def __init__(self, robot: Robot, impedance: DesiredImpedance, min_singular_value: float = 1e-3):
        from ..errors import ConfigurationError

        if impedance.dim != robot.m:
            raise ConfigurationError(
                f"impedance has dimension {impedance.dim} but the robot's task {list(robot.task.axes)} has {robot.m}")
        if not min_singular_value > 0:
            raise ConfigurationError(f"min_singular_value must be > 0, got {min_singular_value}")
        self.robot = robot
        self.impedance = impedance
        self.min_singular_value = float(min_singular_value)
        self.n, self.m = robot.n, robot.m

    def check_inputs(self, t, q, v, F):
        """Validate one tick's inputs; returns float arrays."""
        if not np.isfinite(t):
            from ..errors import NonFiniteError

            raise NonFiniteError(f"time must be finite, got {t}")
        return (as_vector(q, self.n, "q"), as_vector(v, self.n, "v"),
                as_vector(np.zeros(self.m) if F is None else F, self.m, "F (measured force)"))

    def task_error(self, terms, x_d, xd_d):
        """e (m,) and ė (m,) from the robot terms and the references."""
        if self.robot.task.has_rotation:
            e = self.robot.task.error(terms.x, terms.rotation, x_d)
        else:
            e = terms.x - x_d
        return e, terms.xdot - xd_d

    @abstractmethod
    def reset(self, t: float, q, v, F=None) -> None:
        """Start a new run at time t [s] from state (q, q̇) with measured force F."""

    @abstractmethod
    def compute(self, t: float, q, v, F=None, diagnostics: bool = False):
        """Joint torque τ (n,) [N m] for this tick; with ``diagnostics``, (τ, Diagnostics)."""
