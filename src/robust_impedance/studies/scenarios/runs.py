"""Running a scenario: :func:`run_scenario`, a frozen copy of its designed gains, and the
comparison of its controllers on the true and the exact plant.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Iterator
from dataclasses import fields, replace
from typing import Any

import numpy as np

from robust_impedance._checks import number
from robust_impedance.errors import ConfigurationError, RobustImpedanceError, RobustImpedanceWarning
from robust_impedance.loop.record import ScenarioInfo
from robust_impedance.loop.simulation import Run, run_loop
from robust_impedance.studies.scenarios.builder import CONTROLLERS, Built, build
from robust_impedance.studies.scenarios.reading import settle_for
from robust_impedance.studies.scenarios.schema import DESIGNED_GAINS, Scenario, load_scenario


def run_scenario(
    scenario,
    controller: str | None = None,
    plant: str = "true",
    duration: float | None = None,
    progress: bool | None = None,
    callback=None,
    journal: str | os.PathLike | None = None,
) -> Run:
    """Build and simulate a scenario (a name, a path, a :class:`Scenario`, or a :class:`Built`
    one: then ``controller`` and ``plant`` are its own); the Run's metadata holds the scenario
    and the choices.

    Raises:
        SimulationDiverged: with the partial run in ``exc.run``.
    """
    b = scenario if isinstance(scenario, Built) else build(scenario, controller, plant)
    if isinstance(scenario, Built) and (controller is not None or plant != "true"):
        raise ConfigurationError("a built scenario runs its own controller and plant: build it with them")
    kind = b.scenario.get("controller", "type") if controller is None else controller
    info = ScenarioInfo(b.scenario.name, b.scenario.origin, b.scenario.data, kind, plant)
    length = b.options.duration if duration is None else number(duration, "duration", "s", positive=True)
    settle = settle_for(b.scenario.get("", "settle_time"), length)
    options = replace(
        b.options, duration=length, progress=progress, callback=callback, scenario=info, settle_time=settle,
        journal=journal,
    )  # fmt: skip
    with warnings.catch_warnings():
        if not isinstance(scenario, Built):  # build has said it
            warnings.filterwarnings("ignore", "the plant is outside the certified box", RobustImpedanceWarning)
        return _narrowed_truth(run_loop(b.run_plant, b.controller, b.q0, b.v0, options, b.integrator), b)


def _narrowed_truth(run: Run, b: Built) -> Run:
    """A run that narrowed its box (D26) with the simulated plant's own coordinates beside it
    (``theta_true``: what its figure draws the intervals around).
    """
    kept = run.info.extra.get("narrowing")
    if not kept or b.uncertainty is None:
        return run
    try:
        theta = b.uncertainty.coordinates_of(b.plant)
    except RobustImpedanceError:  # a plant off the box's reference arm: no truth to draw
        return run
    kept = {**kept, "theta_true": theta.tolist()}
    return Run(run.series, info=replace(run.info, extra={**run.info.extra, "narrowing": kept}))


def frozen_scenario(built: Built) -> dict[str, Any]:
    """The scenario's data with its controller's gains written in (``check --write``): each of
    the schema's designed keys (:data:`~robust_impedance.studies.scenarios.schema.DESIGNED_GAINS`)
    from the controller's :class:`~robust_impedance.controllers.vsmrc.LoopSpec`, the design's own
    keys dropped, and M_m, B_m, K_m as the design may have raised them on the force axes.

    Raises:
        ConfigurationError: the controller is not VSMRC (only its gains are designed).
    """
    spec = built.controller.loop_spec()
    if spec is None:
        raise ConfigurationError(f"only VSMRC's gains are designed, not {type(built.controller).__name__}'s")
    values = {f.name: getattr(spec, f.name) for f in fields(spec) if f.name in DESIGNED_GAINS}
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in built.scenario.data.items()}
    c = {k: v for k, v in data.get("controller", {}).items() if not k.startswith("design")}
    c.update({k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in values.items()})
    data["controller"] = c
    imp = dict(data.get("impedance", {}))
    for key, mat in (
        ("Mm", built.controller.impedance.Mm),
        ("Bm", built.controller.impedance.Bm),
        ("Km", built.controller.impedance.Km),
    ):
        if key in imp:
            imp[key] = np.diag(mat).tolist()
    data["impedance"] = imp
    return data


def compare_runs(scenario, duration: float | None = None, progress: bool | None = None) -> Iterator[tuple[str, Run]]:
    """The scenario with each of :data:`CONTROLLERS`, each on the true and the exact plant, one
    ``("controller/plant", run)`` at a time (a run a library error stopped is its partial
    record; the error itself when it has none). The command line saves each as it comes.
    """
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    for ctl in CONTROLLERS:
        for plant in ("true", "exact"):
            try:
                run = run_scenario(scn, ctl, plant, duration=duration, progress=progress)
            except RobustImpedanceError as exc:
                if exc.run is None:
                    raise
                run = exc.run
            yield f"{ctl}/{plant}", run


def compare(scenario, duration: float | None = None, progress: bool | None = None) -> dict[str, Run]:
    """The scenario with each of :data:`CONTROLLERS`, each on the true and the exact plant."""
    return dict(compare_runs(scenario, duration, progress))
