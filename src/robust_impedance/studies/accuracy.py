"""The accuracy a design buys (docs/derivations.md D19): the settled force error and the peak
motion error its gains give over the certified box, predicted by short runs of the scenario on
the box's vertices that set them, beside the tolerance the user states
(``[controller] design_tolerance``), and the trade when the prediction is past it.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, replace
from typing import Any, cast

import numpy as np

from robust_impedance.arm.robot import Robot
from robust_impedance.controllers.base import Controller
from robust_impedance.controllers.narrowing import NarrowingController
from robust_impedance.errors import RobustImpedanceError, RobustImpedanceWarning
from robust_impedance.loop.certificate import Certificate
from robust_impedance.loop.environments import Environment
from robust_impedance.loop.plants import PinocchioPlant
from robust_impedance.loop.record import windowed_variation
from robust_impedance.loop.simulation import RunOptions, run_loop

#: A windowed torque variation past this after the first 0.2 s is chatter [N m/s].
CHATTER = 100.0
#: What the design aims for when the scenario says nothing: the force within 1 N after
#: settling and the motion within 5 mm.
DEFAULT_TOLERANCE = (1.0, 0.005)
#: The most plants an accuracy prediction runs: every vertex of the certified box up to this
#: many (a box of up to 4 free parameters), else the lightest and the heaviest corner and
#: those the certificate found nearest its limit (:func:`chosen_plants`).
ACCURACY_PLANTS = 16


@dataclass(frozen=True)
class PlantAccuracy:
    """One plant's figures: the settled force error (the largest over the force axes) [N] and
    the peak motion error (the largest over the translational motion axes) [m], or NaN; and
    the run's status; and the largest torque variation over a 0.2 s window after the first
    0.2 s [N m/s] (:func:`~robust_impedance.loop.record.windowed_variation`: past
    :data:`CHATTER` the run chatters); ``held``: the force error is a contact task's held one
    (from 0.5 s after the first contact to the release).
    """

    plant: str
    force_error: float
    motion_error: float
    status: str
    variation: float = math.nan
    held: bool = False


@dataclass(frozen=True)
class Accuracy:
    """The accuracy predicted over the certified box.

    Attributes:
        rows: One :class:`PlantAccuracy` per plant run.
        tolerance: (force [N], motion [m]) it is judged against.
        conditions: What the runs' readings were (the scenario's faults: their ages, noise
            and bias), for the report.
    """

    rows: tuple[PlantAccuracy, ...]
    tolerance: tuple[float, float] = DEFAULT_TOLERANCE
    conditions: str = "no faults"

    @property
    def force_error(self) -> float:
        """The worst settled force error [N] (NaN without force axes)."""
        return _worst(r.force_error for r in self.rows)

    @property
    def motion_error(self) -> float:
        """The worst peak motion error [m] (NaN without motion axes)."""
        return _worst(r.motion_error for r in self.rows)

    @property
    def ok(self) -> bool:
        """The same as :attr:`meets`."""
        return self.meets

    @property
    def meets(self) -> bool:
        """Whether every run completed within the tolerance (NaN figures do not count)."""
        f, m = self.tolerance
        ok_f = not self.force_error > f
        ok_m = not self.motion_error > m
        return ok_f and ok_m and all(r.status == "completed" for r in self.rows)

    def text(self) -> str:
        """Lines for the terminal."""
        f, m = self.tolerance
        worst_f = max(self.rows, key=lambda r: -1.0 if math.isnan(r.force_error) else r.force_error)
        worst_m = max(self.rows, key=lambda r: -1.0 if math.isnan(r.motion_error) else r.motion_error)
        head = "within" if self.meets else "PAST"
        force = "no force axes" if math.isnan(self.force_error) else f"{self.force_error:.3g} N (at {worst_f.plant})"
        motion = (
            "no motion axes"
            if math.isnan(self.motion_error)
            else f"{1e3 * self.motion_error:.3g} mm (at {worst_m.plant})"
        )
        what = (
            "force error from 0.5 s after the first contact to the release"
            if any(r.held for r in self.rows)
            else "settled force error"
        )
        lines = [
            f"predicted accuracy over the certified box ({len(self.rows)} plants, {self.conditions}): {what} "
            f"{force}, peak motion error {motion}: {head} the tolerance {f:g} N, {1e3 * m:g} mm"
        ]
        loud = [r for r in self.rows if r.variation > CHATTER]
        if loud:
            w = max(loud, key=lambda r: r.variation)
            lines.append(
                f"  chatter: the torque varies by {w.variation:.3g} N m/s over its worst 0.2 s window at {w.plant} "
                f"(past {CHATTER:g} N m/s after the first 0.2 s)"
            )
        bad = [r for r in self.rows if r.status != "completed"]
        if bad:
            lines.append(f"  runs that did not complete: {', '.join(f'{r.plant} ({r.status})' for r in bad)}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-able data."""
        return {
            "force_error": self.force_error,
            "motion_error": self.motion_error,
            "tolerance": list(self.tolerance),
            "conditions": self.conditions,
            "meets": self.meets,
            "rows": [r.__dict__ for r in self.rows],
        }


def _worst(values: Any) -> float:
    vals = [v for v in values if not math.isnan(v)]
    return max(vals) if vals else math.nan


def run_accuracy(
    controller: Controller,
    label: str,
    robot: Robot,
    environment: Environment,
    q0: np.ndarray,
    v0: np.ndarray | None,
    options: RunOptions,
    substeps: int,
    force_axes: Sequence[int],
    motion_axes: Sequence[int],
) -> PlantAccuracy:
    """A run of ``controller`` (a fork; a narrowing controller's own fresh copy, which narrows as
    the scenario's run does) on ``robot`` with ``options``: the settled force error
    over ``force_axes`` (a contact task's: its held force error, from 0.5 s after the first
    contact to the release, the slide included, which is what the task promises) and the peak
    motion error over ``motion_axes`` (a run a library error stops is a row with its status).
    """
    # a narrowing controller's runs narrow too (its fork is the prior, what a certificate takes)
    ctl = cast(Controller, controller.again()) if isinstance(controller, NarrowingController) else controller.fork()
    plant = PinocchioPlant(robot, environment, max_step=ctl.period / int(substeps))
    opts = replace(options, progress=False, callback=None, loop_check=False)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RobustImpedanceWarning)
            run = run_loop(plant, ctl, q0, v0, opts, {})
    except RobustImpedanceError as exc:
        return PlantAccuracy(label, math.inf, math.inf, f"failed: {exc}"[:120])
    if run.status != "completed" or len(run) < 2:
        return PlantAccuracy(label, math.inf, math.inf, run.status)
    m = run.metrics()
    held = "force_error_held" in m and bool(force_axes)
    if held:  # a contact task: the window it promises (D20)
        fe = m["force_error_held"] if m["force_error_held"] == m["force_error_held"] else math.inf  # NaN: never held
    else:
        settled = m["force_error_settled"]
        if force_axes and not settled:  # the settle time falls after the press: its later half
            settled = _late_press_error(run)
        fe = max((settled[i] for i in force_axes), default=math.nan) if settled else math.inf
    me = max((m["e_peak"][i] for i in motion_axes), default=math.nan)
    tv = windowed_variation(run.t, run.tau, after=float(run.t[0]) + 0.2)
    return PlantAccuracy(label, float(fe), float(me), run.status, float(tv.max(initial=0.0)), held)


def _late_press_error(run) -> list[float]:
    """The largest |F - F_d| per axis over the later half of a contact task's press and slide
    (phases 1-2) [N], for a run whose settle time falls after them; empty when it never pressed.
    """
    phase = run.series.get("phase")
    if phase is None:
        return []
    idx = np.flatnonzero((phase == 1) | (phase == 2))
    if not idx.size:
        return []
    late = idx[idx.size // 2 :]
    return np.abs(run.F[late] - run.F_d[late]).max(0).tolist()


def chosen_plants(
    plants: Sequence[tuple[str, Robot, bool]], certificate: Certificate | None, count: int
) -> list[tuple[str, Robot, bool]]:
    """All the plants when there are at most ``count``; else the lightest and the heaviest
    corner and those the certificate found nearest its limit.
    """
    if len(plants) <= count:
        return list(plants)
    keep = {plants[0][0], plants[-1][0]}
    if certificate is not None:
        for e in sorted(certificate.entries, key=lambda e: -e.fast):
            if len(keep) >= count:
                break
            keep.add(e.plant)
    return [p for p in plants if p[0] in keep][:count]


__all__ = [
    "ACCURACY_PLANTS",
    "CHATTER",
    "DEFAULT_TOLERANCE",
    "Accuracy",
    "PlantAccuracy",
    "chosen_plants",
    "run_accuracy",
]
