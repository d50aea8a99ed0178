"""The intervals a user states what is unknown with, and the box coordinates they become: one
body's (or payload's) mass, centre of mass and inertia intervals, parsed (``[lo, hi]``,
``'±X%'``, ``'±X <unit>'``, :class:`Rel`) and mapped onto Pinocchio's dynamic parameters, in
the physical or the dynamic parameterisation (docs/derivations.md D1).
"""

from __future__ import annotations

import itertools
import re
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from robust_impedance.arm.inertia import (
    BodyInertia,
    check_physical,
    dynamic_parameters,
)
from robust_impedance.errors import InertialParameterError, ShapeError

_INERTIA_ENTRIES = ("xx", "xy", "yy", "xz", "yz", "zz")  # Pinocchio's dynamic-parameter order


#: Units accepted in interval strings, per kind of quantity: name -> factor to SI.
UNITS: dict[str, dict[str, float]] = {
    "length": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "mass": {"kg": 1.0, "g": 1e-3},
    "inertia": {"kg m^2": 1.0, "kg m2": 1.0, "kgm^2": 1.0, "kgm2": 1.0},
    "factor": {},
}


_ENTRY_INDEX = {"xx": (0, 0), "xy": (0, 1), "yy": (1, 1), "xz": (0, 2), "yz": (1, 2), "zz": (2, 2)}


@dataclass(frozen=True)
class Rel:
    """A relative interval: the reference value ± ``fraction`` of its magnitude.

    ``Rel(0.2)`` on a 10 kg mass is [8, 12] kg. Strings ``"±20%"`` or ``"20%"`` mean the same.
    """

    fraction: float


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


def _interval_product(a: tuple[float, float], b: tuple[float, float]) -> tuple[float, float]:
    """Range of x y for x in [a0, a1], y in [b0, b1]."""
    p = (a[0] * b[0], a[0] * b[1], a[1] * b[0], a[1] * b[1])
    return min(p), max(p)


def _inertial_item(parameterization: str, joint, label, ref: BodyInertia, spec, placement=None) -> _Item:
    """Intervals of one rigid body (in a frame placed at ``placement`` in the joint frame)
    -> an _Item in the joint frame's dynamic parameters.
    """
    X = pin.SE3.Identity() if placement is None else placement
    m_lo, m_hi = (
        _interval(spec["mass"], ref.mass, f"{label}.mass") if spec.get("mass") is not None else (ref.mass, ref.mass)
    )
    if m_lo < 0:
        raise InertialParameterError(f"{label}.mass: interval [{m_lo}, {m_hi}] allows a negative mass")
    com_box = _com_box(spec.get("com"), ref.com, label)
    I_names, I_maps, I_lo, I_hi = _inertia_box(spec.get("inertia"), ref.inertia, label)
    # The listed inertia coordinates replace the reference's; the rest of it stays fixed.
    I_fixed = ref.inertia - sum(
        (r * E for r, E in zip(_ref_coords(ref.inertia, I_maps), I_maps, strict=True)), np.zeros((3, 3))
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
    if not com_uncertain and parameterization == "physical":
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
            sa, sb = _square_range(*w[a]), _square_range(*w[b])
            extra = (m_lo * (sa[0] + sb[0]), m_hi * (sa[1] + sb[1]))
        else:  # - m c_i c_k
            prod = _interval_product(w[i], w[k])
            neg = _interval_product(m_iv, prod)
            extra = (-neg[1], -neg[0])
        lo[idx], hi[idx] = base[0] + extra[0], base[1] + extra[1]
    dyn_names = ["m", "mcx", "mcy", "mcz", "Ixx", "Ixy", "Iyy", "Ixz", "Iyz", "Izz"]
    return _Item(joint, label, dyn_names, np.eye(10), lo, hi, np.zeros(10), physical)


def _square_range(lo: float, hi: float) -> tuple[float, float]:
    """Range of c^2 for c in [lo, hi]."""
    lo2, hi2 = lo * lo, hi * hi
    return (0.0 if lo <= 0.0 <= hi else min(lo2, hi2)), max(lo2, hi2)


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
            f"{label}.com: give {{x = [lo, hi], ...}}, three intervals, or one for every axis ('±1cm'); got {spec!r}"
        ) from None
    if n != 3:
        raise ShapeError(f"{label}.com", (3,), (n,))
    return [_interval(iv, ref_com[i], f"{label}.com.{'xyz'[i]}", "length") for i, iv in enumerate(spec)]


def _ref_coords(I: np.ndarray, maps: list[np.ndarray]) -> list[float]:
    """Coordinates of I along each basis matrix (entries or principal directions)."""
    return [float(np.sum(I * E) / np.sum(E * E)) for E in maps]


def _inertia_box(spec, ref_I, label):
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
