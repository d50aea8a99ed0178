"""The series a run records: each one's meaning, unit and width (:data:`SERIES_TABLE`), and the
compiled row writer the recorder fills its table with.
"""

from __future__ import annotations

import functools
import math
from typing import Any, NamedTuple

import numpy as np

from robust_impedance.loop import kernel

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
