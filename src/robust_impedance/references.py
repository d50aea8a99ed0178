"""Reference trajectories x_d(t) and F_d(t): value, first and second time derivatives.

A trajectory is any object with ``evaluate(t) -> (p, pd, pdd)``, each of shape (m,), in the
units of what it describes ([m] or [rad] for motion, [N] for force) and their rates per [s].
"""

from __future__ import annotations

from typing import Protocol, Sequence

import numpy as np

from .errors import ConfigurationError, ShapeError


class Trajectory(Protocol):
    dim: int

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Value, rate and second rate at time t [s], each of shape (dim,)."""


class Constant:
    """A constant reference, shape (m,)."""

    def __init__(self, value: Sequence[float]):
        self.value = np.atleast_1d(np.asarray(value, dtype=float)).copy()
        if not np.all(np.isfinite(self.value)):
            raise ConfigurationError(f"constant reference must be finite, got {self.value}")
        self.dim = self.value.size
        self._zero = np.zeros(self.dim)

    def evaluate(self, t: float):
        return self.value, self._zero, self._zero

    def to_dict(self) -> dict:
        return {"type": "constant", "value": self.value.tolist()}


class MinimumJerk:
    """Minimum-jerk motion from ``start`` to ``goal`` over ``duration`` [s] starting at
    ``t0`` [s], then holding the goal: p = start + (goal - start)(10 u^3 - 15 u^4 + 6 u^5),
    u = (t - t0) / duration (zero velocity and acceleration at both ends)."""

    def __init__(self, start: Sequence[float], goal: Sequence[float], duration: float, t0: float = 0.0):
        self.start = np.atleast_1d(np.asarray(start, dtype=float)).copy()
        self.goal = np.atleast_1d(np.asarray(goal, dtype=float)).copy()
        if self.start.shape != self.goal.shape:
            raise ShapeError("goal", self.start.shape, self.goal.shape)
        if not (np.isfinite(duration) and duration > 0):
            raise ConfigurationError(f"minimum-jerk duration must be > 0 s, got {duration}")
        self.duration = float(duration)
        self.t0 = float(t0)
        self.dim = self.start.size
        self._delta = self.goal - self.start

    def evaluate(self, t: float):
        u = (t - self.t0) / self.duration
        if u <= 0.0:
            return self.start, np.zeros(self.dim), np.zeros(self.dim)
        if u >= 1.0:
            return self.goal, np.zeros(self.dim), np.zeros(self.dim)
        T = self.duration
        s = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
        sd = 30.0 * u * u * (1.0 - u) ** 2 / T
        sdd = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (T * T)
        d = self._delta
        return self.start + s * d, sd * d, sdd * d

    def to_dict(self) -> dict:
        return {"type": "minimum_jerk", "start": self.start.tolist(), "goal": self.goal.tolist(),
                "duration": self.duration, "t0": self.t0}


class Stack:
    """Components taken from several trajectories: ``Stack([(traj, [rows...]), ...], dim)``
    puts each trajectory's components into the given rows of an m-vector."""

    def __init__(self, parts: Sequence[tuple[Trajectory, Sequence[int]]], dim: int):
        self.parts = [(traj, np.asarray(rows, dtype=int)) for traj, rows in parts]
        self.dim = int(dim)
        covered = np.concatenate([rows for _, rows in self.parts]) if self.parts else np.zeros(0, int)
        if sorted(covered.tolist()) != list(range(self.dim)):
            raise ConfigurationError(f"stacked reference rows {covered.tolist()} must cover 0..{self.dim - 1} once")
        for traj, rows in self.parts:
            if traj.dim != rows.size:
                raise ShapeError("stacked reference part", (rows.size,), (traj.dim,))

    def evaluate(self, t: float):
        p, pd, pdd = np.empty(self.dim), np.empty(self.dim), np.empty(self.dim)
        for traj, rows in self.parts:
            a, b, c = traj.evaluate(t)
            p[rows], pd[rows], pdd[rows] = a, b, c
        return p, pd, pdd

    def to_dict(self) -> dict:
        return {"type": "stack", "dim": self.dim,
                "parts": [{"rows": rows.tolist(), **getattr(traj, "to_dict", lambda: {})()} for traj, rows in self.parts]}


class Scaled:
    """A trajectory's components scaled element-wise: ``gain * traj`` (e.g. x_fd = F_fd / k_e)."""

    def __init__(self, traj: Trajectory, gain: Sequence[float]):
        self.traj = traj
        self.gain = np.broadcast_to(np.asarray(gain, dtype=float), (traj.dim,)).copy()
        self.dim = traj.dim

    def evaluate(self, t: float):
        p, pd, pdd = self.traj.evaluate(t)
        return self.gain * p, self.gain * pd, self.gain * pdd

    def to_dict(self) -> dict:
        return {"type": "scaled", "gain": self.gain.tolist(), "of": getattr(self.traj, "to_dict", lambda: {})()}


class Offset:
    """A trajectory plus a constant offset (e.g. a wall position added to x_fd)."""

    def __init__(self, traj: Trajectory, offset: Sequence[float]):
        self.traj = traj
        self.offset = np.broadcast_to(np.asarray(offset, dtype=float), (traj.dim,)).copy()
        self.dim = traj.dim

    def evaluate(self, t: float):
        p, pd, pdd = self.traj.evaluate(t)
        return p + self.offset, pd, pdd

    def to_dict(self) -> dict:
        return {"type": "offset", "offset": self.offset.tolist(), "of": getattr(self.traj, "to_dict", lambda: {})()}


__all__ = ["Constant", "MinimumJerk", "Offset", "Scaled", "Stack", "Trajectory"]
