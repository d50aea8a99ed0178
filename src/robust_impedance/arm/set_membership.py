"""Set-membership narrowing of an uncertainty box from what the arm does (docs/derivations.md D25).

The dynamics are linear in the box's coordinates θ (:class:`~robust_impedance.arm.bounds.Uncertainty`:
π(θ) = π₀ + P θ, the 10 n dynamic parameters). With the momentum p = M(q) q̇ = Y_p(q, q̇) π and
ṗ = τ - Jᵀ F + (Ṁ - C) q̇ - G = τ - Jᵀ F + Y_h(q, q̇) π (Ṁ = C + Cᵀ), a window [t_a, t_b] of
ticks with the torque held over each tick gives, with no acceleration measured,

    (Y_p(t_b) - Y_p(t_a) - ∫ Y_h dt) π  =  T Σ τ_k - ∫ Jᵀ F dt,

the integrals by the trapezoidal rule over the ticks. Each window is n slabs
|A θ - b| <= ε (A = (...) P, b the right side less (...) π₀), ε the stated bound on the
window's equation error [N m s] (the readings' and the torque's errors through the window, and
the quadrature's). The feasible set is the intersection of the slabs with the prior box; the
narrowed box is its bounding box: one linear programme per coordinate and side (scipy's HiGHS),
padded outward by the solver's tolerance. Sound by construction: when every window's error is
within ε the true θ satisfies every slab, so it never leaves the narrowed box. An empty feasible
set says the bound was wrong or the plant changed (:meth:`SetMembership.update` returns None).

Ṁ q̇ comes from the gravity-free regressor M(q) w = Y₀(q, 0, w) π differenced along q̇ (central,
a step of :data:`DERIVATIVE_STEP` s: its error, O(step²), is far below any reading's).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin
from scipy.optimize import linprog

from robust_impedance.arm.bounds import Uncertainty
from robust_impedance.errors import ConfigurationError

#: The central difference's step along q̇ for Ṁ q̇ [s].
DERIVATIVE_STEP = 1e-6

#: The outward pad of each LP bound, relative to the prior interval's width (HiGHS's tolerance).
PAD = 1e-7


class Narrowed(NamedTuple):
    """A narrowed box: its ends (k,) in the box's coordinates, and the slabs it used."""

    lo: np.ndarray
    hi: np.ndarray
    slabs: int


def bounding_box(A: np.ndarray, b: np.ndarray, eps: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> Narrowed | None:
    """The bounding box of {θ in [lo, hi] : |A θ - b| <= ε} (2k HiGHS linear programmes), padded
    outward by :data:`PAD` of the prior widths; None when the set is empty.

    Args:
        A: (r, k) slab normals; b, eps: (r,) their centres and half-widths (eps >= 0).
        lo, hi: (k,) the prior box.
    """
    k = lo.shape[0]
    if A.shape[0] == 0:
        return Narrowed(lo.copy(), hi.copy(), 0)
    rows = np.vstack([A, -A])
    rhs = np.concatenate([b + eps, -b + eps])
    bounds = list(zip(lo.tolist(), hi.tolist(), strict=True))
    new_lo, new_hi = lo.copy(), hi.copy()
    pad = PAD * np.maximum(hi - lo, 1e-12)
    for i in range(k):
        for sign in (1.0, -1.0):
            c = np.zeros(k)
            c[i] = sign
            res = linprog(c, A_ub=rows, b_ub=rhs, bounds=bounds, method="highs")
            if res.status == 2:  # infeasible: no θ of the box explains the data
                return None
            if res.status != 0:
                continue  # the solver could not say: keep the prior side (sound)
            if sign > 0:
                new_lo[i] = max(lo[i], res.x[i] - pad[i])
            else:
                new_hi[i] = min(hi[i], res.x[i] + pad[i])
    return Narrowed(new_lo, new_hi, A.shape[0])


class SetMembership:
    """The feasible set of a box's coordinates from the ticks of a run (module docstring).

    Args:
        uncertainty: The box (its coordinates θ, their prior [lo, hi], π(θ) = π₀ + P θ).
        epsilon: The bound on a window's equation error per joint [N m s] (one number or n).
        window: Ticks per window (>= 2).

    Feed every tick with :meth:`add` (the state at the tick, the torque held over the tick
    after it, the force on the environment and the contact Jacobian's transpose product); call
    :meth:`update` at a slow rate.
    """

    def __init__(self, uncertainty: Uncertainty, epsilon: float | np.ndarray, window: int = 20):
        if not isinstance(uncertainty, Uncertainty):
            raise ConfigurationError(f"uncertainty must be an Uncertainty, got {type(uncertainty).__name__}")
        n = uncertainty.n
        eps = np.broadcast_to(np.asarray(epsilon, dtype=float), (n,)).copy()
        if not np.all(np.isfinite(eps)) or np.any(eps < 0):
            raise ConfigurationError(f"epsilon must be finite numbers >= 0 [N m s], got {epsilon!r}")
        if isinstance(window, bool) or not isinstance(window, int) or window < 2:
            raise ConfigurationError(f"window must be an integer >= 2 ticks, got {window!r}")
        self.uncertainty, self.epsilon, self.window = uncertainty, eps, window
        self.n, self.k = n, len(uncertainty.names)
        self._P = uncertainty.P
        self._pi0 = uncertainty.parameters(np.zeros(self.k))
        model = uncertainty.robot.model
        self._model, self._data = model.copy(), model.createData()
        self._model0 = model.copy()
        self._model0.gravity = pin.Motion.Zero()
        self._data0 = self._model0.createData()
        self._arm = np.asarray(model.armature, dtype=float)
        self._zero = np.zeros(n)
        self._rows: list[np.ndarray] = []
        self._rhs: list[np.ndarray] = []
        self._start: tuple[np.ndarray, float] | None = None  # Y_p at the window's start, its time
        self._arm_start = np.zeros(n)  # the armature's momentum there
        self._last: tuple[float, np.ndarray, np.ndarray, np.ndarray] | None = None  # t, Y_h, τ, JᵀF
        self._integral = np.zeros((n, 10 * n))  # ∫ Y_h dt so far in the window
        self._impulse = np.zeros(n)  # T Σ τ - ∫ Jᵀ F dt so far
        self._ticks = 0
        self.lo, self.hi = uncertainty.lo.copy(), uncertainty.hi.copy()

    def _regressors(self, q: np.ndarray, v: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Y_p (n, 10n), Y_h (n, 10n) at (q, q̇), and the armature's part of p and ṗ (n,)."""
        m0, d0, h = self._model0, self._data0, DERIVATIVE_STEP
        Yp = pin.computeJointTorqueRegressor(m0, d0, q, self._zero, v).copy()
        plus = pin.computeJointTorqueRegressor(m0, d0, pin.integrate(m0, q, h * v), self._zero, v).copy()
        minus = pin.computeJointTorqueRegressor(m0, d0, pin.integrate(m0, q, -h * v), self._zero, v)
        Yh = (plus - minus) / (2 * h) - pin.computeJointTorqueRegressor(self._model, self._data, q, v, self._zero)
        return Yp, Yh, self._arm * v

    def add(self, t: float, q: np.ndarray, v: np.ndarray, tau: np.ndarray, JtF: np.ndarray | None = None) -> None:
        """One tick at t [s]: q (n,) [rad], q̇ (n,) [rad/s], the torque τ (n,) [N m] held from t
        to the next tick, Jᵀ F (n,) [N m] (None: free space).
        """
        JtF = self._zero if JtF is None else np.asarray(JtF, dtype=float)
        Yp, Yh, arm_p = self._regressors(q, v)
        if self._last is not None:
            t0, Yh0, tau0, JtF0 = self._last
            dt = t - t0
            if not dt > 0:
                raise ConfigurationError(f"add: time {t!r} [s] must be after the previous tick's ({t0!r})")
            self._integral += 0.5 * dt * (Yh0 + Yh)
            self._impulse += dt * tau0 - 0.5 * dt * (JtF0 + JtF)
        if self._start is None:
            self._start = (Yp, t)
            self._arm_start = arm_p
        self._ticks += 1
        self._last = (t, Yh, np.asarray(tau, dtype=float).copy(), JtF.copy())
        if self._ticks > self.window:
            Yp0, _ = self._start
            W = Yp - Yp0 - self._integral  # (n, 10n): the window's equation, W π = impulse - armature's Δp
            rhs = self._impulse - (arm_p - self._arm_start) - W @ self._pi0
            self._rows.append(W @ self._P)
            self._rhs.append(rhs)
            self._start, self._arm_start = (Yp, t), arm_p
            self._integral = np.zeros_like(self._integral)
            self._impulse = np.zeros(self.n)
            self._ticks = 1

    @property
    def slabs(self) -> int:
        """Slabs gathered so far (n a window)."""
        return self.n * len(self._rows)

    def residuals(self, theta: np.ndarray) -> np.ndarray:
        """|A θ - b| of every slab at θ (r,) [N m s]: within ε on each when θ explains the data."""
        if not self._rows:
            return np.zeros(0)
        return np.abs(np.vstack(self._rows) @ theta - np.concatenate(self._rhs))

    def update(self) -> Narrowed | None:
        """The narrowed box from every slab so far (None: empty, the bound or the plant was wrong);
        :attr:`lo` and :attr:`hi` follow it.
        """
        if not self._rows:
            return Narrowed(self.lo.copy(), self.hi.copy(), 0)
        A, b = np.vstack(self._rows), np.concatenate(self._rhs)
        eps = np.tile(self.epsilon, len(self._rows))
        out = bounding_box(A, b, eps, self.uncertainty.lo, self.uncertainty.hi)
        if out is not None:
            self.lo, self.hi = out.lo, out.hi
        return out


__all__ = ["DERIVATIVE_STEP", "PAD", "Narrowed", "SetMembership", "bounding_box"]
