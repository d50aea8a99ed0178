"""The actuator limits, one stage (docs/derivations.md D16): the URDF's effort limits read
once (:func:`urdf_effort`), a controller's torque and torque-rate limits parsed once
(:func:`effort_limit`, :func:`rate_limit`), and the saturation itself (:func:`limited_torque`),
which the controller applies last and the faulted arm's own saturation
(:class:`~robust_impedance.loop.faults.Actuation`) applies again.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from robust_impedance._checks import as_vector, warn
from robust_impedance.arm.robot import Robot
from robust_impedance.errors import ConfigurationError, RobustImpedanceWarning


def urdf_effort(robot: Robot) -> np.ndarray:
    """The URDF's effort limit per joint (n,) [N m], inf where a joint has none (0, missing or
    infinite: Pinocchio's model keeps what the URDF says).
    """
    effort = np.asarray(robot.model.effortLimit, dtype=float).copy()
    effort[~(np.isfinite(effort) & (effort > 0))] = np.inf
    return effort


def effort_limit(robot: Robot, spec: str | npt.ArrayLike | None) -> np.ndarray | None:
    """The per-joint torque limit [N m] of ``spec``: ``"urdf"`` (the effort limits; a joint
    without one is not limited, with a warning), ``"none"`` or None (no limit), or n numbers.

    Raises:
        ConfigurationError: another string, or a limit that is not > 0.
    """
    if spec is None or (isinstance(spec, str) and spec == "none"):
        return None
    if isinstance(spec, str):
        if spec != "urdf":
            raise ConfigurationError(
                f"torque_limit must be 'urdf', 'none', None or {robot.n} numbers [N m], got {spec!r}"
            )
        effort = urdf_effort(robot)
        bad = np.isinf(effort)
        if bad.any():
            names = [robot.joint_names[i] for i in np.flatnonzero(bad)]
            warn(
                f"joints {names} have no effort limit in the URDF (0, missing or infinite): "
                f"their torque is not limited",
                RobustImpedanceWarning,
            )
        return None if np.all(bad) else effort
    lim = as_vector(spec, robot.n, "torque_limit")
    if np.any(lim <= 0):
        raise ConfigurationError(f"torque_limit must be > 0 [N m] per joint, got {lim.tolist()}")
    return lim.copy()


def rate_limit(robot: Robot, spec: Any) -> np.ndarray | None:
    """The per-joint torque-rate limit [N m/s] of ``spec`` (one number or n; None: off;
    Franka's is 1000 N m/s).

    Raises:
        ConfigurationError: a limit that is not a finite number > 0.
    """
    if spec is None:
        return None
    try:
        arr = np.broadcast_to(np.asarray(spec, dtype=float), (robot.n,)).copy()
    except (TypeError, ValueError):
        arr = np.array([np.nan])
    if not np.all(np.isfinite(arr)) or np.any(arr <= 0):
        raise ConfigurationError(f"torque_rate_limit must be > 0 [N m/s] (one number or {robot.n}), got {spec!r}")
    return arr


def limited_torque(
    tau: np.ndarray,
    limit: np.ndarray | None,
    rate: np.ndarray | None = None,
    previous: np.ndarray | None = None,
    interval: float = float("nan"),
) -> np.ndarray:
    """τ within |τ| <= ``limit`` [N m] and, with a ``rate`` [N m/s] and the ``previous`` applied
    torque, within |τ - previous| <= rate × ``interval`` [s] (no rate step at a first tick, NaN
    interval). Returns ``tau`` itself, not a copy, when nothing is limited (the common case
    costs one comparison), so ``result is tau`` says whether a limit acted.
    """
    out = tau
    if limit is not None and (abs(tau) > limit).any():
        out = np.minimum(np.maximum(tau, -limit), limit)
    if rate is not None and previous is not None and interval == interval:
        step = rate * interval
        if (abs(out - previous) > step).any():
            out = np.minimum(np.maximum(out, previous - step), previous + step)
    return out


__all__ = ["effort_limit", "limited_torque", "rate_limit", "urdf_effort"]
