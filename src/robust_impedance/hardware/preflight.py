"""Before the first torque: the scenario built at the robot's own start state, its gains checked
on the robot's model, the tick's compute time measured on this host, the robot's limits made the
controller's (docs/franka.md).
"""

from __future__ import annotations

import math
import time
import warnings
from dataclasses import dataclass
from typing import Any

import numpy as np

from robust_impedance.analysis.loop_rate import CheckReport, SampledDataWarning
from robust_impedance.controllers.base import Controller
from robust_impedance.errors import ConfigurationError
from robust_impedance.hardware.link import RobotReading
from robust_impedance.studies.scenario_check import check_scenario
from robust_impedance.studies.scenarios import build
from robust_impedance.studies.scenarios.builder import Built
from robust_impedance.studies.scenarios.loading import Scenario

#: The share of the cycle the tick's compute may take at its p99.9 (the rest is the robot's
#: communication; the certificate assumes the torque of cycle k acts in cycle k + 1).
COMPUTE_BUDGET = 0.5


class PreflightError(ConfigurationError):
    """The robot's run was refused before any torque (the gains fail the check on the robot's
    model, or the host's tick is too slow for the cycle); ``report`` is the check's report.
    """

    def __init__(self, message: str, report: CheckReport | None = None):
        super().__init__(message)
        self.report = report


@dataclass(frozen=True)
class TickTiming:
    """The controller's compute time on this host [s], measured at the robot's start state."""

    p50: float
    p99: float
    p99_9: float
    max: float
    samples: int

    def to_dict(self) -> dict[str, float]:
        """The timing as a JSON-able dict [s]."""
        return {"p50": self.p50, "p99": self.p99, "p99_9": self.p99_9, "max": self.max, "samples": self.samples}


def at_robot_start(scn: Scenario, start: RobotReading, limits: tuple[Any, float | None] | None) -> Scenario:
    """The scenario started where the robot is (``[initial] q`` its reading, at rest), with the
    robot's torque and torque-rate limits as the controller's (the tighter of the scenario's and
    the robot's).
    """
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in scn.data.items()}
    data.pop("extends", None)
    data["initial"] = {"q": [float(x) for x in start.q]}
    if limits is not None:
        effort, rate = limits
        n = len(effort)
        ctl = dict(data.get("controller", {}))
        given = ctl.get("torque_limit", "urdf")
        tighter = np.asarray(effort, dtype=float)
        if not isinstance(given, str) and given is not None:  # the scenario's own numbers, where tighter
            tighter = np.minimum(np.broadcast_to(np.asarray(given, dtype=float), (n,)), tighter)
        ctl["torque_limit"] = tighter.tolist()  # "urdf" and "none" give way to the robot's own
        if rate is not None:
            given_rate = ctl.get("torque_rate_limit")
            both = (
                rate if given_rate is None else np.minimum(np.broadcast_to(np.asarray(given_rate, float), (n,)), rate)
            )
            ctl["torque_rate_limit"] = np.broadcast_to(np.asarray(both, dtype=float), (n,)).tolist()
        data["controller"] = ctl
    return Scenario(data, scn.origin)


def checked_build(scn: Scenario, check: bool = True) -> tuple[Built, CheckReport | None]:
    """The scenario built (the controller designed at its start state) and its loop-rate check on
    the robot's model; refused (:class:`PreflightError`) when the check fails, unless ``check`` is False.
    """
    with warnings.catch_warnings():  # the controller's own start check: the report says it all
        warnings.simplefilter("ignore", SampledDataWarning)
        built = build(scn, plant="exact")
        if not check or built.controller.loop_spec() is None:
            return built, None
        report = check_scenario(built, accuracy=False)
    if not report.ok:
        raise PreflightError(
            f"refused before any torque: the gains of {scn.name} fail the loop-rate check on the robot's model "
            f"at its start state:\n{report.text()}\n(`robust-impedance check` for the full report; --no-check "
            "overrides, at your own risk)",
            report,
        )
    return built, report


def measure_tick(controller: Controller, start: RobotReading, samples: int = 2000) -> TickTiming:
    """The controller's compute time at ``start`` over ``samples`` ticks (then reset there)."""
    period = controller.period
    controller.reset(start.t, start.q, start.v, start.F)
    times = np.empty(samples)
    clock = time.perf_counter
    for k in range(samples):
        c0 = clock()
        controller.compute(start.t + (k + 1) * period, start.q, start.v, start.F, diagnostics=True, check=False)
        times[k] = clock() - c0
    controller.reset(start.t, start.q, start.v, start.F)
    warm = times[min(10, samples // 10) :]  # the first ticks load the kernels
    pct = np.percentile(warm, [50.0, 99.0, 99.9])
    return TickTiming(float(pct[0]), float(pct[1]), float(pct[2]), float(warm.max()), int(warm.size))


def check_timing(timing: TickTiming, period: float, budget: float = COMPUTE_BUDGET) -> None:
    """Refuse (:class:`PreflightError`) a tick whose p99.9 is past ``budget`` of the cycle."""
    if not (math.isfinite(timing.p99_9) and timing.p99_9 <= budget * period):
        raise PreflightError(
            f"refused before any torque: the tick's compute time p99.9 is {1e6 * timing.p99_9:.0f} µs on this host, "
            "past "
            f"{budget:.0%} of the {1e3 * period:g} ms cycle ({1e6 * budget * period:.0f} µs): the robot would miss "
            "cycles (an idle host, a real-time kernel, `robust-impedance bench`)"
        )


__all__ = [
    "COMPUTE_BUDGET",
    "PreflightError",
    "TickTiming",
    "at_robot_start",
    "check_timing",
    "checked_build",
    "measure_tick",
]
