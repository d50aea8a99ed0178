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

import copy
import itertools
import math
from collections.abc import Callable, Mapping, Sequence
from typing import Any

import numpy as np
import numpy.typing as npt

from robust_impedance.arm.inertia import (
    BodyInertia,
    body_index,
    inertia_from_parameters,
)
from robust_impedance.arm.intervals import (  # noqa: F401 (the module's names, here as before the split)
    _ENTRY_INDEX,
    _HOW,
    _INERTIA_ENTRIES,
    UNITS,
    PayloadUncertainty,
    Rel,
    _com_box,
    _inertia_box,
    _inertial_item,
    _interval,
    _interval_product,
    _Item,
    _Physical,
    _ref_coords,
    _square_range,
)
from robust_impedance.arm.regressor_model import (  # noqa: F401 (the module's names, here as before the split)
    ModelTerms,
    RegressorModel,
    box_bound,
    worst_case,
)
from robust_impedance.arm.robot import Robot, frame_id
from robust_impedance.arm.task_bounds import (  # noqa: F401 (the module's names, here as before the split)
    JointBounds,
    TaskBounds,
    composed_task_bound,
    task_bounds,
    task_inertia_bound,
)
from robust_impedance.errors import ConfigurationError, InertialParameterError, ShapeError, UnknownNameError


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
        return _inertial_item(self.parameterization, j, label, ref, spec)

    def _payload_item(self, robot: Robot, p: PayloadUncertainty) -> _Item:
        model = robot.model
        frame = model.frames[frame_id(model, p.frame)]
        if frame.parentJoint == 0:
            raise InertialParameterError(f"payload frame {p.frame!r} is fixed to the base")
        spec = {"mass": p.mass, "com": p.com, "inertia": p.inertia}
        return _inertial_item(
            self.parameterization,
            frame.parentJoint,
            f"payload@{p.frame}",
            BodyInertia(0.0),
            spec,
            placement=frame.placement,
        )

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

    # ------------------------------------------------------------------ a narrowed box
    def narrowed(self, lo: npt.ArrayLike, hi: npt.ArrayLike) -> Uncertainty:
        """The same uncertainty on the sub-box [lo, hi] of its coordinates (k,) each (the
        set-membership estimator's narrowed box, docs/derivations.md D25): its nominal point
        the sub-box's centre, its bounds, vertices and samples the sub-box's, the same
        reference arm, disturbance bound and parameterization; its physical box narrowed as
        :meth:`physical_box` says.

        Raises:
            ConfigurationError: not (k,) each, not finite, reversed, or not inside this box.
        """
        k = len(self.names)
        try:
            a, b = (np.asarray(x, dtype=float).reshape(-1) for x in (lo, hi))
        except (TypeError, ValueError):
            raise ConfigurationError(f"a narrowed box is (lo, hi), {k} numbers each") from None
        if a.shape != (k,) or b.shape != (k,) or not (np.all(np.isfinite(a)) and np.all(np.isfinite(b))):
            raise ConfigurationError(f"a narrowed box is (lo, hi), {k} finite numbers each ({', '.join(self.names)})")
        slack = 1e-9 * np.maximum(1.0, np.abs(self.hi - self.lo))
        if np.any(a > b) or np.any(a < self.lo - slack) or np.any(b > self.hi + slack):
            bad = [self.names[i] for i in np.flatnonzero((a > b) | (a < self.lo - slack) | (b > self.hi + slack))]
            raise ConfigurationError(f"the narrowed box must be a sub-box of this one; not so on {', '.join(bad)}")
        out = copy.copy(self)
        out.lo, out.hi = np.maximum(a, self.lo), np.minimum(b, self.hi)
        out.center = 0.5 * (out.lo + out.hi)
        out.dl, out.dh = out.lo - out.center, out.hi - out.center
        plo, phi = self.physical_box(out.lo, out.hi)
        items, at, start = [], 0, 0
        for it in self.items:
            width, ph = len(it.names), it.physical
            if ph is not None:
                kk = len(ph.names)
                ph = ph._replace(lo=plo[at : at + kk].copy(), hi=phi[at : at + kk].copy())
                at += kk
            items.append(it._replace(lo=out.lo[start : start + width], hi=out.hi[start : start + width], physical=ph))
            start += width
        out.items = items
        out._evaluator = out.regressor_model()
        return out

    def physical_box(self, lo: npt.ArrayLike, hi: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
        """The physical box (one interval per :attr:`physical_names`) of a sub-box [lo, hi] of
        the coordinates: sound, never wider than the stated physical box. A coordinate that is
        a physical parameter itself (a mass; an inertia coordinate of a fixed-COM body) takes
        its sub-box interval; a body's mass in the dynamic hull takes the hull's mass
        coordinate; the others (a COM or an inertia seen only through the hull's products)
        keep their stated intervals.
        """
        a, b = np.asarray(lo, dtype=float), np.asarray(hi, dtype=float)
        plo, phi = self.physical_lo.copy(), self.physical_hi.copy()
        index = {name: i for i, name in enumerate(self.names)}
        at, start = 0, 0
        for it in self.items:
            ph = it.physical
            if ph is None:
                start += len(it.names)
                continue
            for j, name in enumerate(ph.names):
                own = index.get(f"{it.label}.{name}")
                if own is None and name == "mass" and it.names and it.names[0] != "mass":
                    own = start  # the dynamic hull: its first coordinate is the mass
                if own is not None:
                    plo[at + j] = max(plo[at + j], a[own])
                    phi[at + j] = min(phi[at + j], b[own])
            at += len(ph.names)
            start += len(it.names)
        return plo, phi


def paper_uncertainty(robot: Robot, parameterization: str = "dynamic") -> Uncertainty:
    """The paper's section 4 uncertainty: m2 ∈ [0, 10] kg, I2 (about z at the COM) ∈ [0, 2]
    kg m^2, so m̂2 = 5 kg, Î2 = 1 kg m^2, δm2 = 5 kg, δI2 = 1 kg m^2.

    ``parameterization="dynamic"`` (default) gives exactly the paper's printed δM, δC, δG;
    ``"physical"`` gives the exact (tighter) bounds of the same box.
    """
    return Uncertainty(
        robot, bodies={"link2": {"mass": (0.0, 10.0), "inertia": {"zz": (0.0, 2.0)}}}, parameterization=parameterization
    )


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
