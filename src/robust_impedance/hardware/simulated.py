"""The library's plants behind the robot seam: a :class:`~robust_impedance.loop.plants.Plant`
driven as a robot is (its clock the plant's, one period a cycle), for tests and for a dry run of
a robot's scenario before the robot (docs/franka.md).

The torque written in a cycle is held over the next period (as a robot's is). The readings may
pass through a scenario's ``[faults]`` readings path (noise, bias, filters, delays, drops:
:class:`~robust_impedance.loop.faults.Sensing`), which a robot has of its own. Cycles can be
missed on purpose (``missed``: the cycle's reading comes one period late, the torque held over
both) and the robot's stop can be raised on purpose (``stop_at``: a
:class:`~robust_impedance.errors.RobotError` from :meth:`SimulatedLink.read` at that time), to
test what a real robot does that a simulator does not.
"""

from __future__ import annotations

import math
from collections.abc import Collection

import numpy as np

from robust_impedance._checks import as_vector
from robust_impedance.errors import ConfigurationError, RobotError
from robust_impedance.hardware.link import RobotLink, RobotReading
from robust_impedance.loop.faults import Faults, Sensing
from robust_impedance.loop.plants import Plant
from robust_impedance.loop.record import PlantInfo


class SimulatedLink(RobotLink):
    """A library plant as a robot.

    Args:
        plant: The plant (already reset at its start state: the "robot" is where it is).
        period: The robot's cycle [s].
        missed: Cycle indices whose reading arrives one period late (the robot's clock jumps 2
            periods; the torque of the cycle before is held over both).
        stop_at: (t [s], error): the robot stops the motion at t (``error`` raised from
            :meth:`read`; once).
        success_rate: What the readings report as the command success rate.
        faults: What the readings go through (the torque's path and the ticks' timing are the
            seam's own: missed cycles above); None: the plant's readings as they are.
    """

    name = "simulated"
    realtime = False  # it waits for the host: the pre-flight times the tick and says it, refuses nothing

    def __init__(
        self,
        plant: Plant,
        period: float,
        *,
        missed: Collection[int] = (),
        stop_at: tuple[float, RobotError] | None = None,
        success_rate: float = 1.0,
        faults: Faults | None = None,
    ):
        if not isinstance(plant, Plant):
            raise ConfigurationError(f"plant must be a robust_impedance Plant, got {type(plant).__name__}")
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
            raise ConfigurationError(f"period must be a finite number > 0 [s], got {period!r}")
        if stop_at is not None and not (len(stop_at) == 2 and isinstance(stop_at[1], RobotError)):
            raise ConfigurationError(f"stop_at must be (t [s], a RobotError), got {stop_at!r:.80}")
        self.plant = plant
        self.robot = plant.robot
        self.period = float(period)
        self.missed = frozenset(int(k) for k in missed)
        self.stop_at = stop_at
        self.success_rate = float(success_rate)
        self._tau = np.zeros(plant.n)
        self._cycle = 0
        self._moving = False
        self.recoveries = 0
        self.finished = False
        if faults is not None and not isinstance(faults, Faults):
            raise ConfigurationError(f"faults must be a Faults (or None), got {type(faults).__name__}")
        self._sensing = Sensing(faults, plant) if faults is not None and faults.senses else None

    def _reading(self) -> RobotReading:
        meas = self.plant.sense()
        if self._sensing is not None:
            meas = self._sensing.read(meas, self.plant.t)
        return RobotReading(self.plant.t, meas.q.copy(), meas.v.copy(), meas.F.copy(), self.success_rate)

    def state(self) -> RobotReading:
        """The plant's reading now, stamped with its time."""
        return self._reading()

    def begin(self) -> RobotReading:
        """The motion starts: no torque held yet; the plant's reading."""
        self._tau = np.zeros(self.plant.n)
        self._cycle = 0
        self._moving = True
        self.finished = False
        if self._sensing is not None:
            self._sensing.reset()  # the readings' path starts with the motion (its delays empty)
        return self._reading()

    def read(self) -> RobotReading:
        """Step the plant one period (two on a missed cycle) with the held torque; its reading (or the planned stop)."""
        if not self._moving:
            raise RobotError("command", "read outside a motion: call begin() first")
        self._cycle += 1
        periods = 2 if self._cycle in self.missed else 1
        self.plant.step(self._tau, periods * self.period)
        if self.stop_at is not None and self.plant.t >= self.stop_at[0] - 1e-12:
            error, self.stop_at = self.stop_at[1], None
            self._moving = False
            raise error
        return self._reading()

    def write(self, tau: np.ndarray) -> None:
        """Hold τ (n,) [N m] over the next period."""
        if not self._moving:
            raise RobotError("command", "torque written outside a motion")
        self._tau = as_vector(tau, self.plant.n, "tau")

    def finish(self, tau: np.ndarray) -> None:
        """Hold τ and end the motion."""
        self.write(tau)
        self._moving = False
        self.finished = True

    def applied(self, reading: RobotReading) -> None:
        """None: a simulated start is in the state the scenario says, not held by a robot's own
        controller; the first tick has no rate step (as in :func:`~robust_impedance.loop.simulation.simulate`).
        """
        return None

    def recover(self) -> str:
        """Nothing to clear on a plant; counted in :attr:`recoveries`."""
        self.recoveries += 1
        self._moving = False
        return "the simulated robot needs no recovery: it holds where it stopped"

    def describe(self) -> PlantInfo:
        """The plant's description, its engine marked as behind the robot seam."""
        info = self.plant.describe()
        return PlantInfo(
            engine=f"simulated robot ({info.engine})", robot=info.robot, frame=info.frame,
            perturbations=info.perturbations, environment=info.environment, integrator=info.integrator,
        )  # fmt: skip


__all__ = ["SimulatedLink"]
