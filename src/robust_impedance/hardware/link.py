"""The robot seam: what the real-time loop needs of a robot (docs/franka.md, docs/architecture.md).

A plant (:class:`~robust_impedance.loop.plants.Plant`) is stepped by the loop: the loop owns its
clock. A robot is not: it keeps its own clock, and the loop waits on it. A
:class:`RobotLink` is that contract, one call per cycle:

- :meth:`RobotLink.begin` enters torque control and returns the first reading;
- :meth:`RobotLink.read` blocks until the robot's next cycle and returns its reading, stamped
  with the robot's time (a missed cycle is a reading one period later than expected: a late
  tick, which the controller integrates over);
- :meth:`RobotLink.write` sends the joint torque the controller asked for, in the library's
  convention (the whole torque, gravity included): the link subtracts what the robot adds
  itself;
- :meth:`RobotLink.finish` sends the last command and ends the motion.

A robot that stops the motion (a reflex, lost cycles) raises
:class:`~robust_impedance.errors.RobotError` from :meth:`read` or :meth:`write`;
:meth:`RobotLink.recover` is then the documented way back to a state the next run starts from.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from typing import NamedTuple

import numpy as np

from robust_impedance.arm.robot import Robot
from robust_impedance.loop.record import PlantInfo


class RobotReading(NamedTuple):
    """One cycle's reading of a robot.

    Attributes:
        t: The robot's time [s] (its own clock: monotonic, one period a cycle).
        q: Joint positions (n,) [rad].
        v: Joint velocities (n,) [rad/s].
        F: The force reading (m,) [N, N m] in the task axes, the force the robot exerts ON the
            environment (the library's sign, docs/derivations.md).
        success_rate: The share of the robot's last cycles whose command arrived in time
            (0..1; NaN when the robot does not say).
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    F: np.ndarray
    success_rate: float = float("nan")


class RobotLink(ABC):
    """A robot the real-time loop drives (:func:`~robust_impedance.hardware.runner.run_controller`).

    Attributes:
        robot: The robot's model (the URDF it is): the record's kinematics and the replay.
        n: Joints.
        m: Task coordinates.
        period: The robot's cycle [s].
        name: The driver's name, for the record (``"franka"``, ``"simulated"``).
        realtime: Whether the robot keeps its cycle whatever the host does (a real arm: a tick
            the host computes late is a missed cycle, so the pre-flight refuses a slow host); a
            simulated one waits for the host.
    """

    robot: Robot
    period: float
    name: str = "robot"
    realtime: bool = True

    @property
    def n(self) -> int:
        """Joints (the model's)."""
        return self.robot.n

    @property
    def m(self) -> int:
        """Task coordinates (the model's)."""
        return self.robot.m

    @abstractmethod
    def state(self) -> RobotReading:
        """The robot's state now, outside a motion (before :meth:`begin`: where it starts)."""

    @abstractmethod
    def begin(self) -> RobotReading:
        """Enter torque control; the first cycle's reading."""

    @abstractmethod
    def read(self) -> RobotReading:
        """Wait for the robot's next cycle; its reading.

        Raises:
            RobotError: the robot stopped the motion.
        """

    @abstractmethod
    def write(self, tau: np.ndarray) -> None:
        """Send the joint torque τ (n,) [N m] for this cycle: the whole torque the controller
        asked for (gravity included); the link subtracts what the robot adds itself.

        Raises:
            RobotError: the robot refused it.
        """

    @abstractmethod
    def finish(self, tau: np.ndarray) -> None:
        """Send the last command τ (n,) [N m] and end the motion."""

    @abstractmethod
    def recover(self) -> str:
        """After a :class:`~robust_impedance.errors.RobotError`: bring the robot back to a
        state the next motion can start from; says what it did.
        """

    def applied(self, reading: RobotReading) -> np.ndarray | None:
        """The whole joint torque (n,) [N m] the robot applies at ``reading`` before the first
        command (a Franka: its own gravity compensation), from which the controller's torque-rate
        limit ramps; None: not known (no rate step at the first tick).
        """
        return None

    def limits(self) -> tuple[tuple[float, ...], float | None] | None:
        """The robot's joint torque limits (n,) [N m] and torque-rate limit [N m/s] (None: none
        stated): the controller's limits on it (the tighter of these and the scenario's).
        """
        return None

    def close(self) -> None:  # noqa: B027 - optional: most links hold nothing to release
        """Release the connection (nothing by default)."""

    def describe(self) -> PlantInfo:
        """What the run record keeps of this robot."""
        src = self.robot.source
        robot = src.to_dict() if src is not None else {"name": self.robot.name}
        return PlantInfo(engine=self.name, robot=robot, frame=self.robot.frame, environment={"type": "real"})


__all__ = ["RobotLink", "RobotReading"]
