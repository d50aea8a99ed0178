"""Closed-loop simulation with a digital controller, and the :class:`Run` record.

The controller runs at its control period (default 1 ms) with a zero-order hold on the
torque; the plant, a :class:`~robust_impedance.robot.Robot` whose inertials may differ from
the controller's model, integrates with ``substeps`` classical Runge-Kutta (RK4) steps per
period (DESIGN.md note 12). At each tick the controller gets the time, the plant's q, q̇ and
the force sensor's reading (the environment's force on the task axes, plus optional bias and
Gaussian noise).

A run that diverges (non-finite or runaway state) stops with :class:`SimulationDiverged`,
which carries the record up to then; Ctrl-C stops a run early and returns what was computed
(``run.status == "interrupted"``).
"""

from __future__ import annotations

import json
import math
import os
import platform
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

import numpy as np
import pinocchio as pin

from ._checks import as_vector
from .controllers.base import Controller
from .environments import Environment, FreeSpace, PlantState
from .errors import ConfigurationError, RobustImpedanceError, SimulationDiverged
from .robot import Robot

#: Series a Run holds, name -> (what, unit).
SERIES = {
    "t": ("time", "s"),
    "q": ("joint positions", "rad"),
    "v": ("joint velocities", "rad/s"),
    "tau": ("joint torques", "N m"),
    "x": ("task coordinates", "m, rad"),
    "x_d": ("desired task coordinates", "m, rad"),
    "e": ("task error x - x_d", "m, rad"),
    "F": ("force on the environment, task axes", "N"),
    "F_meas": ("force sensor reading, task axes", "N"),
    "F_d": ("desired force, task axes", "N"),
    "s": ("switching function", "m/s"),
    "z": ("compensator state", "m/s"),
    "delta_T": ("task-space robust bound", "N"),
    "robust": ("robust torque", "N m"),
    "envelope": ("bound on |s| of eq 20 (NaN for the nominal baseline)", "m/s"),
    "position": ("contact point, world", "m"),
}


def software_versions() -> dict:
    from . import __version__
    import scipy

    return {"robust_impedance": __version__, "pinocchio": pin.__version__, "numpy": np.__version__,
            "scipy": scipy.__version__, "python": platform.python_version()}


@dataclass
class Run:
    """The record of one simulation: time series (one row per control tick) and metadata.

    Attributes:
        series: name -> array with first axis over ticks (see :data:`SERIES`).
        metadata: Scenario parameters, robot source, environment, software versions,
            ``status`` ("completed", "interrupted", "diverged").
    """

    series: dict[str, np.ndarray]
    metadata: dict = field(default_factory=dict)

    def __getattr__(self, name):
        try:
            return self.__dict__["series"][name]
        except KeyError:
            raise AttributeError(name) from None

    @property
    def status(self) -> str:
        return self.metadata.get("status", "completed")

    def __len__(self) -> int:
        return len(self.series["t"])

    def truncated(self, count: int) -> "Run":
        return Run({k: v[:count].copy() for k, v in self.series.items()}, dict(self.metadata))

    def save(self, path: str | os.PathLike) -> Path:
        """Write the run to one ``.npz`` file (series + JSON metadata), atomically."""
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as fh:
            np.savez_compressed(fh, __metadata__=np.array(json.dumps(self.metadata, default=_json_default)),
                                **self.series)
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> "Run":
        """Read a run written by :meth:`save`."""
        path = Path(path)
        if not path.is_file():
            raise RobustImpedanceError(f"run file not found: {path}")
        try:
            with np.load(path, allow_pickle=False) as npz:
                meta = json.loads(str(npz["__metadata__"]))
                series = {k: npz[k] for k in npz.files if k != "__metadata__"}
        except (OSError, ValueError, KeyError) as exc:
            raise RobustImpedanceError(f"{path} is not a robust_impedance run file: {exc}") from exc
        return cls(series, meta)

    def metrics(self, settle_time: float | None = None) -> dict:
        """Summary figures of the run.

        Args:
            settle_time: Start [s] of the window for "after settling" figures (default: the
                scenario's ``settle_time`` metadata, else half the run).

        Returns:
            A dict: ``e_peak``, ``e_rms`` (per task axis, over the run), ``e_peak_settled``,
            ``force_error_settled`` (max |F - F_d| per axis after settling) [N],
            ``tau_peak`` (per joint) [N m], ``tau_total_variation`` (Σ |Δτ| per joint per
            second, a chattering measure) [N m/s], ``s_peak`` (per axis), ``reaching_time``
            [s] (first time from which every |s_i| stays within its boundary layer, NaN if
            never), ``t_max`` (eq 19's bound at the start).
        """
        t = self.series["t"]
        if len(t) < 2:
            return {"ticks": int(len(t))}
        if settle_time is None:
            settle_time = self.metadata.get("settle_time", 0.5 * t[-1])
        after = t >= settle_time
        e, F, F_d, tau, s = (self.series[k] for k in ("e", "F", "F_d", "tau", "s"))
        duration = t[-1] - t[0]
        layer = np.asarray(self.metadata.get("boundary_layer", np.zeros(s.shape[1])), dtype=float)
        tol = np.where(layer > 0, layer, 1e-6)
        inside = np.all(np.abs(s) <= tol + 1e-12, axis=1)
        outside_idx = np.flatnonzero(~inside)
        if outside_idx.size == 0:
            reaching = float(t[0])
        elif outside_idx[-1] + 1 < len(t):
            reaching = float(t[outside_idx[-1] + 1])
        else:
            reaching = float("nan")
        out = {
            "ticks": int(len(t)),
            "duration": float(duration),
            "e_peak": np.abs(e).max(0).tolist(),
            "e_rms": np.sqrt((e ** 2).mean(0)).tolist(),
            "e_peak_settled": np.abs(e[after]).max(0).tolist() if after.any() else [],
            "force_error_settled": np.abs(F[after] - F_d[after]).max(0).tolist() if after.any() else [],
            "tau_peak": np.abs(tau).max(0).tolist(),
            "tau_total_variation": (np.abs(np.diff(tau, axis=0)).sum(0) / max(duration, 1e-12)).tolist(),
            "s_peak": np.abs(s).max(0).tolist(),
            "reaching_time": reaching,
            "t_max": self.metadata.get("t_max", float("nan")),
            "settle_time": float(settle_time),
            "status": self.status,
        }
        return out


def _json_default(obj):
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer)):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    raise TypeError(f"not JSON-serialisable: {type(obj).__name__}")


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
        if not self.enabled:
            return
        now = time.perf_counter()
        if not force and now - self._last < 0.2:
            return
        self._last = now
        frac = min(max(done / self.total, 0.0), 1.0) if self.total > 0 else 1.0
        bar = "#" * int(30 * frac)
        rate = done / max(now - self._start, 1e-9)
        self.stream.write(f"\r{self.label} [{bar:<30}] {100 * frac:5.1f}%  t={done:.3f}/{self.total:.3f} s"
                          f"  ({rate:.2f}x real time)")
        self.stream.flush()

    def close(self) -> None:
        if self.enabled:
            self.update(self.total, force=True)
            self.stream.write("\n")
            self.stream.flush()


def simulate(
    plant: Robot,
    controller: Controller,
    environment: Environment | None = None,
    duration: float = 1.0,
    q0=None,
    v0=None,
    t0: float = 0.0,
    substeps: int = 2,
    disturbance: Callable[[float], np.ndarray] | None = None,
    sensor_bias=None,
    sensor_noise: float = 0.0,
    seed: int = 0,
    progress: bool | None = None,
    callback: Callable[[float, np.ndarray], None] | None = None,
    metadata: Mapping | None = None,
    max_speed: float = 1e3,
) -> Run:
    """Run ``controller`` on ``plant`` against ``environment`` for ``duration`` seconds.

    Args:
        plant: The "true" arm (its inertials may differ from the controller's model); its
            end-effector frame is the contact point and its task axes define F's components.
        controller: A :class:`~robust_impedance.controllers.Controller` (its ``period`` sets
            the control period; 1 ms if it has none).
        environment: Free space by default.
        duration: [s].
        q0, v0: Initial state (n,) [rad], [rad/s] (default neutral, at rest).
        t0: Start time [s].
        substeps: RK4 plant steps per control period.
        disturbance: f̃(t) (n,) [N m], the external joint disturbance of eq 1.
        sensor_bias: Constant force-sensor bias on the task axes (m,) [N].
        sensor_noise: Standard deviation of Gaussian sensor noise [N].
        seed: Seed of the noise generator.
        progress: Show a progress bar (default: when stderr is a terminal).
        callback: Called as ``callback(t, q)`` after every tick (e.g. a live viewer).
        metadata: Extra metadata for the Run (scenario parameters).
        max_speed: Joint speed [rad/s] beyond which the run is declared diverged.

    Returns:
        The :class:`Run` (``status`` "completed" or "interrupted").

    Raises:
        SimulationDiverged: non-finite or runaway state; ``exc.run`` holds the record.
    """
    environment = environment or FreeSpace()
    n, m = plant.n, plant.m
    if controller.n != n or controller.m != m:
        raise ConfigurationError(
            f"controller is for n={controller.n}, m={controller.m}; the plant has n={n}, m={m}")
    period = float(getattr(controller, "period", 1e-3))
    if not (np.isfinite(duration) and duration > 0):
        raise ConfigurationError(f"duration must be > 0 s, got {duration}")
    if int(substeps) < 1:
        raise ConfigurationError(f"substeps must be >= 1, got {substeps}")
    substeps = int(substeps)
    q = plant.neutral() if q0 is None else as_vector(q0, n, "q0").copy()
    v = np.zeros(n) if v0 is None else as_vector(v0, n, "v0").copy()
    bias = np.zeros(m) if sensor_bias is None else as_vector(sensor_bias, m, "sensor_bias")
    rng = np.random.default_rng(seed)
    ticks = int(round(duration / period)) + 1
    h = period / substeps
    task = plant.task

    ps = PlantState(plant.model, plant.model.createData(), plant.frame_id)
    rec = {
        "t": np.zeros(ticks), "q": np.zeros((ticks, n)), "v": np.zeros((ticks, n)), "tau": np.zeros((ticks, n)),
        "x": np.zeros((ticks, m)), "x_d": np.zeros((ticks, m)), "e": np.zeros((ticks, m)),
        "F": np.zeros((ticks, m)), "F_meas": np.zeros((ticks, m)), "F_d": np.zeros((ticks, m)),
        "s": np.zeros((ticks, m)), "z": np.zeros((ticks, m)), "delta_T": np.zeros((ticks, m)),
        "robust": np.zeros((ticks, n)), "position": np.zeros((ticks, 3)), "envelope": np.zeros(ticks),
    }
    meta = {
        "plant": plant.source.to_dict() if plant.source else {"name": plant.name},
        "plant_perturbations": [repr(p) for p in plant.perturbations],
        "frame": plant.frame, "task_axes": list(task.axes),
        "environment": environment.to_dict(), "controller": type(controller).__name__,
        "period": period, "substeps": substeps, "duration": float(duration), "t0": float(t0),
        "sensor_noise": float(sensor_noise), "sensor_bias": bias.tolist(), "seed": int(seed),
        "boundary_layer": np.asarray(getattr(controller, "boundary_layer", np.zeros(m))).tolist(),
        "versions": software_versions(), "status": "running",
    }
    meta.update(dict(metadata or {}))
    dist = disturbance
    to_task = task.force_components
    environment.reset(ps, q, v)
    controller.reset(t0, q, v, to_task(environment.measure(ps, q, v)) + bias)
    reaching = getattr(controller, "reaching", None)
    if reaching is not None:
        meta["t_max"] = reaching.t_max
        meta["reaching"] = {"V0": reaching.V0, "k_lo": reaching.k_lo, "k_hi": reaching.k_hi,
                            "lambda_D": reaching.lambda_D, "eps": reaching.eps}
    bar = Progress(duration, enabled=progress)
    k = 0
    status = "completed"
    has_bias = bool(np.any(bias))
    max_speed2 = float(max_speed) ** 2
    series = [rec[name] for name in ("t", "q", "v", "tau", "x", "position", "x_d", "e", "F_d", "F_meas", "s", "z",
                                     "delta_T", "robust", "envelope")]
    try:
        for k in range(ticks):
            t = t0 + k * period
            contact = environment.contact(ps, q, v)
            F_meas = to_task(environment.measure(ps, q, v, contact))
            if has_bias:
                F_meas += bias
            if sensor_noise > 0:
                F_meas += rng.normal(scale=sensor_noise, size=m)
            tau, diag = controller.compute(t, q, v, F_meas, diagnostics=True, check=False)
            if not math.isfinite(np.vdot(tau, tau)):
                raise SimulationDiverged(f"the controller returned a non-finite torque at t = {t:.4f} s: {tau}")
            # record this tick (state at t, torque held over [t, t + period))
            placement = contact.placement
            row = (t, q, v, tau, task.coordinates(placement), placement.translation, diag.x_d, diag.e, diag.F_d,
                   F_meas, diag.s, diag.z, diag.delta_T, diag.robust, diag.envelope)
            for arr, value in zip(series, row):
                arr[k] = value
            if k == ticks - 1:
                d = None if dist is None else dist(t)
                rec["F"][k] = to_task(environment.dynamics(ps, q, v, tau if d is None else tau - d, contact)[1])
                break
            for i in range(substeps):
                q, v, F_true = _rk4_step(environment, ps, q, v, tau, dist, t + i * h, h, contact if i == 0 else None)
                if i == 0:
                    rec["F"][k] = to_task(F_true)
                q, v = environment.after_step(ps, q, v)
            speed2 = np.vdot(v, v)
            if not (speed2 <= max_speed2 and math.isfinite(np.vdot(q, q))):
                raise SimulationDiverged(
                    f"the simulation diverged at t = {t + period:.4f} s (|v| = {math.sqrt(speed2):.3g} rad/s); "
                    f"the record up to t = {t:.4f} s is kept")
            if callback is not None:
                callback(t, q)
            bar.update(t - t0 + period)
    except SimulationDiverged as exc:
        meta["status"] = "diverged"
        meta["error"] = str(exc)
        bar.close()
        raise SimulationDiverged(str(exc), run=Run(rec, meta).truncated(k + 1)) from None
    except RobustImpedanceError as exc:
        meta["status"] = "failed"
        meta["error"] = str(exc)
        bar.close()
        raise type(exc)(f"{exc} (at t = {t0 + k * period:.4f} s)") from exc
    except KeyboardInterrupt:
        status = "interrupted"
        k -= 1
    bar.close()
    meta["status"] = status
    return Run(rec, meta).truncated(k + 1)


_RK4_WEIGHTS = np.array([1.0, 2.0, 2.0, 1.0])


def _rk4_step(env: Environment, ps: PlantState, q, v, tau, dist, t, h, contact=None):
    """One classical Runge-Kutta step of the plant under the held torque τ (minus the
    disturbance f̃(t) if any); ``contact`` is the environment's contact at (q, q̇) if known.
    Returns (q, q̇) at t + h (views of one state vector) and the force at the step's start."""
    n = q.shape[0]
    hh, h6 = 0.5 * h, h / 6.0
    if dist is None:
        tau1 = tau2 = tau4 = tau
    else:
        tau1, tau2, tau4 = tau - dist(t), tau - dist(t + hh), tau - dist(t + h)
    dynamics = env.dynamics
    x = np.concatenate((q, v))
    K = np.empty((4, 2 * n))  # the stages' state derivatives (q̇, q̈)
    K[0, :n] = v
    a, F1 = dynamics(ps, q, v, tau1, contact)
    K[0, n:] = a
    for i, (c, tau_i) in enumerate(((hh, tau2), (hh, tau2), (h, tau4)), start=1):
        xi = x + c * K[i - 1]
        K[i, :n] = xi[n:]
        K[i, n:] = dynamics(ps, xi[:n], xi[n:], tau_i)[0]
    x += h6 * _RK4_WEIGHTS.dot(K)
    return x[:n], x[n:], F1


__all__ = ["Progress", "Run", "SERIES", "simulate", "software_versions"]
