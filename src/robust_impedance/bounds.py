"""Uncertainty bounds: parameter intervals to element-wise bounds δM, δC, δG (eqs 4 and 8).

A user states what is unknown about an arm as intervals on physical parameters: per body
(mass, centre of mass per axis, inertia at the COM by entries or principal moments) and per
unknown payload at a frame, plus a bound on the external disturbance f̃(t). From these,
:class:`Uncertainty` computes, at any state,

- the joint-space bounds of eq 4: |M - M̂| <= δM(q), |C - Ĉ| <= δC(q, q̇), |G - Ĝ| <= δG(q),
  element-wise, for every parameter vector in the box (:meth:`Uncertainty.joint_bounds`);
- their task-space images of eq 8 (:func:`task_bounds`);
- a lumped bound on |ΔM a + ΔC b + ΔG| for given vectors a, b (:meth:`Uncertainty.lumped`),
  which is never looser than δM|a| + δC|b| + δG (DESIGN.md note 5).

How the bounds are computed (DESIGN.md notes 4-5). M, C (Christoffel form) and G are linear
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
import re
from dataclasses import dataclass
from typing import Callable, Mapping, NamedTuple, Sequence

import numpy as np
import pinocchio as pin

from .errors import InertialParameterError, ShapeError, UnknownNameError
from .inertia import BodyInertia, body_index, check_physical, dynamic_parameters
from .robot import Robot

_INERTIA_ENTRIES = ("xx", "xy", "yy", "xz", "yz", "zz")  # Pinocchio's dynamic-parameter order
_ENTRY_INDEX = {"xx": (0, 0), "xy": (0, 1), "yy": (1, 1), "xz": (0, 2), "yz": (1, 2), "zz": (2, 2)}


@dataclass(frozen=True)
class Rel:
    """A relative interval: the reference value ± ``fraction`` of its magnitude.

    ``Rel(0.2)`` on a 10 kg mass is [8, 12] kg. Strings ``"±20%"`` or ``"20%"`` mean the same.
    """

    fraction: float


def _interval(spec, reference: float, what: str) -> tuple[float, float]:
    """Parse one interval spec into absolute (lo, hi)."""
    if isinstance(spec, str):
        m = re.fullmatch(r"\s*(?:±|\+-|\+/-)?\s*([0-9.eE+-]+)\s*%\s*", spec)
        if not m:
            raise InertialParameterError(f"{what}: cannot read interval {spec!r}; use (lo, hi), 'X%' or '±X%'")
        spec = Rel(float(m.group(1)) / 100.0)
    if isinstance(spec, Rel):
        if not np.isfinite(spec.fraction) or spec.fraction < 0:
            raise InertialParameterError(f"{what}: relative interval must be >= 0, got {spec.fraction}")
        half = abs(reference) * spec.fraction
        return reference - half, reference + half
    try:
        lo, hi = (float(v) for v in spec)
    except (TypeError, ValueError) as exc:
        raise InertialParameterError(f"{what}: interval must be (lo, hi), Rel(f) or 'X%', got {spec!r}") from exc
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


class _Item(NamedTuple):
    """One uncertain block: π of joint ``joint`` gets ``P @ θ`` added (θ in [lo, hi])."""

    joint: int
    label: str
    names: list[str]
    P: np.ndarray  # (10, k)
    lo: np.ndarray  # (k,)
    hi: np.ndarray  # (k,)
    offset: np.ndarray  # (10,): the part of π that does not move with θ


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


def worst_case(W: np.ndarray, dl: np.ndarray, dh: np.ndarray) -> np.ndarray:
    """max over Δθ ∈ [dl, dh] of |W Δθ|, element-wise over the leading axes of W.

    Args:
        W: Shape (..., k): linear forms in the k uncertain coordinates.
        dl, dh: Box of Δθ, shape (k,), dl <= 0 <= dh.
    """
    a, b = W * dl, W * dh
    return np.maximum(np.maximum(a, b).sum(-1), -np.minimum(a, b).sum(-1))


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
        if parameterization not in ("physical", "dynamic"):
            raise InertialParameterError(
                f"parameterization must be 'physical' or 'dynamic', got {parameterization!r}")
        self.robot = robot
        self.n = robot.n
        self.parameterization = parameterization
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
            self.P[10 * (it.joint - 1): 10 * it.joint, col: col + kk] += it.P
            col += kk
        # Only the regressor columns of uncertain bodies matter.
        self._cols = np.flatnonzero(np.any(self.P != 0, axis=1))
        self._Pc = np.ascontiguousarray(self.P[self._cols])
        self._disturbance = self._check_disturbance(disturbance)
        self._model = robot.model
        self._data = robot.model.createData()
        self._zero = np.zeros(self.n)
        self._eye = np.eye(self.n)

    # ------------------------------------------------------------------ building
    def _body_item(self, robot: Robot, name: str, spec: Mapping) -> _Item:
        j = body_index(robot, name)
        label = robot.body_names[j - 1]
        if not isinstance(spec, Mapping) or set(spec) - {"mass", "com", "inertia"}:
            raise InertialParameterError(
                f"bodies[{name!r}] must be a dict with keys among mass, com, inertia; got {spec!r}")
        if j in self._replaced:
            raise InertialParameterError(f"body {name!r} is listed twice (as {robot.body_names[j - 1]!r})")
        self._replaced.add(j)
        ref = BodyInertia.from_pin(robot.model.inertias[j])
        return self._inertial_item(j, label, ref, spec)

    def _payload_item(self, robot: Robot, p: PayloadUncertainty) -> _Item:
        model = robot.model
        if not model.existFrame(p.frame):
            raise UnknownNameError("frame", p.frame, [f.name for f in model.frames])
        frame = model.frames[model.getFrameId(p.frame)]
        if frame.parentJoint == 0:
            raise InertialParameterError(f"payload frame {p.frame!r} is fixed to the base")
        spec = {"mass": p.mass, "com": p.com, "inertia": p.inertia}
        return self._inertial_item(frame.parentJoint, f"payload@{p.frame}", BodyInertia(0.0), spec,
                                   placement=frame.placement)

    def _inertial_item(self, joint, label, ref: BodyInertia, spec, placement=None) -> _Item:
        """Intervals of one rigid body (in a frame placed at ``placement`` in the joint frame)
        -> an _Item in the joint frame's dynamic parameters."""
        X = pin.SE3.Identity() if placement is None else placement
        m_lo, m_hi = (_interval(spec["mass"], ref.mass, f"{label}.mass") if spec.get("mass") is not None
                      else (ref.mass, ref.mass))
        if m_lo < 0:
            raise InertialParameterError(f"{label}.mass: interval [{m_lo}, {m_hi}] allows a negative mass")
        com_box = self._com_box(spec.get("com"), ref.com, label)
        I_names, I_maps, I_lo, I_hi = self._inertia_box(spec.get("inertia"), ref.inertia, label)
        # The listed inertia coordinates replace the reference's; the rest of it stays fixed.
        I_fixed = ref.inertia - sum((r * E for r, E in zip(self._ref_coords(ref.inertia, I_maps), I_maps)),
                                    np.zeros((3, 3)))
        I_vertices = [I_fixed + sum((v * E for v, E in zip(vertex, I_maps)), np.zeros((3, 3)))
                      for vertex in itertools.product(*zip(I_lo, I_hi))]
        # Physical at every vertex of the inertia box means physical in all of it (convex set).
        for I in I_vertices:
            check_physical(m_lo, ref.com, I, f"{label} (a vertex of its inertia box)")

        def pi_of(m, c, I):
            return dynamic_parameters(m, c, I, X.rotation, X.translation)

        com_uncertain = any(lo != hi for lo, hi in com_box)
        if not com_uncertain and self.parameterization == "physical":
            # θ = (m, listed inertia coordinates): π = offset + P θ, linear since the COM is fixed.
            c = np.array([lo for lo, _ in com_box])
            P = np.column_stack([pi_of(1.0, c, np.zeros((3, 3)))] + [pi_of(0.0, c, E) for E in I_maps])
            return _Item(joint, label, ["mass"] + I_names, P, np.array([m_lo, *I_lo]), np.array([m_hi, *I_hi]),
                         pi_of(0.0, c, I_fixed))
        # Dynamic hull: θ = the 10 dynamic parameters, over a sound enclosure of the box's image.
        R, p = X.rotation, X.translation
        m_iv = (m_lo, m_hi)
        c_w = np.array([R @ np.array(c) + p for c in itertools.product(*com_box)])  # affine: exact
        w = list(zip(c_w.min(0), c_w.max(0)))
        I_rot = np.array([R @ I @ R.T for I in I_vertices])  # linear in the box: exact per entry
        lo = np.empty(10)
        hi = np.empty(10)
        lo[0], hi[0] = m_iv
        mc = np.array([[m * cw for cw in c_w] for m in m_iv]).reshape(-1, 3)  # bilinear: vertices exact
        lo[1:4], hi[1:4] = mc.min(0), mc.max(0)
        for idx, (i, k) in zip(range(4, 10), ((0, 0), (0, 1), (1, 1), (0, 2), (1, 2), (2, 2))):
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
        return _Item(joint, label, dyn_names, np.eye(10), lo, hi, np.zeros(10))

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
        if isinstance(spec, Mapping):
            for axis, iv in spec.items():
                if axis not in ("x", "y", "z"):
                    raise InertialParameterError(f"{label}.com: unknown axis {axis!r}; valid: x, y, z")
                i = "xyz".index(axis)
                box[i] = _interval(iv, ref_com[i], f"{label}.com.{axis}")
            return box
        if len(spec) != 3:
            raise ShapeError(f"{label}.com", (3,), (len(spec),))
        return [_interval(iv, ref_com[i], f"{label}.com.{'xyz'[i]}") for i, iv in enumerate(spec)]

    @staticmethod
    def _ref_coords(I: np.ndarray, maps: list[np.ndarray]) -> list[float]:
        """Coordinates of I along each basis matrix (entries or principal directions)."""
        return [float(np.sum(I * E) / np.sum(E * E)) for E in maps]

    def _inertia_box(self, spec, ref_I, label):
        if spec is None:
            return [], [], [], []
        if not isinstance(spec, Mapping):
            raise InertialParameterError(f"{label}.inertia must be a dict of entries or {{'principal': [...]}}")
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
                a, b = _interval(ivs[i], p[i], f"{label}.inertia.principal[{i}]")
                names.append(f"I{i + 1}")
                maps.append(E)
                lo.append(a)
                hi.append(b)
            return names, maps, lo, hi
        for entry, iv in spec.items():
            if entry not in _ENTRY_INDEX:
                raise InertialParameterError(
                    f"{label}.inertia: unknown entry {entry!r}; valid: {', '.join(_INERTIA_ENTRIES)}, principal")
            i, k = _ENTRY_INDEX[entry]
            E = np.zeros((3, 3))
            E[i, k] = E[k, i] = 1.0
            a, b = _interval(iv, ref_I[i, k], f"{label}.inertia.{entry}")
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
                    f"nominal {key} = {value} lies outside its interval [{self.lo[i]}, {self.hi[i]}]")
            center[i] = value
        return center

    def _check_disturbance(self, disturbance):
        if disturbance is None:
            return None
        if callable(disturbance):
            return disturbance
        d = np.asarray(disturbance, dtype=float)
        if d.shape != (self.n,):
            raise ShapeError("disturbance bound", (self.n,), d.shape)
        if np.any(d < 0) or not np.all(np.isfinite(d)):
            raise InertialParameterError(f"disturbance bound must be finite and >= 0, got {d}")
        return d

    # ------------------------------------------------------------------ models
    def parameters(self, theta: np.ndarray) -> np.ndarray:
        """The robot's 10 n dynamic parameters at a point θ of the box, shape (10 n,)."""
        pi = np.concatenate([self.robot.model.inertias[j].toDynamicParameters() for j in range(1, self.n + 1)])
        for j in self._replaced:  # bodies with intervals: rebuilt from θ
            pi[10 * (j - 1): 10 * j] = 0.0
        for it in self.items:
            pi[10 * (it.joint - 1): 10 * it.joint] += it.offset
        return pi + self.P @ theta

    def robot_at(self, theta: np.ndarray) -> Robot:
        """A copy of the reference robot whose parameters are θ (shape (k,))."""
        theta = np.asarray(theta, dtype=float)
        if theta.shape != self.center.shape:
            raise ShapeError("theta", self.center.shape, theta.shape)
        pi = self.parameters(theta)
        model = self.robot.model.copy()
        for j in range(1, self.n + 1):
            model.inertias[j] = pin.Inertia.FromDynamicParameters(pi[10 * (j - 1): 10 * j])
        return self.robot.copy(model=model, perturbations=self.robot.perturbations + (("uncertainty", theta.tolist()),))

    def nominal_robot(self) -> Robot:
        """The controller's model: the reference robot at the nominal point θ̂."""
        return self.robot_at(self.center)

    def vertices(self) -> np.ndarray:
        """All vertices of the box, shape (2^k', k) (k' the non-degenerate coordinates)."""
        free = np.flatnonzero(self.hi > self.lo)
        out = np.tile(self.center, (2 ** len(free), 1))
        for r, bits in enumerate(itertools.product((0, 1), repeat=len(free))):
            for i, b in zip(free, bits):
                out[r, i] = self.hi[i] if b else self.lo[i]
        return out

    def sample(self, rng: np.random.Generator, count: int) -> np.ndarray:
        """Uniform samples of θ in the box, shape (count, k)."""
        return rng.uniform(self.lo, self.hi, size=(count, len(self.lo)))

    # ------------------------------------------------------------------ bounds
    def _regressor(self, q, v, a) -> np.ndarray:
        return pin.computeJointTorqueRegressor(self._model, self._data, q, v, a)[:, self._cols]

    def sensitivities(self, q, v) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """∂M/∂θ (n, n, k), ∂C/∂θ (n, n, k), ∂G/∂θ (n, k) at (q, q̇): 3n + 1 regressor calls."""
        n, Pc, zero, eye = self.n, self._Pc, self._zero, self._eye
        Y0 = self._regressor(q, zero, zero)
        dG = Y0 @ Pc
        dM = np.empty((n, n, Pc.shape[1]))
        dC = np.empty((n, n, Pc.shape[1]))
        for j in range(n):
            e = eye[j]
            dM[:, j] = (self._regressor(q, zero, e) - Y0) @ Pc
            dC[:, j] = (self._regressor(q, 0.5 * (v + e), zero) - self._regressor(q, 0.5 * (v - e), zero)) @ Pc
        return dM, dC, dG

    def joint_bounds(self, q, v) -> JointBounds:
        """δM(q), δC(q, q̇), δG(q) of eq 4 (element-wise, sound; exact for fixed-COM
        physical boxes)."""
        dM, dC, dG = self.sensitivities(q, v)
        return JointBounds(worst_case(dM, self.dl, self.dh), worst_case(dC, self.dl, self.dh),
                           worst_case(dG, self.dl, self.dh))

    def lumped_regressor(self, q, v, a, b) -> np.ndarray:
        """W with ΔM a + ΔC(q, v) b + ΔG = W Δθ, shape (n, k): three regressor calls."""
        zero = self._zero
        Y = (self._regressor(q, 0.5 * (v + b), a) - self._regressor(q, 0.5 * (v - b), zero)
             + self._regressor(q, zero, zero))
        return Y @ self._Pc

    def lumped(self, q, v, a, b) -> np.ndarray:
        """Bound on |ΔM a + ΔC(q, v) b + ΔG| element-wise, shape (n,) (DESIGN.md note 5).

        Never exceeds δM|a| + δC|b| + δG and is exact (attained at a vertex) for a
        fixed-COM physical box.
        """
        return worst_case(self.lumped_regressor(q, v, a, b), self.dl, self.dh)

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
        return self._disturbance is not None


def task_bounds(jb: JointBounds, Jinv: np.ndarray, Jdot: np.ndarray) -> TaskBounds:
    """Task-space images of the joint-space bounds, eq 8.

    δM(x) = |J⁻ᵀ| δM(q) |J⁻¹|, δC(x) = |J⁻ᵀ| δC(q) |J⁻¹| + |J⁻ᵀ| δM(q) |J⁻¹ J̇ J⁻¹|,
    δG(x) = |J⁻ᵀ| δG(q).

    Args:
        jb: Joint-space bounds.
        Jinv: J⁻¹ (or a right inverse for a redundant arm), shape (n, m).
        Jdot: J̇, shape (m, n).
    """
    aJinvT = np.abs(Jinv.T)
    aJinv = np.abs(Jinv)
    dMx = aJinvT @ jb.dM @ aJinv
    dCx = aJinvT @ jb.dC @ aJinv + aJinvT @ jb.dM @ np.abs(Jinv @ Jdot @ Jinv)
    return TaskBounds(dMx, dCx, aJinvT @ jb.dG)


def paper_uncertainty(robot: Robot, parameterization: str = "dynamic") -> Uncertainty:
    """The paper's section 4 uncertainty: m2 ∈ [0, 10] kg, I2 (about z at the COM) ∈ [0, 2]
    kg m^2, so m̂2 = 5 kg, Î2 = 1 kg m^2, δm2 = 5 kg, δI2 = 1 kg m^2.

    ``parameterization="dynamic"`` (default) gives exactly the paper's printed δM, δC, δG;
    ``"physical"`` gives the exact (tighter) bounds of the same box.
    """
    return Uncertainty(robot, bodies={"link2": {"mass": (0.0, 10.0), "inertia": {"zz": (0.0, 2.0)}}},
                       parameterization=parameterization)


__all__ = [
    "JointBounds",
    "PayloadUncertainty",
    "Rel",
    "TaskBounds",
    "Uncertainty",
    "paper_uncertainty",
    "task_bounds",
    "worst_case",
]
