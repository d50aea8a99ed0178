"""The desired impedance (eq 11), its hybrid (eqs 30-32) and constrained (eqs 36-37) forms,
the compensator gains that make it the sliding mode (eqs 15-16), and the reaching-time bound
(eqs 19-20).

Conventions: task coordinates as in :mod:`robust_impedance.arm.robot`; F is the force (wrench)
the robot exerts on the environment, in the same task axes [N, N m]. Matrices are (m, m);
a scalar or a vector of length m stands for a (diagonal) matrix.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from functools import cached_property
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
from scipy.linalg import expm

from robust_impedance._checks import as_matrix
from robust_impedance.compat import keyword_form, legacy_arguments
from robust_impedance.controllers.references import Constant, Offset, ReferenceTable, Scaled, Stack, Trajectory
from robust_impedance.errors import ConfigurationError


def _psd(M: np.ndarray, name: str) -> None:
    """Refuse a matrix whose symmetric part has a negative eigenvalue (the impedance would be
    unstable); a skew part (gyroscopic coupling) is allowed.
    """
    sym = 0.5 * (M + M.T)
    if np.linalg.eigvalsh(sym).min() < -1e-12 * max(1.0, np.abs(M).max()):
        raise ConfigurationError(
            f"{name} must be positive semi-definite (its symmetric part; else the impedance is unstable), "
            f"got {M.tolist()}"
        )


def _spd(M: np.ndarray, name: str) -> None:
    if np.abs(M - M.T).max() > 1e-12 * max(1.0, np.abs(M).max()) or np.linalg.eigvalsh(M).min() <= 0:
        raise ConfigurationError(f"{name} must be symmetric positive definite, got {M.tolist()}")


@dataclass
class DesiredImpedance:
    """M_m ë + B_m ė + K_m e = -K_f e_f, e = x - x_d(t), e_f = F - F_d(t) (eq 11).

    Attributes:
        Mm: Desired inertia, (m, m), symmetric positive definite [kg].
        Bm: Desired damping, (m, m) [N s/m].
        Km: Desired stiffness, (m, m) [N/m].
        Kf: Force-error gain, (m, m) (I: impedance to force errors; 0: pure motion control).
        motion: x_d(t), a :class:`~robust_impedance.controllers.references.Trajectory` of dimension m.
        force: F_d(t), a trajectory of dimension m [N] (default zero).
        force_axes: Indices of the force-controlled task axes (default: those with a non-zero
            K_f diagonal entry; the hybrid and constrained forms name theirs).
    """

    Mm: np.ndarray
    Bm: np.ndarray
    Km: np.ndarray
    Kf: np.ndarray
    motion: Trajectory
    force: Trajectory | None = None
    force_axes: Iterable[int] | None = None

    def __post_init__(self):
        if not isinstance(self.motion, Trajectory):
            raise ConfigurationError(
                f"motion must be a reference trajectory (Constant, MinimumJerk, ...), got {self.motion!r:.80}"
            )
        m = self.motion.dim
        self.Mm = as_matrix(self.Mm, (m, m), "Mm")
        self.Bm = as_matrix(self.Bm, (m, m), "Bm")
        self.Km = as_matrix(self.Km, (m, m), "Km")
        self.Kf = as_matrix(self.Kf, (m, m), "Kf")
        _spd(self.Mm, "Mm (desired inertia)")
        _psd(self.Bm, "Bm (desired damping)")
        _psd(self.Km, "Km (desired stiffness)")
        if self.force is None:
            self.force = Constant(np.zeros(m))
        if self.force.dim != m:
            raise ConfigurationError(f"force reference has dimension {self.force.dim}, motion has {m}")
        if self.force_axes is None:
            self.force_axes = tuple(int(i) for i in np.flatnonzero(np.diag(self.Kf)))
        else:
            axes = tuple(sorted({int(i) for i in self.force_axes}))
            if any(not 0 <= i < m for i in axes):
                raise ConfigurationError(f"force_axes must be indices in 0..{m - 1}, got {list(axes)}")
            self.force_axes = axes
        self._table: ReferenceTable | None = None

    @property
    def dim(self) -> int:
        """The task dimension m."""
        return self.motion.dim

    @property
    def references(self) -> ReferenceTable:
        """The motion and force references as one :class:`ReferenceTable`."""
        table = self._table
        if table is None or table.motion is not self.motion or table.force is not self.force:
            assert self.force is not None  # set in __post_init__
            table = self._table = ReferenceTable(self.motion, self.force)
        return table

    def reference(self, t: float):
        """x_d, ẋ_d, ẍ_d (each (m,)) and F_d (m,) at time t [s]."""
        return self.references(t)

    def accel(self, e, edot, ef) -> np.ndarray:
        """ë that the impedance prescribes: M_m⁻¹ (-B_m ė - K_m e - K_f e_f), shape (m,)."""
        return np.linalg.solve(self.Mm, -self.Bm @ edot - self.Km @ e - self.Kf @ ef)


def _axes_split(force_axes: Iterable[int], dim: int) -> tuple[np.ndarray, np.ndarray]:
    given = sorted({int(a) for a in force_axes})
    f = np.asarray(given, dtype=int)
    if f.size == 0 or f.min() < 0 or f.max() >= dim:
        raise ConfigurationError(f"force axes must be indices in 0..{dim - 1}, got {given}")
    p = np.setdiff1d(np.arange(dim), f)
    return f, p


def _blocks(dim, f, p, force_block, motion_block, name):
    out = np.zeros((dim, dim))
    out[np.ix_(f, f)] = as_matrix(force_block, (f.size, f.size), f"{name} (force axes)")
    if p.size:
        out[np.ix_(p, p)] = as_matrix(motion_block, (p.size, p.size), f"{name} (motion axes)")
    return out


#: hybrid_impedance's 0.1 form: the six impedance blocks as arguments (deprecated).
_HYBRID_OLD = (
    "dim", "force_axes", "stiffness", "surface", "force_reference", "motion_reference",
    "Mm1", "Bm1", "Km1", "Mm2", "Bm2", "Km2",
)  # fmt: skip


def _hybrid_is_new(args: tuple, kwargs: dict) -> bool:
    return len(args) <= 8 and not set(kwargs) & set(_HYBRID_OLD[6:])


def _hybrid_translate(args: tuple, kwargs: dict) -> tuple[tuple, dict]:
    given = legacy_arguments("hybrid_impedance", _HYBRID_OLD, args, kwargs)
    head = tuple(given.pop(k) for k in _HYBRID_OLD[:6])
    blocks = [given.pop(k) for k in _HYBRID_OLD[6:]]
    return (*head, tuple(blocks[:3]), tuple(blocks[3:])), {}


@keyword_form("hybrid_impedance(dim, ..., Mm1, Bm1, Km1, Mm2, Bm2, Km2)", _hybrid_is_new, _hybrid_translate)
def hybrid_impedance(
    dim: int,
    force_axes: Iterable[int],
    stiffness: npt.ArrayLike,
    surface: npt.ArrayLike,
    force_reference: Trajectory,
    motion_reference: Trajectory | None,
    force_impedance: tuple[Any, Any, Any],
    motion_impedance: tuple[Any, Any, Any],
) -> DesiredImpedance:
    """Robust hybrid position/force control on an elastic surface (eqs 30-32).

    Along the force axes (the surface normals) the environment is elastic, F_f = K_e (x_f -
    x_e); the desired impedance there has K_f = I and x_fd = x_e + K_e⁻¹ F_fd (eq 32, with
    the surface position x_e added since the paper measures x from it). Along the motion
    axes K_f = 0 and x_pd(t) is tracked against friction. Closed loop (eq 33):
    M_m1 ë_f + B_m1 ė_f + (K_m1 + K_e) e_f = 0 and M_m2 ë_p + B_m2 ė_p + K_m2 e_p = 0.

    Args:
        dim: Task dimension m.
        force_axes: Indices of the force-controlled task coordinates.
        stiffness: K_e per force axis [N/m] (> 0).
        surface: x_e, the undeformed surface position per force axis [m].
        force_reference: F_fd(t) on the force axes [N].
        motion_reference: x_pd(t) on the motion axes [m] (None when every axis is a force axis).
        force_impedance: (M_m1, B_m1, K_m1), the desired inertia [kg], damping [N s/m] and
            stiffness [N/m] on the force axes (numbers, one per axis, or matrices).
        motion_impedance: (M_m2, B_m2, K_m2), the same on the motion axes.

    The 0.1 form with the six blocks as arguments (``..., Mm1, Bm1, Km1, Mm2, Bm2, Km2``)
    still works, deprecated until 0.3.
    """
    (Mm1, Bm1, Km1), (Mm2, Bm2, Km2) = force_impedance, motion_impedance
    f, p = _axes_split(force_axes, dim)
    Ke = np.broadcast_to(np.asarray(stiffness, dtype=float), (f.size,)).copy()
    if np.any(Ke <= 0) or not np.all(np.isfinite(Ke)):
        raise ConfigurationError(f"surface stiffness K_e must be > 0 N/m, got {Ke}")
    if force_reference.dim != f.size:
        raise ConfigurationError(f"force reference has dimension {force_reference.dim}, expected {f.size}")
    x_fd = Offset(Scaled(force_reference, 1.0 / Ke), surface)
    parts: list[tuple[Trajectory, Any]] = [(x_fd, f)]
    if p.size:
        if motion_reference is None or motion_reference.dim != p.size:
            raise ConfigurationError(f"motion reference must have dimension {p.size} (the motion axes)")
        parts.append((motion_reference, p))
    motion = Stack(parts, dim)
    force = Stack([(force_reference, f)] + ([(Constant(np.zeros(p.size)), p)] if p.size else []), dim)
    Kf = np.zeros((dim, dim))
    Kf[f, f] = 1.0
    return DesiredImpedance(
        _blocks(dim, f, p, Mm1, Mm2, "Mm"),
        _blocks(dim, f, p, Bm1, Bm2, "Bm"),
        _blocks(dim, f, p, Km1, Km2, "Km"),
        Kf,
        motion,
        force,
        tuple(f.tolist()),
    )


def constrained_impedance(
    dim: int,
    force_axes: Iterable[int],
    surface: npt.ArrayLike,
    force_reference: Trajectory,
    motion_reference: Trajectory | None,
    Mm1,
    Mm2,
    Bm2,
    Km2,
    Bm1=None,
) -> DesiredImpedance:
    """Robust constrained motion on a rigid surface x_f = x_e (eqs 36-37).

    Along the constrained axes the impedance is M_m1 ë_f = -(F_f - F_fd), with B = K = 0 and
    K_f = I, so that on the surface (ë_f = 0) F_f = F_fd (eq 38); along the motion axes
    M_m2 ë_p + B_m2 ė_p + K_m2 e_p = 0.

    ``Bm1`` (default 0, the paper's) adds a damping M_m1 ë_f + B_m1 ė_f = -(F_f - F_fd): on
    the surface (ė_f = ë_f = 0) still F_f = F_fd, and off it (a one-sided surface, the approach
    of a contact task) the free flight is damped instead of accelerating toward the surface
    (docs/derivations.md D20).
    """
    f, p = _axes_split(force_axes, dim)
    if force_reference.dim != f.size:
        raise ConfigurationError(f"force reference has dimension {force_reference.dim}, expected {f.size}")
    parts: list[tuple[Trajectory, Any]] = [(Constant(np.broadcast_to(np.asarray(surface, float), (f.size,))), f)]
    if p.size:
        if motion_reference is None or motion_reference.dim != p.size:
            raise ConfigurationError(f"motion reference must have dimension {p.size} (the motion axes)")
        parts.append((motion_reference, p))
    force = Stack([(force_reference, f)] + ([(Constant(np.zeros(p.size)), p)] if p.size else []), dim)
    Kf = np.zeros((dim, dim))
    Kf[f, f] = 1.0
    zeros = np.zeros((f.size, f.size))
    return DesiredImpedance(
        _blocks(dim, f, p, Mm1, Mm2, "Mm"),
        _blocks(dim, f, p, zeros if Bm1 is None else Bm1, Bm2, "Bm"),
        _blocks(dim, f, p, zeros, Km2, "Km"),
        Kf,
        Stack(parts, dim),
        force,
        tuple(f.tolist()),
    )


class CompensatorGains(NamedTuple):
    """Gains of the dynamic compensator ż = A z + K_pz e + K_vz ė + K_fz e_f (eq 12), and the
    switching function's s = ė + F1 e + F2 z (eq 13). All (m, m).
    """

    A: np.ndarray
    F1: np.ndarray
    F2: np.ndarray
    Kpz: np.ndarray
    Kvz: np.ndarray
    Kfz: np.ndarray


def compensator_gains(
    impedance: DesiredImpedance, A: npt.ArrayLike, F1: npt.ArrayLike = 0.0, F2: npt.ArrayLike = 1.0
) -> CompensatorGains:
    """Eq 16: the compensator gains that make the sliding mode s = 0 the desired impedance.

    K_vz = F2⁻¹ (M_m⁻¹ B_m - F1 + F2 A F2⁻¹), K_pz = F2⁻¹ (M_m⁻¹ K_m + F2 A F2⁻¹ F1),
    K_fz = F2⁻¹ M_m⁻¹ K_f.

    Args:
        impedance: The desired impedance.
        A: Compensator matrix, semi-negative definite (symmetric part <= 0).
        F1: Any matrix (default 0, the paper's section 4).
        F2: Any non-singular matrix (default I).

    Raises:
        ConfigurationError: A not semi-negative definite, F2 singular, shapes.
    """
    m = impedance.dim
    A = as_matrix(A, (m, m), "A")
    F1 = as_matrix(F1, (m, m), "F1")
    F2 = as_matrix(F2, (m, m), "F2")
    if np.linalg.eigvalsh(0.5 * (A + A.T)).max() > 1e-12 * max(1.0, np.abs(A).max()):
        raise ConfigurationError(
            f"A must be semi-negative definite (eigenvalues of its symmetric part <= 0), got {A.tolist()}"
        )
    if np.linalg.cond(F2) > 1e12:
        raise ConfigurationError(f"F2 must be non-singular, got {F2.tolist()}")
    F2inv = np.linalg.inv(F2)
    Mminv = np.linalg.inv(impedance.Mm)
    F2AF2inv = F2 @ A @ F2inv
    Kvz = F2inv @ (Mminv @ impedance.Bm - F1 + F2AF2inv)
    Kpz = F2inv @ (Mminv @ impedance.Km + F2AF2inv @ F1)
    Kfz = F2inv @ Mminv @ impedance.Kf
    return CompensatorGains(A, F1, F2, Kpz, Kvz, Kfz)


def zero_order_hold(A: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The exact zero-order-hold discretisation of eq 12, ż = A z + u with u held over ``dt``
    [s] (docs/derivations.md D8): z⁺ = Φ z + Γ u with Φ = exp(A dt) and Γ = ∫₀^dt exp(A τ) dτ,
    both (m, m), from one matrix exponential of the augmented system.
    """
    m = A.shape[0]
    aug = np.zeros((2 * m, 2 * m))
    aug[:m, :m] = A * dt
    aug[:m, m:] = np.eye(m) * dt
    E = expm(aug)
    return E[:m, :m].copy(), E[:m, m:].copy()


def sliding_mode_coefficients(g: CompensatorGains) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Eq 15: the sliding mode is ë + B ė + K e = -Kf e_f with
    B = F1 - F2 A F2⁻¹ + F2 K_vz, K = F2 K_pz - F2 A F2⁻¹ F1, Kf = F2 K_fz.
    """
    F2inv = np.linalg.inv(g.F2)
    F2AF2inv = g.F2 @ g.A @ F2inv
    return (g.F1 - F2AF2inv + g.F2 @ g.Kvz, g.F2 @ g.Kpz - F2AF2inv @ g.F1, g.F2 @ g.Kfz)


@dataclass(frozen=True)
class ReachingBound:
    """Theorem 1's reaching-phase guarantees (eqs 19-20).

    With V = ½ sᵀ M(x) s, k'_x I <= M(x) <= k''_x I (eq 9), c3 = 2 λ_min(D) / k''_x and
    c4 = ε √(2 / k''_x): the reaching time is at most
    t_max = (2 / c3) ln(1 + (c3 / c4) √V0) (eq 19), and
    ‖s(t)‖ <= √(2 / k'_x) [(√V0 + c4/c3) exp(-c3 t / 2) - c4/c3] (eq 20 corrected).

    Note: the paper prints eq 20 with √(2 / k''_x). That does not follow from eq 22: the lower
    bound V >= ½ k'_x ‖s‖² is what turns a bound on V into one on ‖s‖, so the factor is
    √(2 / k'_x). With ε = 0 the reaching is only exponential (t_max = inf).

    Attributes:
        V0: ½ s0ᵀ M(x0) s0.
        k_lo, k_hi: k'_x and k''_x.
        lambda_D: λ_min(D).
        eps: ε.
    """

    V0: float
    k_lo: float
    k_hi: float
    lambda_D: float
    eps: float

    @cached_property
    def c3(self) -> float:
        """c3 = 2 λ_min(D) / k''_x [1/s] of eq 19."""
        return 2.0 * self.lambda_D / self.k_hi

    @cached_property
    def c4(self) -> float:
        """c4 = ε √(2 / k''_x) of eq 19."""
        return self.eps * math.sqrt(2.0 / self.k_hi)

    @cached_property
    def _envelope_constants(self) -> tuple[float, float, float, float]:
        """(c4/c3, √V0 + c4/c3, -c3/2, √(2/k'_x)) of eq 20, kept for the per-tick report."""
        r = self.c4 / self.c3
        return r, math.sqrt(self.V0) + r, -0.5 * self.c3, math.sqrt(2.0 / self.k_lo)

    @cached_property
    def t_max(self) -> float:
        """Upper bound on the reaching time [s] (eq 19)."""
        if self.V0 <= 0:
            return 0.0
        if self.eps <= 0:
            return float("inf")
        return 2.0 / self.c3 * np.log1p(self.c3 / self.c4 * np.sqrt(self.V0))

    def envelope(self, t: npt.ArrayLike) -> np.ndarray:
        """Upper bound on ‖s(t)‖ (eq 20, with k'_x) at the times t [s] (any shape), zero after
        t_max: :meth:`envelope_at` element-wise.
        """
        t = np.asarray(t, dtype=float)
        return np.array([self.envelope_at(float(ti)) for ti in t.ravel()]).reshape(t.shape)

    def envelope_at(self, t: float) -> float:
        """Upper bound on ‖s(t)‖ [m/s] at one time t [s]: eq 20 with k'_x (docs/derivations.md
        D7), √(2/k'_x) max((√V0 + c4/c3) exp(-c3 t/2) - c4/c3, 0). Cheap: the controller's
        per-tick report.
        """
        r, a, rate, scale = self._envelope_constants
        root_v = a * math.exp(rate * t) - r
        return scale * root_v if root_v > 0.0 else 0.0


def saturate(x: np.ndarray) -> np.ndarray:
    """sat(x) = min(max(x, -1), 1), element-wise: Remark 5's boundary-layer function applied
    to an already scaled argument (s_i / Δ_i).
    """
    return np.minimum(np.maximum(x, -1.0), 1.0)


def switching(s: np.ndarray, layer: np.ndarray) -> np.ndarray:
    """The switching function of eqs 17 and 26: sat(s_i / Δ_i) where Δ_i > 0, sgn(s_i) where
    Δ_i = 0 (Remark 5), shape of s.
    """
    layer = np.asarray(layer, dtype=float)
    out = np.sign(s)
    pos = layer > 0
    out[pos] = saturate(s[pos] / layer[pos])
    return out


__all__ = [
    "zero_order_hold",
    "CompensatorGains",
    "DesiredImpedance",
    "ReachingBound",
    "compensator_gains",
    "constrained_impedance",
    "hybrid_impedance",
    "saturate",
    "sliding_mode_coefficients",
    "switching",
]
