"""Uncertainty bounds: parameter intervals to element-wise bounds δM, δC, δG (eqs 4 and 8).

A user states what is unknown about an arm as intervals on physical parameters: per body
(mass, centre of mass per axis, inertia at the COM by entries or principal moments) and per
unknown payload at a frame, plus a bound on the external disturbance f̃(t). From these,
:class:`Uncertainty` computes, at any state,

- the joint-space bounds of eq 4: |M - M̂| <= δM(q), |C - Ĉ| <= δC(q, q̇), |G - Ĝ| <= δG(q),
  element-wise, for every parameter vector in the box (:meth:`Uncertainty.joint_bounds`);
- their task-space images of eq 8 (:func:`task_bounds`);
- a lumped bound on |ΔM a + ΔC b + ΔG| for given vectors a, b (:meth:`Uncertainty.lumped`),
  which is never looser than δM|a| + δC|b| + δG (docs/derivations.md D3).

How the bounds are computed (docs/derivations.md D1-D4). M, C (Christoffel form) and G are linear
in Pinocchio's 10 dynamic parameters π per body, through the joint torque regressor Y:
``M a + C(q, v) v + G = Y(q, v, a) π``. Polarisation gives every term from regressor calls:
``M e_j = (Y(q, 0, e_j) - Y(q, 0, 0)) π``, ``C(q, v) e_j = (Y(q, (v+e_j)/2, 0) -
Y(q, (v-e_j)/2, 0)) π`` and ``M a + C(q, v) b + G = (Y(q, (v+b)/2, a) - Y(q, (v-b)/2, 0) +
Y(q, 0, 0)) π``. The uncertain coordinates θ map affinely onto π, Δπ = P Δθ, and the bound
of a linear form w·Δθ over the box is attained at a vertex:
``max |w·Δθ| = max(Σ max(w dl, w dh), -Σ min(w dl, w dh))`` with Δθ ∈ [dl, dh].

Two parameterisations of a body's box:

- ``"physical"`` (default): θ = (mass, inertia entries at the COM) with the COM fixed. The map
  onto π is linear, so the bounds are exact (attained by a vertex of the box).
- ``"dynamic"``: θ = the body's 10 dynamic parameters, ranging over the interval hull of the
  physical box. Sound but looser, since it forgets that m, m c and the inertia about the
  origin move together. This is what the paper's section 4 did by hand: its δM, δC, δG are
  exactly these bounds (they bound |a + b cos q2| by |a| + |b||cos q2|).

A body whose COM is uncertain always uses the dynamic hull (a sound enclosure of the
bilinear map).
"""

from __future__ import annotations

import itertools
import math
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from robust_impedance.arm.inertia import (
    BodyInertia,
    body_index,
    check_physical,
    dynamic_parameters,
    inertia_from_parameters,
)
from robust_impedance.arm.robot import Robot, frame_id
from robust_impedance.errors import ConfigurationError, InertialParameterError, ShapeError, UnknownNameError

_INERTIA_ENTRIES = ("xx", "xy", "yy", "xz", "yz", "zz")  # Pinocchio's dynamic-parameter order
_ENTRY_INDEX = {"xx": (0, 0), "xy": (0, 1), "yy": (1, 1), "xz": (0, 2), "yz": (1, 2), "zz": (2, 2)}


@dataclass(frozen=True)
class Rel:
    """A relative interval: the reference value ± ``fraction`` of its magnitude.

    ``Rel(0.2)`` on a 10 kg mass is [8, 12] kg. Strings ``"±20%"`` or ``"20%"`` mean the same.
    """

    fraction: float


#: Units accepted in interval strings, per kind of quantity: name -> factor to SI.
UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "mass": {"kg": 1.0, "g": 1e-3},
    "inertia": {"kg m^2": 1.0, "kg m2": 1.0, "kgm^2": 1.0, "kgm2": 1.0},
    "factor": {},
}
_HOW = "write [lo, hi] in SI units, '±X%' (relative to the reference value) or '±X <unit>' (about it)"


def _interval(spec, reference: float, what: str, kind: str = "mass") -> tuple[float, float]:
    """Parse one interval spec into absolute (lo, hi).

    Accepted: ``(lo, hi)`` [SI]; ``Rel(f)``, ``"±X%"`` or ``"X%"`` (the reference ± X % of its
    magnitude); ``"±X unit"`` with a unit of the quantity's kind (:data:`UNITS`: ``"±1cm"``
    for a COM). Anything else, and a relative interval of a zero reference (which would be a
    point), is refused with how to write it.
    """
    if isinstance(spec, str):
        text = spec.strip()
        pct = re.fullmatch(r"(?:±|\+-|\+/-)?\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*%", text)
        if pct:
            spec = Rel(float(pct.group(1)) / 100.0)
        else:
            units = UNITS[kind]
            m = re.fullmatch(r"(?:±|\+-|\+/-)\s*([0-9]*\.?[0-9]+(?:[eE][+-]?[0-9]+)?)\s*([A-Za-z][A-Za-z0-9 ^]*)", text)
            if m and m.group(2).strip() in units:
                half = float(m.group(1)) * units[m.group(2).strip()]
                return reference - half, reference + half
            if m:
                valid = ", ".join(units) or "none: this value has no unit"
                raise InertialParameterError(f"{what}: unknown unit {m.group(2).strip()!r} in {spec!r}; units: {valid}")
            raise InertialParameterError(f"{what}: cannot read the interval {spec!r}; {_HOW}")
    if isinstance(spec, Rel):
        if not np.isfinite(spec.fraction) or spec.fraction < 0:
            raise InertialParameterError(f"{what}: relative interval must be >= 0, got {spec.fraction}")
        if reference == 0.0 and spec.fraction > 0:
            raise InertialParameterError(
                f"{what}: a relative interval of a zero reference value would be the point [0, 0]; "
                f"give an absolute one, [lo, hi] in SI units" + (" or '±X cm'" if kind == "length" else "")
            )
        half = abs(reference) * spec.fraction
        return reference - half, reference + half
    try:
        lo, hi = (float(v) for v in spec)
    except (TypeError, ValueError) as exc:
        raise InertialParameterError(f"{what}: cannot read the interval {spec!r}; {_HOW}") from exc
    if not (np.isfinite(lo) and np.isfinite(hi)):
        raise InertialParameterError(f"{what}: interval must be finite, got [{lo}, {hi}]")
    if lo > hi:
        raise InertialParameterError(f"{what}: interval has lo > hi: [{lo}, {hi}]")
    return lo, hi


@dataclass(frozen=True)
class PayloadUncertainty:
    """An unknown payload fixed to a frame: intervals on its mass [kg], COM (3 axes, in the
    frame) [m] and inertia at its COM [kg m^2] (entries ``xx`` ... or ``principal``).

    Missing entries are fixed at zero (a point mass at the frame origin by default).
    """

    frame: str
    mass: tuple[float, float] | Rel | str = (0.0, 0.0)
    com: Mapping[str, tuple[float, float]] | Sequence[tuple[float, float]] | None = None
    inertia: Mapping[str, tuple[float, float]] | None = None


class _Physical(NamedTuple):
    """One uncertain body's physical box: its varying parameters (mass, COM axes, inertia
    coordinates) with their intervals, and how a point of it becomes dynamic parameters.
    """

    label: str
    names: list[str]  # the varying ones, e.g. ["mass", "com.x", "Izz"]
    lo: np.ndarray
    hi: np.ndarray
    fixed: dict[str, float]  # the parameters whose interval is a point
    I_names: list[str]  # every listed inertia coordinate
    I_fixed: np.ndarray  # the inertia at the COM less its listed coordinates
    I_maps: list[np.ndarray]
    pi_of: Callable[[float, np.ndarray, np.ndarray], np.ndarray]

    def body(self, values: np.ndarray) -> tuple[float, np.ndarray, np.ndarray]:
        """(mass [kg], COM (3,) [m], inertia at the COM (3, 3) [kg m^2]) at a point of the box."""
        get = {**self.fixed, **dict(zip(self.names, (float(x) for x in values), strict=True))}
        c = np.array([get[f"com.{a}"] for a in "xyz"])
        I = self.I_fixed + sum((get[n] * E for n, E in zip(self.I_names, self.I_maps, strict=True)), np.zeros((3, 3)))
        return get["mass"], c, I

    def block(self, values: np.ndarray) -> np.ndarray:
        """The body's dynamic parameters (10,) at a point of the box, refusing a point that
        is not a physical body (saying why).
        """
        m, c, I = self.body(values)
        check_physical(m, c, I, self.label)
        if m == 0.0 and np.abs(I).max() > 0.0:
            raise InertialParameterError(
                f"{self.label}: a massless body with rotational inertia (principal moments "
                f"{np.round(np.linalg.eigvalsh(I), 6).tolist()} kg m^2) is not a physical body"
            )
        return self.pi_of(m, c, I)


class _Item(NamedTuple):
    """One uncertain block: π of joint ``joint`` gets ``P @ θ`` added (θ in [lo, hi])."""

    joint: int
    label: str
    names: list[str]
    P: np.ndarray  # (10, k)
    lo: np.ndarray  # (k,)
    hi: np.ndarray  # (k,)
    offset: np.ndarray  # (10,): the part of π that does not move with θ
    physical: _Physical | None = None  # its physical box


class JointBounds(NamedTuple):
    """Element-wise joint-space bounds of eq 4 at one state.

    Attributes:
        dM: δM(q), shape (n, n).
        dC: δC(q, q̇), shape (n, n).
        dG: δG(q), shape (n,).
    """

    dM: np.ndarray
    dC: np.ndarray
    dG: np.ndarray


class TaskBounds(NamedTuple):
    """Element-wise task-space bounds of eq 8: δM(x) (m, m), δC(x, ẋ) (m, m), δG(x) (m,)."""

    dM: np.ndarray
    dC: np.ndarray
    dG: np.ndarray


def _interval_product(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    """Range of x y for x in [a0, a1], y in [b0, b1]."""
    p = (a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1])
    return min(p), max(p)


def box_bound(W: np.ndarray, r: np.ndarray, c: np.ndarray | None = None) -> np.ndarray:
    """Max over Δθ in the box c ± r of |W Δθ|, element-wise over the leading axes of W:
    ``|W| r + |W c|`` (docs/derivations.md D2; attained at a vertex).

    Args:
        W: Shape (..., k): linear forms in the k uncertain coordinates.
        r: The box's half-widths, shape (k,), >= 0.
        c: Its centre relative to the nominal point, shape (k,) (None: the nominal point is
            the centre, and the bound is |W| r).
    """
    out = abs(W).dot(r)
    if c is not None:
        out += abs(W.dot(c))
    return out


def worst_case(W: np.ndarray, dl: np.ndarray, dh: np.ndarray) -> np.ndarray:
    """Max over Δθ ∈ [dl, dh] of |W Δθ|, element-wise over the leading axes of W
    (:func:`box_bound` with r = (dh - dl)/2, c = (dh + dl)/2).

    Args:
        W: Shape (..., k): linear forms in the k uncertain coordinates.
        dl, dh: Box of Δθ, shape (k,), dl <= 0 <= dh.
    """
    return box_bound(W, 0.5 * (dh - dl), 0.5 * (dh + dl))


class ModelTerms(NamedTuple):
    """The controller's model and the element-wise bounds of eq 4 at one state, from one stack
    of regressor calls (:meth:`RegressorModel.composed`).

    Attributes:
        M, C, G: M̂(q) (n, n), Ĉ(q, q̇) (n, n), Ĝ(q) (n,) of the nominal parameters.
        dM, dC, dG: δM (n, n), δC (n, n), δG (n,) of eq 4.
    """

    M: np.ndarray
    C: np.ndarray
    G: np.ndarray
    dM: np.ndarray
    dC: np.ndarray
    dG: np.ndarray


class RegressorModel:
    """Nominal dynamics and their parameter sensitivities from Pinocchio's joint torque
    regressor Y (``M a + C(q, v) v + G = Y(q, v, a) π``), with preallocated buffers: the
    controller's hot path (docs/derivations.md D3-D4).

    A second copy of the model with zero gravity gives, with the polarisation identity,
    ``M a + C(q, v) b + G = (Y(q, (v+b)/2, a) - Y₀(q, (v-b)/2, 0)) π`` in two calls (Y₀ the
    gravity-free regressor), and the columns M e_j = Y₀(q, 0, e_j) π,
    C e_j = (Y₀(q, (v+e_j)/2, 0) - Y₀(q, (v-e_j)/2, 0)) π, G = Y(q, 0, 0) π in 3n + 1.
    Every product with π goes through one matrix Π = [π̂ | P] (10n, 1 + k), so the model
    terms and their derivatives along the k uncertain coordinates come out together.

    When the box has few coordinates (1.3 (k + 1) < 3n + 1, e.g. the paper's two or a few
    masses on a 7-joint arm), :meth:`composed` uses instead k + 1 copies of the model, the
    nominal one and one per coordinate at the box centre stepped by its half-width r_i (plus
    the centre itself when the nominal point is off it): ``crba``, ``computeCoriolisMatrix``
    and ``computeGeneralizedGravity`` on each give M̂, Ĉ, Ĝ and, by linearity in π,
    r_i ∂(M, C, G)/∂θ_i as differences: 3 (k + 1) cheap calls in place of 3n + 1 regressor
    calls. ``method`` says which is used.

    Args:
        model: The arm's Pinocchio model (its kinematics; its inertias are not used).
        pi_hat: Nominal dynamic parameters (10 n,).
        P: Map of the uncertain coordinates onto π, (10 n, k).
        dl, dh: The box of Δθ about the nominal point, (k,).
        armature: Rotor inertias added to M's diagonal (n,), default the model's.
    """

    def __init__(
        self,
        model: pin.Model,
        pi_hat: np.ndarray,
        P: np.ndarray,
        dl: np.ndarray,
        dh: np.ndarray,
        armature: np.ndarray | None = None,
    ):
        n = model.nv
        self.n = n
        self._model, self._data = model, model.createData()
        self._model0 = model.copy()
        self._model0.gravity = pin.Motion.Zero()
        self._data0 = self._model0.createData()
        self._Pi = np.ascontiguousarray(np.column_stack([pi_hat, P]))
        self.k = P.shape[1]
        self._r = 0.5 * (dh - dl)
        self._c = 0.5 * (dh + dl)
        self._c[np.abs(self._c) <= 1e-12 * self._r] = 0.0  # rounding of the box centre
        #: Whether the nominal point is the box's centre (the bound is then |W| r).
        self.centred = not np.any(self._c)
        arm = np.asarray(model.armature if armature is None else armature, dtype=float).reshape(n)
        self._armature = arm if np.any(arm) else None
        self._zero = np.zeros(n)
        self._eye = np.eye(n)
        self._half_eye = 0.5 * np.eye(n)
        self._stack = np.empty((3 * n + 1, n, 10 * n))
        self._models = self._stepped_models(model, pi_hat, P) if 1.3 * (self.k + 1) < 3 * n + 1 else None

    @property
    def method(self) -> str:
        """How :meth:`composed` evaluates: ``"models"`` or ``"regressors"`` (see above)."""
        return "regressors" if self._models is None else "models"

    @property
    def model_count(self) -> int:
        """Models whose M, C, G :meth:`composed` evaluates (0 with the regressor method)."""
        return 0 if self._models is None else len(self._models)

    def _stepped_models(self, model: pin.Model, pi_hat: np.ndarray, P: np.ndarray):
        """Models (with their data) at the nominal point, at the box centre π̂ + P c if that
        differs, and at the centre stepped by each non-degenerate coordinate's half-width;
        None if one of them cannot be represented as a ``pin.Inertia``. The models share one
        ``pin.Data`` (they differ only in their inertias, and Pinocchio's calls on them return
        copies): one workspace in the cache instead of one a model.
        """
        centre = pi_hat + P @ self._c
        points = [pi_hat] + ([] if self.centred else [centre])
        points += [centre + self._r[i] * P[:, i] for i in np.flatnonzero(self._r > 0)]
        out = []
        data = model.createData()  # one for all: Data holds the joints' structure, not inertias
        for pi in points:
            mk = model.copy()
            for j in range(1, self.n + 1):
                try:
                    mk.inertias[j] = inertia_from_parameters(pi[10 * (j - 1) : 10 * j])
                except InertialParameterError:
                    return None
            mk.armature = np.zeros(self.n) if self._armature is None else self._armature
            out.append((mk, data))
        return out

    def bound(self, W: np.ndarray) -> np.ndarray:
        """Max |W Δθ| over the box, element-wise over W's leading axes (:func:`box_bound`)."""
        return box_bound(W, self._r, None if self.centred else self._c)

    def regressors_at(self, q, up, um, a) -> tuple[np.ndarray, np.ndarray]:
        """The two regressors (n, 10n) of :meth:`lumped`, from up = (v + b)/2 and um = (v - b)/2
        (n,): Y(q, up, a) of the model and Y(q, um, 0) of the gravity-free one, with
        (Y - Y0) π = M a + C(q, v) b + G (docs/derivations.md D3).
        """
        Y = pin.computeJointTorqueRegressor(self._model, self._data, q, up, a)
        return Y, pin.computeJointTorqueRegressor(self._model0, self._data0, q, um, self._zero)

    @property
    def parameter_map(self) -> np.ndarray:
        """Π = [π̂ | P] (10n, 1 + k): the nominal parameters and the map of θ onto π."""
        return self._Pi

    @property
    def half_widths(self) -> np.ndarray:
        """The box's half-widths r (k,) in θ."""
        return self._r

    @property
    def centre_offset(self) -> np.ndarray:
        """The box's centre relative to the nominal point, c (k,) (zero when :attr:`centred`)."""
        return self._c

    @property
    def armature(self) -> np.ndarray | None:
        """The rotor inertias added to M's diagonal (n,), or None."""
        return self._armature

    def stepped_terms(
        self, q, v, Ms: np.ndarray | None = None, Cs: np.ndarray | None = None, Gs: np.ndarray | None = None
    ) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
        """M, C, G of each stepped model (:attr:`model_count` of them, the nominal first): what
        :meth:`composed` reduces to its bounds with the ``"models"`` method (3 Pinocchio calls a
        model). Returns them as three tuples of Pinocchio's fresh arrays, (n, n), (n, n) and
        (n,) each, which :func:`~robust_impedance.controllers.kernel.stepped_bounds` takes as
        they are (no copy into a stack: the tick's path); given Ms, Cs (count, n, n) and Gs
        (count, n), also writes them there.
        """
        assert self._models is not None  # the caller checked the method
        crba, coriolis, gravity = pin.crba, pin.computeCoriolisMatrix, pin.computeGeneralizedGravity
        Ml, Cl, Gl = [], [], []
        for mk, dk in self._models:
            Ml.append(crba(mk, dk, q))
            Cl.append(coriolis(mk, dk, q, v))
            Gl.append(gravity(mk, dk, q))
        if Ms is not None and Cs is not None and Gs is not None:
            Ms[:], Cs[:], Gs[:] = Ml, Cl, Gl
        return tuple(Ml), tuple(Cl), tuple(Gl)

    def lumped(self, q, v, a, b) -> tuple[np.ndarray, np.ndarray]:
        """τ̂ = M̂ a + Ĉ(q, v) b + Ĝ (n,) [N m] and W (n, k) with ΔM a + ΔC b + ΔG = W Δθ:
        two regressor calls.
        """
        up = (v + b) * 0.5
        Y, Y0 = self.regressors_at(q, up, up - b, a)
        Y -= Y0
        R = Y.dot(self._Pi)
        tau = R[:, 0]
        if self._armature is not None:
            tau += self._armature * a
        return tau, R[:, 1:]

    def sensitivity_stack(self, q, v) -> np.ndarray:
        """S (3n + 1, n, 1 + k): S[0] = [G | ∂G/∂θ]; S[1 + j] = [M e_j | ∂(M e_j)/∂θ];
        S[1 + n + j] - S[1 + 2n + j] = [C e_j | ∂(C e_j)/∂θ]. 3n + 1 regressor calls.
        """
        n, B = self.n, self._stack
        reg = pin.computeJointTorqueRegressor
        m0, d0, zero, eye = self._model0, self._data0, self._zero, self._eye
        B[0] = reg(self._model, self._data, q, zero, zero)
        for j in range(n):
            B[1 + j] = reg(m0, d0, q, zero, eye[j])
        hv = 0.5 * v
        vp, vm = hv + self._half_eye, hv - self._half_eye
        for j in range(n):
            B[1 + n + j] = reg(m0, d0, q, vp[j], zero)
            B[1 + 2 * n + j] = reg(m0, d0, q, vm[j], zero)
        return B.reshape(-1, 10 * n).dot(self._Pi).reshape(3 * n + 1, n, 1 + self.k)

    def composed(self, q, v) -> ModelTerms:
        """M̂, Ĉ, Ĝ and δM, δC, δG of eq 4 at (q, q̇)."""
        if self._models is not None:
            return self._composed_models(q, v)
        n = self.n
        S = self.sensitivity_stack(q, v)
        Mc = S[1 : n + 1]  # Mc[j, i] = (M e_j)_i: the transpose of M's layout
        Cc = S[n + 1 : 2 * n + 1] - S[2 * n + 1 :]
        M = Mc[:, :, 0].T
        if self._armature is not None:
            M = M + np.diag(self._armature)
        return ModelTerms(
            M,
            Cc[:, :, 0].T,
            S[0, :, 0],
            self.bound(Mc[:, :, 1:]).T,
            self.bound(Cc[:, :, 1:]).T,
            self.bound(S[0, :, 1:]),
        )

    def _composed_models(self, q, v) -> ModelTerms:
        # M, C, G are linear in π: with T_c at the box centre and T_i at the centre stepped by
        # r_i along θ_i, max |T(θ) - T̂| over the box = |T_c - T̂| + Σ_i |T_i - T_c|
        crba, coriolis, gravity = pin.crba, pin.computeCoriolisMatrix, pin.computeGeneralizedGravity
        assert self._models is not None  # the caller checked
        (m0, d0), steps = self._models[0], self._models[1:]
        M, C, G = crba(m0, d0, q), coriolis(m0, d0, q, v), gravity(m0, d0, q)
        Mc, Cc, Gc = M, C, G
        bM = bC = bG = None
        if not self.centred:
            (mc, dc), steps = steps[0], steps[1:]
            Mc, Cc, Gc = crba(mc, dc, q), coriolis(mc, dc, q, v), gravity(mc, dc, q)
            bM, bC, bG = abs(Mc - M), abs(Cc - C), abs(Gc - G)
        for mk, dk in steps:
            dM, dC, dG = abs(crba(mk, dk, q) - Mc), abs(coriolis(mk, dk, q, v) - Cc), abs(gravity(mk, dk, q) - Gc)
            if bM is None:
                bM, bC, bG = dM, dC, dG
            else:
                bM += dM
                bC += dC
                bG += dG
        if bM is None or bC is None or bG is None:  # nothing uncertain
            bM, bC, bG = np.zeros_like(M), np.zeros_like(C), np.zeros_like(G)
        return ModelTerms(M, C, G, bM, bC, bG)


class Uncertainty:
    """What is unknown about an arm, as intervals, and the bounds that follow.

    Args:
        robot: The reference arm: relative intervals and unlisted parameters refer to it.
        bodies: body (link or joint name) -> dict with any of ``mass`` (interval),
            ``com`` (dict axis -> interval, or 3 intervals), ``inertia`` (dict of entries
            ``xx, xy, yy, xz, yz, zz`` -> interval, or ``{"principal": [3 intervals]}`` about
            the reference's principal axes). An interval is ``(lo, hi)``, :class:`Rel` or
            ``"±X%"``.
        payloads: Unknown payloads (:class:`PayloadUncertainty`).
        disturbance: Bound δf̃ on the external joint disturbance, shape (n,) [N m], or a
            function of time t [s] returning one.
        nominal: Optional label -> θ̂ for the controller's model (default: the box centre).
        parameterization: ``"physical"`` (exact for fixed COM) or ``"dynamic"`` (the
            interval hull in Pinocchio's dynamic parameters: the paper's hand-made bounds).

    Attributes:
        n: Number of joints.
        names: Names of the uncertain coordinates θ, in order.
        lo, hi, center: The box and the nominal point θ̂, shape (k,).
    """

    def __init__(
        self,
        robot: Robot,
        bodies: Mapping[str, Mapping] | None = None,
        payloads: Sequence[PayloadUncertainty] = (),
        disturbance: Sequence[float] | Callable[[float], np.ndarray] | None = None,
        nominal: Mapping[str, float] | None = None,
        parameterization: str = "physical",
    ):
        if not isinstance(robot, Robot):
            raise InertialParameterError(f"robot must be a robust_impedance Robot (load_robot(...)), got {robot!r:.80}")
        if parameterization not in ("physical", "dynamic"):
            raise InertialParameterError(f"parameterization must be 'physical' or 'dynamic', got {parameterization!r}")
        self.robot = robot
        self.n = robot.n
        self.parameterization = parameterization
        if bodies is not None and not isinstance(bodies, Mapping):
            raise InertialParameterError(
                f"bodies must map a body (link or joint) name to its intervals, e.g. "
                f"{{'link2': {{'mass': '±20%'}}}}; got {bodies!r}"
            )
        if isinstance(payloads, (PayloadUncertainty, str, Mapping)) or not all(
            isinstance(p, PayloadUncertainty) for p in payloads
        ):
            raise InertialParameterError(f"payloads must be a list of PayloadUncertainty, got {payloads!r}")
        self._bodies_spec = dict(bodies or {})
        self._payload_spec = list(payloads)
        items: list[_Item] = []
        self._replaced: set[int] = set()  # joints whose body parameters come from θ
        for name, spec in self._bodies_spec.items():
            items.append(self._body_item(robot, name, spec))
        for p in self._payload_spec:
            items.append(self._payload_item(robot, p))
        self.items = items
        self.names = [f"{it.label}.{nm}" for it in items for nm in it.names]
        self.lo = np.concatenate([it.lo for it in items]) if items else np.zeros(0)
        self.hi = np.concatenate([it.hi for it in items]) if items else np.zeros(0)
        self.center = self._nominal_point(nominal)
        self.dl = self.lo - self.center
        self.dh = self.hi - self.center
        # P maps the k uncertain coordinates onto the robot's 10 n dynamic parameters.
        k = len(self.names)
        self.P = np.zeros((10 * self.n, k))
        col = 0
        for it in items:
            kk = it.P.shape[1]
            self.P[10 * (it.joint - 1) : 10 * it.joint, col : col + kk] += it.P
            col += kk
        self._disturbance = self._check_disturbance(disturbance)
        # for the methods below: one set of buffers (not thread-safe: use regressor_model() per thread)
        self._evaluator = self.regressor_model()

    # ------------------------------------------------------------------ building
    def _body_item(self, robot: Robot, name: str, spec: Mapping) -> _Item:
        j = body_index(robot, name)
        label = robot.body_names[j - 1]
        if not isinstance(spec, Mapping) or set(spec) - {"mass", "com", "inertia"}:
            raise InertialParameterError(
                f"bodies[{name!r}] must be a dict with keys among mass, com, inertia; got {spec!r}"
            )
        if j in self._replaced:
            raise InertialParameterError(f"body {name!r} is listed twice (as {robot.body_names[j - 1]!r})")
        self._replaced.add(j)
        ref = BodyInertia.from_pin(robot.model.inertias[j])
        return self._inertial_item(j, label, ref, spec)

    def _payload_item(self, robot: Robot, p: PayloadUncertainty) -> _Item:
        model = robot.model
        frame = model.frames[frame_id(model, p.frame)]
        if frame.parentJoint == 0:
            raise InertialParameterError(f"payload frame {p.frame!r} is fixed to the base")
        spec = {"mass": p.mass, "com": p.com, "inertia": p.inertia}
        return self._inertial_item(
            frame.parentJoint, f"payload@{p.frame}", BodyInertia(0.0), spec, placement=frame.placement
        )

    def _inertial_item(self, joint, label, ref: BodyInertia, spec, placement=None) -> _Item:
        """Intervals of one rigid body (in a frame placed at ``placement`` in the joint frame)
        -> an _Item in the joint frame's dynamic parameters.
        """
        X = pin.SE3.Identity() if placement is None else placement
        m_lo, m_hi = (
            _interval(spec["mass"], ref.mass, f"{label}.mass") if spec.get("mass") is not None else (ref.mass, ref.mass)
        )
        if m_lo < 0:
            raise InertialParameterError(f"{label}.mass: interval [{m_lo}, {m_hi}] allows a negative mass")
        com_box = self._com_box(spec.get("com"), ref.com, label)
        I_names, I_maps, I_lo, I_hi = self._inertia_box(spec.get("inertia"), ref.inertia, label)
        # The listed inertia coordinates replace the reference's; the rest of it stays fixed.
        I_fixed = ref.inertia - sum(
            (r * E for r, E in zip(self._ref_coords(ref.inertia, I_maps), I_maps, strict=True)), np.zeros((3, 3))
        )
        I_vertices = [
            I_fixed + sum((v * E for v, E in zip(vertex, I_maps, strict=True)), np.zeros((3, 3)))
            for vertex in itertools.product(*zip(I_lo, I_hi, strict=True))
        ]
        # Physical at every vertex of the inertia box means physical in all of it (convex set).
        for I in I_vertices:
            check_physical(m_lo, ref.com, I, f"{label} (a vertex of its inertia box)")

        def pi_of(m, c, I):
            return dynamic_parameters(m, c, I, X.rotation, X.translation)

        bounds = [("mass", m_lo, m_hi)] + [(f"com.{a}", *com_box[i]) for i, a in enumerate("xyz")]
        bounds += list(zip(I_names, I_lo, I_hi, strict=True))
        physical = _Physical(
            label,
            [nm for nm, lo, hi in bounds if hi > lo],
            np.array([lo for _, lo, hi in bounds if hi > lo]),
            np.array([hi for _, lo, hi in bounds if hi > lo]),
            {nm: lo for nm, lo, hi in bounds if hi == lo},
            list(I_names),
            I_fixed,
            list(I_maps),
            pi_of,
        )

        com_uncertain = any(lo != hi for lo, hi in com_box)
        if not com_uncertain and self.parameterization == "physical":
            # θ = (m, listed inertia coordinates): π = offset + P θ, linear since the COM is fixed.
            c = np.array([lo for lo, _ in com_box])
            P = np.column_stack([pi_of(1.0, c, np.zeros((3, 3)))] + [pi_of(0.0, c, E) for E in I_maps])
            return _Item(
                joint,
                label,
                ["mass"] + I_names,
                P,
                np.array([m_lo, *I_lo]),
                np.array([m_hi, *I_hi]),
                pi_of(0.0, c, I_fixed),
                physical,
            )
        # Dynamic hull: θ = the 10 dynamic parameters, over a sound enclosure of the box's image.
        R, p = X.rotation, X.translation
        m_iv = (m_lo, m_hi)
        c_w = np.array([R @ np.array(c) + p for c in itertools.product(*com_box)])  # affine: exact
        w = list(zip(c_w.min(0), c_w.max(0), strict=True))
        I_rot = np.array([R @ I @ R.T for I in I_vertices])  # linear in the box: exact per entry
        lo = np.empty(10)
        hi = np.empty(10)
        lo[0], hi[0] = m_iv
        mc = np.array([[m * cw for cw in c_w] for m in m_iv]).reshape(-1, 3)  # bilinear: vertices exact
        lo[1:4], hi[1:4] = mc.min(0), mc.max(0)
        for idx, (i, k) in zip(range(4, 10), ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2)), strict=True):
            base = (I_rot[:, i, k].min(), I_rot[:, i, k].max())
            if i == k:  # + m (c_a^2 + c_b^2) over the two other axes
                a, b = [ax for ax in range(3) if ax != i]
                sa, sb = self._square_range(*w[a]), self._square_range(*w[b])
                extra = (m_lo * (sa[0] + sb[0]), m_hi * (sa[1] + sb[1]))
            else:  # - m c_i c_k
                prod = _interval_product(w[i], w[k])
                neg = _interval_product(m_iv, prod)
                extra = (-neg[1], -neg[0])
            lo[idx], hi[idx] = base[0] + extra[0], base[1] + extra[1]
        dyn_names = ["m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz"]
        return _Item(joint, label, dyn_names, np.eye(10), lo, hi, np.zeros(10), physical)

    @staticmethod
    def _square_range(lo: float, hi: float) -> tuple[float, float]:
        """Range of c^2 for c in [lo, hi]."""
        lo2, hi2 = lo * lo, hi * hi
        return (0.0 if lo <= 0.0 <= hi else min(lo2, hi2)), max(lo2, hi2)

    @staticmethod
    def _com_box(spec, ref_com, label) -> list[tuple[float, float]]:
        box = [(float(c), float(c)) for c in ref_com]
        if spec is None:
            return box
        if isinstance(spec, (str, Rel)):  # the same interval on each axis
            return [_interval(spec, ref_com[i], f"{label}.com.{'xyz'[i]}", "length") for i in range(3)]
        if isinstance(spec, Mapping):
            for axis, iv in spec.items():
                if axis not in ("x", "y", "z"):
                    raise InertialParameterError(f"{label}.com: unknown axis {axis!r}; valid: x, y, z")
                i = "xyz".index(axis)
                box[i] = _interval(iv, ref_com[i], f"{label}.com.{axis}", "length")
            return box
        try:
            n = len(spec)
        except TypeError:
            raise InertialParameterError(
                f"{label}.com: give {{x = [lo, hi], ...}}, three intervals, or one for every axis ('±1cm'); "
                f"got {spec!r}"
            ) from None
        if n != 3:
            raise ShapeError(f"{label}.com", (3,), (n,))
        return [_interval(iv, ref_com[i], f"{label}.com.{'xyz'[i]}", "length") for i, iv in enumerate(spec)]

    @staticmethod
    def _ref_coords(I: np.ndarray, maps: list[np.ndarray]) -> list[float]:
        """Coordinates of I along each basis matrix (entries or principal directions)."""
        return [float(np.sum(I * E) / np.sum(E * E)) for E in maps]

    def _inertia_box(self, spec, ref_I, label):
        if spec is None:
            return [], [], [], []
        if isinstance(spec, (str, Rel)) or (isinstance(spec, Mapping) and set(spec) == {"scale"}):
            # the whole tensor at the COM scaled: I = s I_ref, s in the interval (physical for s >= 0)
            factor = spec if not isinstance(spec, Mapping) else spec["scale"]
            a, b = _interval(factor, 1.0, f"{label}.inertia (scale)", "factor")
            return ["Iscale"], [np.array(ref_I, dtype=float)], [a], [b]
        if not isinstance(spec, Mapping):
            raise InertialParameterError(
                f"{label}.inertia must be '±X%' (the tensor scaled), {{scale = [lo, hi]}}, a table of entries "
                f"(xx, xy, ...) or {{principal = [3 intervals]}}; got {spec!r}"
            )
        names, maps, lo, hi = [], [], [], []
        if "principal" in spec:
            if set(spec) != {"principal"}:
                raise InertialParameterError(f"{label}.inertia: give either 'principal' or entries, not both")
            ivs = spec["principal"]
            if len(ivs) != 3:
                raise ShapeError(f"{label}.inertia.principal", (3,), (len(ivs),))
            p, R = np.linalg.eigh(ref_I)
            for i in range(3):
                E = np.outer(R[:, i], R[:, i])
                a, b = _interval(ivs[i], p[i], f"{label}.inertia.principal[{i}]", "inertia")
                names.append(f"I{i + 1}")
                maps.append(E)
                lo.append(a)
                hi.append(b)
            return names, maps, lo, hi
        for entry, iv in spec.items():
            if entry not in _ENTRY_INDEX:
                raise InertialParameterError(
                    f"{label}.inertia: unknown entry {entry!r}; valid: {', '.join(_INERTIA_ENTRIES)}, principal"
                )
            i, k = _ENTRY_INDEX[entry]
            E = np.zeros((3, 3))
            E[i, k] = E[k, i] = 1.0
            a, b = _interval(iv, ref_I[i, k], f"{label}.inertia.{entry}", "inertia")
            names.append(f"I{entry}")
            maps.append(E)
            lo.append(a)
            hi.append(b)
        return names, maps, lo, hi

    def _nominal_point(self, nominal) -> np.ndarray:
        center = 0.5 * (self.lo + self.hi)
        for key, value in (nominal or {}).items():
            if key not in self.names:
                raise UnknownNameError("uncertain parameter", key, self.names)
            i = self.names.index(key)
            if not self.lo[i] <= value <= self.hi[i]:
                raise InertialParameterError(
                    f"nominal {key} = {value} lies outside its interval [{self.lo[i]}, {self.hi[i]}]"
                )
            center[i] = value
        return center

    def _check_disturbance(self, disturbance):
        if disturbance is None:
            return None
        if callable(disturbance):
            return disturbance
        try:
            d = np.asarray(disturbance, dtype=float)
        except (TypeError, ValueError):
            raise InertialParameterError(
                f"disturbance bound must be {self.n} numbers [N m] or a function of t, got {disturbance!r}"
            ) from None
        if d.shape != (self.n,):
            raise ShapeError("disturbance bound", (self.n,), d.shape)
        if np.any(d < 0) or not np.all(np.isfinite(d)):
            raise InertialParameterError(f"disturbance bound must be finite and >= 0, got {d}")
        return d

    # ------------------------------------------------------------------ models
    def parameters(self, theta: np.ndarray) -> np.ndarray:
        """The robot's 10 n dynamic parameters at a point θ of the box, shape (10 n,)."""
        pi = self.robot.dynamic_parameters()
        for j in self._replaced:  # bodies with intervals: rebuilt from θ
            pi[10 * (j - 1) : 10 * j] = 0.0
        for it in self.items:
            pi[10 * (it.joint - 1) : 10 * it.joint] += it.offset
        return pi + self.P @ theta

    def robot_at(self, theta: np.ndarray) -> Robot:
        """A copy of the reference robot whose parameters are θ (shape (k,))."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape != self.center.shape:
            raise ShapeError("theta", self.center.shape, theta.shape)
        pi = self.parameters(theta)
        model = self.robot.model.copy()
        for j in range(1, self.n + 1):
            model.inertias[j] = inertia_from_parameters(pi[10 * (j - 1) : 10 * j])
        return self.robot.copy(model=model, perturbations=self.robot.perturbations + (("uncertainty", theta.tolist()),))

    def nominal_robot(self) -> Robot:
        """The controller's model: the reference robot at the nominal point θ̂."""
        return self.robot_at(self.center)

    # ------------------------------------------------------------------ the physical box
    @property
    def physical_names(self) -> list[str]:
        """The varying physical parameters ("link2.mass", "link7.com.x", "payload@tcp.mass", ...)."""
        return [f"{it.label}.{nm}" for it in self.items if it.physical for nm in it.physical.names]

    @property
    def physical_lo(self) -> np.ndarray:
        """Lower ends of the physical box, one per :attr:`physical_names`."""
        return np.concatenate([it.physical.lo for it in self.items if it.physical] or [np.zeros(0)])

    @property
    def physical_hi(self) -> np.ndarray:
        """Upper ends of the physical box, one per :attr:`physical_names`."""
        return np.concatenate([it.physical.hi for it in self.items if it.physical] or [np.zeros(0)])

    def physical_parameters(self, values: npt.ArrayLike) -> np.ndarray:
        """The robot's 10 n dynamic parameters at a point of the physical box (one value per
        :attr:`physical_names`).

        Raises:
            InertialParameterError: the point is not a physical body (negative moments, the
                triangle inequality, a massless body with inertia), naming the body.
        """
        vals = np.asarray(values, dtype=float).reshape(-1)
        if vals.shape != (len(self.physical_names),):
            raise ShapeError("physical values", (len(self.physical_names),), vals.shape)
        pi = self.robot.dynamic_parameters()
        for j in self._replaced:
            pi[10 * (j - 1) : 10 * j] = 0.0
        at = 0
        for it in self.items:
            ph = it.physical
            assert ph is not None  # every item has its physical box
            k = len(ph.names)
            pi[10 * (it.joint - 1) : 10 * it.joint] += ph.block(vals[at : at + k])
            at += k
        return pi

    def robot_at_physical(self, values: npt.ArrayLike) -> Robot:
        """A copy of the reference robot at a point of the physical box (see :meth:`physical_parameters`)."""
        pi = self.physical_parameters(values)
        model = self.robot.model.copy()
        for j in range(1, self.n + 1):
            model.inertias[j] = inertia_from_parameters(pi[10 * (j - 1) : 10 * j])
        vals = np.asarray(values, dtype=float).reshape(-1).tolist()
        return self.robot.copy(model=model, perturbations=self.robot.perturbations + (("physical", vals),))

    def corner(self, which: str | Mapping[str, str] = "upper") -> np.ndarray:
        """A corner of the physical box: ``"upper"``, ``"lower"``, or parameter name ->
        ``"lower"`` / ``"upper"`` (the others upper). Names are those of :attr:`physical_names`.
        """
        lo, hi, names = self.physical_lo, self.physical_hi, self.physical_names
        if isinstance(which, str):
            if which not in ("upper", "lower"):
                raise InertialParameterError(f"a corner is 'upper', 'lower' or a table of those, got {which!r}")
            return (hi if which == "upper" else lo).copy()
        if not isinstance(which, Mapping):
            raise InertialParameterError(f"a corner is 'upper', 'lower' or a table of those, got {which!r}")
        out = hi.copy()
        for name, end in which.items():
            if name not in names:
                raise UnknownNameError("uncertain physical parameter", name, names)
            if end not in ("upper", "lower"):
                raise InertialParameterError(f"corner[{name!r}] must be 'lower' or 'upper', got {end!r}")
            if end == "lower":
                out[names.index(name)] = lo[names.index(name)]
        return out

    def physical_vertices(self) -> np.ndarray:
        """All corners of the physical box, shape (2^k, k) (k varying physical parameters;
        some may not be physical plants: :meth:`physical_parameters` says which).
        """
        lo, hi = self.physical_lo, self.physical_hi
        return np.array(
            [
                [h if b else lo_ for lo_, h, b in zip(lo, hi, bits, strict=True)]
                for bits in itertools.product((0, 1), repeat=len(lo))
            ]
        ).reshape(-1, len(lo))

    def vertices(self) -> np.ndarray:
        """All vertices of the box, shape (2^k', k) (k' the non-degenerate coordinates)."""
        free = np.flatnonzero(self.hi > self.lo)
        out = np.tile(self.center, (2 ** len(free), 1))
        for r, bits in enumerate(itertools.product((0, 1), repeat=len(free))):
            for i, b in zip(free, bits, strict=True):
                out[r, i] = self.hi[i] if b else self.lo[i]
        return out

    def sample(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """Uniform samples of θ in the box, shape (count, k)."""
        return rng.uniform(self.lo, self.hi, size=(count, len(self.lo)))

    # ------------------------------------------------------------------ bounds
    def regressor_model(
        self,
        pi_hat: np.ndarray | None = None,
        armature: npt.ArrayLike | None = None,
        theta_hat: np.ndarray | None = None,
    ) -> RegressorModel:
        """A :class:`RegressorModel` of this box: nominal terms (at ``pi_hat`` (10 n,), default
        the box's nominal point θ̂; ``armature`` (n,) default the reference robot's) and bounds
        from regressor calls, with its own buffers. ``theta_hat`` (k,) is the box coordinate
        of ``pi_hat`` (default the nominal point): the bound covers the box about it.
        """
        pi = self.parameters(self.center) if pi_hat is None else np.asarray(pi_hat, dtype=float)
        if pi.shape != (10 * self.n,):
            raise ShapeError("pi_hat", (10 * self.n,), pi.shape)
        th = self.center if theta_hat is None else np.asarray(theta_hat, dtype=float)
        return RegressorModel(
            self.robot.model,
            pi,
            self.P,
            self.lo - th,
            self.hi - th,
            None if armature is None else np.asarray(armature, dtype=float),
        )

    def coordinates_of(self, robot: Robot) -> np.ndarray:
        """The box coordinates θ (k,) of ``robot``'s inertial parameters (inside the box or not).

        Raises:
            InertialParameterError: ``robot`` differs from the box's reference arm other than
                along the box's coordinates (another body's parameters, the kinematics, the
                armature); the message names what differs.
        """
        if robot.n != self.n:
            raise InertialParameterError(f"the robot has {robot.n} joints, the uncertainty's reference arm {self.n}")
        ref = self.robot.model
        for j in range(1, self.n + 1):
            if not robot.model.jointPlacements[j].isApprox(ref.jointPlacements[j], 1e-9):
                raise InertialParameterError(
                    f"the robot and the uncertainty's reference arm differ in their kinematics (joint "
                    f"{ref.names[j]!r}): they are not the same arm"
                )
        if not np.allclose(robot.model.armature, ref.armature, rtol=1e-9, atol=1e-12):
            raise InertialParameterError(
                f"the robot's armature {np.asarray(robot.model.armature).tolist()} differs from the uncertainty's "
                f"reference {np.asarray(ref.armature).tolist()}; no bound covers that difference"
            )
        pi = robot.dynamic_parameters()
        d = pi - self.parameters(self.center)
        x = np.linalg.lstsq(self.P, d, rcond=None)[0] if self.P.shape[1] else np.zeros(0)
        resid = d - self.P @ x
        tol = 1e-9 * max(1.0, float(np.abs(pi).max()))
        if np.abs(resid).max(initial=0.0) > tol:
            bad = sorted({robot.body_names[i // 10] for i in np.flatnonzero(np.abs(resid) > tol)})
            raise InertialParameterError(
                f"the robot differs from the uncertainty's reference arm outside the stated box, on "
                f"{', '.join(repr(b) for b in bad)} (largest difference {np.abs(resid).max():.3g} in the dynamic "
                f"parameters): use uncertainty.nominal_robot() or robot_at(θ), or state intervals that cover it"
            )
        return self.center + x

    def contains(self, robot: Robot, tol: float = 1e-9) -> bool:
        """Whether ``robot``'s inertial parameters are those of a point of the box (a linear
        feasibility problem when several coordinates move the same body's parameters, such
        as a payload on a body with intervals); see :meth:`coordinates_of` for the errors.
        """
        from scipy.optimize import linprog

        th = self.coordinates_of(robot)
        slack = tol * np.maximum(1.0, np.abs(self.hi - self.lo))
        if np.all(th >= self.lo - slack) and np.all(th <= self.hi + slack):
            return True
        rows = np.flatnonzero(np.abs(self.P).max(axis=1) > 0)
        A, b = self.P[rows], (self.P @ th)[rows]
        scale = np.maximum(np.abs(A).max(axis=1), 1e-300)
        res = linprog(
            np.zeros(len(th)),
            A_eq=A / scale[:, None],
            b_eq=b / scale,
            bounds=list(zip(self.lo - slack, self.hi + slack, strict=True)),
            method="highs",
        )
        return bool(res.status == 0)

    def model_for(self, robot: Robot) -> RegressorModel:
        """The :class:`RegressorModel` of a controller whose model is ``robot``: its nominal
        terms are ``robot``'s and its bounds cover every plant of the box about ``robot``'s
        own parameters (sound whether or not ``robot`` is the box's nominal point, inside
        the box or not; docs/derivations.md D2).

        Raises:
            InertialParameterError: as :meth:`coordinates_of`: differences no bound covers.
        """
        return self.regressor_model(robot.dynamic_parameters(), robot.model.armature, self.coordinates_of(robot))

    def sensitivities(self, q, v) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """∂M/∂θ (n, n, k), ∂C/∂θ (n, n, k), ∂G/∂θ (n, k) at (q, q̇): 3n + 1 regressor calls."""
        n = self.n
        S = self._evaluator.sensitivity_stack(q, v)
        dM = S[1 : n + 1, :, 1:].transpose(1, 0, 2)
        dC = (S[n + 1 : 2 * n + 1, :, 1:] - S[2 * n + 1 :, :, 1:]).transpose(1, 0, 2)
        return dM.copy(), dC.copy(), S[0, :, 1:].copy()

    def joint_bounds(self, q, v) -> JointBounds:
        """δM(q), δC(q, q̇), δG(q) of eq 4 (element-wise, sound; exact for fixed-COM
        physical boxes).
        """
        t = self._evaluator.composed(q, v)
        return JointBounds(t.dM, t.dC, t.dG)

    def lumped_regressor(self, q, v, a, b) -> np.ndarray:
        """W with ΔM a + ΔC(q, v) b + ΔG = W Δθ, shape (n, k): two regressor calls."""
        return self._evaluator.lumped(q, v, a, b)[1].copy()

    def lumped(self, q, v, a, b) -> np.ndarray:
        """Bound on |ΔM a + ΔC(q, v) b + ΔG| element-wise, shape (n,) (docs/derivations.md D3).

        Never exceeds δM|a| + δC|b| + δG and is exact (attained at a vertex) for a
        fixed-COM physical box.
        """
        ev = self._evaluator
        return ev.bound(ev.lumped(q, v, a, b)[1])

    def disturbance(self, t: float) -> np.ndarray:
        """δf̃(t), shape (n,) [N m] (zeros when no disturbance bound was given)."""
        if self._disturbance is None:
            return np.zeros(self.n)
        if callable(self._disturbance):
            d = np.asarray(self._disturbance(t), dtype=float)
            if d.shape != (self.n,) or np.any(d < 0) or not np.all(np.isfinite(d)):
                raise InertialParameterError(f"disturbance bound at t={t} must be (n,) finite >= 0, got {d}")
            return d
        return self._disturbance

    @property
    def has_disturbance(self) -> bool:
        """Whether a disturbance bound δf̃ was given."""
        return self._disturbance is not None


def task_inertia_bound(dM: np.ndarray, Jinv: np.ndarray) -> np.ndarray:
    """Eq 8's δM(x) = |J⁻ᵀ| δM(q) |J⁻¹|, shape (m, m) (docs/derivations.md D5).

    Args:
        dM: δM(q), shape (n, n).
        Jinv: J⁻¹ (or a right inverse for a redundant arm), shape (n, m).
    """
    return abs(Jinv.T).dot(dM).dot(abs(Jinv))


def task_bounds(jb: JointBounds, Jinv: np.ndarray, Jdot: np.ndarray) -> TaskBounds:
    """Task-space images of the joint-space bounds, eq 8 (docs/derivations.md D5).

    δM(x) = |J⁻ᵀ| δM(q) |J⁻¹|, δC(x) = |J⁻ᵀ| δC(q) |J⁻¹| + |J⁻ᵀ| δM(q) |J⁻¹ J̇ J⁻¹|,
    δG(x) = |J⁻ᵀ| δG(q).

    Args:
        jb: Joint-space bounds.
        Jinv: J⁻¹ (or a right inverse for a redundant arm), shape (n, m).
        Jdot: J̇, shape (m, n).
    """
    aJinvT = np.abs(Jinv.T)
    dCx = aJinvT @ jb.dC @ np.abs(Jinv) + aJinvT @ jb.dM @ np.abs(Jinv @ Jdot @ Jinv)
    return TaskBounds(task_inertia_bound(jb.dM, Jinv), dCx, aJinvT @ jb.dG)


def composed_task_bound(
    jb: JointBounds | ModelTerms,
    Jinv: np.ndarray,
    Jdot: np.ndarray,
    xd_eq: np.ndarray,
    xdd_eq: np.ndarray,
    extra_a: np.ndarray | None = None,
    extra_v: np.ndarray | None = None,
) -> np.ndarray:
    """Eq 18's δT = δM(x) |ẍ_eq| + δC(x) |ẋ_eq| + δG(x) with the matrices of eq 8
    (:func:`task_bounds`), evaluated right to left with matrix-vector products only:
    ``|J⁻ᵀ| (δM (|J⁻¹| |ẍ_eq| + |J⁻¹ J̇ J⁻¹| |ẋ_eq| + a') + δC (|J⁻¹| |ẋ_eq| + v') + δG)``,
    shape (m,) [N].

    Args:
        jb: δM, δC, δG at the tick's state (:class:`JointBounds` or :class:`ModelTerms`).
        Jinv: J⁻¹ or a right inverse, shape (n, m); Jdot: J̇, shape (m, n).
        xd_eq, xdd_eq: ẋ_eq, ẍ_eq of eq 18, shape (m,).
        extra_a, extra_v: a', v' (n,): the parts of |q̈_r|, |q̇_r| that J⁻¹ ẍ_eq and J⁻¹ ẋ_eq
            do not see (a redundant arm's null-space motion, docs/derivations.md D5); None
            for a square J.
    """
    aJp = abs(Jinv)
    axd = abs(xd_eq)
    qa = aJp.dot(abs(xdd_eq)) + abs(Jinv.dot(Jdot.dot(Jinv))).dot(axd)
    qv = aJp.dot(axd)
    if extra_a is not None:
        qa += extra_a
    if extra_v is not None:
        qv += extra_v
    return aJp.T.dot(jb.dM.dot(qa) + jb.dC.dot(qv) + jb.dG)


def paper_uncertainty(robot: Robot, parameterization: str = "dynamic") -> Uncertainty:
    """The paper's section 4 uncertainty: m2 ∈ [0, 10] kg, I2 (about z at the COM) ∈ [0, 2]
    kg m^2, so m̂2 = 5 kg, Î2 = 1 kg m^2, δm2 = 5 kg, δI2 = 1 kg m^2.

    ``parameterization="dynamic"`` (default) gives exactly the paper's printed δM, δC, δG;
    ``"physical"`` gives the exact (tighter) bounds of the same box.
    """
    return Uncertainty(
        robot, bodies={"link2": {"mass": (0.0, 10.0), "inertia": {"zz": (0.0, 2.0)}}}, parameterization=parameterization
    )


# ---------------------------------------------------------------------- sub-boxes
def certified_box(
    uncertainty: Uncertainty | None, box: tuple[np.ndarray, np.ndarray] | None = None, raise_massless: bool = False
) -> tuple[tuple[np.ndarray, np.ndarray] | None, dict[str, tuple[float, float]]]:
    """The sub-box to certify: ``box`` if given; else the whole box, or with
    ``raise_massless`` each mass interval that starts at 0 raised to 5 % of its upper end (a
    massless body has no loop-rate gain set); and its description.
    """
    if uncertainty is None:
        return None, {}
    if box is None:
        lo, hi = uncertainty.lo.copy(), uncertainty.hi.copy()
        if raise_massless:
            for i, name in enumerate(uncertainty.names):
                if name.endswith((".mass", ".m")) and lo[i] <= 0.0 < hi[i]:
                    lo[i] = 0.05 * hi[i]
        box = (lo, hi)
    return box, {name: (float(a), float(b)) for name, a, b in zip(uncertainty.names, box[0], box[1], strict=True)}


def sub_box(uncertainty: Uncertainty, spec: Any) -> tuple[np.ndarray, np.ndarray]:
    """A sub-box of the uncertainty to certify: ``"box"`` for the stated box itself (as
    stated: no narrowing by ``design_tolerance``); or ``spec`` maps box parameter names
    (:attr:`~robust_impedance.arm.bounds.Uncertainty.names`) to ``(lo, hi)`` inside the box's own
    range; the others keep the stated ranges (a lower end of 0 included: the certificate puts
    the nearest regular plant in place of a degenerate vertex, and says so). ``(lo, hi)``
    arrays, one value per parameter, are checked the same way.

    Raises:
        ConfigurationError: an unknown name, a range that is not finite, reversed, or outside
            the box.
    """
    names = list(uncertainty.names)
    if isinstance(spec, str):
        if spec != "box":
            raise ConfigurationError(
                f"certify must be 'box' (the stated box) or map box parameters to [lo, hi], got {spec!r}"
            )
        return uncertainty.lo.copy(), uncertainty.hi.copy()
    if isinstance(spec, tuple) and len(spec) == 2 and not isinstance(spec[0], str):
        try:
            lo, hi = (np.asarray(x, dtype=float).reshape(-1) for x in spec)
        except (TypeError, ValueError):
            raise ConfigurationError(f"certify (lo, hi) must be arrays of numbers, got {spec!r:.80}") from None
        if lo.shape != (len(names),) or hi.shape != (len(names),):
            raise ConfigurationError(
                f"certify (lo, hi) must each have one value per box parameter ({len(names)}: {', '.join(names)})"
            )
        spec = {name: (a, b) for name, a, b in zip(names, lo, hi, strict=True)}
    if not isinstance(spec, Mapping):
        raise ConfigurationError(f"certify must map box parameters to [lo, hi], got {spec!r:.80}")
    lo, hi = uncertainty.lo.copy(), uncertainty.hi.copy()
    for name, rng in spec.items():
        if name not in names:
            raise ConfigurationError(
                f"certify: {name!r} is not a parameter of the box; its parameters: {', '.join(names)}"
            )
        try:
            a, b = (float(x) for x in rng)
        except (TypeError, ValueError):
            raise ConfigurationError(f"certify: {name} must be [lo, hi], got {rng!r}") from None
        i = names.index(name)
        if not (math.isfinite(a) and math.isfinite(b)) or a > b:
            raise ConfigurationError(f"certify: {name} must be [lo, hi] with finite lo <= hi, got [{a:g}, {b:g}]")
        if not (uncertainty.lo[i] - 1e-12 <= a <= b <= uncertainty.hi[i] + 1e-12):
            raise ConfigurationError(
                f"certify: {name} [{a:g}, {b:g}] must lie inside the box's "
                f"[{uncertainty.lo[i]:g}, {uncertainty.hi[i]:g}]"
            )
        lo[i], hi[i] = a, b
    return lo, hi


__all__ = [
    "JointBounds",
    "ModelTerms",
    "PayloadUncertainty",
    "RegressorModel",
    "Rel",
    "TaskBounds",
    "Uncertainty",
    "box_bound",
    "certified_box",
    "composed_task_bound",
    "paper_uncertainty",
    "sub_box",
    "task_bounds",
    "task_inertia_bound",
    "worst_case",
]
