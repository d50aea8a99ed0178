"""What every controller shares: one ``compute`` call per control tick, state passed in.

A controller holds its configuration and its own internal state (the VSMRC compensator z)
and nothing of the robot's state: each tick gets the time, q, q̇ and the measured force F and
returns the joint torque. The kinematic inversion both controllers need, a right inverse of
the task Jacobian with its null-space projector, lives here.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np
from scipy.linalg.lapack import dgesv as _dgesv, dposv as _dposv

from .._checks import as_vector
from ..errors import ConfigurationError, NonFiniteError, SingularJacobianError
from ..impedance import DesiredImpedance
from ..robot import Robot


class TaskInverse(NamedTuple):
    """J⁺ = Jᵀ (J Jᵀ)⁻¹ (n, m) (J⁻¹ when square), (J Jᵀ)⁻¹ (m, m; None when square),
    N = I - J⁺ J (n, n; None when square), and ``sigma_bound``: a lower bound on σ_min(J),
    1/‖J⁺‖_F (σ_min / √m <= sigma_bound <= σ_min)."""

    Jp: np.ndarray
    AAinv: np.ndarray | None
    N: np.ndarray | None
    sigma_bound: float


_EYE: dict[int, np.ndarray] = {}


def _eye(k: int) -> np.ndarray:
    eye = _EYE.get(k)
    if eye is None:
        eye = _EYE[k] = np.eye(k)
        eye.flags.writeable = False
    return eye


def task_inverse(J: np.ndarray, min_singular_value: float, q=None) -> TaskInverse:
    """Right inverse of a full-row-rank task Jacobian (the inverse when square).

    One LAPACK solve (LU for a square J, Cholesky of J Jᵀ otherwise). The singularity test is
    exact but cheap: σ_min(J)² >= 1 / trace((J Jᵀ)⁻¹) = 1/‖J⁺‖_F², so only when that bound
    falls below ``min_singular_value`` are the singular values computed.

    Raises:
        SingularJacobianError: σ_min(J) < ``min_singular_value`` (near a singularity the
            paper's law, which needs J⁻¹, would blow up; this says so instead).
    """
    m, n = J.shape
    if m == n:
        _, _, Jp, info = _dgesv(J, _eye(m))
        AAinv = N = None
    else:
        _, AAinv, info = _dposv(J.dot(J.T), _eye(m))
        Jp = J.T.dot(AAinv)
        N = None
    frob = float(np.vdot(Jp, Jp)) if info == 0 else float("inf")  # ‖J⁺‖_F² = trace((J Jᵀ)⁻¹)
    if not frob * min_singular_value * min_singular_value <= 1.0:
        smin = float(np.linalg.svd(J, compute_uv=False)[-1]) if np.all(np.isfinite(J)) else float("nan")
        if not smin >= min_singular_value:
            where = "" if q is None else f" at q = {np.round(q, 4).tolist()}"
            raise SingularJacobianError(
                f"task Jacobian is (near) singular{where}: smallest singular value {smin:.3g} < "
                f"min_singular_value = {min_singular_value:g}; keep the arm away from singular "
                f"configurations or lower min_singular_value")
    if m != n:
        N = _eye(n) - Jp.dot(J)
    return TaskInverse(Jp, AAinv, N, 1.0 / math.sqrt(frob) if frob > 0 else math.inf)


class Controller(ABC):
    """Base class: a torque controller for a :class:`Robot` holding a desired impedance.

    Args:
        robot: The controller's model of the arm (the nominal parameters).
        impedance: The desired impedance (its dimension must be the robot's task dimension).
        min_singular_value: Smallest σ(J) accepted before :class:`SingularJacobianError`.
    """

    def __init__(self, robot: Robot, impedance: DesiredImpedance, min_singular_value: float = 1e-3):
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
        try:
            finite = math.isfinite(t)
        except TypeError:
            finite = False
        if not finite:
            raise NonFiniteError(f"time must be a finite number of seconds, got {t!r}")
        return (as_vector(q, self.n, "q"), as_vector(v, self.n, "v"),
                as_vector(np.zeros(self.m) if F is None else F, self.m, "F (measured force)"))

    @abstractmethod
    def reset(self, t: float, q, v, F=None) -> None:
        """Start a new run at time t [s] from state (q, q̇) with measured force F."""

    @abstractmethod
    def compute(self, t: float, q, v, F=None, diagnostics: bool = False):
        """Joint torque τ (n,) [N m] for this tick; with ``diagnostics``, (τ, Diagnostics)."""
