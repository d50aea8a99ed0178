"""A controller on a robot: the real-time loop over the robot seam (docs/franka.md).

One cycle: the robot's reading (its time, q, q̇, F) -> the controller's torque -> the envelope's
test -> the torque written. The run's time is the robot's clock since the first cycle of the
motion (t = 0 there, as in a simulation: a scenario's references start at 0; the robot's clock
at that cycle is ``info.extra["robot"]["t0"]``). Nothing else runs on the control thread: the record is written by
the flight recorder's own thread (:class:`RecordWriter`: the tick goes into a queue; the writer
appends it to the :class:`~robust_impedance.loop.record.Recorder` and journals it every
:data:`~robust_impedance.loop.record.JOURNAL_EVERY` s of robot time), so no file I/O and no
kinematics of the record delay a cycle. During the run Python's cyclic garbage collector is off
(a collection of a full heap takes milliseconds: 7.8 ms seen against franka-sim) and its
thread switch interval is :data:`SWITCH_INTERVAL`.

How a run ends:

- the duration reached: a controlled stop (below), status ``"completed"``;
- the envelope left, a non-finite torque, or Ctrl-C: the same controlled stop, status
  ``"left_envelope"`` or ``"interrupted"``, the reason in the record;
- the robot stopped the motion itself (:class:`~robust_impedance.errors.RobotError`: a reflex,
  lost cycles): no more torque is written; the reason is recorded, :meth:`RobotLink.recover`
  is called, and what it did is recorded (status ``"robot_stopped"``).

The controlled stop blends the torque over ``stop_time`` from the controller's last one to a
joint hold at the stop's configuration q_s, holds ``hold_time`` more, and ends the motion with
that hold (libfranka's ``motion_finished``). The hold is τ = G(q) + r + K (q_s - q) - D q̇: the
model's gravity, the controller's last correction r = τ_last - G(q_last) frozen (what it had
learnt of an unknown payload, clipped to half the joints' effort), and a joint spring-damper of
bandwidth ω on the model's joint inertia matrix at q_s (K = ω² M(q_s), D = 2 ω M(q_s): every
mode critically damped at ω, the coupled ones of aligned joints too, and ω T ≪ 1 at the loop
rate whatever the mode's inertia).
"""

from __future__ import annotations

import gc
import math
import os
import queue
import sys
import threading
import time
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from robust_impedance._checks import warn
from robust_impedance._config import setting
from robust_impedance.controllers.base import Controller, Diagnostics
from robust_impedance.errors import ConfigurationError, RobotError, RobustImpedanceError, RobustImpedanceWarning
from robust_impedance.hardware.link import RobotLink, RobotReading
from robust_impedance.loop.envelope import Envelope
from robust_impedance.loop.record import JOURNAL_EVERY, Recorder, Run, RunInfo, ScenarioInfo
from robust_impedance.loop.simulation import Progress, task_ended

#: The per-tick series a robot's run adds to a simulation's (the recorder's ``extra``).
ROBOT_SERIES = {
    "compute_time": ("the tick's compute time on the control thread (the controller and the envelope)", "s"),
    "success_rate": ("the robot's command success rate over its last cycles (NaN: not reported)", "-"),
}


#: How often the recorder's thread takes the queued ticks [s] (the journal is written every
#: 0.1 s of robot time: a kill -9 loses at most that and this).
WRITE_EVERY = 0.01


#: Python's thread switch interval during a robot's run [s] (its default is 5 ms: the recorder's
#: thread could hold the interpreter through five cycles; at 50 µs the control thread waits at
#: most that for it).
SWITCH_INTERVAL = 5e-5


@dataclass(frozen=True)
class RobotRunOptions:
    """How :func:`run_controller` runs a controller on a robot.

    Attributes:
        duration: Control time before the controlled stop [s] (> 0).
        envelope: Where the run must stay (its first breach: the controlled stop; None: the
            scenario's with :func:`~robust_impedance.hardware.robot_run.run_on_robot`, else the default).
        stop_time: The controlled stop's blend to the damping hold [s] (> 0).
        hold_time: The hold after the blend, before the motion ends [s] (>= 0).
        hold_bandwidth: The hold's joint bandwidth ω [rad/s] (> 0; ω T <= 0.1).
        journal: The flight recorder's file (None: the record in memory only).
        scenario: The scenario the run comes from, for the record.
        settle_time: Start of the metrics' settled window [s] (None: half the run).
        metadata: Extra JSON-able metadata for the run's info.
        progress: A progress line on stderr (None: when stderr is a terminal).
    """

    duration: float = setting(10.0, doc="control time before the controlled stop", unit="s", range="> 0")
    envelope: Envelope | None = setting(None, doc="where the run must stay (its first breach: the controlled stop)")
    stop_time: float = setting(0.2, doc="the controlled stop's blend to the damping hold", unit="s", range="> 0")
    hold_time: float = setting(0.2, doc="the hold after the blend, before the motion ends", unit="s", range=">= 0")
    hold_bandwidth: float = setting(20.0, doc="the hold's joint bandwidth", unit="rad/s", range="> 0")
    journal: str | os.PathLike | None = setting(None, doc="the flight recorder's file (None: in memory)")
    scenario: ScenarioInfo | None = setting(None, doc="the scenario the run comes from")
    settle_time: float | None = setting(None, doc="start of the metrics' settled window", unit="s")
    metadata: Mapping[str, Any] = setting(doc="extra JSON-able metadata for the run's info", factory=dict)
    progress: bool | None = setting(None, doc="a progress line on stderr (None: when it is a terminal)")

    def __post_init__(self) -> None:
        for name, least, strict in (("duration", 0.0, True), ("stop_time", 0.0, True), ("hold_time", 0.0, False),
                                    ("hold_bandwidth", 0.0, True)):  # fmt: skip
            value = getattr(self, name)
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)
            if not ok or (value <= least if strict else value < least):
                raise ConfigurationError(
                    f"{name} must be a finite number {'>' if strict else '>='} {least:g}, got {value!r}"
                )
        if self.envelope is not None and not isinstance(self.envelope, Envelope):
            raise ConfigurationError(f"envelope must be an Envelope, got {self.envelope!r:.80}")


class _Tick(NamedTuple):
    """A robot tick's state for the recorder (its task coordinates from the model's kinematics)."""

    t: float
    q: np.ndarray
    v: np.ndarray
    x: np.ndarray | None = None
    position: np.ndarray | None = None


class RecordWriter(threading.Thread):
    """The flight recorder's thread: ticks from the control thread (:meth:`put`, a queue's
    append: no I/O, no kinematics) into the recorder and its journal.
    """

    def __init__(self, recorder: Recorder, progress: Progress | None = None):
        super().__init__(name="robust_impedance-record", daemon=True)
        self.recorder = recorder
        self.progress = progress
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self.put = self._queue.put
        self.error: BaseException | None = None
        self._flushed = -math.inf
        self._last: Diagnostics | None = None
        self._t_prev = math.nan

    def run(self) -> None:
        """Append the queued ticks every :data:`WRITE_EVERY` seconds until the end marker (None):
        a batch a wake-up, not a wake-up a tick (each would take the interpreter from the
        control thread).
        """
        get = self._queue.get_nowait
        while True:
            time.sleep(WRITE_EVERY)
            while True:
                try:
                    item = get()
                except queue.Empty:
                    break
                if item is None:
                    return
                if self.error is None:
                    self._write(*item)

    def _write(self, reading: RobotReading, tau: np.ndarray, diag: Diagnostics | None, compute: float) -> None:
        """One tick into the recorder (the journal every 0.1 s of robot time, the progress line)."""
        rec = self.recorder
        try:
            if diag is None:  # the controlled stop: the controller's quantities frozen, the error the true one
                diag = self._stopping(reading, tau)
            else:
                self._last = diag
            rec.record(_Tick(reading.t, reading.q, reading.v), tau, reading.F, diag)
            rec.record_extra((compute, reading.success_rate))
            self._t_prev = reading.t
            if self.progress is not None:
                self.progress.update(reading.t)
            if rec.journaling and reading.t - self._flushed >= JOURNAL_EVERY:
                rec.flush()
                self._flushed = reading.t
        except BaseException as exc:  # noqa: BLE001 - said by close(); the control thread goes on
            self.error = exc

    def _stopping(self, reading: RobotReading, tau: np.ndarray) -> Diagnostics:
        """A controlled-stop tick's record: the last control tick's with this tick's time, true
        error (against the last reference), torque and interval.
        """
        last, robot = self._last, self.recorder.robot
        if last is None:
            return Diagnostics.blank(reading.t, robot.n, robot.m)
        placement = robot.forward(reading.q)
        e = robot.task.error_at(placement.translation, placement.rotation, last.x_d)
        return last._replace(t=reading.t, e=e, tau_cmd=tau, interval=reading.t - self._t_prev)

    def close(self) -> None:
        """Write what is queued, then stop the thread (the journal stays open: the caller closes it)."""
        self._queue.put(None)
        self.join()
        if self.progress is not None:
            self.progress.close()
        if self.error is not None:
            warn(f"the run's record stopped being written: {self.error}", RobustImpedanceWarning)


@dataclass
class _Ending:
    """How the control loop ended: status, reason, the last reading and torque."""

    status: str = "completed"
    reason: str | None = None
    reading: RobotReading | None = None
    tau: np.ndarray | None = None
    robot_error: RobotError | None = None
    notes: list[str] = field(default_factory=list)
    t_robot: float = 0.0


def run_controller(link: RobotLink, controller: Controller, options: RobotRunOptions | None = None) -> Run:
    """Run ``controller`` on the robot behind ``link`` for ``options.duration`` seconds of the
    robot's time, then stop it under control (the module's docstring).

    The controller starts from the robot's state at :meth:`RobotLink.begin` (not a scenario's);
    its period must be the robot's cycle.

    Returns:
        The :class:`~robust_impedance.loop.record.Run` (status ``"completed"``,
        ``"left_envelope"``, ``"interrupted"`` or ``"robot_stopped"``), with the per-tick
        :data:`ROBOT_SERIES` and ``info.extra["timing"]`` (the compute time's p50/p99/p99.9/max
        [s], the ticks on time, the lowest success rate).
    """
    opts = RobotRunOptions() if options is None else options
    if not isinstance(link, RobotLink):
        raise ConfigurationError(f"link must be a RobotLink, got {type(link).__name__}")
    if not isinstance(controller, Controller):
        raise ConfigurationError(f"controller must be a robust_impedance Controller, got {type(controller).__name__}")
    if controller.n != link.n or controller.m != link.m:
        raise ConfigurationError(
            f"controller is for n={controller.n}, m={controller.m}; the robot has n={link.n}, m={link.m}"
        )
    if abs(controller.period - link.period) > 1e-9:
        raise ConfigurationError(
            f"the controller's period {controller.period:g} s is not the robot's cycle {link.period:g} s"
        )
    ticks = int(math.ceil((opts.duration + opts.stop_time + opts.hold_time) / link.period)) + 8
    rec = Recorder(link.robot, _info(link, controller, opts), capacity=ticks, extra=tuple(ROBOT_SERIES))
    if opts.journal is not None:
        rec.journal_to(opts.journal)
    writer = RecordWriter(rec, Progress(opts.duration, label="on the robot", enabled=opts.progress))
    switch = sys.getswitchinterval()
    sys.setswitchinterval(SWITCH_INTERVAL)  # the control thread gets the GIL back from the writer within it
    collecting = gc.isenabled()
    gc.collect()
    gc.freeze()  # what exists now is never scanned again
    gc.disable()  # no collection pause in a cycle (the loop makes no reference cycles: refcounts free it)
    writer.start()
    try:
        ending = _control(link, controller, opts, writer.put)
        if ending.robot_error is None:
            ending = _controlled_stop(link, controller, opts, ending, writer.put)
        else:
            ending.notes.append(f"recovery: {_recover(link)}")
    finally:
        writer.close()
        sys.setswitchinterval(switch)
        gc.unfreeze()
        if collecting:
            gc.enable()
        try:
            rec.close_journal()
        except RobustImpedanceError as exc:
            warn(f"the run's journal was not completed: {exc}", RobustImpedanceWarning)
    return _finished(rec, ending, controller)


def _control(link: RobotLink, controller: Controller, opts: RobotRunOptions, put) -> _Ending:
    """The control loop proper, until the duration, a breach, Ctrl-C or the robot's stop."""
    ending = _Ending()
    try:
        first = link.begin()
    except RobotError as exc:
        return _Ending("robot_stopped", exc.reason, robot_error=exc)
    try:
        first = _settle(link, first, controller)
    except RobotError as exc:
        return _Ending("robot_stopped", exc.reason, robot_error=exc)
    t_robot = first.t  # the run's time is the robot's since the controller's first cycle (references start at 0)
    ending.notes.append(f"the robot's clock read {t_robot:.4f} s at the controller's first cycle: the run's t = 0")
    reading = first._replace(t=0.0)
    controller.reset(reading.t, reading.q, reading.v, reading.F)
    _ramp_from(controller, link.applied(reading), reading.t - link.period)
    leaves = (opts.envelope or Envelope()).checker(link.robot, controller, reading.t, opts.duration)
    compute, clock = controller.compute, time.perf_counter
    t_end = reading.t + opts.duration - 0.5 * link.period
    applied = link.applied(reading)
    tau = sent = np.zeros(link.n) if applied is None else applied  # what the robot holds: the stop blends from it
    try:
        while True:
            c0 = clock()
            tau, diag = compute(reading.t, reading.q, reading.v, reading.F, diagnostics=True, check=False)
            tau_cmd = diag.tau_cmd if diag.tau_cmd is not None else tau
            breach: str | None = None
            if not np.all(np.isfinite(tau)):
                breach = f"the controller returned a non-finite torque: {tau}"
            else:
                breach = leaves(diag.e, tau_cmd, reading.q, reading.v, reading.F, diag.F_d)
            put((reading, tau, diag, clock() - c0))
            if breach:
                ending.status, ending.reason = "left_envelope", f"left the envelope at t = {reading.t:.4f} s: {breach}"
                break
            if reading.t >= t_end:
                sent = tau
                break
            link.write(tau)
            sent = tau
            reading = link.read()
            reading = reading._replace(t=reading.t - t_robot)
    except KeyboardInterrupt:
        ending.status, ending.reason = "interrupted", f"stopped by Ctrl-C at t = {reading.t:.4f} s"
    except RobotError as exc:
        ending.status, ending.reason, ending.robot_error = (
            "robot_stopped",
            f"at t = {reading.t:.4f} s: {exc.reason}",
            exc,
        )
    ending.reading, ending.tau, ending.t_robot = reading, np.asarray(sent, dtype=float), t_robot
    return ending


#: Cycles the loop runs before the controller's first torque, sending the controller model's
#: gravity (the link's rate limit ramps the robot's torque to it): the host's first cycles are slow
#: (caches, the recorder's thread starting), and a robot that checks its torque's rate counts a
#: late command against the one before it.
SETTLE_CYCLES = 20


def _settle(link: RobotLink, first: RobotReading, controller: Controller) -> RobotReading:
    """:data:`SETTLE_CYCLES` cycles of the model's gravity G(q) (none on a link that does not
    say what the robot applies, a simulated one); the last reading.
    """
    if link.applied(first) is None:
        return first
    model = controller.robot.model
    data = model.createData()
    reading = first
    for _ in range(SETTLE_CYCLES):
        link.write(pin.computeGeneralizedGravity(model, data, reading.q))
        reading = link.read()
    return reading


def _ramp_from(controller: Controller, applied: np.ndarray | None, t_before: float) -> None:
    """The controller's torque-rate limit from the torque the robot applies before the first
    command (as if it had been the last tick's at ``t_before``): a robot that checks its torque's
    rate (the FR3: ``controller_torque_discontinuity``) sees the first commands ramp.
    """
    if applied is None or controller.torque_rate_limit is None:
        return
    st = controller.state
    st.tau_applied = np.asarray(applied, dtype=float).copy()
    st.t_last = float(t_before)


def _controlled_stop(link: RobotLink, controller: Controller, opts: RobotRunOptions, ending: _Ending, put) -> _Ending:
    """Blend from the last torque to the joint hold, hold, end the motion (the module's docstring)."""
    model = controller.robot.model
    data = model.createData()
    reading, start = ending.reading, ending.tau
    assert reading is not None and start is not None
    q_s, t_stop, w = reading.q.copy(), reading.t, float(opts.hold_bandwidth)
    if w * link.period > 0.1:
        raise ConfigurationError(
            f"hold_bandwidth {w:g} rad/s is past 0.1 / period: the hold would not be stable at the loop rate"
        )
    inertia = pin.crba(model, data, q_s).copy()
    inertia = np.triu(inertia) + np.triu(inertia, 1).T  # crba fills the upper triangle
    K, D = w * w * inertia, 2.0 * w * inertia
    effort = np.asarray(model.effortLimit, dtype=float)
    bound = np.where(np.isfinite(effort) & (effort > 0), 0.5 * effort, np.inf)
    r = np.clip(start - pin.computeGeneralizedGravity(model, data, q_s), -bound, bound)
    tau = start
    try:
        while True:
            elapsed = reading.t - t_stop
            alpha = min(1.0, elapsed / opts.stop_time)
            hold = pin.computeGeneralizedGravity(model, data, reading.q) + r + K @ (q_s - reading.q) - D @ reading.v
            tau = (1.0 - alpha) * start + alpha * hold
            if elapsed > 0:
                put((reading, tau, None, math.nan))
            if elapsed >= opts.stop_time + opts.hold_time - 0.5 * link.period:
                break
            link.write(tau)
            reading = link.read()
            reading = reading._replace(t=reading.t - ending.t_robot)
        link.finish(tau)
    except KeyboardInterrupt:  # a second Ctrl-C: end the motion with what is being sent
        link.finish(tau)
        ending.notes.append("a second Ctrl-C ended the controlled stop early")
    except RobotError as exc:
        ending.notes.append(f"the robot stopped the motion during the controlled stop: {exc.reason}")
        ending.notes.append(f"recovery: {_recover(link)}")
    ending.notes.append(f"controlled stop: {reading.t - t_stop:.3f} s to the joint hold (bandwidth {w:g} rad/s)")
    return ending


def _recover(link: RobotLink) -> str:
    try:
        return link.recover()
    except RobotError as exc:
        return f"the recovery failed: {exc.reason}"


def _info(link: RobotLink, controller: Controller, opts: RobotRunOptions) -> RunInfo:
    info = RunInfo(
        tuple(link.robot.task.axes), controller.describe(), link.describe(), float(opts.duration), 0.0,
        opts.settle_time, opts.scenario,
    )  # fmt: skip
    extra = {"robot": {"driver": link.name, "period": link.period}, **dict(opts.metadata)}
    return replace(info, extra={**info.extra, **extra})


#: The start of a run whose success rate the summary leaves out [s] (the robot's rolling window
#: of cycles is filling: franka-sim reports 0 for its first ticks).
RATE_WARMUP = 0.1


def timing_summary(run: Run, period: float) -> dict[str, float]:
    """The run's compute time p50/p99/p99.9/max [s], the share of its cycles on time (an
    interval within 1.5 periods) and the lowest success rate the robot reported after its first
    :data:`RATE_WARMUP` seconds.
    """
    compute = np.asarray(run.series.get("compute_time", np.array([])), dtype=float)
    compute = compute[np.isfinite(compute)]
    interval = np.asarray(run.series["interval"], dtype=float)
    interval = interval[np.isfinite(interval)]
    rate = np.asarray(run.series.get("success_rate", np.array([])), dtype=float)
    rate = rate[int(round(RATE_WARMUP / period)) :]  # the robot's rolling window fills first
    rate = rate[np.isfinite(rate)]
    out: dict[str, float] = {"ticks": float(len(run))}
    if compute.size:
        for label, p in (("p50", 50.0), ("p99", 99.0), ("p99_9", 99.9)):
            out[f"compute_{label}"] = float(np.percentile(compute, p))
        out["compute_max"] = float(compute.max())
    out["on_time"] = float(np.mean(interval <= 1.5 * period)) if interval.size else math.nan
    out["late_ticks"] = float(np.count_nonzero(interval > 1.5 * period))
    out["success_rate_min"] = float(rate.min()) if rate.size else math.nan
    return out


def _finished(rec: Recorder, ending: _Ending, controller: Controller) -> Run:
    run = task_ended(rec.run(ending.status, ending.reason), controller)  # a contact task's outcome, as a simulation's
    period = float(run.info.extra.get("robot", {}).get("period", run.info.controller.period))
    extra = {**run.info.extra, "timing": timing_summary(run, period), "stop": ending.notes}
    extra["robot"] = {**extra.get("robot", {}), "t0": ending.t_robot}
    if ending.robot_error is not None:
        extra["robot_error"] = {"kind": ending.robot_error.kind, "reason": ending.robot_error.reason}
    return Run(run.series, info=replace(run.info, extra=extra))


__all__ = ["ROBOT_SERIES", "RecordWriter", "RobotRunOptions", "run_controller", "timing_summary"]
