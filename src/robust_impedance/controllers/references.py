"""Reference trajectories x_d(t) and F_d(t): value, first and second time derivatives.

A trajectory is any object with ``evaluate(t) -> (p, pd, pdd)``, each of shape (m,), in the
units of what it describes ([m] or [rad] for motion, [N] for force) and their rates per [s].

The shipped trajectories are affine in scalar time laws: p(t) = c₀ + Σ_i φ_i(t) c_i (a
minimum-jerk move is start + φ(t) (goal - start); stacking, scaling and offsetting keep the
form). They say so through ``affine() -> (c₀, [(law, c_i), ...])``, and
:class:`ReferenceTable` evaluates a whole desired impedance's x_d, ẋ_d, ẍ_d and F_d with one
matrix-vector product per tick (the controller's hot path). Other trajectories are evaluated
through ``evaluate``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any, Protocol, runtime_checkable

import numpy as np
import numpy.typing as npt

from robust_impedance.controllers import kernel
from robust_impedance.errors import ConfigurationError, ShapeError


@runtime_checkable
class Trajectory(Protocol):
    """A reference trajectory: its dimension and (value, rate, acceleration) at t [s]."""

    dim: int

    def evaluate(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Value, rate and second rate at time t [s], each of shape (dim,)."""


@runtime_checkable
class Affine(Protocol):
    """A trajectory affine in scalar time laws (the module docstring): ``affine()`` gives
    (c₀, [(law, c_i), ...]), or None when it is not (a wrapper of one that is not).
    """

    def affine(self) -> tuple[np.ndarray, list] | None:
        """The affine form, or None."""


@runtime_checkable
class Savable(Protocol):
    """A trajectory that describes itself for the run record (JSON-ready)."""

    def to_dict(self) -> dict:
        """A JSON-ready description."""


def describe(traj: Trajectory) -> dict[str, Any]:
    """What the run record keeps of a trajectory: its ``to_dict()`` (:class:`Savable`), or,
    for one that has none, its class and that it is not saved (the record cannot rebuild it).
    """
    if isinstance(traj, Savable):
        return traj.to_dict()
    kind = type(traj)
    return {"type": "unsaved", "class": f"{kind.__module__}.{kind.__qualname__}", "dim": int(traj.dim),
            "why": "the trajectory has no to_dict(): the record keeps its class, not its values"}  # fmt: skip


class MinimumJerkLaw:
    """The scalar minimum-jerk law φ(t) = 10 u³ - 15 u⁴ + 6 u⁵, u = (t - t0)/T clamped to
    [0, 1], with φ' and φ'' [1/s, 1/s²].
    """

    __slots__ = ("t0", "duration")

    def __init__(self, t0: float, duration: float):
        self.t0, self.duration = float(t0), float(duration)

    def __call__(self, t: float) -> tuple[float, float, float]:
        """(value, rate, acceleration) at time t [s]."""
        T = self.duration
        u = (t - self.t0) / T
        if u <= 0.0:
            return 0.0, 0.0, 0.0
        if u >= 1.0:
            return 1.0, 0.0, 0.0
        return (
            u * u * u * (10.0 - 15.0 * u + 6.0 * u * u),
            30.0 * u * u * (1.0 - u) ** 2 / T,
            60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (T * T),
        )


def affine_form(traj: Trajectory) -> tuple[np.ndarray, list] | None:
    """``traj.affine()`` if the trajectory has one (:class:`Affine`), else None."""
    return traj.affine() if isinstance(traj, Affine) else None


class ReferenceTable:
    """x_d, ẋ_d, ẍ_d (motion) and F_d (force) at time t from one matrix-vector product, when
    both trajectories are affine in scalar laws (see the module docstring); otherwise through
    their ``evaluate``.

    Args:
        motion, force: Trajectories of the same dimension m.
    """

    def __init__(self, motion: Trajectory, force: Trajectory):
        self.motion, self.force = motion, force
        m = motion.dim
        self._m = m
        am, af = affine_form(motion), affine_form(force)
        self.affine = am is not None and af is not None
        if am is None or af is None:
            return
        laws: list = []
        for _, terms in (am, af):
            for law, _ in terms:
                if not any(law is other for other in laws):
                    laws.append(law)
        self._laws = laws
        k = len(laws)
        # rows: x_d, ẋ_d, ẍ_d, F_d; columns: 1, φ (k), φ' (k), φ'' (k)
        table = np.zeros((4 * m, 1 + 3 * k))
        table[:m, 0], table[3 * m :, 0] = am[0], af[0]
        for rows, terms, derivatives in ((0, am[1], 3), (3, af[1], 1)):
            for law, coeff in terms:
                i = next(j for j, other in enumerate(laws) if other is law)
                for d in range(derivatives):
                    table[(rows + d) * m : (rows + d + 1) * m, 1 + d * k + i] += coeff
        self._table = table
        self._phi = np.zeros(1 + 3 * k)
        self._phi[0] = 1.0
        self._m, self._k = m, k
        #: The minimum-jerk laws as (t0, T) rows, when every law is one: then one compiled call
        #: evaluates the block (:func:`~robust_impedance.controllers.kernel.minimum_jerk_block`).
        self._jerk = (
            np.array([(law.t0, law.duration) for law in laws], dtype=float).reshape(k, 2)
            if all(type(law) is MinimumJerkLaw for law in laws)
            else None
        )

    def _split(self, out: np.ndarray):
        m = self._m
        return out[:m], out[m : 2 * m], out[2 * m : 3 * m], out[3 * m :]

    def block(self, t: float) -> np.ndarray:
        """[x_d, ẋ_d, ẍ_d, F_d] at time t [s] as one fresh array (4m,)."""
        if not self.affine:
            x, xd, xdd = self.motion.evaluate(t)
            return np.concatenate((x, xd, xdd, self.force.evaluate(t)[0]))
        if self._k == 0:
            return self._table[:, 0].copy()
        if self._jerk is not None:
            return kernel.minimum_jerk_block(self._table, self._jerk, float(t))
        phi, k = self._phi, self._k  # laws of another kind: each evaluated in Python
        for i, law in enumerate(self._laws):
            phi[1 + i], phi[1 + k + i], phi[1 + 2 * k + i] = law(t)
        return self._table.dot(phi)

    def __call__(self, t: float):
        """(x_d, ẋ_d, ẍ_d, F_d) at time t [s], each (m,) (views of :meth:`block`)."""
        return self._split(self.block(t))

    def peak(self, times: npt.ArrayLike, rows: Sequence[int]) -> float:
        """The largest |entry| of the given ``rows`` of :meth:`block` (indices into its 4m)
        over ``times`` [s]; 0 with no times or rows. One compiled call when every law is a
        minimum-jerk one (:func:`~robust_impedance.controllers.kernel.minimum_jerk_peak`).
        """
        times = np.asarray(times, dtype=float).ravel()
        idx = np.asarray(rows, dtype=np.int64).ravel()
        if not times.size or not idx.size:
            return 0.0
        if self.affine and self._k and self._jerk is not None:
            return float(kernel.minimum_jerk_peak(self._table, self._jerk, times, idx))
        if self.affine and not self._k:
            times = times[:1]  # constant references: one block says it
        peak = 0.0
        for t in times:
            for a in np.abs(self.block(float(t))[idx]):
                if a > peak:
                    peak = float(a)
        return peak


class Constant:
    """A constant reference, shape (m,)."""

    def __init__(self, value: npt.ArrayLike):
        try:
            self.value = np.atleast_1d(np.asarray(value, dtype=float)).copy()
        except (TypeError, ValueError):
            raise ConfigurationError(f"constant reference must be numbers, got {value!r}") from None
        if not np.all(np.isfinite(self.value)):
            raise ConfigurationError(f"constant reference must be finite, got {self.value}")
        self.dim = self.value.size
        self._zero = np.zeros(self.dim)

    def evaluate(self, t: float):
        """(value, rate, acceleration) at time t [s], each (dim,)."""
        return self.value, self._zero, self._zero

    def affine(self):
        """The affine form (see :class:`ReferenceTable`), or None."""
        return self.value.copy(), []

    def to_dict(self) -> dict:
        """A JSON-ready description."""
        return {"type": "constant", "value": self.value.tolist()}


class MinimumJerk:
    """Minimum-jerk motion from ``start`` to ``goal`` over ``duration`` [s] starting at
    ``t0`` [s], then holding the goal: p = start + (goal - start)(10 u^3 - 15 u^4 + 6 u^5),
    u = (t - t0) / duration (zero velocity and acceleration at both ends).
    """

    def __init__(self, start: npt.ArrayLike, goal: npt.ArrayLike, duration: float, t0: float = 0.0):
        self.start = np.atleast_1d(np.asarray(start, dtype=float)).copy()
        self.goal = np.atleast_1d(np.asarray(goal, dtype=float)).copy()
        if self.start.shape != self.goal.shape:
            raise ShapeError("goal", self.start.shape, self.goal.shape)
        if not (np.all(np.isfinite(self.start)) and np.all(np.isfinite(self.goal))):
            raise ConfigurationError(f"minimum-jerk start and goal must be finite, got {self.start}, {self.goal}")
        if not (np.isfinite(duration) and duration > 0):
            raise ConfigurationError(f"minimum-jerk duration must be > 0 s, got {duration}")
        if not np.isfinite(t0):
            raise ConfigurationError(f"minimum-jerk start time must be finite, got {t0}")
        self.duration = float(duration)
        self.t0 = float(t0)
        self.dim = self.start.size
        self._delta = self.goal - self.start
        self.law = MinimumJerkLaw(self.t0, self.duration)

    def evaluate(self, t: float):
        """(value, rate, acceleration) at time t [s], each (dim,)."""
        s, sd, sdd = self.law(t)
        d = self._delta
        return self.start + s * d, sd * d, sdd * d

    def affine(self):
        """The affine form (see :class:`ReferenceTable`), or None."""
        return self.start.copy(), [(self.law, self._delta.copy())]

    def to_dict(self) -> dict:
        """A JSON-ready description."""
        return {
            "type": "minimum_jerk",
            "start": self.start.tolist(),
            "goal": self.goal.tolist(),
            "duration": self.duration,
            "t0": self.t0,
        }


class Stack:
    """Components taken from several trajectories: ``Stack([(traj, [rows...]), ...], dim)``
    puts each trajectory's components into the given rows of an m-vector.
    """

    def __init__(self, parts: Sequence[tuple[Trajectory, npt.ArrayLike]], dim: int):
        self.parts = [(traj, np.asarray(rows, dtype=int)) for traj, rows in parts]
        self.dim = int(dim)
        covered = np.concatenate([rows for _, rows in self.parts]) if self.parts else np.zeros(0, int)
        if sorted(covered.tolist()) != list(range(self.dim)):
            raise ConfigurationError(f"stacked reference rows {covered.tolist()} must cover 0..{self.dim - 1} once")
        for traj, rows in self.parts:
            if traj.dim != rows.size:
                raise ShapeError("stacked reference part", (rows.size,), (traj.dim,))

    def evaluate(self, t: float):
        """(value, rate, acceleration) at time t [s], each (dim,)."""
        p, pd, pdd = np.empty(self.dim), np.empty(self.dim), np.empty(self.dim)
        for traj, rows in self.parts:
            a, b, c = traj.evaluate(t)
            p[rows], pd[rows], pdd[rows] = a, b, c
        return p, pd, pdd

    def affine(self):
        """The affine form (see :class:`ReferenceTable`), or None."""
        offset, terms = np.zeros(self.dim), []
        for traj, rows in self.parts:
            form = affine_form(traj)
            if form is None:
                return None
            offset[rows] = form[0]
            for law, coeff in form[1]:
                full = np.zeros(self.dim)
                full[rows] = coeff
                terms.append((law, full))
        return offset, terms

    def to_dict(self) -> dict:
        """A JSON-ready description."""
        return {
            "type": "stack",
            "dim": self.dim,
            "parts": [{"rows": rows.tolist(), **describe(traj)} for traj, rows in self.parts],
        }


class Scaled:
    """A trajectory's components scaled element-wise: ``gain * traj`` (e.g. x_fd = F_fd / k_e)."""

    def __init__(self, traj: Trajectory, gain: npt.ArrayLike):
        self.traj = traj
        self.gain = np.broadcast_to(np.asarray(gain, dtype=float), (traj.dim,)).copy()
        self.dim = traj.dim

    def evaluate(self, t: float):
        """(value, rate, acceleration) at time t [s], each (dim,)."""
        p, pd, pdd = self.traj.evaluate(t)
        return self.gain * p, self.gain * pd, self.gain * pdd

    def affine(self):
        """The affine form (see :class:`ReferenceTable`), or None."""
        form = affine_form(self.traj)
        if form is None:
            return None
        return self.gain * form[0], [(law, self.gain * c) for law, c in form[1]]

    def to_dict(self) -> dict:
        """A JSON-ready description."""
        return {"type": "scaled", "gain": self.gain.tolist(), "of": describe(self.traj)}


class Offset:
    """A trajectory plus a constant offset (e.g. a wall position added to x_fd)."""

    def __init__(self, traj: Trajectory, offset: npt.ArrayLike):
        self.traj = traj
        self.offset = np.broadcast_to(np.asarray(offset, dtype=float), (traj.dim,)).copy()
        self.dim = traj.dim

    def evaluate(self, t: float):
        """(value, rate, acceleration) at time t [s], each (dim,)."""
        p, pd, pdd = self.traj.evaluate(t)
        return p + self.offset, pd, pdd

    def affine(self):
        """The affine form (see :class:`ReferenceTable`), or None."""
        form = affine_form(self.traj)
        if form is None:
            return None
        return form[0] + self.offset, form[1]

    def to_dict(self) -> dict:
        """A JSON-ready description."""
        return {"type": "offset", "offset": self.offset.tolist(), "of": describe(self.traj)}


__all__ = [
    "Affine",
    "Constant",
    "MinimumJerk",
    "MinimumJerkLaw",
    "Offset",
    "ReferenceTable",
    "Scaled",
    "Savable",
    "Stack",
    "Trajectory",
    "affine_form",
    "describe",
]
