"""The plant contract, and the library's own plant: a Pinocchio arm integrated by RK4 against
an environment.

A :class:`Plant` owns its state and advances it. The closed loop only ever asks it to

- :meth:`Plant.reset` to (q0, q̇0) at t0;
- report its true state (:meth:`Plant.state`) and, separately, what its sensors read
  (:meth:`Plant.sense`: q, q̇ and the force on the environment in task axes);
- give the true force on the environment at the current state under a torque
  (:meth:`Plant.force`, for the run record);
- :meth:`Plant.step` with a torque held for any duration (a control period, a sub-period
  latency, a late tick).

:class:`PinocchioPlant` is the implementation on Pinocchio's forward dynamics; another
physics engine, or a real arm's driver, implements the same five methods and runs in
:func:`~robust_impedance.loop.simulation.simulate` unchanged.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from robust_impedance._checks import as_vector
from robust_impedance.arm.robot import Robot, TaskSpace
from robust_impedance.errors import ConfigurationError, SimulationDiverged
from robust_impedance.loop import kernel
from robust_impedance.loop.environments import Contact, Environment, FreeSpace, PlantState, law_stage
from robust_impedance.loop.record import PlantInfo


class Measurement(NamedTuple):
    """What a plant's sensors read at one instant.

    Attributes:
        q: Joint positions (n,) [rad].
        v: Joint velocities (n,) [rad/s].
        F: Force on the environment, task axes (m,) [N].
    """

    q: np.ndarray
    v: np.ndarray
    F: np.ndarray


class TrueState(NamedTuple):
    """A plant's true state at one instant (arrays that later steps do not modify).

    Attributes:
        t: Time [s].
        q: Joint positions (n,) [rad].
        v: Joint velocities (n,) [rad/s].
        x: Task coordinates of the contact frame (m,) [m, rad].
        position: The contact frame's origin, world axes (3,) [m].
        rotation: The contact frame's orientation, world axes (3, 3) (None: not known; then
            the run computes it from q).
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    x: np.ndarray
    position: np.ndarray
    rotation: np.ndarray | None = None


class PlantSnapshot(NamedTuple):
    """A plant's whole state at one instant (:meth:`Plant.snapshot`), to restore it there.

    Attributes:
        t: Time [s].
        q, v: Joint positions (n,) [rad] and velocities (n,) [rad/s].
        F: The force reading at this state (m,) [N]: on a constraint it depends on the torque
            held over the last step, so it is state, not a function of (q, q̇).
        mode: The environment's contact mode (a rigid wall's; None otherwise).
    """

    t: float
    q: np.ndarray
    v: np.ndarray
    F: np.ndarray
    mode: Any = None


class Plant(ABC):
    """What the closed loop needs of an arm, simulated or real.

    Attributes:
        n: Joints.
        m: Task coordinates.
        task: The task axes in which forces are reported.
        robot: The arm's model (its kinematics: the record's x and the replay).
        environment: What the arm touches, when the plant models it (None: the plant does
            not say, as a real arm's driver; the loop-rate record then assumes no contact).
    """

    n: int
    m: int
    task: TaskSpace
    robot: Robot
    environment: Environment | None = None

    @property
    def contact_stiffness(self) -> float | None:
        """The stiffness the force path sees [N/m] (docs/derivations.md D15): the environment's
        (:attr:`~robust_impedance.loop.environments.Environment.stiffness`), None without one.
        A plant whose contact is its own (MuJoCo's) says its own.
        """
        return None if self.environment is None else self.environment.stiffness

    @abstractmethod
    def reset(self, q0: npt.ArrayLike, v0: npt.ArrayLike | None = None, t0: float = 0.0) -> None:
        """Put the plant at (q0, q̇0) [rad, rad/s] at time t0 [s]."""

    @property
    @abstractmethod
    def t(self) -> float:
        """The plant's time [s]."""

    @abstractmethod
    def state(self) -> TrueState:
        """The true state now."""

    @abstractmethod
    def sense(self) -> Measurement:
        """What the sensors read now (the same reading until the next step)."""

    @abstractmethod
    def force(self, tau: np.ndarray) -> np.ndarray:
        """The true force (m,) [N] on the environment now, with the torque τ (n,) [N m] applied."""

    @abstractmethod
    def step(self, tau: np.ndarray, duration: float) -> None:
        """Advance by ``duration`` [s] (>= 0) with the torque τ (n,) [N m] held."""

    def describe(self) -> PlantInfo:
        """What the run record keeps of this plant."""
        return PlantInfo(engine=type(self).__name__)

    def snapshot(self) -> PlantSnapshot:
        """The plant's whole state now, for :meth:`restore` (the one-tick certificate linearises
        the loop by restoring perturbed copies). A plant that cannot (a real arm) raises.

        Raises:
            ConfigurationError: this plant cannot be snapshotted.
        """
        raise ConfigurationError(f"{type(self).__name__} cannot be snapshotted (no snapshot/restore)")

    def restore(self, snapshot: PlantSnapshot) -> None:
        """Put the plant back in the state of ``snapshot`` (its q, q̇, reading and mode).

        Raises:
            ConfigurationError: this plant cannot be restored.
        """
        raise ConfigurationError(f"{type(self).__name__} cannot be restored (no snapshot/restore)")


@dataclass
class PinocchioPlantData:
    """A :class:`PinocchioPlant`'s run-time data (:meth:`PinocchioPlant.create_data`):
    Pinocchio's data, the state, the noise generator and the RK4 stages' buffers; its
    configuration (robot, environment, step, faults) is the plant's own.

    Attributes:
        ps: The model, Pinocchio's data for it and the contact frame.
        rng: The sensor-noise generator.
        t: Time [s]; q, v: joint positions [rad] and velocities [rad/s] (n,).
        mode: The environment's contact mode (None before a reset).
        contact: The contact's kinematics and force at (q, q̇) (None before a reset).
        reading: The sensor reading at the state.
        stages: The RK4 stages' states and derivatives (2, 4, 2n).
        scratch: The applied torque (n,) and the contact force (3,) buffers.
    """

    ps: PlantState
    rng: np.random.Generator
    t: float
    q: np.ndarray
    v: np.ndarray
    mode: Any
    contact: Contact | None
    reading: Measurement
    stages: np.ndarray
    scratch: tuple[np.ndarray, np.ndarray]


class PinocchioPlant(Plant):
    """A Pinocchio arm integrated by classical Runge-Kutta (RK4) against an environment.

    Args:
        robot: The "true" arm (its inertials may differ from the controller's model); its
            end-effector frame is the contact point and its task axes give F's components.
        environment: Free space by default.
        max_step: Largest RK4 step [s]; a step of ``duration`` takes
            ceil(duration / max_step) equal RK4 steps.
        disturbance: f̃(t) (n,) [N m], the external joint disturbance of eq 1 (subtracted from
            the applied torque).
        sensor_bias: Constant force-sensor bias on the task axes (m,) [N].
        sensor_noise: Standard deviation of Gaussian force-sensor noise [N].
        seed: Seed of the noise generator.
        max_speed: Joint speed [rad/s] beyond which a step raises :class:`SimulationDiverged`.

    The force sensor reads the environment's force at the current state: for an elastic wall
    the state sets it; for a constraint (a rigid wall) it is the constraint force at the
    current state under the torque held over the last step (zero before the first step);
    see docs/derivations.md D11.
    """

    environment: Environment  # a plant of the library always has one (FreeSpace by default)

    def __init__(
        self,
        robot: Robot,
        environment: Environment | None = None,
        max_step: float = 5e-4,
        disturbance: Callable[[float], np.ndarray] | None = None,
        sensor_bias: npt.ArrayLike | None = None,
        sensor_noise: float = 0.0,
        seed: int = 0,
        max_speed: float = 1e3,
    ):
        self.robot = robot
        self.n, self.m = robot.n, robot.m
        self.task = robot.task
        self.environment = environment or FreeSpace()
        if not (isinstance(max_step, (int, float)) and math.isfinite(max_step) and max_step > 0):
            raise ConfigurationError(f"max_step must be a finite number > 0 [s], got {max_step!r}")
        self.max_step = float(max_step)
        self.disturbance = disturbance
        self.bias = np.zeros(self.m) if sensor_bias is None else as_vector(sensor_bias, self.m, "sensor_bias")
        if not (isinstance(sensor_noise, (int, float)) and math.isfinite(sensor_noise) and sensor_noise >= 0):
            raise ConfigurationError(f"sensor_noise must be a finite number >= 0 [N], got {sensor_noise!r}")
        self.noise = float(sensor_noise)
        self.seed = int(seed)
        if not max_speed > 0:
            raise ConfigurationError(f"max_speed must be > 0 [rad/s], got {max_speed!r}")
        self.max_speed = float(max_speed)
        self._max_speed2 = self.max_speed * self.max_speed
        self._has_bias = bool(np.any(self.bias))
        self._to_task = robot.task.force_components
        self.attach(self.create_data())

    # ------------------------------------------------------------------ run-time data
    def create_data(self) -> PinocchioPlantData:
        """Fresh run-time data made from the configuration: Pinocchio's data for the robot's
        model, the state at the neutral configuration at rest, the noise generator at its seed,
        the RK4 stages' buffers.
        """
        robot, n, m = self.robot, self.n, self.m
        q, v = robot.neutral(), np.zeros(n)
        return PinocchioPlantData(
            PlantState(robot.model, robot.model.createData(), robot.frame_id),
            np.random.default_rng(self.seed),
            0.0,
            q,
            v,
            None,
            None,
            Measurement(q, v, np.zeros(m)),
            np.empty((2, 4, 2 * n)),
            (np.empty(n), np.empty(3)),
        )

    def attach(self, data: PinocchioPlantData) -> None:
        """Run on ``data`` from now on (bound to the plant for the RK4 stages' hot path)."""
        self._ps, self._rng, self._t, self._q, self._v = data.ps, data.rng, data.t, data.q, data.v
        self._mode: Any = data.mode
        self._contact: Contact | None = data.contact
        self._reading = data.reading
        self._first: tuple[Any, np.ndarray, np.ndarray] | None = None  # (τ, q̈, F) of force(τ)
        self._split: tuple[float, int, float] = (math.nan, 1, 0.0)  # the last step's (duration, count, h)
        self._XK = data.stages  # the RK4 stages' states (q, q̇), then their derivatives
        self._stage_q = [row[: self.n] for row in self._XK[0]]
        self._stage_v = [row[self.n :] for row in self._XK[0]]
        self._applied_buf, self._F_buf = data.scratch

    @property
    def data(self) -> PinocchioPlantData:
        """The run-time data the plant runs on, as it stands."""
        return PinocchioPlantData(
            self._ps, self._rng, self._t, self._q, self._v, self._mode, self._contact, self._reading, self._XK,
            (self._applied_buf, self._F_buf),
        )  # fmt: skip

    def fork(self) -> PinocchioPlant:
        """A plant of the same configuration (robot, environment, integration, faults) with
        run-time data of its own, fresh (:meth:`create_data`); the environment is shared.
        """
        other = copy.copy(self)
        other.attach(other.create_data())
        return other

    # ------------------------------------------------------------------ the contract
    def reset(self, q0: npt.ArrayLike, v0: npt.ArrayLike | None = None, t0: float = 0.0) -> None:
        """Start at (q0, q̇0) at t0 [s]; the noise generator restarts from its seed."""
        self._q = as_vector(q0, self.n, "q0").copy()
        self._v = np.zeros(self.n) if v0 is None else as_vector(v0, self.n, "v0").copy()
        self._t = float(t0)
        self._rng = np.random.default_rng(self.seed)
        self._mode = self.environment.initial_mode(self._ps, self._q, self._v)
        self._arrive(None, True)

    @property
    def t(self) -> float:
        """The plant's time [s]."""
        return self._t

    def state(self) -> TrueState:
        """The true state now (x from the contact frame's placement)."""
        placement = self._contact.placement  # type: ignore[union-attr]
        position, rotation = placement.translation, placement.rotation  # fresh copies from Pinocchio
        return TrueState(self._t, self._q, self._v, self.task.coordinates_at(position, rotation), position, rotation)

    def sense(self) -> Measurement:
        """q, q̇ and the force reading (with the sensor's bias and noise), fixed until the next step."""
        return self._reading

    def force(self, tau: np.ndarray) -> np.ndarray:
        """The true force (m,) [N] now under τ (kept for the next step's first RK4 stage)."""
        applied = tau if self.disturbance is None else tau - self.disturbance(self._t)
        a, F = self.environment.dynamics(self._ps, self._q, self._v, applied, self._mode, self._contact)
        self._first = (tau, a, F)
        return self._to_task(F)

    def step(self, tau: np.ndarray, duration: float) -> None:
        """RK4 over ``duration`` [s] with τ held, in ceil(duration / max_step) equal steps,
        committing the environment's events after each.

        Raises:
            SimulationDiverged: a non-finite state or a joint speed past ``max_speed``.
        """
        if not duration > 0.0:
            if duration == 0.0:
                return
            raise ConfigurationError(f"step duration must be >= 0 s, got {duration!r}")
        if duration == self._split[0]:  # the common case: one control period
            count, h = self._split[1], self._split[2]
        else:
            count = max(1, math.ceil(duration / self.max_step - 1e-9))
            h = duration / count
            self._split = (duration, count, h)
        env, ps = self.environment, self._ps
        q, v, mode, t = self._q, self._v, self._mode, self._t
        first = self._first
        self._first = None
        if first is None or first[0] is not tau:
            first = None
        sensed = None
        events = env.has_events
        for i in range(count):
            q, v = self._rk4(q, v, tau, mode, t + i * h, h, first if i == 0 else None)
            if events:
                q, v, mode, sensed = env.commit(ps, q, v, tau, mode)
        self._q, self._v, self._mode, self._t = q, v, mode, t + duration
        if not kernel.speed_squared(q, v) <= self._max_speed2:  # NaN (a non-finite state) fails too
            speed = float(np.linalg.norm(v))
            raise SimulationDiverged(f"the plant diverged at t = {self._t:.4f} s (|v| = {speed:.3g} rad/s)")
        self._arrive(sensed, False)

    def snapshot(self) -> PlantSnapshot:
        """t, q, q̇, the reading (bias and noise included) and the contact mode."""
        return PlantSnapshot(self._t, self._q.copy(), self._v.copy(), self._reading.F.copy(), self._mode)

    def restore(self, snapshot: PlantSnapshot) -> None:
        """The state of ``snapshot``; the contact's kinematics are computed anew at its (q, q̇)."""
        self._t = float(snapshot.t)
        self._q = as_vector(snapshot.q, self.n, "q").copy()
        self._v = as_vector(snapshot.v, self.n, "v").copy()
        self._mode = snapshot.mode
        self._first = None
        self._contact = self.environment.contact(self._ps, self._q, self._v)
        self._reading = Measurement(self._q, self._v, as_vector(snapshot.F, self.m, "F").copy())

    def describe(self) -> PlantInfo:
        """Engine, the arm's source and perturbations, environment, integrator, sensors."""
        robot = self.robot
        return PlantInfo(
            engine="pinocchio",
            robot=robot.source.to_dict() if robot.source else {"name": robot.name},
            frame=robot.frame,
            perturbations=tuple(repr(p) for p in robot.perturbations),
            environment=self.environment.to_dict(),
            integrator={"method": "rk4", "max_step": self.max_step},
            sensors={"noise": self.noise, "bias": self.bias.tolist(), "seed": self.seed},
        )

    # ------------------------------------------------------------------ internals
    def _applied(self, tau: np.ndarray, t: float) -> np.ndarray:
        return tau if self.disturbance is None else tau - self.disturbance(t)

    def _arrive(self, sensed: np.ndarray | None, initial: bool) -> None:
        """At a new state: its contact (kept for the record and the next step's first stage)
        and the sensor reading (the environment's ``sensed`` force, or the contact's).
        """
        env = self.environment
        contact = self._contact = env.contact(self._ps, self._q, self._v)
        if initial:
            sensed = env.initial_reading(contact)
        F3 = contact.force if sensed is None else sensed
        F = self._to_task(_NO_FORCE if F3 is None else F3)
        if self._has_bias:
            F += self.bias
        if self.noise > 0:
            F += self._rng.normal(scale=self.noise, size=self.m)
        self._reading = Measurement(self._q, self._v, F)

    def _rk4(
        self,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray,
        mode: Any,
        t: float,
        h: float,
        first: tuple[Any, np.ndarray, np.ndarray] | None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """One classical Runge-Kutta step under the held τ (minus f̃(t)); ``first`` is the
        stage-1 derivative if :meth:`force` computed it. Returns (q, q̇) at t + h (views of
        one new state vector).

        The stages' states and derivatives live in two (4, 2n) buffers that
        :func:`~robust_impedance.loop.kernel.rk4_first`, ``rk4_next`` and ``rk4_last`` fill
        (the last also sums the step); where the environment's force
        is a law of the state alone (:meth:`Environment.stage_law`), an inner stage is
        Pinocchio's calls and one compiled call (docs/derivations.md D23).
        """
        ps, env = self._ps, self.environment
        hh = 0.5 * h
        if self.disturbance is None:
            tau1 = tau2 = tau4 = tau
        else:
            tau1, tau2, tau4 = self._applied(tau, t), self._applied(tau, t + hh), self._applied(tau, t + h)
        XK, Xq, Xv = self._XK, self._stage_q, self._stage_v
        if first is not None:
            a = first[1]
        else:
            a = env.dynamics(ps, q, v, tau1, mode, self._contact if q is self._q else None)[0]
        kernel.rk4_first(XK, q, v, a, hh)
        law = env.stage_law()
        model, data = ps.model, ps.data
        applied, F = self._applied_buf, self._F_buf
        x = np.empty(2 * self.n)  # the step's end state
        for i, c, tau_i in ((1, hh, tau2), (2, h, tau2), (3, h, tau4)):
            qi, vi = Xq[i], Xv[i]
            if law is None:
                a = env.dynamics(ps, qi, vi, tau_i, mode)[0]
            elif law.kinematic:
                a = law_stage(ps, qi, vi, tau_i, law.params, applied, F)[0]
            else:
                a = pin.aba(model, data, qi, vi, tau_i)
            if i < 3:
                kernel.rk4_next(XK, a, i, c)
            else:
                kernel.rk4_last(XK, a, h, x)
        n = self.n
        return x[:n], x[n:]


_NO_FORCE = np.zeros(3)
_NO_FORCE.flags.writeable = False


__all__ = ["Measurement", "PinocchioPlant", "Plant", "PlantSnapshot", "TrueState"]
