"""The loop-rate check of a scenario (``robust-impedance check``, docs/derivations.md D15):
:func:`~robust_impedance.analysis.loop_rate.check` along the scenario's own nominal run.
"""

from __future__ import annotations

import warnings
from collections.abc import Callable
from dataclasses import replace
from typing import Any

import numpy as np

from robust_impedance._checks import callable_or_none, flag, whole
from robust_impedance.analysis.loop_rate import CheckReport, SampledDataWarning, check
from robust_impedance.errors import ConfigurationError, RobustImpedanceError
from robust_impedance.loop.certificate import Certificate, CertificateCase, box_description, box_plants, certify
from robust_impedance.loop.run_check import path_sizes
from robust_impedance.loop.simulation import simulate
from robust_impedance.studies.scenarios.build import (
    Built,
    build,
    force_path_stiffness,
    predict_accuracy,
    reading_ages,
    settle_for,
)


def _nominal_path(built: Built) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """:func:`path_sizes` (with a 20 % allowance) of the scenario's run on the controller's own
    model (the exact plant): what the check and the design size for.
    """
    ctl = built.controller
    spec = ctl.loop_spec()
    if spec is None:
        raise ConfigurationError(f"check is for the VSMRC controller, not {type(ctl).__name__}")
    try:
        options = built.run_options(progress=False, loop_check=False)
        run = simulate(built.nominal, ctl, options, environment=built.environment, integration=built.integration)
    except RobustImpedanceError as exc:  # the gains may not hold even the model: size on what was run
        if exc.run is None or len(exc.run) < 2:
            raise
        run = exc.run
    dT, beta, qs = path_sizes(run, spec.uncertainty, spec.n > spec.m, allowance=1.2)
    return dT, beta, [built.q0, *qs]


def check_scenario(
    scenario: Any,
    delay: int | None = None,
    state_delay: int | None = None,
    certificate: bool = True,
    progress: Callable[[int, int], None] | None = None,
    accuracy: bool = True,
) -> CheckReport:
    """The loop-rate check of a scenario's VSMRC controller (a name, a path, a
    :class:`~robust_impedance.studies.scenarios.Scenario` or a built one): the one-tick
    certificate of the whole loop over the certified box (:func:`certify_scenario`, the
    verdict; docs/derivations.md D19) and the per-loop conditions along its own nominal run
    (:func:`~robust_impedance.analysis.loop_rate.check`, D15: the explanation). ``delay`` and
    ``state_delay`` [ticks] default to the ages of the scenario's readings under its faults
    (:func:`~robust_impedance.studies.scenarios.build.reading_ages`), whatever its design assumed.

    Args:
        certificate: Make the certificate (False: the per-loop conditions only, the fast pre-screen).
        accuracy: Predict the settled force error and the peak motion error over the certified
            box (:func:`~robust_impedance.studies.accuracy.predict_accuracy`), beside the margin.
        progress: Called as ``progress(done, total)`` as the certificate's linearisations finish.
    """
    flag(certificate, "certificate")
    flag(accuracy, "accuracy")
    callable_or_none(progress, "progress", "progress(done, total)")
    b = scenario if isinstance(scenario, Built) else build(scenario, plant="exact")
    spec = b.controller.loop_spec()
    if spec is None:  # the loop-rate conditions are for a controller that has them
        raise ConfigurationError(
            f"check is for the VSMRC controller, not {type(b.controller).__name__} (certify_scenario certifies any)"
        )
    delay, state_delay = _ages(b, delay, state_delay)
    with warnings.catch_warnings():  # the controller's own start check on the path: the report says it all
        warnings.simplefilter("ignore", SampledDataWarning)
        dT, beta, qs = _nominal_path(b)
    report = check(spec, qs, dT, beta, delay, force_path_stiffness(b.scenario, b.environment), state_delay=state_delay)
    if not certificate:
        return report
    cert = certify_scenario(b, delay=delay, state_delay=state_delay, progress=progress)
    acc = predict_accuracy(b, cert) if accuracy else None  # every vertex, up to ACCURACY_PLANTS
    covered = box_description(b.uncertainty, spec.certify_box)
    return replace(report, certificate=cert, accuracy=acc, certified=covered or report.certified)


#: The longest reading age a check takes [ticks] (a longer one is a mistake, and its
#: per-loop delay polynomials and queues would need memory past any machine's).
MAX_AGE = 1000


def _ages(b: Built, delay: int | None, state_delay: int | None) -> tuple[int, int]:
    """The readings' ages [ticks]: given, or the scenario's (the force's >= 1, the joints' >= 0).

    Raises:
        ConfigurationError: an age that is not a whole number of ticks in its range.
    """
    ages = reading_ages(b.scenario)
    out = []
    for name, value, default, least in (("delay", delay, ages[0], 1), ("state_delay", state_delay, ages[1], 0)):
        if value is None:
            out.append(default)
            continue
        if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or not least <= value <= MAX_AGE:
            raise ConfigurationError(f"{name} must be a whole number of ticks from {least} to {MAX_AGE}, got {value!r}")
        out.append(int(value))
    return out[0], out[1]


def certify_scenario(
    scenario: Any,
    controller: str | None = None,
    delay: int | None = None,
    state_delay: int | None = None,
    points: int = 2,
    progress: Callable[[int, int], None] | None = None,
) -> Certificate:
    """The one-tick certificate (docs/derivations.md D19) of a scenario's controller, any
    :class:`~robust_impedance.controllers.Controller` (``controller``: a type other than the
    scenario's), over the vertices of its certified box (VSMRC's ``certify``; the whole stated
    box otherwise, a degenerate vertex replaced by the nearest regular plants, named), at the
    operating points of a run on the controller's own model, with the scenario's readings in
    flight (``delay``: the force reading's age, >= 1; ``state_delay``: the joint readings',
    default the scenario's faults').
    """
    whole(points, "points", 0, 10000)
    callable_or_none(progress, "progress", "progress(done, total)")
    b = scenario if isinstance(scenario, Built) else build(scenario, controller, plant="exact")
    delay, state_delay = _ages(b, delay, state_delay)
    ctl = b.controller
    spec = ctl.loop_spec()
    box = spec.certify_box if spec is not None else None
    plants, skipped = box_plants(b.uncertainty, box)
    case = CertificateCase(
        b.nominal,
        b.q0,
        plants,
        b.environment,
        b.v0,
        duration=b.options.duration,
        delays=(max(int(delay) - 1, 0), int(state_delay)),
        substeps=int(b.sim["substeps"]),
        skipped=skipped,
        settle_time=settle_for(b.scenario.get("", "settle_time"), b.options.duration),
    )
    return certify(ctl, case, points=points, progress=progress)


__all__ = ["certify_scenario", "check_scenario"]
