"""A plain model-based impedance controller: the baseline VSMRC is compared against.

It realises the same desired impedance (eq 11) with the nominal model only, no switching
term: ẍ_c = ẍ_d + M_m⁻¹ (-B_m ė - K_m e - K_f e_f), q̈_c = J⁺ (ẍ_c - J̇ q̇) + null-space
posture, τ = M̂ q̈_c + Ĉ q̇ + Ĝ + Jᵀ F. With the exact model the closed loop is the desired
impedance; with a wrong model it is not, which is what the robust controller is for.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from robust_impedance._checks import as_vector
from robust_impedance.arm.robot import Robot
from robust_impedance.controllers.base import Controller, ControllerInfo, ControllerState, Diagnostics, task_inverse
from robust_impedance.controllers.contact_task import ContactTask
from robust_impedance.controllers.impedance import DesiredImpedance
from robust_impedance.errors import ConfigurationError


@dataclass
class NominalState(ControllerState):
    """The baseline's run state: the base's and the null-space posture q_p (n,) [rad]."""

    q_posture: np.ndarray = field(default_factory=lambda: np.zeros(0))


class NominalImpedanceController(Controller):
    """Model-based impedance control with the nominal model (no robustness term).

    Args:
        robot: The controller's (nominal) model.
        impedance: Desired impedance.
        posture: Null-space posture (n,) [rad] for redundant arms (default: q at reset).
        posture_stiffness: Null-space stiffness gain [1/s²].
        posture_damping: Null-space damping gain [1/s].
        min_singular_value: Smallest σ(J) accepted.
        period: Control period [s].
        torque_limit, torque_rate_limit: The actuator limits (see :class:`Controller`).
    """

    state: NominalState

    def __init__(
        self,
        robot: Robot,
        impedance: DesiredImpedance,
        posture: npt.ArrayLike | None = None,
        posture_stiffness: float = 1.0,
        posture_damping: float = 10.0,
        min_singular_value: float = 1e-3,
        period: float = 1e-3,
        torque_limit: str | npt.ArrayLike | None = "urdf",
        torque_rate_limit: float | npt.ArrayLike | None = None,
        task: ContactTask | None = None,
    ):
        super().__init__(robot, impedance, period, min_singular_value, torque_limit, torque_rate_limit, task=task)
        for name, val in (("posture_stiffness", posture_stiffness), ("posture_damping", posture_damping)):
            if not (isinstance(val, (int, float)) and math.isfinite(val) and val >= 0):
                raise ConfigurationError(f"{name} must be a finite number >= 0, got {val!r}")
        self.posture = None if posture is None else as_vector(posture, self.n, "posture")
        self.posture_stiffness = float(posture_stiffness)
        self.posture_damping = float(posture_damping)
        self._Mm_inv = np.linalg.inv(impedance.Mm)

    def new_state(self) -> NominalState:
        """A fresh run state (the posture is set by :meth:`start`)."""
        n, m = self.n, self.m
        return NominalState(
            last_in=(np.zeros(n), np.zeros(n), np.zeros(m)), last_out=(np.zeros(n), None), q_posture=np.zeros(n)
        )

    def start(self, t: float, q: np.ndarray, v: np.ndarray, F: np.ndarray) -> None:
        """Take the posture (q at reset unless one was given)."""
        self.state = self.new_state()
        self.state.q_posture = q.copy() if self.posture is None else self.posture

    def tick(
        self, t: float, q: np.ndarray, v: np.ndarray, F: np.ndarray, diagnostics: bool
    ) -> tuple[np.ndarray, Diagnostics | None]:
        """τ = M̂ q̈_c + Ĉ q̇ + Ĝ + Jᵀ F (see the module docstring)."""
        imp = self.impedance
        robot = self.robot
        J, Jdot, placement = robot.frame_jacobians(q, v)
        block = self.reference_block(t)
        m = self.m
        x_d, xd_d, xdd_d, F_d = block[:m], block[m : 2 * m], block[2 * m : 3 * m], block[3 * m :]
        e = robot.task.error_at(placement.translation, placement.rotation, x_d)
        edot = J @ v - xd_d
        ef = F - F_d
        xdd_c = xdd_d + self._Mm_inv @ (-imp.Bm @ edot - imp.Km @ e - imp.Kf @ ef)
        inv = task_inverse(J, self.min_singular_value, q)
        qdd_c = inv.Jp @ (xdd_c - Jdot @ v)
        if inv.N is not None:
            qdd_c += inv.N @ (-self.posture_stiffness * (q - self.state.q_posture) - self.posture_damping * v)
        # M̂ q̈_c + Ĉ q̇ + Ĝ is one rnea call
        tau = pin.rnea(robot.model, robot.data, q, v, qdd_c) + J.T @ F
        if not diagnostics:
            return tau, None
        return tau, Diagnostics.blank(
            t,
            self.n,
            self.m,
            e=e,
            edot=edot,
            ef=ef,
            x_d=np.array(x_d, copy=True),
            F_d=np.array(F_d, copy=True),
            qdd_r=qdd_c,
            sigma_bound=inv.sigma_bound,
        )

    def describe(self) -> ControllerInfo:
        """The baseline's description (no switching function, no reaching bound)."""
        return self._info(posture_stiffness=self.posture_stiffness, posture_damping=self.posture_damping)
