"""A plain model-based impedance controller: the baseline VSMRC is compared against.

It realises the same desired impedance (eq 11) with the nominal model only, no switching
term: ẍ_c = ẍ_d + M_m⁻¹ (-B_m ė - K_m e - K_f e_f), q̈_c = J⁺ (ẍ_c - J̇ q̇) + null-space
posture, τ = M̂ q̈_c + Ĉ q̇ + Ĝ + Jᵀ F. With the exact model the closed loop is the desired
impedance; with a wrong model it is not, which is what the robust controller is for.
"""

from __future__ import annotations

import numpy as np
import pinocchio as pin

from ..impedance import DesiredImpedance
from ..robot import Robot
from .base import Controller, task_inverse


class NominalImpedanceController(Controller):
    """Model-based impedance control with the nominal model (no robustness term).

    Args:
        robot: The controller's (nominal) model.
        impedance: Desired impedance.
        posture: Null-space posture (n,) for redundant arms (default: q at reset).
        posture_stiffness, posture_damping: Null-space PD gains [1/s^2], [1/s].
        min_singular_value: Smallest σ(J) accepted.
    """

    def __init__(self, robot: Robot, impedance: DesiredImpedance, posture=None,
                 posture_stiffness: float = 1.0, posture_damping: float = 10.0, min_singular_value: float = 1e-3):
        super().__init__(robot, impedance, min_singular_value)
        self.posture = posture
        self.posture_stiffness = float(posture_stiffness)
        self.posture_damping = float(posture_damping)
        self._Mm_inv = np.linalg.inv(impedance.Mm)
        self._q_posture = None

    def reset(self, t: float, q, v, F=None) -> None:
        q, v, F = self.check_inputs(t, q, v, F)
        self._q_posture = q.copy() if self.posture is None else np.asarray(self.posture, float)

    def compute(self, t: float, q, v, F=None, diagnostics: bool = False, check: bool = True):
        if check:
            q, v, F = self.check_inputs(t, q, v, F)
        elif F is None:
            F = np.zeros(self.m)
        if self._q_posture is None:
            self.reset(t, q, v, F)
        imp = self.impedance
        robot = self.robot
        J, Jdot, placement = robot.frame_jacobians(q, v)
        x_d, xd_d, xdd_d, F_d = imp.reference(t)
        e = robot.task.error_at(placement.translation, placement.rotation, x_d)
        edot = J @ v - xd_d
        ef = F - F_d
        xdd_c = xdd_d + self._Mm_inv @ (-imp.Bm @ edot - imp.Km @ e - imp.Kf @ ef)
        inv = task_inverse(J, self.min_singular_value, q)
        qdd_c = inv.Jp @ (xdd_c - Jdot @ v)
        if inv.N is not None:
            qdd_c += inv.N @ (-self.posture_stiffness * (q - self._q_posture) - self.posture_damping * v)
        # M̂ q̈_c + Ĉ q̇ + Ĝ is one rnea call
        tau = pin.rnea(robot.model, robot.data, q, v, qdd_c) + J.T @ F
        if not diagnostics:
            return tau
        from .vsmrc import Diagnostics

        zero_m = np.zeros(self.m)
        return tau, Diagnostics(float(t), zero_m, zero_m, e, edot, ef, x_d.copy(), np.array(F_d, copy=True),
                                zero_m, np.zeros(self.n), np.zeros(self.n), v.copy(), qdd_c, inv.sigma_bound,
                                float("nan"), float("nan"))
