"""A scenario on a robot (:func:`run_on_robot`): the pre-flight (:mod:`~robust_impedance.hardware.preflight`)
then the real-time loop (:func:`~robust_impedance.hardware.runner.run_controller`); docs/franka.md.
"""

from __future__ import annotations

import sys
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from robust_impedance.arm.robot import Robot
from robust_impedance.controllers.narrowing import NarrowingController
from robust_impedance.errors import ConfigurationError
from robust_impedance.hardware.link import RobotLink
from robust_impedance.hardware.preflight import (
    PreflightError,
    at_robot_start,
    check_timing,
    checked_build,
    measure_tick,
)
from robust_impedance.hardware.runner import RobotRunOptions, run_controller
from robust_impedance.loop.record import Run, ScenarioInfo
from robust_impedance.studies.scenarios.loading import Scenario, load_scenario
from robust_impedance.studies.scenarios.reading import settle_for
from robust_impedance.studies.scenarios.scenario_arm import scenario_robot


def _say(text: str) -> None:
    print(text, file=sys.stderr)


def run_on_robot(
    scenario: Any,
    link: RobotLink | Callable[[Robot], RobotLink],
    options: RobotRunOptions | None = None,
    *,
    duration: float | None = None,
    check: bool = True,
    say: Callable[[str], None] | None = None,
) -> Run:
    """Run a scenario's controller on a robot.

    Before the first torque: the robot's state read (the start state: the scenario's ``[initial]``
    is replaced by it), the robot's torque and torque-rate limits made the controller's, the
    controller designed there, its gains checked on the robot's model (refused, with the report,
    when the check fails: :class:`~robust_impedance.hardware.preflight.PreflightError`), the tick's
    compute time measured on this host (refused past half the cycle at its p99.9 on a real-time
    link: :attr:`RobotLink.realtime`). ``check=False`` overrides both refusals (said in the record).

    Args:
        scenario: A shipped name, a path or a :class:`Scenario` (its ``[robot]`` the URDF the robot is).
        link: The robot (a :class:`RobotLink`), or what makes it from the scenario's model
            (``lambda robot: FrankaLink(host, robot)``).
        options: The run (its envelope None: the scenario's).
        duration: Control time [s] (None: the scenario's ``duration``).
        check: Refuse a run that fails the pre-flight (False: run it, said).
        say: Where the pre-flight's lines go (default: stderr).
    """
    say = say or _say
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    if not isinstance(link, RobotLink):
        if not callable(link):
            raise ConfigurationError(f"link must be a RobotLink or a function of the robot's model, got {link!r:.80}")
        link = link(scenario_robot(scn))
        if not isinstance(link, RobotLink):
            raise ConfigurationError(f"the link factory must return a RobotLink, got {type(link).__name__}")
    start = link.state()
    say(f"  start state read from the robot: q = [{', '.join(f'{x:.4f}' for x in start.q)}] rad")
    built, report = checked_build(at_robot_start(scn, start, link.limits()), check)
    if link.realtime and isinstance(built.controller, NarrowingController):
        raise PreflightError(
            "[uncertainty] narrow = true does its work beside the tick (the regressors and the linear programmes, "
            "8-11 ms every 0.1 s) between two ticks: not on a real-time link yet (docs/derivations.md D26); run it "
            "--simulated, or without narrow"
        )
    if built.reference.n != link.n or built.reference.task.axes != link.robot.task.axes:
        raise ConfigurationError(f"the scenario's arm ({built.reference!r}) is not the robot's ({link.robot!r})")
    link.robot = built.reference  # the task's axes as the scenario builds them (a contact task's surface frame)
    say("  check on the robot's model: " + ("skipped (--no-check)" if report is None else report.summary()))
    timing = measure_tick(built.controller, start)
    say(
        f"  tick on this host: p50 {1e6 * timing.p50:.1f} µs, p99.9 {1e6 * timing.p99_9:.1f} µs "
        f"({timing.samples} ticks)"
    )
    if check and link.realtime:  # a simulated link waits for the host: nothing to miss
        check_timing(timing, link.period)
    opts = RobotRunOptions() if options is None else options
    duration = float(scn.get("", "duration")) if duration is None else float(duration)
    preflight = {"check": None if report is None else report.summary(), "timing": timing.to_dict(), "checked": check}
    kind = scn.get("controller", "type")
    settle = opts.settle_time if opts.settle_time is not None else settle_for(scn.get("", "settle_time"), duration)
    opts = replace(
        opts,
        duration=duration,
        envelope=built.options.envelope if opts.envelope is None else opts.envelope,
        scenario=opts.scenario or ScenarioInfo(scn.name, scn.origin, built.scenario.data, kind, "robot"),
        settle_time=settle,
        metadata={**dict(opts.metadata), "preflight": preflight},
    )  # fmt: skip
    return run_controller(link, built.controller, opts)


__all__ = ["run_on_robot"]
