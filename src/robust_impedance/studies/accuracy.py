"""The accuracy a design buys (docs/derivations.md D19): the settled force error and the peak
motion error its gains give over the certified box, predicted by short runs of the scenario on
the box's vertices that set them, beside the tolerance the user states
(``[controller] design_tolerance``), and the trade when the prediction is past it.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from robust_impedance.arm.robot import Robot
from robust_impedance.controllers.vsmrc import VSMRCController
from robust_impedance.errors import RobustImpedanceError, RobustImpedanceWarning
from robust_impedance.loop.certificate import Certificate, box_plants
from robust_impedance.loop.plants import PinocchioPlant
from robust_impedance.loop.simulation import Envelope, run_loop
from robust_impedance.studies.scenarios.build import Built, settle_for

#: What the design aims for when the scenario says nothing: the force within 1 N after
#: settling and the motion within 5 mm.
DEFAULT_TOLERANCE = (1.0, 0.005)


@dataclass(frozen=True)
class PlantAccuracy:
    """One plant's figures: the settled force error (the largest over the force axes) [N] and
    the peak motion error (the largest over the translational motion axes) [m], or NaN; and
    the run's status.
    """

    plant: str
    force_error: float
    motion_error: float
    status: str


@dataclass(frozen=True)
class Accuracy:
    """The accuracy predicted over the certified box.

    Attributes:
        rows: One :class:`PlantAccuracy` per plant run.
        tolerance: (force [N], motion [m]) it is judged against.
    """

    rows: tuple[PlantAccuracy, ...]
    tolerance: tuple[float, float] = DEFAULT_TOLERANCE

    @property
    def force_error(self) -> float:
        """The worst settled force error [N] (NaN without force axes)."""
        return _worst(r.force_error for r in self.rows)

    @property
    def motion_error(self) -> float:
        """The worst peak motion error [m] (NaN without motion axes)."""
        return _worst(r.motion_error for r in self.rows)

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
        lines = [
            f"predicted accuracy over the certified box ({len(self.rows)} plants): settled force error "
            f"{self.force_error:.3g} N (at {worst_f.plant}), peak motion error {1e3 * self.motion_error:.3g} mm "
            f"(at {worst_m.plant}): {head} the tolerance {f:g} N, {1e3 * m:g} mm"
        ]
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
            "meets": self.meets,
            "rows": [r.__dict__ for r in self.rows],
        }


def _worst(values: Any) -> float:
    vals = [v for v in values if not math.isnan(v)]
    return max(vals) if vals else math.nan


def tolerance_of(built: Built) -> tuple[float, float]:
    """The scenario's ``[controller] design_tolerance`` ([force N, motion m]), else the default."""
    given = built.scenario.get("controller", "design_tolerance")
    if given is None:
        return DEFAULT_TOLERANCE
    f, m = (float(x) for x in given)
    return f, m


def run_accuracy(built: Built, label: str, robot: Robot) -> PlantAccuracy:
    """The scenario's run of its controller on ``robot``: the settled force error and the peak
    motion error (a run a library error stops is a row with its status).
    """
    b = built
    ctl = b.controller.fork()
    plant = PinocchioPlant(robot, b.environment, max_step=ctl.period / int(b.sim["substeps"]))
    settle = settle_for(b.scenario.get("", "settle_time"), b.options.duration)
    envelope = b.options.envelope if isinstance(b.options.envelope, Envelope) else Envelope()
    opts = replace(b.options, progress=False, loop_check=False, settle_time=settle, envelope=envelope)
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RobustImpedanceWarning)
            run = run_loop(plant, ctl, b.q0, b.v0, opts, {})
    except RobustImpedanceError as exc:
        return PlantAccuracy(label, math.inf, math.inf, f"failed: {exc}"[:120])
    if run.status != "completed" or len(run) < 2:
        return PlantAccuracy(label, math.inf, math.inf, run.status)
    m = run.metrics()
    force_axes = list(b.impedance.force_axes or ())
    trans = np.asarray(b.reference.task.translational, dtype=bool)
    motion = [i for i in range(b.reference.m) if trans[i] and i not in force_axes]
    fe = max((m["force_error_settled"][i] for i in force_axes), default=math.nan)
    me = max((m["e_peak"][i] for i in motion), default=math.nan)
    return PlantAccuracy(label, float(fe), float(me), run.status)


def predict_accuracy(built: Built, certificate: Certificate | None = None, count: int = 4) -> Accuracy:
    """The accuracy of the scenario's controller over its certified box: runs on all the box's
    vertices when there are at most ``count``, else on the lightest and the heaviest corner and
    the plants the certificate found nearest its limit (docs/derivations.md D19).
    """
    ctl = built.controller
    box = ctl.loop_spec().certify_box if isinstance(ctl, VSMRCController) else None
    plants, _ = box_plants(built.uncertainty, box)
    if not plants:
        plants = [("the model", built.nominal, True)]
    if len(plants) > count:
        keep = {plants[0][0], plants[-1][0]}
        if certificate is not None:
            for e in sorted(certificate.entries, key=lambda e: -e.fast):
                if len(keep) >= count:
                    break
                keep.add(e.plant)
        plants = [p for p in plants if p[0] in keep][:count]
    rows = tuple(run_accuracy(built, label, robot) for label, robot, _ in plants)
    return Accuracy(rows, tolerance_of(built))


__all__ = ["DEFAULT_TOLERANCE", "Accuracy", "PlantAccuracy", "predict_accuracy", "run_accuracy", "tolerance_of"]
