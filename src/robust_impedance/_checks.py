"""Small input-checking helpers shared by the modules (not part of the public API)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from robust_impedance.errors import ConfigurationError, NonFiniteError, ShapeError


def as_vector(value, n: int, name: str) -> np.ndarray:
    """Return ``value`` as a finite float array of shape ``(n,)``.

    Raises:
        ShapeError: wrong shape.
        NonFiniteError: NaN or infinity in it.
    """
    if type(value) is np.ndarray and value.dtype == np.float64 and value.shape == (n,):
        arr = value  # the hot path of a control loop: no conversion
    else:
        try:
            arr = np.asarray(value, dtype=float)
        except (TypeError, ValueError) as exc:
            raise ShapeError(name, (n,), ()) from exc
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
