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

import contextlib
import json
import math
import os
import sys
import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from robust_impedance._checks import as_vector, require, warn
from robust_impedance._config import setting
from robust_impedance.arm.robot import Robot
from robust_impedance.compat import deprecated, keyword_form, legacy_arguments
from robust_impedance.controllers.base import Controller
from robust_impedance.errors import (
    ConfigurationError,
    RobustImpedanceError,
    RobustImpedanceWarning,
    RunStopped,
    SimulationDiverged,
)
from robust_impedance.loop import kernel
from robust_impedance.loop.envelope import _NONE, Envelope
from robust_impedance.loop.environments import Environment
from robust_impedance.loop.faults import Faults, Sensing
from robust_impedance.loop.plants import PinocchioPlant, Plant
from robust_impedance.loop.record import (
    JOURNAL_EVERY,
    SERIES,
    Recorder,
    Run,
    RunInfo,
    ScenarioInfo,
    jsonable,
    software_versions,
)
from robust_impedance.loop.run_check import outside_certified, with_loop_rate
from robust_impedance.loop.stages import Clock, stages


class Progress:
    """A one-line progress bar on stderr (only when it is a terminal, unless forced)."""

    def __init__(self, total: float, label: str = "simulating", enabled: bool | None = None, stream=None):
        self.stream = stream or sys.stderr
        self.enabled = self.stream.isatty() if enabled is None else enabled
        self.total = total
        self.label = label
        self._last = 0.0
        self._base: tuple[float, float] | None = None  # (done, wall time) at the second update
        self._updates = 0

    def update(self, done: float, force: bool = False) -> None:
        """Redraw the bar at ``done`` seconds (at most every 0.2 s unless ``force``). The rate
        is counted from the second update: the loop updates after each tick's controller and
        record and before the plant's step, so the first whole tick (where every kernel the loop
        calls is loaded or compiled, the plant's integrator's too) is not in it.
        """
        if not self.enabled:
            return
        now = time.perf_counter()
        self._updates += 1
        if self._base is None and self._updates >= 2:
            self._base = (done, now)
        if not force and now - self._last < 0.2:
            return
        self._last = now
        frac = min(max(done / self.total, 0.0), 1.0) if self.total > 0 else 1.0
        bar = "#" * int(30 * frac)
        d0, t0 = self._base if self._base is not None else (done, now)
        rate = f"  ({(done - d0) / max(now - t0, 1e-9):.2f}x real time)" if done > d0 and now > t0 else ""
        self.stream.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%  t={done:.3f}/{self.total:.3f} s{rate}")
        self.stream.flush()

    def close(self) -> None:
        """Draw the bar at 100 % and end its line."""
        if self.enabled:
            self.update(self.total, force=True)
            self.stream.write("\n")
            self.stream.flush()


@dataclass(frozen=True)
class RunOptions:
    """How :func:`simulate` runs a loop: everything but the plant, the controller and the start
    state, as one typed value (checked once).

    Attributes:
        duration: [s] (> 0); the run covers [t0, t0 + duration], one tick per period.
        t0: Start time [s].
        faults: What the real loop does to the readings, the torque and the ticks.
        envelope: Where the run must stay (the first breach stops it, ``"left_envelope"``).
        progress: Show a progress bar (None: when stderr is a terminal).
        callback: Called as ``callback(t, q)`` after every tick (a live viewer, say).
        scenario: The scenario the run comes from, for the record.
        settle_time: Start of the metrics' "after settling" window [s] (None: half the run).
        loop_check: Record in ``info.extra["loop_rate"]`` whether the loop-rate conditions held
            along the run's path (a VSMRC controller with a box; docs/derivations.md D15).
        metadata: Extra metadata for the run's info (0.1-style keys are mapped onto its fields).
        journal: A file the run's record is written into as it goes (the flight recorder,
            :class:`~robust_impedance.loop.record.Journal`: every 0.1 s of run time, synced
            every second), which ``Run.load`` reads if the process dies; the clean run file is
            then saved over it (the CLI's ``run``). None: the record is in memory only.
        q0, v0: The start state (n,) [rad], [rad/s] (None: the arm's neutral configuration, at
            rest); checked against the plant when the run starts.
    """

    duration: float = setting(1.0, doc="run length: [t0, t0 + duration], one tick per period", unit="s", range="> 0")
    t0: float = setting(0.0, doc="start time", unit="s", range="finite")
    faults: Faults = setting(doc="what the real loop does to the readings, the torque and the ticks", factory=Faults)
    envelope: Envelope = setting(doc="where the run must stay (the first breach stops it)", factory=Envelope)
    progress: bool | None = setting(None, doc="a progress bar (None: when stderr is a terminal)")
    callback: Callable[[float, np.ndarray], None] | None = setting(None, doc="callback(t, q) after every tick")
    scenario: ScenarioInfo | None = setting(None, doc="the scenario the run comes from, for the record")
    settle_time: float | None = setting(
        None, doc="start of the metrics' settled window (None: half the run)", unit="s", range="[t0, t0 + duration)"
    )
    loop_check: bool = setting(True, doc="record whether the loop-rate conditions held along the run")
    metadata: Mapping[str, Any] | None = setting(None, doc="extra JSON-able metadata for the run's info")
    journal: str | os.PathLike | None = setting(None, doc="the file the run's record is journaled to as it goes")
    q0: npt.ArrayLike | None = setting(None, doc="start configuration (n,) (None: neutral)", unit="rad")
    v0: npt.ArrayLike | None = setting(None, doc="start velocity (n,) (None: at rest)", unit="rad/s")

    def __post_init__(self) -> None:
        d = self.duration
        if isinstance(d, bool) or not (isinstance(d, (int, float)) and math.isfinite(d) and d > 0):
            raise ConfigurationError(f"duration must be a finite number > 0 [s], got {d!r}")
        if not (isinstance(self.t0, (int, float)) and math.isfinite(self.t0)):
            raise ConfigurationError(f"t0 must be a finite number [s], got {self.t0!r}")
        if not isinstance(self.faults, Faults):
            raise ConfigurationError(f"faults must be a Faults, got {type(self.faults).__name__}")
        if not isinstance(self.envelope, Envelope):
            raise ConfigurationError(f"envelope must be an Envelope, got {self.envelope!r:.80}")
        if self.metadata is not None and not isinstance(self.metadata, Mapping):
            raise ConfigurationError(f"metadata must be a mapping, got {type(self.metadata).__name__}")
        for key, value in (self.metadata or {}).items():  # the run file keeps it as JSON
            try:
                json.dumps({str(key): value}, default=jsonable)
            except (TypeError, ValueError):
                raise ConfigurationError(
                    f"metadata[{key!r}] must be JSON-able (numbers, strings, lists, mappings), got {value!r:.80}"
                ) from None
        if self.journal is not None and not isinstance(self.journal, (str, os.PathLike)):
            raise ConfigurationError(f"journal must be a path (or None), got {self.journal!r:.80}")
        if self.callback is not None and not callable(self.callback):
            raise ConfigurationError(f"callback must be callable as callback(t, q), got {self.callback!r:.80}")
        if self.scenario is not None and not isinstance(self.scenario, ScenarioInfo):
            raise ConfigurationError(f"scenario must be a ScenarioInfo (or None), got {self.scenario!r:.80}")
        for name in ("progress",):
            value = getattr(self, name)
            if value is not None and not isinstance(value, bool):
                raise ConfigurationError(f"{name} must be True, False or None, got {value!r:.80}")
        if not isinstance(self.loop_check, bool):
            raise ConfigurationError(f"loop_check must be True or False, got {self.loop_check!r:.80}")
        st = self.settle_time
        if st is not None:
            if isinstance(st, bool) or not isinstance(st, (int, float)) or not math.isfinite(st):
                raise ConfigurationError(f"settle_time must be a finite time [s] (or None), got {st!r:.80}")
            if not self.t0 <= st < self.t0 + d:
                raise ConfigurationError(
                    f"settle_time {st:g} s must lie within the run [{self.t0:g}, {self.t0 + d:g}) s: the settled "
                    "window would be empty"
                )


@dataclass(frozen=True)
class Integration:
    """How :func:`simulate` integrates the library's plant of a :class:`Robot`
    (:class:`~robust_impedance.loop.plants.PinocchioPlant`; a Plant given to simulate carries
    its own).

    Attributes:
        substeps: RK4 plant steps per control period (>= 1).
        disturbance: f̃(t) (n,) [N m], the external joint disturbance of eq 1 (None: none).
        max_speed: Joint speed [rad/s] beyond which the run is declared diverged.
    """

    substeps: int = setting(2, doc="RK4 plant steps per control period", range=">= 1", key="simulation.substeps")
    disturbance: Callable[[float], np.ndarray] | None = setting(
        None, doc="the external joint disturbance f̃(t) (n,) of eq 1 (None: none)", unit="N m"
    )
    max_speed: float = setting(
        1e3, doc="joint speed past which the run is declared diverged", unit="rad/s", range="> 0"
    )


#: simulate's keyword form of 0.1 (deprecated): its arguments in order.
_LEGACY_SIMULATE = (
    "plant", "controller", "environment", "duration", "q0", "v0", "t0", "substeps", "disturbance", "sensor_bias",
    "sensor_noise", "seed", "progress", "callback", "metadata", "max_speed", "scenario", "settle_time",
    "loop_check", "envelope", "faults", "options",
)  # fmt: skip


_SIMULATE_NEW = frozenset(("plant", "controller", "options", "environment", "integration"))


#: simulate's loose run keywords of 0.1 at their defaults (what ``options=`` excludes).
_LOOSE_DEFAULTS: dict[str, Any] = dict(
    duration=1.0, t0=0.0, progress=None, callback=None, metadata=None, scenario=None, settle_time=None,
    loop_check=True, envelope=None, faults=None,
)  # fmt: skip


_SIMULATE_KEY = "simulate(plant, controller, environment, duration, q0, ...)"


def _simulate_is_new(args: tuple, kwargs: dict) -> bool:
    third = args[2] if len(args) > 2 else None
    return (third is None or isinstance(third, RunOptions)) and len(args) <= 3 and _SIMULATE_NEW.issuperset(kwargs)


def _simulate_translate(args: tuple, kwargs: dict) -> tuple[tuple, dict]:
    """The typed call of a 0.1 keyword-form ``simulate`` call (its checks as they were)."""
    given = legacy_arguments("simulate", _LEGACY_SIMULATE, args, kwargs)
    plant, controller, options = given.pop("plant", None), given.pop("controller", None), given.pop("options", None)
    environment = given.pop("environment", None)
    integration = Integration(
        *(given.pop(k, d) for k, d in (("substeps", 2), ("disturbance", None), ("max_speed", 1e3)))
    )
    bias, noise, seed = given.pop("sensor_bias", None), given.pop("sensor_noise", 0.0), given.pop("seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
        raise ConfigurationError(f"seed must be an integer, got {seed!r}")
    start = {k: given.pop(k) for k in ("q0", "v0") if k in given}
    if options is None:
        if noise or bias is not None or seed:
            deprecated("simulate(sensor_noise, sensor_bias, seed)")
        m = plant.m if isinstance(plant, (Robot, Plant)) else 0
        given["faults"] = fold_faults(given.get("faults"), noise, bias, seed, m)
        given["envelope"] = given.get("envelope") or Envelope()
        options = RunOptions(**given, **start)
    else:
        require(options, RunOptions, "options", "a RunOptions")
        loose = [k for k, v in given.items() if v is not _LOOSE_DEFAULTS[k] and v != _LOOSE_DEFAULTS[k]]
        loose += ["sensor_*/seed"] if noise or bias is not None or seed else []
        if loose:
            raise ConfigurationError(f"{', '.join(loose)}: given in options; give them there only")
        options = replace(options, **start) if start else options
    return (plant, controller, options), {"environment": environment, "integration": integration}


@keyword_form(_SIMULATE_KEY, _simulate_is_new, _simulate_translate)
def simulate(
    plant: Robot | Plant,
    controller: Controller,
    options: RunOptions | None = None,
    *,
    environment: Environment | None = None,
    integration: Integration | None = None,
) -> Run:
    """Run ``controller`` on ``plant`` as ``options`` say (default: 1 s from the neutral
    configuration at rest).

    Args:
        plant: A :class:`~robust_impedance.loop.plants.Plant`, or a :class:`Robot` (the "true"
            arm), for which a :class:`~robust_impedance.loop.plants.PinocchioPlant` is built
            against ``environment`` as ``integration`` says (a Plant carries its own: give
            neither with one).
        controller: A :class:`~robust_impedance.controllers.Controller` (its ``period`` is
            the control period).
        options: The run (:class:`RunOptions`: duration [s], start state, faults, envelope,
            progress, callback, journal, ...).
        environment: What a Robot's plant touches (free space by default).
        integration: How a Robot's plant is integrated (:class:`Integration`: substeps,
            disturbance, max_speed).

    The 0.1 form ``simulate(plant, controller, environment, duration, q0, ...)`` (the run's
    options as keywords) still works, deprecated until 0.3.

    Returns:
        The :class:`Run` (``status`` "completed", "left_envelope" or "interrupted").

    Raises:
        SimulationDiverged: non-finite or runaway state; ``exc.run`` holds the record.
        RobustImpedanceError: any other library error during the run (the singularity guard,
            say), with the record up to then in ``exc.run`` and the time in its message.
    """
    if not isinstance(controller, Controller):
        raise ConfigurationError(f"controller must be a robust_impedance Controller, got {type(controller).__name__}")
    if environment is not None and not isinstance(environment, Environment):
        raise ConfigurationError(f"environment must be an Environment (ElasticWall, ...), got {environment!r:.80}")
    opts = RunOptions() if options is None else options
    require(opts, RunOptions, "options", "a RunOptions")
    how = Integration() if integration is None else integration
    require(how, Integration, "integration", "an Integration")
    the_plant, integrator = _plant(plant, environment, how.substeps, how.disturbance, how.max_speed, controller.period)
    return run_loop(the_plant, controller, opts.q0, opts.v0, opts, integrator)


def _plant(
    plant: Robot | Plant,
    environment: Environment | None,
    substeps: Any,
    disturbance: Callable[[float], np.ndarray] | None,
    max_speed: float,
    period: float,
) -> tuple[Plant, dict[str, Any]]:
    """The plant to run: ``plant`` itself, or the library's plant of a Robot; and what the
    record adds to the plant's integrator description.
    """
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
        return plant, {}
    if isinstance(plant, Robot):
        if isinstance(substeps, bool) or not isinstance(substeps, (int, np.integer)) or substeps < 1:
            raise ConfigurationError(f"substeps must be an integer >= 1, got {substeps!r}")
        if disturbance is not None:
            _check_disturbance(disturbance, plant.n)
        made = PinocchioPlant(
            plant, environment, max_step=period / int(substeps), disturbance=disturbance, max_speed=max_speed
        )
        return made, {"substeps": int(substeps)}
    raise ConfigurationError(f"plant must be a Robot or a Plant, got {type(plant).__name__}")


def _check_disturbance(disturbance: Any, n: int) -> None:
    """f̃(t) must be callable and give n finite joint torques [N m] (checked at t = 0).

    Raises:
        ConfigurationError: it is not, naming what it gave.
    """
    if not callable(disturbance):
        raise ConfigurationError(
            f"disturbance must be a function of t giving {n} joint torques [N m], got {disturbance!r:.80}"
        )
    try:
        value = np.asarray(disturbance(0.0), dtype=float)
    except Exception as exc:  # noqa: BLE001 - a user's function: its failure is said, not leaked raw
        raise ConfigurationError(f"disturbance(0.0) raised {type(exc).__name__}: {exc}") from exc
    if value.shape != (n,) or not np.all(np.isfinite(value)):
        raise ConfigurationError(
            f"disturbance(t) must give {n} finite joint torques [N m] (one per joint), got shape {value.shape}"
        )


def run_loop(
    plant: Plant,
    controller: Controller,
    q0: npt.ArrayLike | None,
    v0: npt.ArrayLike | None,
    options: RunOptions,
    integrator: Mapping[str, Any] | None = None,
) -> Run:
    """The loop itself (docs/derivations.md D11, D17): ``controller`` on ``plant`` with the
    stages of ``options.faults`` (:mod:`~robust_impedance.loop.stages`), one tick per period,
    recorded. :func:`simulate` is this with its arguments checked and its plant built.
    """
    opts = options
    period = controller.period
    faults = opts.faults
    faults.check_for(plant, period)
    n, m = plant.n, plant.m
    if controller.n != n or controller.m != m:
        raise ConfigurationError(f"controller is for n={controller.n}, m={controller.m}; the plant has n={n}, m={m}")
    robot = plant.robot
    q0 = robot.neutral() if q0 is None else as_vector(q0, n, "q0")
    t0 = float(opts.t0)
    if opts.duration < period:
        raise ConfigurationError(
            f"duration {opts.duration:g} s is shorter than the control period {period:g} s: the run would be one tick"
        )
    ticks = int(round(opts.duration / period)) + 1
    _check_memory(ticks, n, m)

    outside = outside_certified(controller, robot)
    if outside:  # always said, in the record too (docs/derivations.md D19)
        warn(f"the plant is outside the certified box: {outside}", RobustImpedanceWarning)
        opts = replace(opts, metadata={**(opts.metadata or {}), "outside_certified_box": outside})
    plant.reset(q0, v0, t0)
    meas = plant.sense()
    controller.reset(t0, meas.q, meas.v, meas.F)
    rec = Recorder(robot, _run_info(plant, controller, opts, integrator), capacity=ticks)
    if opts.journal is not None:
        rec.journal_to(opts.journal)
    try:
        return _ticks(rec, plant, controller, opts, period, ticks, t0)
    finally:
        try:
            rec.close_journal()
        except RobustImpedanceError as exc:  # a full disk: what was written stays readable
            warn(f"the run's journal was not completed: {exc}", RobustImpedanceWarning)


def _ticks(
    rec: Recorder, plant: Plant, controller: Controller, opts: RunOptions, period: float, ticks: int, t0: float
) -> Run:
    """The loop's ticks (:func:`run_loop`), recorded by ``rec`` (and its journal, every
    :data:`~robust_impedance.loop.record.JOURNAL_EVERY` seconds of run time).
    """
    faults, robot = opts.faults, plant.robot
    journal_every = max(1, int(round(JOURNAL_EVERY / period))) if rec.journaling else 0
    bar = Progress(opts.duration, enabled=opts.progress)
    sensing, actuation = stages(faults, plant, period)
    clock = Clock(t0, period, ticks, faults, sensing.events if isinstance(sensing, Sensing) else None)
    leaves = opts.envelope.checker(robot, controller, t0, opts.duration)
    exact, show, callback = sensing.exact, bar.enabled, opts.callback
    compute, sense, state, force, record = controller.compute, plant.sense, plant.state, plant.force, rec._append
    true_error = plant.task.error_at
    t = t0
    try:
        for k in range(ticks):
            at = clock.at(k)
            if at is None:  # a missed tick: the torque is held one period more
                continue
            t = at
            if k:
                actuation.advance(t)
            meas = sensing.read(sense(), t)
            tau, diag = compute(t, meas.q, meas.v, meas.F, diagnostics=True, check=False)
            if math.isnan(kernel.speed_squared(_NONE, tau)):  # |τ|², NaN when τ is not finite
                raise SimulationDiverged(f"the controller returned a non-finite torque at t = {t:.4f} s: {tau}")
            truth = state()
            tau = actuation.send(t, tau)
            if exact:
                e = diag.e
                F_true = force(tau)
                record(t, truth, tau, meas.F, diag, F_true, None, None)
            else:
                rotation = truth.rotation if truth.rotation is not None else robot.forward(truth.q).rotation
                e = true_error(truth.position, rotation, diag.x_d)
                F_true = force(actuation.applied)
                record(t, truth, tau, meas.F, diag, F_true, e, (meas.q, meas.v))
            tau_cmd = diag.tau_cmd if diag.tau_cmd is not None else tau
            breach = leaves(e, tau_cmd, truth.q, truth.v, F_true, diag.F_d)
            if breach:
                bar.close()
                return task_ended(rec.run("left_envelope", f"left the envelope at t = {t:.4f} s: {breach}"), controller)
            if callback is not None:
                callback(t, truth.q)
            if show:
                bar.update(t - t0 + period)
            if journal_every and k % journal_every == 0:
                try:
                    rec.flush()
                except RobustImpedanceError as exc:  # the disk is full: the run goes on in memory
                    warn(f"{exc}; the run goes on, its record in memory", RobustImpedanceWarning)
                    journal_every = 0
                    rec.drop_journal()
    except BaseException as exc:  # noqa: BLE001 - every way a run stops keeps its record (_stopped)
        bar.close()
        return _stopped(exc, rec, controller, t)
    bar.close()
    run = task_ended(rec.run("completed"), controller)
    if not opts.loop_check:
        return run
    return with_loop_rate(run, controller, stiffness=plant.contact_stiffness)


def _stopped(exc: BaseException, rec: Recorder, controller: Controller, t: float) -> Run:
    """How a run that ``exc`` stopped at ``t`` ends, its record kept: diverged (a new
    :class:`SimulationDiverged` with the run), failed (the library's error, with ``exc.run``),
    interrupted (Ctrl-C: the run returned), or a user's exception wrapped in
    :class:`RunStopped`; SystemExit and GeneratorExit are re-raised with the record on them.
    """
    if isinstance(exc, SimulationDiverged):
        message = f"{exc}; the record up to t = {t:.4f} s is kept"
        raise SimulationDiverged(message, run=rec.run("diverged", message)) from None
    if isinstance(exc, RobustImpedanceError):
        exc.add_note(f"(at t = {t:.4f} s of the run; the record up to then is in exc.run)")
        exc.run = rec.run("failed", f"{exc} (at t = {t:.4f} s)")
        raise exc
    if isinstance(exc, KeyboardInterrupt):
        return task_ended(rec.run("interrupted"), controller)
    if isinstance(exc, Exception):  # a user's callback, controller or plant: the record is kept all the same
        message = f"the run stopped at t = {t:.4f} s: {type(exc).__name__}: {exc}; the record up to then is kept"
        raise RunStopped(message, run=rec.run("failed", message)) from exc
    message = f"the run stopped at t = {t:.4f} s: {type(exc).__name__}; the record up to then is kept"
    with contextlib.suppress(AttributeError, TypeError):
        exc.run = rec.run("failed", message)  # type: ignore[attr-defined]
        exc.add_note(f"(the record up to t = {t:.4f} s is in exc.run)")
    raise exc


#: The most memory a run's record may take [bytes] (its whole table is kept: docs/architecture.md).
RECORD_LIMIT = 8 * 1024**3


def _check_memory(ticks: int, n: int, m: int) -> None:
    """Refuse a run whose record would not fit :data:`RECORD_LIMIT` (about 8 (4n + 7m + 13)
    bytes a tick), before allocating it.
    """
    need = 8.0 * ticks * (5 * n + 8 * m + 16)
    if need > RECORD_LIMIT:
        raise ConfigurationError(
            f"the run's record would take {need / 1024**3:.3g} GiB ({ticks:.3g} ticks): past the "
            f"{RECORD_LIMIT / 1024**3:g} GiB a run keeps in memory; shorten the duration or lengthen the period"
        )


def task_ended(run: Run, controller: Controller) -> Run:
    """The run with its contact task's outcome (``info.extra["task_outcome"]``,
    :meth:`~robust_impedance.controllers.contact_task.ContactTask.outcome`); a run of the whole
    duration ("completed") whose task did not end ``"done"`` becomes ``"unfinished"``, with the
    outcome as its error (another status stays). A hand-written loop may call it.
    """
    kept = controller.run_extra()  # what the controller keeps of the run (a narrowing's box, D26)
    if kept:
        run = Run(run.series, info=replace(run.info, extra={**run.info.extra, **kept}))
    task, state = controller.task, controller.state.task
    if task is None or state is None:
        return run
    outcome = task.outcome(state)
    info = replace(run.info, extra={**run.info.extra, "task_outcome": outcome})
    if outcome != "done" and run.status == "completed":
        info = info.with_status("unfinished", f"the contact task did not finish: {outcome}")
    return Run(run.series, info=info)


def _run_info(plant: Plant, controller: Controller, opts: RunOptions, integrator: Mapping[str, Any] | None) -> RunInfo:
    """The run record's info: task axes, the controller's and the plant's descriptions, the
    options (the faults only when some are set), 0.1-style metadata mapped on.
    """
    plant_info = plant.describe()
    if integrator:
        plant_info = replace(plant_info, integrator={**plant_info.integrator, **integrator})
    faults = opts.faults
    info = RunInfo(
        tuple(plant.robot.task.axes),
        controller.describe(),
        plant_info,
        float(opts.duration),
        float(opts.t0),
        opts.settle_time,
        opts.scenario,
        faults=faults.to_dict() if faults.active else {},
    )
    if opts.metadata:
        info = RunInfo.from_legacy(opts.metadata, base=info)
    return info


def fold_faults(faults: Any, sensor_noise: Any, sensor_bias: Any, seed: Any, m: int) -> Faults:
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


__all__ = [
    "SERIES",
    "Envelope",
    "Progress",
    "Run",
    "RunOptions",
    "fold_faults",
    "run_loop",
    "simulate",
    "software_versions",
    "task_ended",
]
