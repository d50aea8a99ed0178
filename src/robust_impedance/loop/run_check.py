"""The loop-rate conditions along a run's own path, for its record (docs/derivations.md D15):
what the run asked of them (:func:`path_sizes`), whether they held (:func:`path_check`), and the
run with that summary in ``info.extra["loop_rate"]`` (:func:`with_loop_rate`, which
:func:`~robust_impedance.loop.simulation.simulate` calls at the end of a completed run).
"""

from __future__ import annotations

from dataclasses import replace
from typing import Any

import numpy as np

from robust_impedance.analysis.loop_rate import as_spec, check
from robust_impedance.arm.bounds import Uncertainty
from robust_impedance.arm.robot import Robot
from robust_impedance.controllers.base import Controller, LoopSpec
from robust_impedance.errors import RobustImpedanceError
from robust_impedance.loop.certificate import outside_box
from robust_impedance.loop.environments import Environment, contact_stiffness
from robust_impedance.loop.record import Run


def path_sizes(
    run: Run, uncertainty: Uncertainty | None, redundant: bool, configurations: int = 12, allowance: float = 1.0
) -> tuple[np.ndarray, np.ndarray, list[np.ndarray]]:
    """What a run's path asks of the loop-rate conditions: the largest δT per task axis, the
    largest joint-space bound β per joint (redundant arms, else zeros) and about
    ``configurations`` configurations along it, the bounds times ``allowance``.
    """
    dT = allowance * np.nan_to_num(np.abs(run.delta_T)).max(axis=0)
    n = run.q.shape[1]
    beta = allowance * _joint_bound_along(uncertainty, run) if redundant and uncertainty is not None else np.zeros(n)
    idx = np.unique(np.linspace(0, len(run) - 1, min(configurations, len(run))).astype(int))
    return dT, beta, [run.q[i] for i in idx]


def _joint_bound_along(uncertainty: Uncertainty, run: Run, samples: int = 60) -> np.ndarray:
    """The largest joint-space bound β = |ΔM q̈ + ΔC q̇ + ΔG| along a run (q̈ by differences):
    the null-space switching term's size.
    """
    t, q, v = run.t, run.q, run.v
    if len(t) < 3:
        return np.zeros(q.shape[1])
    a = np.gradient(v, t, axis=0)
    idx = np.unique(np.linspace(0, len(t) - 1, min(samples, len(t))).astype(int))
    return np.max([uncertainty.lumped(q[i], v[i], a[i], v[i]) for i in idx], axis=0)


def path_check(
    ctl: LoopSpec | Controller, run: Run, stiffness: float | None, configurations: int = 4
) -> dict[str, Any]:
    """Whether the loop-rate conditions held along a run's own path (its configurations and
    its largest δT): a summary for the run record (``info.extra["loop_rate"]``). ``ctl``: the
    controller's :class:`~robust_impedance.controllers.base.LoopSpec` (or, as before, the
    controller itself).
    """
    n = len(run)
    if n < 2:
        return {"checked": False, "why": "too short"}
    spec = as_spec(ctl)
    dT, beta, qs = path_sizes(run, spec.uncertainty, spec.n > spec.m, configurations)
    report = check(spec, qs, dT, beta, stiffness=stiffness)  # at the controller's reading ages
    return {
        "checked": True,
        "ok": report.ok,
        "vacuous": report.inertia.vacuous,
        "conditions": {c.name: round(c.value, 4) for c in report.conditions},
        "certified": {k: list(v) for k, v in report.certified.items()},
    }


def outside_certified(controller: Controller, robot: Robot) -> str | None:
    """Where ``robot`` (a run's plant) lies outside the box a VSMRC controller is certified for
    (its ``certify`` sub-box, else its whole stated box, less a degenerate vertex's cut
    corner: :func:`~robust_impedance.loop.certificate.outside_box`); None when inside, for
    another controller, or for a plant that is not a point of the box's coordinates (another
    arm's kinematics: :meth:`~robust_impedance.arm.bounds.Uncertainty.coordinates_of` says).
    """
    spec = controller.loop_spec()
    if spec is None or spec.uncertainty is None:
        return None
    if robot is spec.robot:
        return None
    try:
        theta = spec.uncertainty.coordinates_of(robot)
    except RobustImpedanceError:
        return None
    return outside_box(spec.uncertainty, spec.certify_box, theta)


def with_loop_rate(
    run: Run, controller: Controller, environment: Environment | None = None, stiffness: float | None = None
) -> Run:
    """The run with ``info.extra["loop_rate"]``: whether the loop-rate conditions held along
    its own path (:func:`path_check`; a VSMRC controller with a box only, else the run as it
    is). It does not change the run's status. ``simulate`` calls it; a hand-written loop may.
    ``stiffness`` [N/m] overrides the environment's (a plant whose contact is its own, as
    MuJoCo's, says it).
    """
    spec = controller.loop_spec()
    if spec is None or spec.uncertainty is None or len(run) < 2:
        return run
    try:
        summary = path_check(spec, run, stiffness if stiffness is not None else contact_stiffness(environment))
    except RobustImpedanceError as exc:
        summary = {"checked": False, "why": str(exc)}
    return Run(run.series, info=replace(run.info, extra={**run.info.extra, "loop_rate": summary}))


__all__ = ["outside_certified", "path_check", "path_sizes", "with_loop_rate"]
