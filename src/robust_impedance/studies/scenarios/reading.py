"""A scenario's values as the builder reads them: required keys, per-axis numbers, paths
relative to the file, the reading ages and the faults, the envelope and the disturbance it states.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from robust_impedance.errors import ConfigurationError
from robust_impedance.loop.faults import Faults
from robust_impedance.loop.simulation import Envelope
from robust_impedance.studies.scenarios.schema import Scenario


def _required(scn: Scenario, section: str, key: str, why: str) -> Any:
    value = scn.get(section, key)
    if value is None:
        raise scn.error(f"[{section}] {key}", f"is required {why}")
    return value


def _floats(scn: Scenario, section: str, key: str, size: int | None, default: Any = ...) -> np.ndarray:
    value = scn.get(section, key, default)
    if value is None:
        raise scn.error(f"[{section}] {key}", "is required")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise scn.error(f"[{section}] {key}", f"must be numbers, got {value!r}") from None
    if size is not None:
        if arr.ndim == 0:
            arr = np.full(size, float(arr))
        if arr.shape != (size,):
            raise scn.error(f"[{section}] {key}", f"must have {size} entries, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise scn.error(f"[{section}] {key}", f"must be finite, got {value!r}")
    return arr


def _path(scn: Scenario, value: str) -> str:
    """A path given in a scenario, resolved against the scenario's folder."""
    p = Path(value).expanduser()
    return str(p if p.is_absolute() else scn.folder / p)


def _given_or(value: Any, default: int) -> int:
    return default if value is None else int(value)


def reading_ages(scn: Scenario) -> tuple[int, int]:
    """How old the scenario's readings are [ticks], from its ``[faults]``: the force reading's,
    1 (on a constraint the sensor reads the force under the previous torque, D11) plus its
    delay (``force_delay``, else ``sensing_delay``); the joint readings', ``sensing_delay``.
    What the design allows for by default, and what the check checks.
    """
    sensing, late = int(scn.get("faults", "sensing_delay")), scn.get("faults", "force_delay")
    return 1 + (sensing if late is None else int(late)), sensing


def _disturbance(scn: Scenario, n: int):
    d = scn.get("simulation", "disturbance")
    if d is None:
        return None
    if not isinstance(d, dict):
        raise scn.error("[simulation] disturbance", "must be a table {amplitude, frequency, offset}")
    try:
        amp = np.broadcast_to(np.asarray(d.get("amplitude", 0.0), float), (n,)).copy()
        off = np.broadcast_to(np.asarray(d.get("offset", 0.0), float), (n,)).copy()
    except (TypeError, ValueError):
        raise scn.error(
            "[simulation] disturbance", f"amplitude and offset must be one number or {n} (one per joint) [N m]"
        ) from None
    w = 2 * np.pi * float(d.get("frequency", 1.0))
    return lambda t: off + amp * np.sin(w * t)


def _faults(scn: Scenario) -> Faults | None:
    """The ``[faults]`` section (None when absent); ``[simulation] sensor_noise``,
    ``sensor_bias`` and ``seed`` are its legacy aliases (folded in by :func:`simulate`).
    """
    section = scn.section("faults")
    if not section:
        return None
    try:
        return Faults.from_mapping(section)
    except ConfigurationError as exc:
        raise scn.error("[faults]", str(exc)) from None


def _envelope(scn: Scenario) -> Envelope | None:
    """The ``[envelope]`` section (None when absent: the defaults)."""
    section = scn.section("envelope")
    if not section:
        return None
    try:
        return Envelope(**section)
    except ConfigurationError as exc:
        raise scn.error("[envelope]", str(exc)) from None


def settle_for(settle_time: float | None, duration: float) -> float | None:
    """The metrics' settling time [s] for a run of ``duration`` [s]: the scenario's, or half the
    run when a shortened run would end before it (its "settled" window would be empty).
    """
    if settle_time is not None and settle_time >= duration:
        return 0.5 * float(duration)
    return settle_time
