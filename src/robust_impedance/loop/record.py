"""The run record: a typed :class:`RunInfo`, the :class:`Run` (series + info) and the public
:class:`Recorder` that makes one, tick by tick.

Whatever made the ticks (the library's simulator, another physics engine, a real arm's
driver loop), feeding the recorder q, q̇, τ, the force reading and the controller's
:class:`~robust_impedance.controllers.Diagnostics` per tick gives the same :class:`Run`, with
the same metrics, figures and replay. A run file is one ``.npz`` holding the series and the
info as JSON, with a format version (:data:`FORMAT_VERSION`).
"""

from __future__ import annotations

import contextlib
import functools
import json
import math
import os
import platform
import struct
import time
import zipfile
import zlib
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from datetime import UTC, datetime
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from robust_impedance._checks import number, require, whole
from robust_impedance._files import JOURNAL_MAGIC, lock_file, write_atomically
from robust_impedance._version import __version__
from robust_impedance.arm.robot import Robot
from robust_impedance.compat import deprecated
from robust_impedance.controllers.base import ControllerInfo, Diagnostics
from robust_impedance.controllers.impedance import ReachingBound
from robust_impedance.errors import ConfigurationError, OutputError, RunFileError, ShapeError, TimingError
from robust_impedance.loop import kernel

#: A run's statuses: how it ended (``running`` while it is recorded).
STATUSES = ("completed", "interrupted", "diverged", "failed", "left_envelope", "running", "unfinished")

#: Version of the run-file layout this library writes and reads.
FORMAT_VERSION = 2
_FORMAT_KEY = "__format__"
_INFO_KEY = "__info__"


class Series(NamedTuple):
    """One series of a run: what it is, its unit, and its width per tick (None: a number;
    ``"n"``: one per joint; ``"m"``: one per task axis; 3: a 3-vector).
    """

    what: str
    unit: str
    width: str | int | None


#: Every series a Run holds: the one table of them (a new series is a line here and its value
#: in :meth:`Recorder.record`'s row, whose two groups, the series with a width and the
#: numbers, each keep this order).
SERIES_TABLE: dict[str, Series] = {
    "t": Series("time", "s", None),
    "q": Series("joint positions", "rad", "n"),
    "v": Series("joint velocities", "rad/s", "n"),
    "tau": Series("joint torques", "N m", "n"),
    "F_meas": Series("force sensor reading, task axes", "N", "m"),
    "x_d": Series("desired task coordinates", "m, rad", "m"),
    "e": Series("true task error x - x_d", "m, rad", "m"),
    "F_d": Series("desired force, task axes", "N", "m"),
    "s": Series("switching function (NaN for controllers without one)", "m/s", "m"),
    "z": Series("compensator state (NaN for controllers without one)", "m/s", "m"),
    "delta_T": Series("task-space robust bound (NaN for controllers without one)", "N", "m"),
    "robust": Series("robust torque (NaN for controllers without one)", "N m", "n"),
    "envelope": Series("bound on |s| of eq 20 (NaN for controllers without one)", "m/s", None),
    "F": Series("force on the environment, task axes", "N", "m"),
    "x": Series("task coordinates", "m, rad", "m"),
    "position": Series("contact point, world", "m", 3),
    "interval": Series("time since the previous tick (NaN at the first)", "s", None),
    "tau_cmd": Series("joint torques the law asked for, before the actuator limits", "N m", "n"),
    "limited": Series("joints whose torque the limits changed (1) or not (0)", "-", "n"),
    "q_meas": Series("joint positions the controller got", "rad", "n"),
    "v_meas": Series("joint velocities the controller got", "rad/s", "n"),
    "e_meas": Series("task error the controller saw", "m, rad", "m"),
    "phase": Series("contact task phase, an index into PHASES (NaN without a task)", "-", None),
}

#: Series a Run holds, name -> (what, unit) (the table's first two columns).
SERIES: dict[str, tuple[str, str]] = {name: (s.what, s.unit) for name, s in SERIES_TABLE.items()}

#: A :class:`Recorder` row in two groups, each in SERIES_TABLE's order: the series with a
#: width, then the numbers.
_VECTORS = tuple(name for name, s in SERIES_TABLE.items() if s.width is not None)
_SCALARS = tuple(name for name, s in SERIES_TABLE.items() if s.width is None)


@functools.cache
def _row_writer() -> Any:
    """The compiled row writer for these groups (:func:`~robust_impedance.loop.kernel.row_writer`),
    made by the first Recorder, not at import (an explicitly typed numba function loads when made).
    """
    return kernel.row_writer(len(_VECTORS), len(_SCALARS))


def software_versions() -> dict[str, str]:
    """Versions of robust_impedance and of the libraries a run's figures depend on."""
    import pinocchio as pin
    import scipy

    return {
        "robust_impedance": __version__,
        "pinocchio": pin.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "python": platform.python_version(),
    }


def jsonable(obj: Any) -> Any:
    """``json.dumps``'s ``default``: numpy arrays and scalars, paths and tuples as JSON values."""
    if isinstance(obj, np.ndarray):
        return obj.tolist()
    if isinstance(obj, (np.floating, np.integer, np.bool_)):
        return obj.item()
    if isinstance(obj, Path):
        return str(obj)
    if isinstance(obj, tuple):
        return list(obj)
    raise TypeError(f"not JSON-serialisable: {type(obj).__name__}")


@dataclass(frozen=True)
class PlantInfo:
    """What a run record keeps of its plant.

    Attributes:
        engine: The physics (``"pinocchio"`` for the library's own RK4 plant, or a real arm's
            driver name).
        robot: How the arm was built (:meth:`~robust_impedance.arm.robot.RobotSource.to_dict`, or
            ``{"name": ...}``): the replay rebuilds the arm from it.
        frame: The contact (end-effector) frame.
        perturbations: The inertial changes from the loaded arm, oldest first.
        environment: The environment's description (``type``, wall point and normal, ...).
        integrator: How the plant integrates (method, largest step [s]).
        sensors: The sensor model (noise σ [N], bias [N], seed).
    """

    engine: str = "pinocchio"
    robot: dict[str, Any] = field(default_factory=dict)
    frame: str = ""
    perturbations: tuple[str, ...] = ()
    environment: dict[str, Any] = field(default_factory=lambda: {"type": "free"})
    integrator: dict[str, Any] = field(default_factory=dict)
    sensors: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ScenarioInfo:
    """The scenario a run came from (None for runs made in Python).

    Attributes:
        name: The scenario's name.
        origin: Its file (or ``<dict>``).
        data: Its content, as parsed.
        controller: The controller type run (``vsmrc``, ``nominal``, or a factory path).
        plant: ``"true"`` (the scenario's plant) or ``"exact"`` (the controller's model).
    """

    name: str
    origin: str = "<dict>"
    data: dict[str, Any] = field(default_factory=dict)
    controller: str = ""
    plant: str = "true"


_CONTROLLER_FIELDS = {f.name for f in fields(ControllerInfo)}


def _controller_to_dict(c: ControllerInfo) -> dict[str, Any]:
    out = {f: getattr(c, f) for f in _CONTROLLER_FIELDS if f != "reaching"}
    out["reaching"] = None if c.reaching is None else {**asdict(c.reaching), "t_max": float(c.reaching.t_max)}
    return out


def _controller_from_dict(d: Mapping[str, Any]) -> ControllerInfo:
    r = d.get("reaching")
    reaching = None if r is None else ReachingBound(**{k: v for k, v in r.items() if k != "t_max"})
    layer = d.get("boundary_layer")
    return ControllerInfo(
        str(d.get("type", "")),
        float(d.get("period", math.nan)),
        None if layer is None else tuple(float(x) for x in layer),
        reaching,
        dict(d.get("parameters", {})),
        tuple(int(i) for i in d.get("force_axes", ())),
    )


@dataclass(frozen=True)
class RunInfo:
    """Everything a run's metrics, figures and replay need besides its series.

    Attributes:
        task_axes: The task coordinates' names (m,).
        controller: The controller's description (its period, boundary layer, force axes and
            reaching bound).
        plant: The plant's description.
        duration: Simulated (or recorded) time asked for [s]; t0: start time [s].
        settle_time: Start of the "after settling" window of the metrics [s] (None: half the
            run).
        scenario: Where the run came from, if from a scenario.
        status: ``"running"``, ``"completed"``, ``"interrupted"``, ``"diverged"`` or
            ``"failed"``.
        error: What stopped a run that did not complete.
        versions: Software versions (:func:`software_versions`).
        created: When the run was recorded (ISO 8601, UTC); host: on which machine.
        extra: Any further user metadata (JSON-serialisable).
        faults: The loop's simulated faults (:meth:`~robust_impedance.loop.faults.Faults.to_dict`;
            empty: none).
    """

    task_axes: tuple[str, ...]
    controller: ControllerInfo
    plant: PlantInfo = field(default_factory=PlantInfo)
    duration: float = math.nan
    t0: float = 0.0
    settle_time: float | None = None
    scenario: ScenarioInfo | None = None
    status: str = "running"
    error: str | None = None
    versions: dict[str, str] = field(default_factory=software_versions)
    created: str = field(default_factory=lambda: datetime.now(UTC).isoformat(timespec="seconds"))
    host: str = field(default_factory=platform.node)
    extra: dict[str, Any] = field(default_factory=dict)
    faults: dict[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ derived
    @property
    def period(self) -> float:
        """Control period [s]."""
        return self.controller.period

    @property
    def force_axes(self) -> tuple[int, ...]:
        """Indices of the force-controlled task axes."""
        return self.controller.force_axes

    @property
    def boundary_layer(self) -> tuple[float, ...] | None:
        """The controller's boundary layer per task axis [m/s], or None."""
        return self.controller.boundary_layer

    def with_status(self, status: str, error: str | None = None) -> RunInfo:
        """A copy with another status (one of :data:`STATUSES`) and error."""
        if status not in STATUSES:
            raise ConfigurationError(f"a run's status is one of {', '.join(STATUSES)}, got {status!r}")
        return replace(self, status=status, error=error)

    # ------------------------------------------------------------------ as a dict
    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (the run file's ``__info__``)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["controller"] = _controller_to_dict(self.controller)
        out["plant"] = asdict(self.plant)
        out["scenario"] = None if self.scenario is None else asdict(self.scenario)
        return json.loads(json.dumps(out, default=jsonable))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RunInfo:
        """Inverse of :meth:`to_dict`.

        Raises:
            RunFileError: not a run's info (a field of the wrong type or an unknown one).
        """
        if not isinstance(d, Mapping):
            raise RunFileError(f"a run's info is a mapping, got {type(d).__name__}")
        try:
            return cls._from_dict(d)
        except (AttributeError, TypeError, ValueError, KeyError) as exc:
            raise RunFileError(f"not a run's info ({type(exc).__name__}: {exc})") from None

    @classmethod
    def _from_dict(cls, d: Mapping[str, Any]) -> RunInfo:
        kw = dict(d)
        kw["task_axes"] = tuple(kw.get("task_axes", ()))
        kw["controller"] = _controller_from_dict(kw.get("controller") or {})
        p = dict(kw.get("plant") or {})
        p["perturbations"] = tuple(p.get("perturbations", ()))
        kw["plant"] = PlantInfo(**p)
        kw["scenario"] = None if kw.get("scenario") is None else ScenarioInfo(**kw["scenario"])
        return cls(**kw)

    def legacy_mapping(self) -> dict[str, Any]:
        """The flat metadata dict of robust_impedance 0.1 (``Run.metadata``), for old code."""
        c, p, s, f = self.controller, self.plant, self.scenario, self.faults
        noise = f.get("force_noise", p.sensors.get("noise", 0.0))
        out: dict[str, Any] = {
            "plant": p.robot,
            "plant_perturbations": list(p.perturbations),
            "frame": p.frame,
            "task_axes": list(self.task_axes),
            "environment": p.environment,
            "controller": c.type,
            "period": c.period,
            "substeps": p.integrator.get("substeps"),
            "duration": self.duration,
            "t0": self.t0,
            "sensor_noise": float(np.max(noise)) if np.size(noise) else 0.0,
            "sensor_bias": f.get("force_bias", p.sensors.get("bias")),
            "seed": f.get("seed", p.sensors.get("seed")),
            "boundary_layer": None if c.boundary_layer is None else list(c.boundary_layer),
            "force_axes": list(c.force_axes),
            "versions": self.versions,
            "status": self.status,
            "t_max": math.nan if c.reaching is None else float(c.reaching.t_max),
            "reaching": None if c.reaching is None else _controller_to_dict(c)["reaching"],
        }
        if self.settle_time is not None:
            out["settle_time"] = self.settle_time
        if self.error is not None:
            out["error"] = self.error
        if s is not None:
            out.update(
                scenario=s.data,
                scenario_name=s.name,
                scenario_origin=s.origin,
                controller_type=s.controller,
                plant_kind=s.plant,
            )
        out.update(self.extra)
        return out

    @classmethod
    def from_legacy(
        cls, meta: Mapping[str, Any], task_axes: tuple[str, ...] = (), base: RunInfo | None = None
    ) -> RunInfo:
        """A RunInfo from a 0.1-style metadata dict; unknown keys go to ``extra``. With
        ``base``, the dict's keys update that info.
        """
        meta = dict(meta)
        info = base or cls(tuple(meta.get("task_axes", task_axes)), ControllerInfo("", math.nan))
        c, p = info.controller, info.plant
        take = meta.pop
        layer = take("boundary_layer", c.boundary_layer)
        c = replace(
            c,
            type=str(take("controller", c.type)),
            period=float(take("period", c.period)),
            boundary_layer=None if layer is None else tuple(float(x) for x in layer),
            force_axes=tuple(int(i) for i in take("force_axes", c.force_axes)),
        )
        sensors = dict(p.sensors)
        for old, new in (("sensor_noise", "noise"), ("sensor_bias", "bias"), ("seed", "seed")):
            if old in meta:
                sensors[new] = take(old)
        integrator = dict(p.integrator)
        if "substeps" in meta:
            integrator["substeps"] = take("substeps")
        p = replace(
            p,
            robot=dict(take("plant", p.robot)),
            frame=str(take("frame", p.frame)),
            perturbations=tuple(take("plant_perturbations", p.perturbations)),
            environment=dict(take("environment", p.environment)),
            sensors=sensors,
            integrator=integrator,
        )
        scenario = info.scenario
        if "scenario_name" in meta or "scenario" in meta:
            scenario = ScenarioInfo(
                str(take("scenario_name", "")),
                str(take("scenario_origin", "<dict>")),
                dict(take("scenario", {}) or {}),
                str(take("controller_type", "")),
                str(take("plant_kind", "true")),
            )
        take("t_max", None)  # derived from the reaching bound
        reaching = take("reaching", None)
        if isinstance(reaching, Mapping):
            c = replace(c, reaching=ReachingBound(**{k: v for k, v in reaching.items() if k != "t_max"}))
        settle = take("settle_time", info.settle_time)
        return replace(
            info,
            task_axes=tuple(take("task_axes", info.task_axes)),
            controller=c,
            plant=p,
            duration=float(take("duration", info.duration)),
            t0=float(take("t0", info.t0)),
            settle_time=None if settle is None else float(settle),
            scenario=scenario,
            status=str(take("status", info.status)),
            error=take("error", info.error),
            versions=dict(take("versions", info.versions)),
            extra={**info.extra, **meta},
        )


class Run:
    """The record of one run: time series (one row per control tick) and a :class:`RunInfo`.

    Args:
        series: name -> array with first axis over ticks (see :data:`SERIES`).
        metadata: A 0.1-style metadata dict (kept for compatibility; mapped onto ``info``).
        info: The run's :class:`RunInfo`.

    Attributes:
        series: As given; each is also an attribute (``run.q``).
        info: The typed run info.
    """

    def __init__(
        self,
        series: Mapping[str, np.ndarray],
        metadata: Mapping[str, Any] | None = None,
        *,
        info: RunInfo | None = None,
    ):
        if not isinstance(series, Mapping) or "t" not in series:
            raise ConfigurationError(f"a run's series are a mapping of arrays with 't' among them, got {series!r:.80}")
        if info is not None and not isinstance(info, RunInfo):
            raise ConfigurationError(f"info must be a RunInfo, got {type(info).__name__}")
        self.series = dict(series)
        if metadata is not None:
            deprecated("Run(series, metadata)")
        if info is None:
            info = RunInfo.from_legacy(metadata or {})
        elif metadata:
            info = RunInfo.from_legacy(metadata, base=info)
        self.info = info

    def __getattr__(self, name: str) -> np.ndarray:
        try:
            return self.__dict__["series"][name]
        except KeyError:
            raise AttributeError(name) from None

    def __repr__(self) -> str:
        return f"Run({len(self)} ticks, {self.info.controller.type or 'controller?'}, status={self.status!r})"

    @property
    def metadata(self) -> Mapping[str, Any]:
        """The run's info as the flat, read-only mapping of robust_impedance 0.1 (use :attr:`info`)."""
        return MappingProxyType(self.info.legacy_mapping())

    @property
    def status(self) -> str:
        """``"completed"``, ``"interrupted"``, ``"diverged"``, ``"failed"`` (or ``"running"``)."""
        return self.info.status

    def __len__(self) -> int:
        return len(self.series["t"])

    def truncated(self, count: int) -> Run:
        """The first ``count`` ticks (copies), 0 <= count <= len(run)."""
        whole(count, "count", 0, len(self), "ticks")
        return Run({k: v[:count].copy() for k, v in self.series.items()}, info=self.info)

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike) -> Path:
        """Write the run to one ``.npz`` file (series + info as JSON + format version),
        atomically: a temporary file of its own in the same folder, flushed to disk, then
        renamed over ``path``. Returns the path written (``.npz`` added if missing).
        """
        path = Path(path)
        if path.suffix != ".npz":
            path = path.with_suffix(".npz")
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
        except OSError as exc:
            raise RunFileError(f"cannot create the folder of {path}: {exc}") from exc
        payload: dict[str, Any] = {
            _FORMAT_KEY: np.array(FORMAT_VERSION),
            _INFO_KEY: np.array(json.dumps(self.info.to_dict())),
            **self.series,
        }
        write_atomically(path, lambda fh: np.savez_compressed(fh, **payload))
        return path

    @classmethod
    def load(cls, path: str | os.PathLike) -> Run:
        """Read a run written by :meth:`save`, or the flight recorder's journal of a run that
        was not closed cleanly (:class:`Journal`: every complete tick it holds, status
        ``"interrupted"``, the error saying so).

        Raises:
            RunFileError: missing, damaged or truncated file, or a file of another format
                version (the message says which).
        """
        if not isinstance(path, (str, os.PathLike)):
            raise RunFileError(f"a run file's path is a string or a path, got {path!r:.80}")
        path = Path(path)
        if not path.is_file():
            raise RunFileError(f"run file not found: {path}")
        if _is_journal(path):
            return _load_journal(path)
        try:
            with np.load(path, allow_pickle=False) as npz:
                names = set(npz.files)
                if _FORMAT_KEY not in names:
                    old = "an older robust_impedance (0.1, format 1)" if "__metadata__" in names else "another program"
                    raise RunFileError(
                        f"{path} was not written by this version: it comes from {old}; this version "
                        f"reads run-file format {FORMAT_VERSION} only: re-run it to get a new file"
                    )
                version = int(npz[_FORMAT_KEY])
                if version != FORMAT_VERSION:
                    raise RunFileError(
                        f"{path} has run-file format {version}; this version of robust_impedance "
                        f"reads format {FORMAT_VERSION} only"
                    )
                try:
                    info = RunInfo.from_dict(json.loads(str(npz[_INFO_KEY])))
                except RunFileError as exc:
                    raise RunFileError(f"{path} is damaged: its info is {exc}") from None
                series = {k: npz[k] for k in npz.files if k not in (_FORMAT_KEY, _INFO_KEY)}
        except RunFileError:
            raise
        except (OSError, ValueError, KeyError, TypeError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            raise RunFileError(f"{path} is damaged or not a robust_impedance run file: {exc}") from exc
        for view, truth in (("q_meas", "q"), ("v_meas", "v"), ("e_meas", "e")):
            if view not in series and truth in series:  # written before faults were simulated
                series[view] = series[truth]
        problem = series_problem(series, len(info.task_axes))
        if problem:
            raise RunFileError(f"{path} is damaged: {problem}")
        return cls(series, info=info)

    # ------------------------------------------------------------------ metrics
    def metrics(self, settle_time: float | None = None) -> dict[str, Any]:
        """Summary figures of the run.

        Args:
            settle_time: Start [s] of the window for "after settling" figures (default: the
                info's ``settle_time``, else half the run).

        Returns:
            A dict: ``e_peak``, ``e_rms`` (per task axis, over the run), ``e_peak_settled``,
            ``force_error_settled`` (max |F - F_d| per axis after settling) [N],
            ``tau_peak`` (per joint) [N m], ``tau_total_variation`` (Σ |Δτ| per joint per
            second, a chattering measure) [N m/s], ``tau_variation_window`` (the same over each
            joint's worst window of :data:`VARIATION_WINDOW` seconds: a burst an average hides;
            :func:`windowed_variation`) [N m/s], ``s_peak`` (per axis), ``reaching_time``
            [s] (first time from which every |s_i| stays within its boundary layer; NaN if
            never, or when the controller has no switching function), ``t_max`` (eq 19's
            bound at the start).
        """
        t = self.series["t"]
        if len(t) < 2:
            return {"ticks": int(len(t)), "status": self.status}
        if settle_time is not None:
            number(settle_time, "settle_time", "s")
        if settle_time is None:
            settle_time = self.info.settle_time if self.info.settle_time is not None else 0.5 * (t[0] + t[-1])
        after = t >= settle_time
        e, F, F_d, tau, s = (self.series[k] for k in ("e", "F", "F_d", "tau", "s"))
        phase = self.series.get("phase")
        pressing = after  # a contact task's force is held while it presses and slides, not in free air
        if phase is not None and np.isfinite(phase).any():
            pressing = after & ((phase == 1) | (phase == 2))
        duration = t[-1] - t[0]
        layer = self.info.boundary_layer
        if layer is None or not np.all(np.isfinite(s)):
            reaching = math.nan
        else:
            lay = np.asarray(layer, dtype=float)
            tol = np.where(lay > 0, lay, 1e-6)
            outside_idx = np.flatnonzero(~np.all(np.abs(s) <= tol + 1e-12, axis=1))
            if outside_idx.size == 0:
                reaching = float(t[0])
            elif outside_idx[-1] + 1 < len(t):
                reaching = float(t[outside_idx[-1] + 1])
            else:
                reaching = math.nan
        rb = self.info.controller.reaching
        task = _contact_metrics(self)
        return {
            **task,
            "ticks": int(len(t)),
            "duration": float(duration),
            "e_peak": np.abs(e).max(0).tolist(),
            "e_rms": np.sqrt((e**2).mean(0)).tolist(),
            "e_peak_settled": np.abs(e[after]).max(0).tolist() if after.any() else [],
            "force_error_settled": np.abs(F[pressing] - F_d[pressing]).max(0).tolist() if pressing.any() else [],
            "tau_peak": np.abs(tau).max(0).tolist(),
            "tau_total_variation": (np.abs(np.diff(tau, axis=0)).sum(0) / max(duration, 1e-12)).tolist(),
            "tau_variation_window": windowed_variation(t, tau).tolist(),
            "s_peak": np.abs(s).max(0).tolist(),
            "reaching_time": reaching,
            "t_max": math.nan if rb is None else float(rb.t_max),
            "settle_time": float(settle_time),
            "status": self.status,
            "outcome": self.info.extra.get("task_outcome"),
        }


#: The window of the windowed torque variation [s] (docs/derivations.md D19: chatter is a
#: windowed variation past 100 N m/s).
VARIATION_WINDOW = 0.2


def windowed_variation(
    t: np.ndarray, tau: np.ndarray, window: float = VARIATION_WINDOW, after: float = -math.inf
) -> np.ndarray:
    """Each joint's torque total variation over its worst window of ``window`` seconds, per
    second (max over windows of Σ |Δτ| / window) [N m/s], counting only the steps at times
    >= ``after`` [s]; over the whole span when it is shorter than the window; zeros for fewer
    than two ticks.

    Args:
        t: Times (N,) [s], increasing; tau: torques (N, n) [N m].
    """
    t = np.asarray(t, dtype=float)
    tau = np.asarray(tau, dtype=float)
    keep = t >= after
    t, tau = t[keep], tau[keep]
    if len(t) < 2:
        return np.zeros(tau.shape[1] if tau.ndim == 2 else 0)
    steps = np.abs(np.diff(tau, axis=0))
    cum = np.vstack([np.zeros((1, tau.shape[1])), np.cumsum(steps, axis=0)])
    span = t[-1] - t[0]
    if span <= window:
        return cum[-1] / max(span, 1e-12)
    end = np.searchsorted(t, t + window, side="right") - 1  # the last sample within each window
    return np.max(cum[end] - cum, axis=0) / window


#: The series a run file must hold (what the metrics and the replay read).
REQUIRED_SERIES = ("t", "q", "v", "tau", "e", "F", "F_d", "s", "position")


def series_problem(series: Mapping[str, np.ndarray], m: int) -> str | None:
    """What makes ``series`` not a run's (None when nothing): a required series missing
    (:data:`REQUIRED_SERIES`), a series whose shape is not its :data:`SERIES_TABLE` entry's
    (n joints, the same for every joint series; m = ``m`` task axes; 3; or one value a tick),
    unequal lengths, or times that are not finite and increasing.
    """
    missing = [k for k in REQUIRED_SERIES if k not in series]
    if missing:
        return f"missing series {missing}"
    lengths = {k: len(v) for k, v in series.items() if np.ndim(v) > 0}
    if len(set(lengths.values())) > 1 or any(np.ndim(v) == 0 for v in series.values()):
        return f"series of unequal lengths {lengths}"
    n = np.shape(series["q"])[1] if np.ndim(series["q"]) == 2 else None
    if not n:
        return f"q must be (ticks, n joints), got shape {np.shape(series['q'])}"
    for name, spec in SERIES_TABLE.items():
        if name not in series:
            continue
        shape = np.shape(series[name])
        width = n if spec.width == "n" else m if spec.width == "m" else spec.width
        if shape != ((shape[0],) if width is None else (shape[0], width)):
            what = {"n": f", {n} joints (as q)", "m": f", {m} task axes (the info's)"}.get(
                str(spec.width), "" if width is None else f", {width}"
            )
            return f"{name} must be (ticks{what}), got shape {shape}"
    t = np.asarray(series["t"], dtype=float)
    if not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        return "its times t are not finite and increasing"
    for name in ("q", "v"):  # the recorder records only finite states (a diverging run stops first)
        if not np.all(np.isfinite(np.asarray(series[name], dtype=float))):
            return f"its joint {'positions q' if name == 'q' else 'velocities v'} are not all finite"
    return None


#: The window after the first contact in which the impact peak is taken [s] (on an elastic
#: surface at least half its contact period, twice the predicted quarter period).
IMPACT_WINDOW = 0.05


def _contact_metrics(run: Run) -> dict[str, Any]:
    """A contact task's figures (docs/derivations.md D20): the first contact [s], the impact
    peak |F| on the normal within :data:`IMPACT_WINDOW` of it [N] (or half the elastic
    contact's period) beside its prediction (the
    peak on an elastic surface, the impulse Λ_n v [N s] on a rigid one, beside the measured
    impulse: the normal force past its reference over the same window), the ticks off the
    surface and the contacts regained (bounces) from the first contact to the release, and
    how long after the retract began the tool left the surface [s].
    """
    task = run.info.controller.parameters.get("task")
    phase = run.series.get("phase")
    if not task or phase is None or not np.isfinite(phase).any():
        return {}
    t, axis = run.series["t"], int(task["axis"])
    push = np.sign(float(task["force"])) * run.series["F"][:, axis]
    on = push > 1e-9
    predicted = task.get("predicted") or {}
    out: dict[str, Any] = {
        "first_contact": math.nan, "impact_peak": math.nan, "impact_predicted": predicted.get("peak", math.nan),
        "impact_impulse": math.nan, "impact_impulse_predicted": predicted.get("impulse", math.nan),
        "off_surface_ticks": 0, "bounces": 0,
        "left_surface_after_retract": math.nan, "phases_reached": sorted({int(p) for p in phase[np.isfinite(phase)]}),
    }  # fmt: skip
    if not on.any():
        return out
    first = int(np.flatnonzero(on)[0])
    released = np.flatnonzero(phase >= 3)
    end = int(released[0]) if released.size else len(t)
    quarter = float(predicted.get("quarter_period", math.nan))
    span = max(IMPACT_WINDOW, 2.0 * quarter) if quarter == quarter else IMPACT_WINDOW
    window = (t >= t[first]) & (t <= t[first] + span)
    touching = on[first:end]
    regained = int(np.count_nonzero(np.diff(touching.astype(int)) == 1))
    # the impact's impulse: the normal force past its reference over the window [N s] (rectangles of one tick)
    excess = np.maximum(push[window] - np.sign(float(task["force"])) * run.series["F_d"][window, axis], 0.0)
    dt = np.diff(t, append=t[-1] + (t[-1] - t[-2] if t.size > 1 else 0.0))[window]
    out.update(
        first_contact=float(t[first]),
        impact_peak=float(push[window].max()),
        impact_impulse=float(excess.dot(dt)),
        off_surface_ticks=int(np.count_nonzero(~touching)),
        bounces=regained,
    )
    retract = np.flatnonzero(phase == 4)
    if retract.size:
        gone = np.flatnonzero((np.arange(len(t)) >= retract[0]) & ~on)
        if gone.size:
            out["left_surface_after_retract"] = float(t[gone[0]] - t[retract[0]])
    return out


#: The longest run time between two journal writes [s] (what a killed process can lose).
JOURNAL_EVERY = 0.1
#: The longest wall time between two syncs of the journal to the disk [s] (what a power cut can lose).
JOURNAL_SYNC = 1.0


class Journal:
    """The flight recorder of a run (docs/architecture.md, "The run file"): the recorder's
    table appended as it fills, into the file the clean run file will replace.

    The file is ``JOURNAL_MAGIC``, an 8-byte little-endian header length, a JSON header (the
    run-file format, the run's info at its start, the table's columns: series name and width,
    in order), then the table's rows, float64 little-endian, appended by :meth:`write`. An
    append-only file survives a kill at any instant: the rows before the last write are whole,
    and a reader drops a cut last row (:meth:`Run.load`). The writes go to the operating
    system (a killed process loses nothing written), and are synced to the disk at most
    :data:`JOURNAL_SYNC` seconds of wall time apart (a power cut loses at most that). The
    loop writes every :data:`JOURNAL_EVERY` seconds of run time, a batch of rows: no I/O on
    the other ticks. The file is created with the user's umask and holds an advisory lock while
    it is written.

    Raises:
        RunFileError: the file cannot be created or written (the message names it).
    """

    def __init__(self, path: str | os.PathLike, info: RunInfo, columns: list[tuple[str, int]]):
        self.path = Path(path)
        self._width = sum(w for _, w in columns)
        header = json.dumps(
            {"format": FORMAT_VERSION, "info": info.to_dict(), "columns": [list(c) for c in columns]}
        ).encode()
        try:
            self._fd = os.open(self.path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o666)
        except OSError as exc:
            raise RunFileError(f"cannot write the run's journal {self.path}: {exc}") from exc
        lock_file(self._fd)
        self._written = 0
        self._synced = time.monotonic()
        self._write(JOURNAL_MAGIC + struct.pack("<Q", len(header)) + header)

    def _write(self, data: bytes | memoryview) -> None:
        view = memoryview(data).cast("B")
        try:
            while view:
                n = os.write(self._fd, view)
                view = view[n:]
        except OSError as exc:
            raise OutputError(f"cannot write the run's journal {self.path}: {exc}") from exc

    def write(self, table: np.ndarray, count: int) -> None:
        """Append the table's rows from the last write up to ``count`` (and sync when the last
        sync is :data:`JOURNAL_SYNC` old).
        """
        if count > self._written:
            rows = np.ascontiguousarray(table[self._written : count], dtype="<f8")
            self._write(rows.data)
            self._written = count
        now = time.monotonic()
        if now - self._synced >= JOURNAL_SYNC:
            self._sync()
            self._synced = now

    def _sync(self) -> None:
        try:
            os.fsync(self._fd)
        except OSError as exc:
            raise OutputError(f"cannot sync the run's journal {self.path}: {exc}") from exc

    def close(self) -> None:
        """Sync and close (the file stays: the clean run file is written over it)."""
        if self._fd < 0:
            return
        try:
            self._sync()
        finally:
            os.close(self._fd)
            self._fd = -1


def _is_journal(path: Path) -> bool:
    try:
        with open(path, "rb") as fh:
            return fh.read(len(JOURNAL_MAGIC)) == JOURNAL_MAGIC
    except OSError:
        return False


def _load_journal(path: Path) -> Run:
    """The run in a journal (:class:`Journal`): its complete rows, status ``"interrupted"``."""
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise RunFileError(f"cannot read {path}: {exc}") from exc
    at = len(JOURNAL_MAGIC)
    try:
        (size,) = struct.unpack("<Q", raw[at : at + 8])
        header = json.loads(raw[at + 8 : at + 8 + size].decode())
        columns = [(str(name), int(width)) for name, width in header["columns"]]
        info = RunInfo.from_dict(header["info"])
    except (struct.error, ValueError, KeyError, TypeError, RunFileError) as exc:
        raise RunFileError(f"{path} is a damaged journal (its header): {exc}") from None
    if header.get("format") != FORMAT_VERSION:
        raise RunFileError(
            f"{path} is a journal of run-file format {header.get('format')}; this version reads {FORMAT_VERSION}"
        )
    width = sum(w for _, w in columns)
    body = raw[at + 8 + size :]
    rows = len(body) // (8 * width)
    if rows == 0:
        raise RunFileError(f"{path} is the journal of a run that stopped before its first tick was written")
    table = np.frombuffer(body[: rows * 8 * width], dtype="<f8").reshape(rows, width).astype(float)
    series, col = {}, 0
    for name, w in columns:
        shape = SERIES_TABLE[name].width if name in SERIES_TABLE else None
        series[name] = table[:, col] if shape is None else table[:, col : col + w].copy()
        col += w
    t_end = float(series["t"][-1])
    info = info.with_status(
        "interrupted",
        f"the run was not closed cleanly (its process stopped): the journal holds {rows} ticks, to t = {t_end:.4f} s",
    )
    problem = series_problem(series, len(info.task_axes))
    if problem:
        raise RunFileError(f"{path} is a damaged journal: {problem}")
    return Run(series, info=info)


class Recorder:
    """Builds a :class:`Run` tick by tick, from the library's simulator or from a user's own
    loop (a real robot's driver, another physics engine).

    Args:
        robot: The arm (n joints, m task axes); used for x and the contact position when a
            tick does not give them.
        info: The run's info (default: one made from the robot alone; ``status`` is set by
            :meth:`run`).
        capacity: Ticks to preallocate (the arrays grow when it is passed).

    Example:
        >>> rec = Recorder(robot, info)                               # doctest: +SKIP
        >>> tau, diag = controller.compute(t, q, v, F, diagnostics=True)  # doctest: +SKIP
        >>> rec.record(t, q, v, tau, F, diag)                         # doctest: +SKIP
        >>> run = rec.run("completed")                                # doctest: +SKIP
    """

    def __init__(self, robot: Robot, info: RunInfo | None = None, capacity: int = 1024):
        require(robot, Robot, "robot", "a robust_impedance Robot")
        if info is not None:
            require(info, RunInfo, "info", "a RunInfo (or None)")
        whole(capacity, "capacity", 0, unit="ticks")
        self.robot = robot
        n, m = robot.n, robot.m
        self.info = info or RunInfo(tuple(robot.task.axes), ControllerInfo("", math.nan))
        self._journal: Journal | None = None
        widths = {None: (), "n": (n,), "m": (m,), 3: (3,)}
        self._shapes = {name: widths[s.width] for name, s in SERIES_TABLE.items()}
        self._widths = np.array([self._shapes[name][0] for name in _VECTORS], dtype=np.int64)
        self._widths.flags.writeable = False
        self._no_limits = np.zeros(n)  # the row's ``limited`` when a tick's record has none
        self._no_limits.flags.writeable = False
        self._count = 0
        self._t_last = -math.inf
        self._allocate(max(int(capacity), 1), None)
        self._write_row = _row_writer()

    def __len__(self) -> int:
        return self._count

    def _allocate(self, capacity: int, old: np.ndarray | None) -> None:
        """One table (capacity, columns) for every series, the vectors' columns first (the
        row's order), each series a view of its columns; the ``old`` table's rows kept.
        """
        columns = int(self._widths.sum()) + len(_SCALARS)
        self._table = np.zeros((capacity, columns))
        if old is not None:
            self._table[: len(old)] = old
        self._capacity = capacity
        data, col = {}, 0
        for name in _VECTORS:
            width = self._shapes[name][0]
            data[name] = self._table[:, col : col + width]
            col += width
        for name in _SCALARS:
            data[name] = self._table[:, col]
            col += 1
        self._data = {name: data[name] for name in SERIES_TABLE}
        self._order = [data[name] for name in (*_VECTORS, *_SCALARS)]

    def _grow(self) -> None:
        self._allocate(2 * self._capacity, self._table)

    def record(
        self,
        t: float,
        q: npt.ArrayLike,
        v: npt.ArrayLike,
        tau: npt.ArrayLike,
        F_meas: npt.ArrayLike,
        diagnostics: Diagnostics | None = None,
        *,
        F: npt.ArrayLike | None = None,
        x: npt.ArrayLike | None = None,
        position: npt.ArrayLike | None = None,
        e: npt.ArrayLike | None = None,
        q_meas: npt.ArrayLike | None = None,
        v_meas: npt.ArrayLike | None = None,
    ) -> None:
        """Append one tick.

        Args:
            t: Time [s].
            q, v: The arm's true joint positions (n,) [rad] and velocities (n,) [rad/s] at t.
            tau: The torque sent to the arm at t (n,) [N m].
            F_meas: The force reading the controller got (m,) [N].
            diagnostics: The controller's record of the tick (None: NaN quantities).
            F: The true force on the environment (m,) [N] (default: the reading).
            x: Task coordinates (m,) and ``position``: the contact point (3,) [m], world axes
                (default: from the robot's kinematics at q).
            e: The true task error (m,) [m, rad] (default: the controller's, ``diagnostics.e``,
                which is the true one when it read the true q).
            q_meas, v_meas: The joint readings the controller got (default: q and v).
        """
        k = self._count
        if not (k == 0 or t > self._t_last) or not math.isfinite(t):  # also refuses a NaN t
            raise TimingError(f"record: time {t!r} [s] must be finite and after the previous tick's ({self._t_last})")
        self._t_last = t
        if k == self._capacity:
            self._grow()
        d = diagnostics if diagnostics is not None else Diagnostics.blank(t, self.robot.n, self.robot.m)
        if x is None or position is None:
            placement = self.robot.forward(q)  # checks q: (n,), finite
            x = self.robot.task.coordinates(placement) if x is None else x
            position = placement.translation if position is None else position
        vectors = (  # one value per series with a width, in _VECTORS' order
            q,
            v,
            tau,
            F_meas,
            d.x_d,
            d.e if e is None else e,
            d.F_d,
            d.s,
            d.z,
            d.delta_T,
            d.robust,
            F_meas if F is None else F,
            x,
            position,
            tau if d.tau_cmd is None else d.tau_cmd,
            self._no_limits if d.limited is None else d.limited,
            q if q_meas is None else q_meas,
            v if v_meas is None else v_meas,
            d.e,
        )
        scalars = (t, d.envelope, d.interval, d.phase)  # _SCALARS' order
        try:  # float arrays and floats: one compiled copy into the table's row
            written = self._write_row(self._table, k, self._widths, vectors, scalars)
        except TypeError:  # lists, other dtypes, (1,) numbers: numpy converts them below
            written = False
        if not written:
            self._write_converted(k, (*vectors, *scalars))
        self._count = k + 1

    def _write_converted(self, k: int, row: tuple) -> None:
        """Row k by numpy's assignment, one series at a time (what any array-like takes);
        a value that does not fit its series raises ShapeError with the series' name.
        """
        try:
            for arr, value in zip(self._order, row, strict=True):
                arr[k] = value
        except (ValueError, TypeError):  # say which, by name and shape
            for name, value in zip((*_VECTORS, *_SCALARS), row, strict=True):
                shape, got = self._shapes[name], np.shape(value)
                if got != shape and not (shape == () and got in ((), (1,))):
                    raise ShapeError(name, shape, got) from None
            raise

    def journal_to(self, path: str | os.PathLike) -> Journal:
        """Write the record as it goes into ``path`` (:class:`Journal`), from now on: each
        :meth:`flush` appends the ticks recorded since the last.
        """
        columns = [(name, self._shapes[name][0]) for name in _VECTORS] + [(name, 1) for name in _SCALARS]
        self._journal = Journal(path, self.info.with_status("running"), columns)
        return self._journal

    def flush(self) -> None:
        """Append the ticks recorded since the last flush to the journal (none: nothing)."""
        if self._journal is not None:
            self._journal.write(self._table, self._count)

    @property
    def journaling(self) -> bool:
        """Whether a journal is open."""
        return self._journal is not None

    def drop_journal(self) -> None:
        """Stop journaling (after a write error: the file keeps what was written)."""
        if self._journal is not None:
            with contextlib.suppress(RunFileError, OSError):
                self._journal.close()
            self._journal = None

    def close_journal(self) -> None:
        """Flush and close the journal (the file stays; nothing without one)."""
        if self._journal is not None:
            try:
                self.flush()
            finally:
                self._journal.close()
                self._journal = None

    def run(self, status: str | None = None, error: str | None = None) -> Run:
        """The run recorded so far (copies), with ``status`` (and ``error``) set in its info."""
        info = self.info if status is None else self.info.with_status(status, error)
        k = self._count
        return Run({name: arr[:k].copy() for name, arr in self._data.items()}, info=info)


__all__ = [
    "JOURNAL_EVERY",
    "JOURNAL_MAGIC",
    "JOURNAL_SYNC",
    "Journal",
    "VARIATION_WINDOW",
    "windowed_variation",
    "SERIES_TABLE",
    "Series",
    "FORMAT_VERSION",
    "PlantInfo",
    "Recorder",
    "Run",
    "RunInfo",
    "SERIES",
    "ScenarioInfo",
    "software_versions",
    "write_atomically",
]
