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


#: The factor on the error model's ε (:class:`ReadingErrors`): the terms it bounds to first order
#: only (q's error through M(q) and G(q)) and the quadrature's, which it leaves out.
ERROR_MARGIN = 1.25

#: The smallest ε [N m s] the error model gives: the quadrature's and the central difference's
#: error on exact readings (7.6e-7 N m s measured on the paper's arm, D25).
EPSILON_FLOOR = 1e-5


class ReadingErrors(NamedTuple):
    """Bounds on what the estimator reads, from which each window's ε follows (D25's error model).

    Attributes:
        position: On each q [rad].
        velocity: On each q̇ [rad/s].
        force: On the force reading, one number or one per task axis (m,) [N, N m].
        torque: On each joint's torque, the one applied against the one the estimator is told [N m].
    """

    position: float = 0.0
    velocity: float = 0.0
    force: float | tuple[float, ...] = 0.0
    torque: float = 0.0

    def checked(self) -> ReadingErrors:
        """These errors, or ConfigurationError naming the one that is not a finite number >= 0."""
        for name in ("position", "velocity", "torque"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and not isinstance(value, bool) and 0 <= value < np.inf):
                raise ConfigurationError(f"reading errors: {name} must be a finite number >= 0, got {value!r}")
        force = np.atleast_1d(np.asarray(self.force, dtype=float))
        if force.ndim != 1 or not np.all(np.isfinite(force)) or np.any(force < 0):
            raise ConfigurationError(f"reading errors: force must be numbers >= 0 [N, N m], got {self.force!r}")
        return self


class Narrowed(NamedTuple):
    """A narrowed box: its ends (k,) in the box's coordinates, and the slabs it used."""

    lo: np.ndarray
    hi: np.ndarray
    slabs: int


#: The largest slab violation [in the scaled problem: the box's widths 1, each slab's row of
#: largest entry 1] the feasibility LP calls solver rounding, not an empty set (HiGHS's own
#: feasibility tolerance is 1e-7).
EMPTY_TOLERANCE = 1e-6


def bounding_box(A: np.ndarray, b: np.ndarray, eps: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> Narrowed | None:
    """The bounding box of {θ in [lo, hi] : |A θ - b| <= ε} (2k + 1 HiGHS linear programmes),
    padded outward by :data:`PAD` of the prior widths; None when the set is empty.

    The programmes are scaled (θ = lo + w x with x in [0, 1], each slab divided by its row's
    largest entry: the coordinates and the slabs differ in scale by orders of magnitude, a
    precaution for the solver's tolerances). One programme first finds the least
    violation t of all slabs (min t: |A θ - b| <= ε + t); past :data:`EMPTY_TOLERANCE` the set
    is empty, else the bounds are taken with every slab widened by t (a wider set: sound).

    Args:
        A: (r, k) slab normals; b, eps: (r,) their centres and half-widths (eps >= 0).
        lo, hi: (k,) the prior box.
    """
    k = lo.shape[0]
    if A.shape[0] == 0:
        return Narrowed(lo.copy(), hi.copy(), 0)
    w = np.maximum(hi - lo, 1e-12)
    As, bs = A * w, b - A @ lo  # in x: |As x - bs| <= eps
    scale = np.abs(As).max(axis=1)
    used = scale > 0
    if np.any(np.abs(bs[~used]) > eps[~used]):  # a slab no θ moves, and the data off it
        return None
    As, bs, es = As[used] / scale[used, None], bs[used] / scale[used], eps[used] / scale[used]
    rows = np.vstack([As, -As])
    rhs = np.concatenate([bs + es, -bs + es])
    unit = [(0.0, 1.0)] * k
    least = linprog(
        np.r_[np.zeros(k), 1.0], A_ub=np.hstack([rows, -np.ones((rows.shape[0], 1))]), b_ub=rhs,
        bounds=[*unit, (0.0, None)], method="highs",
    )  # fmt: skip
    if least.status != 0:
        return Narrowed(lo.copy(), hi.copy(), A.shape[0])  # the solver could not say: the prior (sound)
    violation = float(least.x[-1])
    if violation > EMPTY_TOLERANCE:
        return None  # no θ of the box explains the data
    rhs = rhs + violation
    new_lo, new_hi = lo.copy(), hi.copy()
    pad = PAD * w
    for i in range(k):
        for sign in (1.0, -1.0):
            c = np.zeros(k)
            c[i] = sign
            res = linprog(c, A_ub=rows, b_ub=rhs, bounds=unit, method="highs")
            if res.status != 0:
                continue  # the solver could not say: keep the prior side (sound)
            x = lo[i] + w[i] * res.x[i]
            if sign > 0:
                new_lo[i] = max(lo[i], x - pad[i])
            else:
                new_hi[i] = min(hi[i], x + pad[i])
    return Narrowed(new_lo, new_hi, A.shape[0])


class SetMembership:
    """The feasible set of a box's coordinates from the ticks of a run (module docstring).

    Args:
        uncertainty: The box (its coordinates θ, their prior [lo, hi], π(θ) = π₀ + P θ).
        epsilon: The bound on a window's equation error per joint [N m s] (one number or n);
            None: each window's own, from ``errors`` (D25's error model).
        window: Ticks per window (>= 2).
        errors: The readings' and the torque's error bounds the error model takes (with
            ``epsilon`` None).

    Feed every tick with :meth:`add` (the state at the tick, the torque held over the tick
    after it, the force on the environment and the contact Jacobian's transpose product, and
    the Jacobian for the error model); call :meth:`update` at a slow rate.
    """

    def __init__(
        self,
        uncertainty: Uncertainty,
        epsilon: float | np.ndarray | None,
        window: int = 20,
        errors: ReadingErrors | None = None,
    ):
        if not isinstance(uncertainty, Uncertainty):
            raise ConfigurationError(f"uncertainty must be an Uncertainty, got {type(uncertainty).__name__}")
        n = uncertainty.n
        if epsilon is None:
            if not isinstance(errors, ReadingErrors):
                raise ConfigurationError("give epsilon [N m s] or the reading errors (ReadingErrors) it follows from")
            errors.checked()
            epsilon = 0.0
        eps = np.broadcast_to(np.asarray(epsilon, dtype=float), (n,)).copy()
        if not np.all(np.isfinite(eps)) or np.any(eps < 0):
            raise ConfigurationError(f"epsilon must be finite numbers >= 0 [N m s], got {epsilon!r}")
        self.errors = errors if errors is not None and not np.any(eps) else None
        self._bounds = uncertainty.regressor_model() if self.errors is not None else None  # M̂, δM at q
        if isinstance(window, bool) or not isinstance(window, int) or window < 2:
            raise ConfigurationError(f"window must be an integer >= 2 ticks, got {window!r}")
        self.uncertainty, self.epsilon, self.window = uncertainty, eps, window
        self._quadrature = np.zeros(n)  # Σ ½ dt |Δ(Jᵀ F)| so far in the window: the trapezoid's error bound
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
        self._eps: list[np.ndarray] = []  # each window's ε (n,) [N m s]
        self._row_sums = np.zeros(n)  # Σ_k max |M_jk| over the box at the window's start (the error model)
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

    def _box_row_sums(self, q: np.ndarray, v: np.ndarray) -> np.ndarray:
        """Σ_k max |M_jk| (n,) over the box at (q, q̇): |M̂| + δM (the error model's), and
        |Ĝ| + δG (n,) alongside, stacked (2, n).
        """
        assert self._bounds is not None
        mt = self._bounds.composed(q, v)
        return np.vstack([(np.abs(mt.M) + mt.dM).sum(axis=1), np.abs(mt.G) + mt.dG])

    def _window_epsilon(self, sums_a: np.ndarray, sums_b: np.ndarray, v_a, v_b, span: float, J) -> np.ndarray:
        """The error model's ε (n,) [N m s] of a window of ``span`` seconds (D25): the velocity's
        error through M at both ends, q's through M q̇ and G (first order), the torque's and the
        force's (through |J|ᵀ) over the window; times :data:`ERROR_MARGIN`, at least
        :data:`EPSILON_FLOOR`.
        """
        e = self.errors
        assert e is not None
        eps = e.velocity * (sums_a[0] + sums_b[0])
        eps += e.position * (sums_a[0] * np.abs(v_a).max() + sums_b[0] * np.abs(v_b).max() + span * self.n * sums_b[1])
        eps += span * e.torque
        if J is not None:
            force = np.broadcast_to(np.asarray(e.force, dtype=float), (J.shape[0],))
            eps += span * np.abs(J).T.dot(force)
        return np.maximum(ERROR_MARGIN * eps, EPSILON_FLOOR)

    def add(
        self,
        t: float,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray,
        JtF: np.ndarray | None = None,
        J: np.ndarray | None = None,
    ) -> None:
        """One tick at t [s]: q (n,) [rad], q̇ (n,) [rad/s], the torque τ (n,) [N m] held from t
        to the next tick, Jᵀ F (n,) [N m] (None: free space), and the task Jacobian J (m, n)
        the force reading acts through (the error model's force term; None: no force read).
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
            self._quadrature += 0.5 * dt * np.abs(JtF - JtF0)  # the trapezoid's error on a monotone F
        model = self._bounds is not None
        if self._start is None:
            self._start = (Yp, t)
            self._arm_start = arm_p
            if model:
                self._sums_start, self._v_start = self._box_row_sums(q, v), np.array(v, dtype=float)
        self._ticks += 1
        self._last = (t, Yh, np.asarray(tau, dtype=float).copy(), JtF.copy())
        if self._ticks > self.window:
            Yp0, _ = self._start
            W = Yp - Yp0 - self._integral  # (n, 10n): the window's equation, W π = impulse - armature's Δp
            rhs = self._impulse - (arm_p - self._arm_start) - W @ self._pi0
            self._rows.append(W @ self._P)
            self._rhs.append(rhs)
            if model:
                sums = self._box_row_sums(q, v)
                span = t - self._start[1]
                self._eps.append(
                    self._window_epsilon(self._sums_start, sums, self._v_start, v, span, J) + self._quadrature
                )
                self._sums_start, self._v_start = sums, np.array(v, dtype=float)
            else:
                self._eps.append(self.epsilon)
            self._start, self._arm_start = (Yp, t), arm_p
            self._integral = np.zeros_like(self._integral)
            self._impulse = np.zeros(self.n)
            self._quadrature = np.zeros(self.n)
            self._ticks = 1

    @property
    def slabs(self) -> int:
        """Slabs gathered so far (n a window)."""
        return self.n * len(self._rows)

    @property
    def window_epsilon(self) -> np.ndarray:
        """Each window's ε so far (windows, n) [N m s] (the stated one, or the error model's)."""
        return np.array(self._eps).reshape(-1, self.n)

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
        eps = np.concatenate(self._eps)
        out = bounding_box(A, b, eps, self.uncertainty.lo, self.uncertainty.hi)
        if out is not None:
            self.lo, self.hi = out.lo, out.hi
        return out


__all__ = [
    "DERIVATIVE_STEP",
    "EMPTY_TOLERANCE",
    "EPSILON_FLOOR",
    "ERROR_MARGIN",
    "PAD",
    "Narrowed",
    "ReadingErrors",
    "SetMembership",
    "bounding_box",
]
