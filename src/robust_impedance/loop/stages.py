"""The loop's stages (docs/derivations.md D11 and D17): what stands between the plant and the
controller, each a small object with one job.

:func:`~robust_impedance.loop.simulation.simulate` wires them as

    clock ─▶ sensing ─▶ controller (its limits inside compute) ─▶ actuation ─▶ plant ─▶ recorder.

- the **clock** (:class:`Clock`) says when each tick runs (a tick late or missed under the
  faults' timing);
- the **sensing** (:class:`IdealSensing`, or :class:`~robust_impedance.loop.faults.Sensing`
  under faults) turns the plant's readings into what the controller gets;
- the **actuation** (:class:`IdealActuation`, or :class:`~robust_impedance.loop.faults.Actuation`)
  holds the torque on the plant until the next tick (the arm's own saturation and latency
  under faults).

The ideal stages are exact pass-throughs: a run without faults is the loop of D11, bit for bit.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np

from robust_impedance._checks import number, require, whole
from robust_impedance.errors import ConfigurationError, ShapeError
from robust_impedance.loop.faults import Actuation, Faults, Sensing
from robust_impedance.loop.plants import Measurement, Plant


class SensingStage(Protocol):
    """What a sensing stage does: a reading at a tick from the plant's own."""

    #: True when the controller gets the plant's own readings (the record then needs no
    #: separate "what the controller saw" series).
    exact: bool

    def reset(self) -> None:
        """Forget the past (filters, delays) before a run."""

    def read(self, truth: Measurement, t: float) -> Measurement:
        """What the controller gets at a tick at time t [s]."""


class ActuationStage(Protocol):
    """What an actuation stage does: take a tick's torque and hold it on the plant."""

    #: The torque the arm applies now (n,) [N m].
    applied: np.ndarray

    def reset(self) -> None:
        """No torque applied, none pending."""

    def send(self, t: float, tau: np.ndarray) -> np.ndarray:
        """Take the torque of the tick at t [s]; returns what the arm will apply."""

    def advance(self, until: float) -> None:
        """Run the plant to time ``until`` [s] under the torques sent."""


class IdealSensing:
    """The controller reads the plant's sensors as they are."""

    exact = True

    def reset(self) -> None:
        """Nothing to forget."""

    def read(self, truth: Measurement, t: float) -> Measurement:
        """The plant's own reading."""
        return truth


class IdealActuation:
    """The tick's torque held on the plant for one control period (zero-order hold).

    Args:
        plant: The plant.
        period: The control period [s].
    """

    def __init__(self, plant: Plant, period: float):
        require(plant, Plant, "plant", "a Plant (PinocchioPlant(robot, environment), ...)")
        self.plant = plant
        self.period = number(period, "period", "s", positive=True)
        self._shape = (plant.n,)
        self.reset()

    def reset(self) -> None:
        """Zero torque applied."""
        self.applied = np.zeros(self.plant.n)

    def send(self, t: float, tau: np.ndarray) -> np.ndarray:
        """Apply τ (n,) [N m] from now on (its finiteness is the loop's check, before the stage)."""
        if tau.shape != self._shape:
            raise ShapeError("tau", self._shape, tau.shape)
        self.applied = tau
        return tau

    def advance(self, until: float) -> None:
        """One period of the plant under the held torque (``until`` is the next tick's time)."""
        self.plant.step(self.applied, self.period)


class Clock:
    """When each tick runs: at t0 + k T, or, under the faults' timing, a tick ``late_by`` [s]
    late (``late_rate``) or missed (``miss_rate``; the torque held one more period; never the
    last tick). The draws come from the sensing stage's event generator, tick by tick, so a
    seeded run repeats.

    Args:
        t0: Start time [s].
        period: Control period T [s].
        ticks: Number of ticks in the run.
        faults: The faults (None: no timing faults).
        events: The generator the timing draws from (the sensing stage's ``events``).
    """

    def __init__(
        self,
        t0: float,
        period: float,
        ticks: int,
        faults: Faults | None = None,
        events: np.random.Generator | None = None,
    ):
        self.t0, self.period = number(t0, "t0", "s"), number(period, "period", "s", positive=True)
        self.ticks = whole(ticks, "ticks", 0)
        if faults is not None:
            require(faults, Faults, "faults", "a Faults (or None)")
        timed = faults is not None and faults.times
        if timed and not isinstance(events, np.random.Generator):
            raise ConfigurationError("a clock with timing faults needs the sensing stage's event generator (events=)")
        self._faults = faults if timed else None
        self._events = events

    def at(self, k: int) -> float | None:
        """The time [s] of tick k, or None when the tick is missed."""
        t = self.t0 + k * self.period
        f = self._faults
        if f is None or not k:
            return t
        events = self._events
        assert events is not None  # checked at construction
        missed = f.miss_rate and events.random() < f.miss_rate
        late = f.late_rate and events.random() < f.late_rate
        if missed and k < self.ticks - 1:
            return None
        return t + f.late_by if late else t


def stages(faults: Faults, plant: Plant, period: float) -> tuple[SensingStage, ActuationStage]:
    """The sensing and actuation stages of a loop with ``faults`` (the ideal ones when no fault
    acts on the readings or the torque).
    """
    require(faults, Faults, "faults", "a Faults")
    require(plant, Plant, "plant", "a Plant (PinocchioPlant(robot, environment), ...)")
    number(period, "period", "s", positive=True)
    if not faults.active:
        return IdealSensing(), IdealActuation(plant, period)
    return Sensing(faults, plant), Actuation(faults, plant)


__all__ = ["ActuationStage", "Clock", "IdealActuation", "IdealSensing", "SensingStage", "stages"]
