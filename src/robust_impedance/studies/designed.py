"""Gains designed by simulation (docs/derivations.md D15): the analysis
(:mod:`robust_impedance.analysis.loop_rate`) is pure; the sizing run on the controller's own
model that feeds it lives here, above the loop.
"""

from __future__ import annotations

import functools
from dataclasses import fields, replace
from typing import Any

import numpy as np

from robust_impedance._checks import require
from robust_impedance.analysis.design import (
    Design,
    DesignConfig,
    DesignPath,
    design,
    rate_limit_scale,
    scaled_impedance,
)
from robust_impedance.arm.bounds import Uncertainty, sub_box
from robust_impedance.arm.robot import Robot
from robust_impedance.compat import keyword_form, legacy_arguments
from robust_impedance.controllers.impedance import DesiredImpedance, compensator_gains
from robust_impedance.controllers.vsmrc import VSMRCController
from robust_impedance.controllers.vsmrc_config import VSMRCConfig
from robust_impedance.errors import ConfigurationError
from robust_impedance.loop.certificate import CertificateCase, box_plants, certified_scale
from robust_impedance.loop.environments import Environment, constrained_axes, contact_stiffness
from robust_impedance.loop.run_check import path_sizes
from robust_impedance.loop.simulation import RunOptions, simulate

#: The designed gains: the design sets these fields of the controller's configuration.
DESIGNED = ("gains", "D", "eps", "boundary_layer", "null_damping", "null_boundary_layer")
_NEW = frozenset(("model", "impedance", "config", "uncertainty", "environment", "known"))
_DESIGN_FIELDS = tuple(f.name for f in fields(DesignConfig))
_CONTROLLER_FIELDS = tuple(f.name for f in fields(VSMRCConfig) if f.name not in DESIGNED + _DESIGN_FIELDS)


def _is_new(args: tuple, kwargs: dict) -> bool:
    config = args[2] if len(args) > 2 else kwargs.get("config")
    return isinstance(config, DesignConfig) and _NEW.issuperset(kwargs)


def _translate(args: tuple, kwargs: dict) -> tuple[tuple, dict]:
    """The typed call of a 0.1 ``(model, impedance, A, q0, **options)`` call."""
    names = ("model", "impedance", "A", "q0", *(k for k in _DESIGN_FIELDS if k not in ("A", "q0")), *_NEW)
    given = legacy_arguments("designed_controller", (*names, *_CONTROLLER_FIELDS), args, kwargs)
    head = [given.pop(k, None) for k in ("model", "impedance")]
    rest = {k: given.pop(k) for k in ("uncertainty", "environment", "known") if k in given}
    controller = {k: given.pop(k) for k in _CONTROLLER_FIELDS if k in given}
    return (*head, DesignConfig(**given, controller=controller)), rest


@keyword_form("designed_controller(model, impedance, A, q0, ...)", _is_new, _translate)
def designed_controller(
    model: Robot,
    impedance: DesiredImpedance,
    config: DesignConfig,
    uncertainty: Uncertainty | None = None,
    environment: Environment | None = None,
) -> VSMRCController:
    """A :class:`~robust_impedance.controllers.VSMRCController` with gains designed for its
    loop rate (:func:`~robust_impedance.analysis.loop_rate.design`): a first design from the
    start state ``config.q0``, a run of ``config.duration`` seconds on the model itself
    (against ``environment``) to size δT and β along the path, and the final design on that
    path (docs/derivations.md D15). :func:`design_and_controller` also returns the design.

    The 0.1 form ``designed_controller(model, impedance, A, q0, **options)`` (the options
    the fields of :class:`DesignConfig`, ``uncertainty``, ``environment`` and the
    controller's own such as ``bound``) still works, deprecated until 0.3.
    """
    return design_and_controller(model, impedance, config, uncertainty, environment)[0]


@keyword_form("designed_controller(model, impedance, A, q0, ...)", _is_new, _translate)
def design_and_controller(
    model: Robot,
    impedance: DesiredImpedance,
    config: DesignConfig,
    uncertainty: Uncertainty | None = None,
    environment: Environment | None = None,
    *,
    known: Design | None = None,
) -> tuple[VSMRCController, Design]:
    """The designed controller of :func:`designed_controller` and its :class:`Design` (the
    gains, the M_m scale, the check of the final design).

    Args:
        model: The controller's model.
        impedance: The desired impedance (its M_m, B_m, K_m may be raised on the force axes).
        config: What the design is for, its sizing run and its certificate
            (:class:`~robust_impedance.analysis.design.DesignConfig`; ``q0`` is needed).
        uncertainty: The box (None: the model alone).
        environment: What the arm will touch (its stiffness sizes the force path, unless
            ``config.stiffness`` says otherwise; its bilateral axes are ``constrained``).
        known: The design of the same inputs, made before (the sizing run and both designs
            are skipped; the result is the same controller).
    """
    require(config, DesignConfig, "config", "a DesignConfig")
    unknown = [k for k in config.controller if k not in _CONTROLLER_FIELDS]
    if unknown:
        raise ConfigurationError(
            f"config.controller: {unknown} are not controller settings the design leaves (those are "
            f"{', '.join(_CONTROLLER_FIELDS)}; the design sets {', '.join(DESIGNED)})"
        )
    if config.q0 is None:
        raise ConfigurationError("the design by simulation needs config.q0, the start configuration [rad]")
    stiffness = contact_stiffness(environment) if config.stiffness == "environment" else config.stiffness
    held = constrained_axes(environment, impedance.force_axes) if config.constrained is None else config.constrained
    box = None if config.certify is None or uncertainty is None else sub_box(uncertainty, config.certify)
    targets = config.replace(stiffness=stiffness, constrained=tuple(held))
    make = functools.partial(_controller, model, impedance, targets, uncertainty, box)
    if known is not None:
        return make(known), known
    m = model.m
    q0 = np.asarray(config.q0, dtype=float)
    first = design(model, impedance, targets, DesignPath([q0], np.zeros(m), 0.0), uncertainty)
    # the sizing run: D alone (a boundary layer so wide that the switching gain is nil), δT recorded
    probe = replace(first, gains=replace(first.gains, boundary_layer=np.full(m, 1e9), null_boundary_layer=1e9))
    sizing = RunOptions(duration=config.duration, q0=q0, v0=config.v0, progress=False, loop_check=False)
    run = simulate(model, make(probe), sizing, environment=environment)
    dT, beta, qs = path_sizes(run, uncertainty, model.n > m, allowance=1.2)
    final = design(model, impedance, targets, DesignPath([q0, *qs], dT, beta), uncertainty)
    if config.rate_fit is not None:
        rate, sigma_v, sigma_F, sigmas = config.rate_fit
        fit = rate_limit_scale(make(final), q0, rate, sigma_v, sigma_F, sigmas)
        if fit.scale <= 0.0:
            raise ConfigurationError(
                f"the readings' noise alone makes torque steps of {fit.step:.3g} N m ({sigmas:g} sigma) per tick on "
                f"joint {fit.joint}, past the {fit.allowed:.3g} N m a tick the torque-rate limit (or design_variation) "
                "allows: no gains fit (lower the noise, filter the readings, or allow fewer sigmas)"
            )
        if fit.scale < 1.0:
            final = final.scaled(fit.scale)
    if config.gain_margin is not None:
        plants, skipped = box_plants(uncertainty, box)
        v0 = None if config.v0 is None else np.asarray(config.v0, dtype=float)
        delays = (max(int(config.delay) - 1, 0), int(config.state_delay))
        case = CertificateCase(model, q0, plants, environment, v0, config.duration, delays, config.substeps, skipped)
        c, cert = certified_scale(make(final), case, margin=float(config.gain_margin))
        final = final.scaled(c, cert)
    return make(final), final


def _controller(
    model: Robot,
    impedance: DesiredImpedance,
    config: DesignConfig,
    uncertainty: Uncertainty | None,
    box: Any,
    made: Design,
) -> VSMRCController:
    """The controller of a design: its gains in the configuration, the rest as ``config`` says."""
    imp = scaled_impedance(impedance, made.mass_scale)
    g = made.gains
    A, F1, F2 = config.compensator(model.m)
    settings = {"reading_ages": (config.delay, config.state_delay), **config.controller}
    vc = VSMRCConfig(
        compensator_gains(imp, A, F1, F2),
        D=g.D,
        eps=0.0 if config.no_robust else g.eps,
        boundary_layer=g.boundary_layer,
        null_damping=g.null_damping,
        null_boundary_layer=g.null_boundary_layer,
        period=config.period,
        certify=box,
        constrained_axes=tuple(config.constrained or ()),
        **settings,
    )
    return VSMRCController(model, imp, vc, None if config.no_robust else uncertainty)


__all__ = ["DESIGNED", "design_and_controller", "designed_controller"]
