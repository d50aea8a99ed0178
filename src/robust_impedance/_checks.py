"""Small input-checking helpers shared by the modules (not part of the public API)."""

from __future__ import annotations

import math
import os
import sys
import warnings
from typing import Any

import numpy as np

from robust_impedance.errors import ConfigurationError, NonFiniteError, RobustImpedanceWarning, ShapeError


def as_vector(value, n: int, name: str) -> np.ndarray:
    """Return ``value`` as a finite float array of shape ``(n,)``.

    Raises:
        ShapeError: wrong shape.
        NonFiniteError: NaN or infinity in it.
    """
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (n,):
        arr = value  # the hot path of a control loop: no conversion
    else:
        if np.iscomplexobj(value):  # numpy would drop the imaginary part, with only a warning
            raise ConfigurationError(f"{name} must be real numbers ({n} of them), got complex values {value!r:.80}")
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError):
            raise ConfigurationError(f"{name} must be {n} numbers, got {value!r:.80}") from None
        if arr.ndim == 0 and n == 1:
            arr = arr.reshape(1)
        if arr.shape != (n,):
            raise ShapeError(name, (n,), arr.shape)
    # one dot product is finite iff every entry is (barring overflow, which the exact test catches)
    if not math.isfinite(np.vdot(arr, arr)) and not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} must be finite, got {arr}")
    return arr


def as_matrix(value: Any, shape: tuple[int, int], name: str) -> np.ndarray:
    """Return ``value`` as a finite float array of ``shape``; a scalar or a vector of
    length ``shape[0]`` for a square shape means a (diagonal) matrix.
    """
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ShapeError(name, shape, ()) from None
    if shape[0] == shape[1]:
        if arr.ndim == 0:
            arr = arr * np.eye(shape[0])
        elif arr.ndim == 1 and arr.shape[0] == shape[0]:
            arr = np.diag(arr)
    if arr.shape != tuple(shape):
        raise ShapeError(name, shape, arr.shape)
    if not np.all(np.isfinite(arr)):
        raise NonFiniteError(f"{name} must be finite, got {arr}")
    return arr


def require(value: Any, kind: type | tuple[type, ...], name: str, what: str) -> None:
    """Raise :class:`ConfigurationError` unless ``value`` is a ``kind`` (``what`` says which)."""
    if not isinstance(value, kind):
        raise ConfigurationError(f"{name} must be {what}, got {type(value).__name__} {value!r:.80}")


def whole(value: Any, name: str, least: int = 0, most: int | None = None, unit: str = "") -> int:
    """``value`` as an int in [least, most], else :class:`ConfigurationError` naming it (a bool,
    a float or a string is not a whole number here).
    """
    ok = isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))
    if not ok or value < least or (most is not None and value > most):
        span = f">= {least}" if most is None else f"from {least} to {most}"
        units = f" [{unit}]" if unit else ""
        raise ConfigurationError(f"{name} must be a whole number {span}{units}, got {value!r}")
    return int(value)


def number(value: Any, name: str, unit: str = "", positive: bool = False, nonneg: bool = False) -> float:
    """``value`` as a finite float (> 0 with ``positive``, >= 0 with ``nonneg``), else
    :class:`ConfigurationError` naming it and the unit.
    """
    ok = isinstance(value, (int, float, np.integer, np.floating)) and not isinstance(value, (bool, np.bool_))
    ok = ok and math.isfinite(value) and (not positive or value > 0) and (not nonneg or value >= 0)
    if not ok:
        what = "> 0" if positive else ">= 0" if nonneg else ""
        units = f" [{unit}]" if unit else ""
        raise ConfigurationError(f"{name} must be a finite number{' ' + what if what else ''}{units}, got {value!r}")
    return float(value)


def flag(value: Any, name: str) -> bool:
    """``value`` if it is a bool, else :class:`ConfigurationError` naming it."""
    if not isinstance(value, (bool, np.bool_)):
        raise ConfigurationError(f"{name} must be True or False, got {value!r}")
    return bool(value)


def callable_or_none(value: Any, name: str, how: str) -> None:
    """:class:`ConfigurationError` unless ``value`` is None or callable (``how``: its call)."""
    if value is not None and not callable(value):
        raise ConfigurationError(f"{name} must be callable as {how} (or None), got {value!r:.80}")


#: The package's folder: a warning points at the first frame outside it (the user's line).
_PACKAGE_DIR = os.path.dirname(os.path.abspath(__file__)) + os.sep


def warn(message: str | Warning, category: type[Warning] = RobustImpedanceWarning) -> None:
    """Warn, pointing at the user's line: the first caller outside the package (a test, a
    script, the CLI's caller), however deep in the library the warning is raised.
    """
    frame = sys._getframe(1)
    level = 2
    while frame.f_back is not None and frame.f_code.co_filename.startswith(_PACKAGE_DIR):
        frame = frame.f_back
        level += 1
    warnings.warn(message, category, stacklevel=level)
