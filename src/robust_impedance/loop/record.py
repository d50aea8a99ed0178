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
import json
import math
import os
import struct
import zipfile
import zlib
from collections.abc import Mapping, Sequence
from pathlib import Path
from types import MappingProxyType
from typing import Any, NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

from robust_impedance._checks import number, require, whole
from robust_impedance._files import JOURNAL_MAGIC, write_atomically
from robust_impedance.arm.robot import Robot
from robust_impedance.compat import deprecated, keyword_form, legacy_arguments
from robust_impedance.controllers.base import ControllerInfo, Diagnostics
from robust_impedance.errors import ConfigurationError, RunFileError, ShapeError, TimingError
from robust_impedance.loop.journal import (  # noqa: F401 (the module's names, here as before the split)
    JOURNAL_EVERY,
    JOURNAL_SYNC,
    Journal,
    _is_journal,
)
from robust_impedance.loop.run_info import (  # noqa: F401 (the module's names, here as before the split)
    _CONTROLLER_FIELDS,
    STATUSES,
    PlantInfo,
    RunInfo,
    ScenarioInfo,
    _controller_from_dict,
    _controller_to_dict,
    jsonable,
    software_versions,
)
from robust_impedance.loop.series import (  # noqa: F401 (the module's names, here as before the split)
    _FORMAT_KEY,
    _INFO_KEY,
    _SCALARS,
    _VECTORS,
    FORMAT_VERSION,
    SERIES,
    SERIES_TABLE,
    VARIATION_WINDOW,
    Series,
    _row_writer,
    windowed_variation,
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
#: How long after the first contact the held force error starts to count [s] (the landing's
#: transient left out): ``force_error_held`` is taken from then until the release.
HELD_AFTER = 0.5


def _contact_metrics(run: Run) -> dict[str, Any]:
    """A contact task's figures (docs/derivations.md D20): the first contact [s], the impact
    peak |F| on the normal within :data:`IMPACT_WINDOW` of it [N] (or half the elastic
    contact's period) beside its prediction (the
    peak on an elastic surface, the impulse Λ_n v [N s] on a rigid one, beside the measured
    impulse: the normal force past its reference over the same window), the ticks off the
    surface and the contacts regained (bounces) from the first contact to the release, the
    largest |F - F_d| on the normal from :data:`HELD_AFTER` after the first contact to the
    release (``force_error_held`` [N], the press and the slide; NaN without that window), and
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
        "off_surface_ticks": 0, "bounces": 0, "force_error_held": math.nan,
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
    held = (t >= t[first] + HELD_AFTER) & (np.arange(len(t)) < end)
    if held.any():
        out["force_error_held"] = float(np.abs(run.series["F"][held, axis] - run.series["F_d"][held, axis]).max())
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


class TickState(Protocol):
    """What :meth:`Recorder.record` reads of a tick's true state (a plant's ``TrueState``)."""

    t: float
    q: npt.ArrayLike
    v: npt.ArrayLike
    x: npt.ArrayLike | None
    position: npt.ArrayLike | None


class _State(NamedTuple):
    t: float
    q: npt.ArrayLike
    v: npt.ArrayLike
    x: npt.ArrayLike | None
    position: npt.ArrayLike | None


_RECORD_OLD = ("t", "q", "v", "tau", "F_meas", "diagnostics", "F", "x", "position", "e", "q_meas", "v_meas")


def _record_is_new(args: tuple, kwargs: dict) -> bool:
    first = args[1] if len(args) > 1 else kwargs.get("state")
    return not isinstance(first, (int, float, np.number)) and "t" not in kwargs


def _record_translate(args: tuple, kwargs: dict) -> tuple[tuple, dict]:
    given = legacy_arguments("Recorder.record", _RECORD_OLD, args[1:], kwargs)
    state = _State(*(given.pop(k, None) for k in ("t", "q", "v", "x", "position")))
    readings = None
    if given.get("q_meas") is not None or given.get("v_meas") is not None:
        readings = (given.pop("q_meas", None), given.pop("v_meas", None))
    given.pop("q_meas", None), given.pop("v_meas", None)
    head = (args[0], state, given.pop("tau"), given.pop("F_meas"), given.pop("diagnostics", None))
    return head, {**given, "readings": readings}


class Recorder:
    """Builds a :class:`Run` tick by tick, from the library's simulator or from a user's own
    loop (a real robot's driver, another physics engine).

    Args:
        robot: The arm (n joints, m task axes); used for x and the contact position when a
            tick does not give them.
        info: The run's info (default: one made from the robot alone; ``status`` is set by
            :meth:`run`).
        capacity: Ticks to preallocate (the arrays grow when it is passed).
        extra: Names of further series of one number a tick, beyond :data:`SERIES_TABLE`
            (a robot's loop: the tick's compute time, the robot's command success rate),
            written with :meth:`record_extra`; NaN for a tick that has none.

    Example:
        >>> rec = Recorder(robot, info)                               # doctest: +SKIP
        >>> tau, diag = controller.compute(t, q, v, F, diagnostics=True)  # doctest: +SKIP
        >>> rec.record(plant.state(), tau, F, diag)                   # doctest: +SKIP
        >>> run = rec.run("completed")                                # doctest: +SKIP
    """

    def __init__(self, robot: Robot, info: RunInfo | None = None, capacity: int = 1024, extra: Sequence[str] = ()):
        require(robot, Robot, "robot", "a robust_impedance Robot")
        if info is not None:
            require(info, RunInfo, "info", "a RunInfo (or None)")
        whole(capacity, "capacity", 0, unit="ticks")
        self._extra = tuple(extra)
        clash = [name for name in self._extra if not isinstance(name, str) or name in SERIES_TABLE]
        if clash or len(set(self._extra)) != len(self._extra):
            raise ConfigurationError(
                f"extra series must be new, distinct names (not {list(SERIES_TABLE)}), got {extra!r}"
            )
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
        self._extra_at = columns
        self._table = np.zeros((capacity, columns + len(self._extra)))
        self._table[:, columns:] = np.nan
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
        for name in self._extra:
            data[name] = self._table[:, col]
            col += 1
        self._data = {name: data[name] for name in (*SERIES_TABLE, *self._extra)}
        self._order = [data[name] for name in (*_VECTORS, *_SCALARS)]

    def _grow(self) -> None:
        self._allocate(2 * self._capacity, self._table)

    @keyword_form("Recorder.record(t, q, v, tau, F_meas, ...)", _record_is_new, _record_translate)
    def record(
        self,
        state: TickState,
        tau: npt.ArrayLike,
        F_meas: npt.ArrayLike,
        diagnostics: Diagnostics | None = None,
        *,
        F: npt.ArrayLike | None = None,
        e: npt.ArrayLike | None = None,
        readings: tuple[npt.ArrayLike, npt.ArrayLike] | None = None,
    ) -> None:
        """Append one tick.

        Args:
            state: The arm's true state at the tick (a plant's
                :class:`~robust_impedance.loop.plants.TrueState`: t [s], q (n,) [rad], v (n,)
                [rad/s], x (m,) and position (3,) [m], world axes; x or position None: from the
                robot's kinematics at q).
            tau: The torque sent to the arm at t (n,) [N m].
            F_meas: The force reading the controller got (m,) [N].
            diagnostics: The controller's record of the tick (None: NaN quantities).
            F: The true force on the environment (m,) [N] (default: the reading).
            e: The true task error (m,) [m, rad] (default: the controller's, ``diagnostics.e``,
                which is the true one when it read the true q).
            readings: (q, v), the joint readings the controller got (default: the true ones).

        The 0.1 form ``record(t, q, v, tau, F_meas, diagnostics, F=, x=, position=, e=,
        q_meas=, v_meas=)`` still works, deprecated until 0.3.
        """
        self._append(state.t, state, tau, F_meas, diagnostics, F, e, readings)

    def _append(self, t, state, tau, F_meas, diagnostics, F, e, readings) -> None:
        """:meth:`record` at time ``t`` (the loop's own call: the state's t may differ from the
        clock's by rounding, and the record keeps the clock's).
        """
        q, v, x, position = state.q, state.v, state.x, state.position
        q_meas, v_meas = (None, None) if readings is None else readings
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

    def record_extra(self, values: Sequence[float]) -> None:
        """The last recorded tick's extra series (one number each, in the ``extra`` order
        given to the recorder).
        """
        if self._count == 0 or len(values) != len(self._extra):
            raise ConfigurationError(
                f"record_extra: {len(self._extra)} values after a recorded tick, got {len(values)} "
                f"at tick {self._count}"
            )
        self._table[self._count - 1, self._extra_at :] = values

    def journal_to(self, path: str | os.PathLike) -> Journal:
        """Write the record as it goes into ``path`` (:class:`Journal`), from now on: each
        :meth:`flush` appends the ticks recorded since the last.
        """
        columns = [(name, self._shapes[name][0]) for name in _VECTORS] + [
            (name, 1) for name in (*_SCALARS, *self._extra)
        ]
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
