"""Gains designed by simulation (docs/derivations.md D15): the analysis
(:mod:`robust_impedance.analysis.loop_rate`) is pure; the sizing run on the controller's own
model that feeds it lives here, above the loop.
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np
import numpy.typing as npt

from robust_impedance._checks import as_matrix
from robust_impedance.analysis.loop_rate import Design, design, rate_limit_scale, scaled_impedance
from robust_impedance.arm.bounds import Uncertainty, sub_box
from robust_impedance.arm.robot import Robot
from robust_impedance.controllers.impedance import DesiredImpedance, compensator_gains
from robust_impedance.controllers.vsmrc import VSMRCController
from robust_impedance.errors import ConfigurationError
from robust_impedance.loop.certificate import CertificateCase, box_plants, certified_scale
from robust_impedance.loop.environments import Environment, constrained_axes, contact_stiffness
from robust_impedance.loop.run_check import path_sizes
from robust_impedance.loop.simulation import simulate


def designed_controller(
    model: Robot, impedance: DesiredImpedance, A: npt.ArrayLike, q0: npt.ArrayLike, **options: Any
) -> VSMRCController:
    """A :class:`~robust_impedance.controllers.VSMRCController` with gains designed for its
    loop rate (:func:`~robust_impedance.analysis.loop_rate.design`): a first design from the
    start state, a run of ``duration`` seconds on the model itself (against ``environment``)
    to size δT and β along the path, and the final design on that path (docs/derivations.md
    D15). The keyword options (``F1``, ``F2``, ``uncertainty``, ``period``, ``environment``,
    ``duration``, ``delay``, ``certify``, ..., and the controller's own such as ``bound``) are
    :func:`design_and_controller`'s.
    """
    return design_and_controller(model, impedance, A, q0, **options)[0]


def design_and_controller(
    model: Robot,
    impedance: DesiredImpedance,
    A: npt.ArrayLike,
    q0: npt.ArrayLike,
    *,
    F1: npt.ArrayLike = 0.0,
    F2: npt.ArrayLike = 1.0,
    uncertainty: Uncertainty | None = None,
    period: float = 1e-3,
    environment: Environment | None = None,
    duration: float = 1.0,
    v0: npt.ArrayLike | None = None,
    delay: int = 1,
    margin: float = 0.8,
    no_robust: bool = False,
    certify: Any = None,
    stiffness: float | None | str = "environment",
    velocity_noise: float = 0.0,
    force_noise: float = 0.25,
    state_delay: int = 0,
    gain_margin: float | None = 1.25,
    substeps: int = 2,
    known: Design | None = None,
    rate_fit: tuple[np.ndarray, float, np.ndarray, float] | None = None,
    **controller: Any,
) -> tuple[VSMRCController, Design]:
    """The designed controller of :func:`designed_controller` and its :class:`Design` (the
    gains, the M_m scale, the check of the final design).

    Args:
        model: The controller's model.
        impedance: The desired impedance (its M_m, B_m, K_m may be raised on the force axes).
        A, F1, F2: The compensator's matrices (eq 16), the user's.
        q0: The start configuration (n,) [rad].
        uncertainty, period: As for the controller.
        environment: What the arm will touch (its stiffness sizes the force path).
        duration: Length of the sizing run [s]; v0: its start velocity.
        delay: Force-sensing delay [ticks].
        margin: Fraction of the loop-rate limits to use.
        no_robust: Without the robust term (T_d = ε = 0), for comparison.
        certify: The sub-box to design for and certify (:func:`sub_box`; default: the box
            without its massless corners).
        stiffness: The contact stiffness the force path is designed for [N/m] (default: the
            environment's, :func:`contact_stiffness`; ``math.inf`` for a contact that acts
            like a constraint within a tick, as MuJoCo's soft contact does).
        velocity_noise: σ of the joint velocity readings [rad/s] the design allows for: on a
            bilateral wall's normal the gain K turns it into contact-force noise K σ_v ‖J_f‖,
            which the design keeps below ``force_noise`` [N] (default 0: clean readings).
        state_delay: Age of the joint readings q, q̇ the torque is computed from [ticks]: the
            s loop's limit falls from T Λ⁻¹ K < 2 to < 1 for a tick (:func:`state_limit`).
        gain_margin: The whole loop's certificate (docs/derivations.md D19) must hold with the
            designed gains times this (default 1.25): the per-loop design is scaled down until
            it does, over the vertices of the certified box (None: the per-loop design only).
        substeps: Plant RK4 steps per period in the certificate's plant.
        known: The design of the same inputs, made before (the sizing run and both designs
            are skipped; the result is the same controller).
        rate_fit: (torque-rate limit (n,) [N m/s], σ_v [rad/s], σ_F (m,) [N, N m], σ count):
            scale the gains down until that many standard deviations of the torque step the
            readings' noise makes per tick fit the rate limit
            (:func:`~robust_impedance.analysis.loop_rate.rate_limit_scale`, docs/derivations.md
            D22), before the certificate's scaling; None: not.
        **controller: Other keyword arguments of the controller (``bound``, ``z0``, ``posture_gain``, ...).
    """
    m = model.m

    A_, F1_, F2_ = (as_matrix(x, (m, m), name) for x, name in ((A, "A"), (F1, "F1"), (F2, "F2")))
    stiffness = contact_stiffness(environment) if stiffness == "environment" else stiffness
    assert not isinstance(stiffness, str)
    box = None if certify is None or uncertainty is None else sub_box(uncertainty, certify)
    held = constrained_axes(environment, impedance.force_axes)
    controller = {"reading_ages": (delay, state_delay), **controller}  # the start check's, by default the design's

    def make(d: Design) -> VSMRCController:
        imp = scaled_impedance(impedance, d.mass_scale)
        g = d.gains
        return VSMRCController(
            model,
            imp,
            compensator_gains(imp, A_, F1_, F2_),
            D=g.D,
            eps=0.0 if no_robust else g.eps,
            boundary_layer=g.boundary_layer,
            null_damping=g.null_damping,
            null_boundary_layer=g.null_boundary_layer,
            uncertainty=None if no_robust else uncertainty,
            period=period,
            certify=box,
            constrained_axes=held,
            **controller,
        )

    if known is not None:
        return make(known), known
    q0 = np.asarray(q0, dtype=float)
    first = design(
        model, impedance, A_, F1_, F2_, uncertainty, period, [q0], np.zeros(m), 0.0, delay, stiffness, box, margin,
        constrained=held, velocity_noise=velocity_noise, force_noise=force_noise, state_delay=state_delay,
    )  # fmt: skip
    # the sizing run: D alone (a boundary layer so wide that the switching gain is nil), δT recorded
    probe = replace(first, gains=replace(first.gains, boundary_layer=np.full(m, 1e9), null_boundary_layer=1e9))
    run = simulate(model, make(probe), environment, duration=duration, q0=q0, v0=v0, progress=False, loop_check=False)
    dT, beta, qs = path_sizes(run, uncertainty, model.n > m, allowance=1.2)
    qs = [q0, *qs]
    final = design(
            model,
            impedance,
            A_,
            F1_,
            F2_,
            uncertainty,
            period,
            qs,
            dT,
            beta,
            delay,
            stiffness,
            box,
            margin,
            constrained=held,
            velocity_noise=velocity_noise,
            force_noise=force_noise,
            state_delay=state_delay,
        )  # fmt: skip
    if rate_fit is not None:
        rate, sigma_v, sigma_F, sigmas = rate_fit
        fit = rate_limit_scale(make(final), q0, rate, sigma_v, sigma_F, sigmas)
        if fit.scale <= 0.0:
            raise ConfigurationError(
                f"the readings' noise alone makes torque steps of {fit.step:.3g} N m ({sigmas:g} sigma) per tick on "
                f"joint {fit.joint}, past the {fit.allowed:.3g} N m the torque-rate limit allows: no gains fit "
                f"(lower the noise, filter the readings, or allow fewer sigmas)"
            )
        if fit.scale < 1.0:
            final = final.scaled(fit.scale)
    if gain_margin is not None:
        plants, skipped = box_plants(uncertainty, box)
        case = CertificateCase(
            model, q0, plants, environment, None if v0 is None else np.asarray(v0, dtype=float), duration,
            (max(int(delay) - 1, 0), int(state_delay)), int(substeps), skipped,
        )  # fmt: skip
        c, cert = certified_scale(make(final), case, margin=float(gain_margin))
        final = final.scaled(c, cert)
    return make(final), final


__all__ = ["design_and_controller", "designed_controller"]
