"""The loop-rate check of a scenario (``robust-impedance check``, docs/derivations.md D15):
:func:`~robust_impedance.analysis.loop_rate.check` along the scenario's own nominal run.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from robust_impedance.analysis.loop_rate import CheckReport, check
from robust_impedance.controllers.vsmrc import VSMRCController
from robust_impedance.errors import ConfigurationError, RobustImpedanceError
from robust_impedance.loop.run_check import path_sizes
from robust_impedance.loop.simulation import simulate
from robust_impedance.studies.scenarios.build import Built, build, force_path_stiffness, reading_ages


def _nominal_path(built: Built) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """:func:`path_sizes` (with a 20 % allowance) of the scenario's run on the controller's own
    model (the exact plant): what the check and the design size for.
    """
    ctl = built.controller
    if not isinstance(ctl, VSMRCController):
        raise ConfigurationError(f"check is for the VSMRC controller, not {type(ctl).__name__}")
    try:
        run = simulate(
            built.nominal,
            ctl,
            built.environment,
            q0=built.q0,
            v0=built.v0,
            progress=False,
            loop_check=False,
            **built.sim,
        )
    except RobustImpedanceError as exc:  # the gains may not hold even the model: size on what was run
        if exc.run is None or len(exc.run) < 2:
            raise
        run = exc.run
    dT, beta, qs = path_sizes(run, ctl.uncertainty, ctl.n > ctl.m, allowance=1.2)
    return dT, beta, [built.q0, *qs]


def check_scenario(scenario: Any, delay: int | None = None, state_delay: int | None = None) -> CheckReport:
    """:func:`check` of a scenario's controller along its own nominal run (a name, a path, a
    :class:`~robust_impedance.studies.scenarios.Scenario` or a built one). ``delay`` and
    ``state_delay`` [ticks] default to the ages of the scenario's readings under its faults
    (:func:`~robust_impedance.studies.scenarios.build.reading_ages`), whatever its design assumed.
    """
    b = scenario if isinstance(scenario, Built) else build(scenario, plant="exact")
    if not isinstance(b.controller, VSMRCController):
        raise ConfigurationError(f"check is for the VSMRC controller, not {type(b.controller).__name__}")
    dT, beta, qs = _nominal_path(b)
    ages = reading_ages(b.scenario)
    delay = ages[0] if delay is None else delay
    state_delay = ages[1] if state_delay is None else state_delay
    return check(
        b.controller, qs, dT, beta, delay, force_path_stiffness(b.scenario, b.environment), state_delay=state_delay
    )


__all__ = ["check_scenario"]
