"""Closed-loop simulation: a :class:`~robust_impedance.controllers.Controller` and a
:class:`~robust_impedance.loop.plants.Plant`, one tick per control period, recorded by the public
:class:`~robust_impedance.loop.record.Recorder`.

The controller runs at its control period with a zero-order hold on the torque; the
library's plant (:class:`~robust_impedance.loop.plants.PinocchioPlant`, a Pinocchio arm whose
inertials may differ from the controller's model) integrates with ``substeps`` RK4 steps per
period (docs/derivations.md D11). A tick is: read the sensors, compute the torque, record the
tick (the state at t, the torque held over [t, t + period), the true force), step the plant.
The last tick is recorded and not stepped: the run covers [t0, t0 + duration].

A run that diverges (non-finite or runaway state) stops with :class:`SimulationDiverged`,
which carries the record up to then; a run stopped by another library error raises it with
the record in ``exc.run`` too; Ctrl-C stops a run early and returns what was computed
(``run.status == "interrupted"``).
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from robust_impedance._checks import as_vector
from robust_impedance.arm.robot import Robot
from robust_impedance.controllers.base import Controller
from robust_impedance.controllers.limits import urdf_effort
from robust_impedance.errors import ConfigurationError, RobustImpedanceError, SimulationDiverged
from robust_impedance.loop.environments import Environment
from robust_impedance.loop.faults import Actuation, Faults, Sensing
from robust_impedance.loop.plants import PinocchioPlant, Plant
from robust_impedance.loop.record import SERIES, Recorder, Run, RunInfo, ScenarioInfo, software_versions
from robust_impedance.loop.run_check import with_loop_rate


class Progress:
    """A one-line progress bar on stderr (only when it is a terminal, unless forced)."""

    def __init__(self, total: float, label: str = "simulating", enabled: bool | None = None, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.total = total
        self.label = label
        self._last = 0.0
        self._start = time.perf_counter()

    def update(self, done: float, force: bool = False) -> None:
        """Redraw the bar at ``done`` seconds (at most every 0.2 s unless ``force``)."""
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self._last < 0.2:
            return
        self._last = now
        frac = min(max(done / self.total, 0.0), 1.0) if self.total > 0 else 1.0
        bar = "#" * int(30 * frac)
        rate = done / max(now - self._start, 1e-9)
        self.stream.write(
            f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%  t={done:.3f}/{self.total:.3f} s  ({rate:.2f}x real time)"
        )
        self.stream.flush()

    def close(self) -> None:
        """Draw the bar at 100 % and end its line."""
        if self.enabled:
            self.update(self.total, force=True)
            self.stream.write("\n")
            self.stream.flush()


@dataclass(frozen=True)
class Envelope:
    """Where a run must stay: the first tick outside stops it (status ``"left_envelope"``, the
    time and the reason in its info; the CLI exits 3). The defaults catch a goal the arm cannot
    reach and flag none of the shipped scenarios.

    Attributes:
        task_error: Largest |e| on a translational task axis [m] (default 0.25).
        rotation_error: Largest |e| on a rotational task axis [rad] (default 1.0).
        torque_factor: Largest |τ_cmd| as a multiple of each joint's effort limit (default 10;
            joints without one are not checked).
        joint_limits: Stop when a joint leaves its URDF position range (finite limits only)
            or passes ``velocity_factor`` times its URDF velocity limit (default True).
        velocity_factor: The multiple of the velocity limit that stops a run (default 1.5).
    """

    task_error: float = 0.25
    rotation_error: float = 1.0
    torque_factor: float = 10.0
    joint_limits: bool = True
    velocity_factor: float = 1.5

    def __post_init__(self) -> None:
        for name in ("task_error", "rotation_error", "torque_factor", "velocity_factor"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0):
                raise ConfigurationError(f"envelope: {name} must be a number > 0, got {value!r}")
        if not isinstance(self.joint_limits, bool):
            raise ConfigurationError(f"envelope: joint_limits must be true or false, got {self.joint_limits!r}")

    def checker(
        self, robot: Robot, controller: Controller
    ) -> Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], str | None]:
        """A per-tick test ``(e, τ_cmd, q, q̇) -> reason or None`` for this arm (e the true
        task error, q and q̇ the true joint state).
        """
        trans = robot.task.translational
        e_max = np.where(trans, self.task_error, self.rotation_error)
        model = robot.model
        effort = urdf_effort(robot)
        tau_max = np.where(np.isfinite(effort), self.torque_factor * effort, np.inf)
        lower = np.asarray(model.lowerPositionLimit, dtype=float)
        upper = np.asarray(model.upperPositionLimit, dtype=float)
        bounded = (lower < upper) & (np.abs(lower) < 1e8) & (np.abs(upper) < 1e8)
        lower, upper = np.where(bounded, lower, -np.inf), np.where(bounded, upper, np.inf)
        vel = np.asarray(model.velocityLimit, dtype=float)
        v_max = np.where(np.isfinite(vel) & (vel > 0), self.velocity_factor * vel, np.inf)
        joints = self.joint_limits and (bounded.any() or np.isfinite(v_max).any())
        axes, names = list(robot.task.axes), robot.joint_names

        def check(e: np.ndarray, tau_cmd: np.ndarray, q: np.ndarray, v: np.ndarray) -> str | None:
            if (abs(e) > e_max).any():
                i = int(np.argmax(abs(e) / e_max))
                return f"task error {e[i]:.4g} on {axes[i]} is past {e_max[i]:g}"
            if (abs(tau_cmd) > tau_max).any():
                j = int(np.argmax(abs(tau_cmd) / tau_max))
                return (
                    f"commanded torque {tau_cmd[j]:.4g} N m on {names[j]} is past "
                    f"{self.torque_factor:g}x its effort limit {effort[j]:g} N m"
                )
            if joints:
                if (q < lower).any() or (q > upper).any():
                    j = int(np.argmax(np.maximum(lower - q, q - upper)))
                    return f"joint {names[j]} at {q[j]:.4g} left its limits [{lower[j]:g}, {upper[j]:g}]"
                if (abs(v) > v_max).any():
                    j = int(np.argmax(abs(v) / v_max))
                    return (
                        f"joint {names[j]} speed {v[j]:.4g} is past {self.velocity_factor:g}x its velocity "
                        f"limit {vel[j]:g}"
                    )
            return None

        return check


def simulate(
    plant: Robot | Plant,
    controller: Controller,
    environment: Environment | None = None,
    duration: float = 1.0,
    q0: npt.ArrayLike | None = None,
    v0: npt.ArrayLike | None = None,
    t0: float = 0.0,
    substeps: int = 2,
    disturbance: Callable[[float], np.ndarray] | None = None,
    sensor_bias: npt.ArrayLike | None = None,
    sensor_noise: float = 0.0,
    seed: int = 0,
    progress: bool | None = None,
    callback: Callable[[float, np.ndarray], None] | None = None,
    metadata: Mapping[str, Any] | None = None,
    max_speed: float = 1e3,
    scenario: ScenarioInfo | None = None,
    settle_time: float | None = None,
    loop_check: bool = True,
    envelope: Envelope | None = None,
    faults: Faults | Mapping[str, Any] | None = None,
) -> Run:
    """Run ``controller`` on ``plant`` for ``duration`` seconds.

    Args:
        plant: A :class:`~robust_impedance.loop.plants.Plant`, or a :class:`Robot` (the "true"
            arm), for which a :class:`~robust_impedance.loop.plants.PinocchioPlant` is built
            with ``environment``, ``substeps``, ``disturbance``, the sensor options and
            ``max_speed`` (a Plant carries its own: give none of those with one).
        controller: A :class:`~robust_impedance.controllers.Controller` (its ``period`` is
            the control period).
        environment: Free space by default.
        duration: [s].
        q0, v0: Initial state (n,) [rad], [rad/s] (default neutral, at rest).
        t0: Start time [s].
        substeps: RK4 plant steps per control period.
        disturbance: f̃(t) (n,) [N m], the external joint disturbance of eq 1.
        sensor_bias: Constant force-sensor bias on the task axes (m,) [N] (the same as
            ``faults.force_bias``).
        sensor_noise: σ of Gaussian force-sensor noise on every task axis [N] (the same as a
            per-axis ``faults.force_noise``).
        seed: Seed of the fault generators (the same as ``faults.seed``).
        progress: Show a progress bar (default: when stderr is a terminal).
        callback: Called as ``callback(t, q)`` after every tick (e.g. a live viewer).
        metadata: Extra metadata for the Run's info (0.1-style keys such as ``settle_time``
            are mapped onto its fields; others are kept in ``info.extra``).
        max_speed: Joint speed [rad/s] beyond which the run is declared diverged.
        scenario: The scenario the run comes from, for the record.
        settle_time: Start of the metrics' "after settling" window [s] (default half the run).
        loop_check: Record in ``info.extra["loop_rate"]`` whether the loop-rate conditions
            held along the run's path (a VSMRC controller with a box; docs/derivations.md D15).
        envelope: Where a run must stay (:class:`Envelope`; default its defaults); the first
            breach stops the run, status ``"left_envelope"``, the record kept.
        faults: What the real loop does to the readings, the torque and the ticks
            (:class:`~robust_impedance.loop.faults.Faults`, or a mapping of its fields; default
            none). The record keeps the true state and, beside it, what the controller saw.

    Returns:
        The :class:`Run` (``status`` "completed" or "interrupted").

    Raises:
        SimulationDiverged: non-finite or runaway state; ``exc.run`` holds the record.
        RobustImpedanceError: any other library error during the run (the singularity guard,
            say), with the record up to then in ``exc.run`` and the time in its message.
    """
    if not isinstance(controller, Controller):
        raise ConfigurationError(f"controller must be a robust_impedance Controller, got {type(controller).__name__}")
    if not (isinstance(duration, (int, float)) and math.isfinite(duration) and duration > 0):
        raise ConfigurationError(f"duration must be a finite number > 0 [s], got {duration!r}")
    period = controller.period
    if environment is not None and not isinstance(environment, Environment):
        raise ConfigurationError(f"environment must be an Environment (ElasticWall, ...), got {environment!r:.80}")
    if metadata is not None and not isinstance(metadata, Mapping):
        raise ConfigurationError(f"metadata must be a mapping, got {type(metadata).__name__}")
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ConfigurationError(f"seed must be an integer, got {seed!r}")
    if isinstance(plant, Plant):
        given = [
            name for name, value in (("environment", environment), ("disturbance", disturbance)) if value is not None
        ]
        given += [
            name
            for name, value, default in (("substeps", substeps, 2), ("max_speed", max_speed, 1e3))
            if value != default
        ]
        if given:
            raise ConfigurationError(f"{', '.join(given)}: a Plant carries its own; give them to the plant")
        the_plant = plant
    elif isinstance(plant, Robot):
        if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
            raise ConfigurationError(f"substeps must be an integer >= 1, got {substeps!r}")
        the_plant = PinocchioPlant(
            plant, environment, max_step=period / int(substeps), disturbance=disturbance, max_speed=max_speed
        )
    else:
        raise ConfigurationError(f"plant must be a Robot or a Plant, got {type(plant).__name__}")
    the_faults = _faults(faults, sensor_noise, sensor_bias, seed, the_plant.m)
    the_faults.check_for(the_plant, period)
    n, m = the_plant.n, the_plant.m
    if controller.n != n or controller.m != m:
        raise ConfigurationError(f"controller is for n={controller.n}, m={controller.m}; the plant has n={n}, m={m}")
    robot = the_plant.robot
    q0 = robot.neutral() if q0 is None else as_vector(q0, n, "q0")
    ticks = int(round(duration / period)) + 1

    the_plant.reset(q0, v0, t0)
    meas = the_plant.sense()
    controller.reset(t0, meas.q, meas.v, meas.F)
    plant_info = the_plant.describe()
    if isinstance(plant, Robot):
        plant_info = replace(plant_info, integrator={**plant_info.integrator, "substeps": int(substeps)})
    info = RunInfo(
        tuple(robot.task.axes),
        controller.describe(),
        plant_info,
        float(duration),
        float(t0),
        settle_time,
        scenario,
        faults=the_faults.to_dict() if the_faults.active else {},
    )
    if metadata:
        info = RunInfo.from_legacy(metadata, base=info)
    rec = Recorder(robot, info, capacity=ticks)
    bar = Progress(duration, enabled=progress)
    show = bar.enabled
    compute, sense, state, force, step, record = (
        controller.compute,
        the_plant.sense,
        the_plant.state,
        the_plant.force,
        the_plant.step,
        rec.record,
    )
    env_ = Envelope() if envelope is None else envelope
    bounds_of = env_.checker(robot, controller)
    # the faulted loop's stages (docs/derivations.md D17); None: the ideal loop, unchanged
    faulty = the_faults.active
    sensing = Sensing(the_faults, the_plant) if faulty else None
    actuation = Actuation(the_faults, the_plant) if faulty else None
    timing = the_faults if the_faults.times else None
    true_error = the_plant.task.error_at
    last = ticks - 1
    tau = np.zeros(n)
    t = t0
    try:
        for k in range(ticks):
            t = t0 + k * period
            if k:
                if actuation is None:
                    step(tau, period)
                else:
                    if timing is not None:
                        missed = the_faults.miss_rate and sensing.events.random() < the_faults.miss_rate  # type: ignore[union-attr]
                        late = the_faults.late_rate and sensing.events.random() < the_faults.late_rate  # type: ignore[union-attr]
                        if missed and k < last:
                            continue
                        if late:
                            t += the_faults.late_by
                    actuation.advance(t)
            truth_meas = sense()
            meas = truth_meas if sensing is None else sensing.read(truth_meas, t)
            tau, diag = compute(t, meas.q, meas.v, meas.F, diagnostics=True, check=False)
            if not math.isfinite(np.vdot(tau, tau)):
                raise SimulationDiverged(f"the controller returned a non-finite torque at t = {t:.4f} s: {tau}")
            truth = state()
            if sensing is None:
                e = diag.e
                record(t, truth.q, truth.v, tau, meas.F, diag, F=force(tau), x=truth.x, position=truth.position)
            else:
                rotation = truth.rotation if truth.rotation is not None else robot.forward(truth.q).rotation
                e = true_error(truth.position, rotation, diag.x_d)
                tau = actuation.send(t, tau)  # type: ignore[union-attr]
                record(
                    t, truth.q, truth.v, tau, meas.F, diag, F=force(actuation.applied),  # type: ignore[union-attr]
                    x=truth.x, position=truth.position, e=e, q_meas=meas.q, v_meas=meas.v,
                )  # fmt: skip
            breach = bounds_of(e, diag.tau_cmd if diag.tau_cmd is not None else tau, truth.q, truth.v)
            if breach:
                bar.close()
                return rec.run("left_envelope", f"left the envelope at t = {t:.4f} s: {breach}")
            if callback is not None:
                callback(t, truth.q)
            if show:
                bar.update(t - t0 + period)
    except SimulationDiverged as exc:
        bar.close()
        message = f"{exc}; the record up to t = {t:.4f} s is kept"
        raise SimulationDiverged(message, run=rec.run("diverged", message)) from None
    except RobustImpedanceError as exc:
        bar.close()
        exc.add_note(f"(at t = {t:.4f} s of the run; the record up to then is in exc.run)")
        exc.run = rec.run("failed", f"{exc} (at t = {t:.4f} s)")
        raise
    except KeyboardInterrupt:
        bar.close()
        return rec.run("interrupted")
    bar.close()
    if not loop_check:
        return rec.run("completed")
    return with_loop_rate(rec.run("completed"), controller, stiffness=the_plant.contact_stiffness)


def _faults(faults: Any, sensor_noise: Any, sensor_bias: Any, seed: Any, m: int) -> Faults:
    """The run's faults: ``faults`` (a Faults or a mapping of its fields) with the legacy
    sensor arguments folded in (giving one both ways is an error).
    """
    if faults is None:
        values: dict[str, Any] = {}
    elif isinstance(faults, Faults):
        values = faults.to_dict()
    elif isinstance(faults, Mapping):
        values = Faults.from_mapping(faults).to_dict()
    else:
        raise ConfigurationError(f"faults must be a Faults or a mapping, got {type(faults).__name__}")
    if not (isinstance(sensor_noise, (int, float)) and math.isfinite(sensor_noise) and sensor_noise >= 0):
        raise ConfigurationError(f"sensor_noise must be a finite number >= 0 [N], got {sensor_noise!r}")
    legacy = {
        "force_noise": (float(sensor_noise),) * m if sensor_noise else None,
        "force_bias": None if sensor_bias is None else as_vector(sensor_bias, m, "sensor_bias").tolist(),
        "seed": int(seed) if seed else None,
    }
    given = faults if isinstance(faults, Mapping) else values
    for key, value in legacy.items():
        if value is None:
            continue
        if faults is not None and key in given and given[key] != getattr(Faults(), key):
            raise ConfigurationError(f"{key} is given twice: as a sensor_* / seed argument and in faults")
        values[key] = value
    if values.get("force_bias") is not None:
        values["force_bias"] = tuple(values["force_bias"])
    return Faults(**values) if values else Faults()


__all__ = ["Envelope", "Progress", "Run", "SERIES", "simulate", "software_versions"]
