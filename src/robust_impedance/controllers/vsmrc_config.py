"""A VSMRC controller's configuration: one frozen, checked value (docs/architecture.md).

:class:`VSMRCConfig` holds what a :class:`~robust_impedance.controllers.vsmrc.VSMRCController`
is configured with for its life (the gains of eqs 12-17 and 26, the period, the bound, the
limits, the reading ages, the contact task); the controller checks its shapes against the
robot's task when it is built from it, and carries its run-time data apart
(:meth:`~robust_impedance.controllers.vsmrc.VSMRCController.create_data`). Each field's unit,
range and doc are in its metadata (:func:`robust_impedance._config.settings`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from robust_impedance._checks import require
from robust_impedance._config import setting
from robust_impedance.controllers.contact_task import ContactTask
from robust_impedance.controllers.impedance import CompensatorGains
from robust_impedance.errors import ConfigurationError


@dataclass(frozen=True, eq=False)
class VSMRCConfig:
    """What a VSMRC controller is configured with (the shapes are checked against the robot
    when a controller is built from it: m task axes, n joints).

    Attributes:
        gains: Compensator gains from :func:`~robust_impedance.controllers.impedance.compensator_gains`.
        D: Positive-definite (m, m) gain on s (a number or m numbers: diagonal) [N s/m].
        eps: ε >= 0 of eq 17 [N].
        boundary_layer: Δ (one number or m) of Remark 5 (0 for the pure sign function) [m/s].
        bound: ``"composed"`` (eq 18 with eq 8, the paper's) or ``"lumped"`` (D3).
        period: Control period [s] at which z integrates (one ``compute`` call per period).
        z0: ``"surface"`` (z0 = -F2⁻¹(ė0 + F1 e0), so s0 = 0: no reaching phase), ``"zero"``,
            or an (m,) array [m/s].
        posture: Null-space posture q_p (n,) [rad] for redundant arms (None: q at the start).
        posture_gain: K_ν >= 0 [1/s] of the posture velocity ν = -K_ν (q - q_p).
        null_damping: D_N >= 0 on the null-space part of σ [N m s/rad].
        null_boundary_layer: Δ_N >= 0 for the null-space switching [rad/s].
        inertia_range: (k'_x, k''_x) [kg] for eqs 19-20 (None: a sound estimate at the start).
        min_singular_value: Smallest σ(J) accepted (else SingularJacobianError).
        strict: Raise, instead of warning, when the gains fail the loop-rate check at the start.
        check_loop_rate: Run that check at the first start (or at construction, given q0).
        expected_loop_rate_failure: Why a failing start check is expected (the paper's
            continuous-time gains, say): the failure is then a note in the run's description
            (``loop_rate_note``), not a warning (None: a failure warns; ``strict`` still raises).
        torque_limit: Per-joint |τ| limit [N m]: ``"urdf"`` (the effort limits), None, or n numbers.
        torque_rate_limit: Per-joint |dτ/dt| limit [N m/s] (None: off).
        anti_windup: Hold the compensator z while a limit changes the torque (D16).
        certify: The sub-box of the uncertainty the loop-rate check certifies (parameter name
            -> (lo, hi), :func:`~robust_impedance.arm.bounds.sub_box`; None: the box without
            its massless corners).
        constrained_axes: Task axes a bilateral wall holds (its force axes).
        reading_ages: (force age >= 1, joint age >= 0) [ticks] of the readings a tick uses, as
            the start check assumes.
        task: A contact task (approach, press, slide, release) or None.
    """

    gains: CompensatorGains = setting(doc="the compensator gains (eq 16)")
    D: npt.ArrayLike = setting(doc="gain on s (eq 26)", unit="N s/m", range="SPD (m, m)")
    eps: float = setting(doc="ε of eq 17", unit="N", range=">= 0")
    boundary_layer: npt.ArrayLike = setting(0.0, doc="Δ of Remark 5", unit="m/s", range=">= 0, per axis")
    bound: str = setting("composed", doc="the modelling-error bound", range="composed | lumped")
    period: float = setting(1e-3, doc="control period", unit="s", range="> 0")
    z0: Any = setting("surface", doc="the compensator's start", range="surface | zero | (m,)")
    posture: npt.ArrayLike | None = setting(None, doc="null-space posture q_p", unit="rad")
    posture_gain: float = setting(1.0, doc="K_ν of the posture velocity", unit="1/s", range=">= 0")
    null_damping: float = setting(10.0, doc="D_N on the null-space part of σ", unit="N m s/rad", range=">= 0")
    null_boundary_layer: float = setting(0.05, doc="Δ_N of the null-space switching", unit="rad/s", range=">= 0")
    inertia_range: tuple[float, float] | None = setting(None, doc="(k'_x, k''_x) of eqs 19-20", unit="kg")
    min_singular_value: float = setting(1e-3, doc="smallest σ(J) accepted", range="> 0")
    strict: bool = setting(False, doc="raise when the start's loop-rate check fails")
    check_loop_rate: bool = setting(True, doc="run the loop-rate check at the first start")
    expected_loop_rate_failure: str | None = setting(
        None, doc="why a failing start check is expected: a note in the run's record, not a warning"
    )
    torque_limit: str | npt.ArrayLike | None = setting("urdf", doc="per-joint |τ| limit", unit="N m")
    torque_rate_limit: float | npt.ArrayLike | None = setting(None, doc="per-joint |dτ/dt| limit", unit="N m/s")
    anti_windup: bool = setting(True, doc="hold z while a limit acts (D16)")
    certify: Any = setting(None, doc="the sub-box the loop-rate check certifies")
    constrained_axes: tuple[int, ...] = setting((), doc="task axes a bilateral wall holds")
    reading_ages: tuple[int, int] = setting((1, 0), doc="force and joint reading ages", unit="ticks")
    task: ContactTask | None = setting(None, doc="the contact task (approach, press, slide, release)")

    def __post_init__(self) -> None:
        require(self.gains, CompensatorGains, "gains", "CompensatorGains from compensator_gains(impedance, A)")
        eps = self.eps
        if isinstance(eps, bool) or not (isinstance(eps, (int, float)) and np.isfinite(eps) and eps >= 0):
            raise ConfigurationError(f"eps must be a finite number >= 0 [N], got {eps!r}")
        if self.bound not in ("composed", "lumped"):
            raise ConfigurationError(f"bound must be 'composed' or 'lumped', got {self.bound!r}")
        if isinstance(self.z0, str) and self.z0 not in ("surface", "zero"):
            raise ConfigurationError(f"z0 must be 'surface', 'zero' or an array, got {self.z0!r}")
        for name in ("posture_gain", "null_damping", "null_boundary_layer"):
            val = getattr(self, name)
            if not (isinstance(val, (int, float)) and np.isfinite(val) and val >= 0):
                raise ConfigurationError(f"{name} must be a finite number >= 0, got {val!r}")
        try:
            force_age, joint_age = (int(a) for a in self.reading_ages)
            ok = force_age >= 1 and joint_age >= 0 and tuple(self.reading_ages) == (force_age, joint_age)
        except (TypeError, ValueError):
            ok = False
        if not ok:
            raise ConfigurationError(
                f"reading_ages must be (force age >= 1, joint age >= 0) in whole ticks, got {self.reading_ages!r}"
            )
        object.__setattr__(self, "reading_ages", (force_age, joint_age))
        try:
            axes = tuple(int(i) for i in self.constrained_axes)
        except (TypeError, ValueError):
            raise ConfigurationError(
                f"constrained_axes must be task axis indices, got {self.constrained_axes!r:.80}"
            ) from None
        object.__setattr__(self, "constrained_axes", axes)
        p = self.period
        if isinstance(p, bool) or not (isinstance(p, (int, float)) and math.isfinite(p) and p > 0):
            raise ConfigurationError(f"period must be a finite number > 0 [s], got {p!r}")

    def replace(self, **changes: Any) -> VSMRCConfig:
        """A copy with ``changes`` (checked again)."""
        return replace(self, **changes)
