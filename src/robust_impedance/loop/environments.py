"""Environments the simulated arm touches: free space, an elastic wall, a rigid wall.

Each computes, for the plant at (q, q̇) with applied joint torque τ (minus any external
disturbance), the joint acceleration q̈ and the force F (3,) [N] that the robot's contact
point exerts on the environment, in world axes (the paper's sign: eq 1 has + Jᵀ F on the
left, the environment pushes back with -F).

Walls are planes placed anywhere: a ``point`` on the undeformed surface and a unit ``normal``
pointing *into* the wall (the direction the robot pushes). Penetration is
``normal · (p - point)``.

Friction (docs/derivations.md D9-D10) is Coulomb, f_t = μ |f_n| sgn(v_t), along the contact
point's tangential velocity v_t, with sgn regularised as v_t / sqrt(|v_t|² + v_s²) with the
stated velocity scale ``v_s`` [m/s] (default 0.01 m/s): a smooth model with no stiction, so
at rest on the wall the friction vanishes.

Environments are pure: :meth:`Environment.dynamics` is a function of the plant state, the
torque and the environment's discrete *mode* (a rigid wall's contact state; None for the
others), which the plant holds. Contact events (a rigid wall's release and impacts) happen
only in :meth:`Environment.commit`, after a plant step, which also gives the force a sensor
reads at the new state (docs/derivations.md D10-D11).
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from robust_impedance._checks import as_vector
from robust_impedance.arm.robot import as_6xn
from robust_impedance.compat import deprecated
from robust_impedance.controllers.impedance import DesiredImpedance
from robust_impedance.errors import ConfigurationError
from robust_impedance.loop import kernel


class PlantState(NamedTuple):
    """The plant quantities an environment needs (filled by the simulator)."""

    model: pin.Model
    data: pin.Data
    frame_id: int


class Contact(NamedTuple):
    """The contact point's kinematics at one plant state, and the force if the state alone
    sets it.

    Attributes:
        placement: The contact frame's placement (world).
        J: Its linear Jacobian (3, n), world axes (None in free space).
        velocity: Its linear velocity (3,) [m/s] (None in free space).
        force: Force on the environment (3,) [N], or None when it depends on the torque
            (a constraint).
    """

    placement: pin.SE3
    J: np.ndarray | None
    velocity: np.ndarray | None
    force: np.ndarray | None


class StageLaw(NamedTuple):
    """How the plant's integrator may evaluate an environment whose force is a function of the
    state alone at its inner stages, without :meth:`Environment.dynamics`'s Python around
    Pinocchio's calls (docs/derivations.md D23).

    Attributes:
        kinematic: The force needs the contact frame's kinematics (an elastic wall); False:
            there is no force (free space), q̈ is ``aba`` under τ.
        params: The arguments of :func:`~robust_impedance.loop.kernel.elastic_stage` after
            (J6, position, q̇, τ) and before its outputs: n, n·point, k_e, b_e, μ, v_s, frozen.
    """

    kinematic: bool
    params: tuple[np.ndarray, float, float, float, float, float, int]


_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_NO_FORCE = np.zeros(3)
_NO_FORCE.flags.writeable = False


def _frame_jacobian(ps: PlantState, q) -> tuple[pin.SE3, np.ndarray]:
    """Contact frame placement and its 6-D ``LOCAL_WORLD_ALIGNED`` Jacobian (6, n): one
    ``computeJointJacobians`` pass (it includes the forward kinematics of q).
    """
    model, data, fid = ps.model, ps.data, ps.frame_id
    pin.computeJointJacobians(model, data, q)
    placement = pin.updateFramePlacement(model, data, fid)
    J6 = pin.getFrameJacobian(model, data, fid, _LWA)
    return placement, (J6 if J6.ndim == 2 else as_6xn(J6))  # as_6xn only for a one-joint arm: the stages' hot path


def law_stage(
    ps: PlantState,
    q: np.ndarray,
    v: np.ndarray,
    tau: np.ndarray,
    params: tuple[np.ndarray, float, float, float, float, float, int],
    applied: np.ndarray,
    F: np.ndarray,
) -> tuple[np.ndarray, bool]:
    """q̈ (n,) [rad/s²] at one integration stage against a state-determined law
    (:class:`StageLaw` ``params``; docs/derivations.md D23): the contact frame's kinematics,
    :func:`~robust_impedance.loop.kernel.elastic_stage` into the buffers ``applied`` (n,) and
    ``F`` (3,) [N], and ``aba`` under τ - Jᵀ F; and whether there is a force (False: F untouched).
    """
    placement, J6 = _frame_jacobian(ps, q)
    normal, offset, k_e, b_e, mu, v_s, frozen = params
    model, data = ps.model, ps.data
    if kernel.elastic_stage(J6, placement.translation, v, tau, normal, offset, k_e, b_e, mu, v_s, frozen, applied, F):
        return pin.aba(model, data, q, v, applied), True
    return pin.aba(model, data, q, v, tau), False


def _held_terms(ps: PlantState, q, v, tau) -> tuple[pin.SE3, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """What the rigid wall's held contact needs of Pinocchio at (q, q̇, τ): the contact frame's
    placement, its 6-D ``LOCAL_WORLD_ALIGNED`` Jacobian (6, n), its classical acceleration at
    q̈ = 0 (3,) [m/s²], q̈_free = M⁻¹ (τ - h) (``aba``) and M⁻¹ (``computeMinverse``).
    """
    model, data, fid = ps.model, ps.data, ps.frame_id
    pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
    pin.computeJointJacobians(model, data)  # from the placements just computed
    placement = pin.updateFramePlacement(model, data, fid)
    J6 = as_6xn(pin.getFrameJacobian(model, data, fid, _LWA))
    drift = pin.getFrameClassicalAcceleration(model, data, fid, _LWA).linear
    return placement, J6, drift, pin.aba(model, data, q, v, tau), pin.computeMinverse(model, data, q)


def _frame_kinematics(ps: PlantState, q, v) -> tuple[pin.SE3, np.ndarray, np.ndarray]:
    """Contact frame placement, linear Jacobian (3, n) and velocity (3,), world axes."""
    placement, J6 = _frame_jacobian(ps, q)
    J = J6[:3]
    return placement, J, J.dot(v)


class Surface(NamedTuple):
    """What a plane surface is, as generic code (a scenario's task, a plant that builds it in
    another engine, a viewer) needs it, never the class that models it.

    Attributes:
        point: A point on the plane (3,) [m, world].
        normal: Unit normal (3,), the direction the arm pushes the surface in.
        stiffness: Its stiffness along the normal [N/m] (inf: rigid).
        friction: Coulomb coefficient μ.
        damping: Its damping along the normal [N s/m] (0 for a rigid one).
    """

    point: np.ndarray
    normal: np.ndarray
    stiffness: float
    friction: float
    damping: float = 0.0

    @property
    def rigid(self) -> bool:
        """Whether the surface is rigid (a constraint, not a spring)."""
        return not math.isfinite(self.stiffness)


class Environment:
    """Base class. Subclasses implement :meth:`contact` and :meth:`dynamics`; what generic code
    asks of one is declared here: :attr:`surface` (the plane, if it is one), :attr:`touches`
    (whether it can push on the arm), :attr:`state_determined` with :meth:`force` (a force set
    by the contact point's position and velocity, which another engine can apply), and
    :attr:`stiffness` and :attr:`holds`.

    The plant calls :meth:`initial_mode` once at reset, :meth:`contact` once per state it
    reaches (for the sensor, the record and the integrator's first stage), :meth:`dynamics`
    at each integration stage (passing the state's contact to the first stage so that nothing
    is computed twice), and :meth:`commit` after each integration step.
    """

    kind = "environment"
    #: Whether :meth:`commit` may change anything (False: the plant need not call it).
    has_events = True

    @contextmanager
    def frozen(self, position: np.ndarray, mode: Any = None) -> Iterator[None]:
        """Within the block, the contact stays in the mode it has at a point at ``position``
        [m] with ``mode`` (in contact, or free), whatever the perturbed states do: the one
        mode's smooth map, which the loop's linearisation is about (docs/derivations.md D19).
        Nothing to freeze here.
        """
        yield

    def initial_mode(self, ps: PlantState, q: np.ndarray, v: np.ndarray) -> Any:
        """The discrete mode at the start of a run (None for an environment without one)."""
        return None

    def stage_law(self) -> StageLaw | None:
        """The law the integrator's inner stages may evaluate directly, now (a frozen contact
        included), when the force is a function of the state alone; None (here, and for a
        constraint): the plant calls :meth:`dynamics`. Both give the same q̈ and F.
        """
        return None

    def in_contact_at(self, position: np.ndarray, mode: Any) -> bool:
        """Whether a point at ``position`` [m] (with ``mode``) is in contact (never, here)."""
        return False

    def contact(self, ps: PlantState, q: np.ndarray, v: np.ndarray) -> Contact:
        """The contact point's kinematics (and state-determined force) at (q, q̇)."""
        pin.forwardKinematics(ps.model, ps.data, q)
        return Contact(pin.updateFramePlacement(ps.model, ps.data, ps.frame_id), None, None, _NO_FORCE)

    def dynamics(
        self,
        ps: PlantState,
        q: np.ndarray,
        v: np.ndarray,
        tau: np.ndarray,
        mode: Any = None,
        contact: Contact | None = None,
    ) -> tuple[np.ndarray, np.ndarray]:
        """q̈ (n,) [rad/s²] and F (3,) [N] on the environment at (q, q̇) under joint torque τ
        in ``mode``; a pure function of its arguments (``contact``: this state's
        :meth:`contact`, if already computed).
        """
        raise NotImplementedError

    def commit(
        self, ps: PlantState, q: np.ndarray, v: np.ndarray, tau: np.ndarray, mode: Any
    ) -> tuple[np.ndarray, np.ndarray, Any, np.ndarray | None]:
        """Discrete events after a plant step that ended at (q, q̇) under the held torque τ.

        Returns:
            (q, q̇, mode) after the events, and the force (3,) [N] a sensor reads at the new
            state under the held torque, or None when it is the state's :meth:`contact` force.
        """
        return q, v, mode, None

    def initial_reading(self, contact: Contact) -> np.ndarray:
        """The force (3,) [N] a sensor reads at the start of a run, before any torque: the
        state's contact force (zero for a constraint, whose force depends on the torque).
        """
        return _NO_FORCE if contact.force is None else contact.force

    @property
    def stiffness(self) -> float | None:
        """The stiffness the force path sees [N/m]: an elastic wall's k_e, inf for a rigid wall,
        None in free space (docs/derivations.md D15).
        """
        return None

    @property
    def holds(self) -> bool:
        """Whether the surface holds the point on it whatever the force's sign (a bilateral
        rigid wall: its normal is a constraint, not a force the arm can lose).
        """
        return False

    @property
    def surface(self) -> Surface | None:
        """The plane the arm touches (:class:`Surface`), or None when the environment is none
        (free space, or a shape that is not a plane).
        """
        return None

    @property
    def touches(self) -> bool:
        """Whether the environment can push on the arm (False only where nothing is there)."""
        return True

    @property
    def state_determined(self) -> bool:
        """Whether :meth:`force` gives the contact force from the contact point's position
        and velocity alone (a spring; not a constraint, whose force depends on the torque).
        """
        return False

    def force(self, p: npt.ArrayLike, vel: npt.ArrayLike) -> np.ndarray:
        """F (3,) [N] the robot exerts on the environment at contact position p (3,) [m] and
        velocity vel (3,) [m/s], where :attr:`state_determined`.

        Raises:
            ConfigurationError: the force is not set by the point's state.
        """
        raise ConfigurationError(f"{type(self).__name__}'s force is not set by the contact point's state alone")

    def to_dict(self) -> dict:
        """A JSON-ready description (``type`` and the parameters)."""
        return {"type": self.kind}


_FREE_LAW = StageLaw(False, (_NO_FORCE, 0.0, 0.0, 0.0, 0.0, 0.0, 0))  # (no law's parameters)


class FreeSpace(Environment):
    """No contact: F = 0."""

    kind = "free"
    has_events = False

    def dynamics(self, ps, q, v, tau, mode=None, contact=None):
        """Free motion: ``aba``."""
        return pin.aba(ps.model, ps.data, q, v, tau), _NO_FORCE

    def stage_law(self) -> StageLaw:
        """No force: ``aba`` under τ."""
        return _FREE_LAW

    @property
    def touches(self) -> bool:
        """Nothing is there."""
        return False

    @property
    def state_determined(self) -> bool:
        """F = 0 whatever the state."""
        return True

    def force(self, p: npt.ArrayLike, vel: npt.ArrayLike) -> np.ndarray:
        """No force."""
        return _NO_FORCE


def _three(value: npt.ArrayLike, what: str) -> np.ndarray:
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ConfigurationError(f"{what} must be 3 numbers [m], got {value!r}") from None
    if arr.shape != (3,) or not np.all(np.isfinite(arr)):
        raise ConfigurationError(f"{what} must be 3 finite numbers, got {value!r}")
    return arr


def _number(value: Any, what: str, lo: float, strict: bool) -> float:
    ok = isinstance(value, numbers.Real) and not isinstance(value, bool) and math.isfinite(value)
    if not ok or (value <= lo if strict else value < lo):
        raise ConfigurationError(f"{what} must be a finite number {'>' if strict else '>='} {lo:g}, got {value!r}")
    return float(value)


class _Wall(Environment):
    def __init__(
        self, point: npt.ArrayLike, normal: npt.ArrayLike, friction: float = 0.0, velocity_scale: float = 0.01
    ):
        self.point = _three(point, "wall point")
        normal = _three(normal, "wall normal")
        norm = np.linalg.norm(normal)
        if not norm > 0 or not np.all(np.isfinite(normal)):
            raise ConfigurationError(f"wall normal must be a non-zero 3-vector, got {normal}")
        self.normal = normal / norm
        self.mu = _number(friction, "friction coefficient", 0.0, strict=False)
        self.v_s = _number(velocity_scale, "friction velocity scale [m/s]", 0.0, strict=True)
        self._offset = float(self.normal.dot(self.point))
        self._n = tuple(self.normal.tolist())
        #: None: contacts come and go; True: held in contact; False: held free (:meth:`frozen`).
        self._frozen: bool | None = None

    @property
    def surface(self) -> Surface:
        """The wall's plane, stiffness and friction."""
        k = self.stiffness
        assert k is not None  # a wall's: k_e, or inf for a rigid one
        return Surface(self.point.copy(), self.normal.copy(), float(k), self.mu, self.normal_damping)

    @property
    def normal_damping(self) -> float:
        """The wall's damping along its normal [N s/m] (none here)."""
        return 0.0

    def in_contact_at(self, position: np.ndarray, mode: Any) -> bool:
        """Whether a point at ``position`` [m] (with ``mode``) is in contact: on or in the surface."""
        return self.penetration(position) >= -1e-9

    @contextmanager
    def frozen(self, position: np.ndarray, mode: Any = None) -> Iterator[None]:
        """The contact held in its mode at ``position``: in contact (a spring or constraint
        that may pull, a one-sided wall's release and the elastic wall's edge ignored) or free
        (no contact, no impact).
        """
        self._frozen = self.in_contact_at(as_vector(position, 3, "position"), mode)
        try:
            yield
        finally:
            self._frozen = None

    def penetration(self, p) -> float:
        """Depth [m] of point p past the undeformed surface (> 0 inside the wall)."""
        return float(self.normal.dot(p)) - self._offset

    def _slip_direction(self, vel):
        """Regularised sgn of the tangential velocity, (3,)."""
        n = self.normal
        vt = vel - n.dot(vel) * n
        return vt * (1.0 / math.sqrt(vt.dot(vt) + self.v_s * self.v_s))

    def to_dict(self) -> dict:
        return {
            "type": self.kind,
            "point": self.point.tolist(),
            "normal": self.normal.tolist(),
            "friction": self.mu,
            "velocity_scale": self.v_s,
        }


class ElasticWall(_Wall):
    """Unilateral elastic wall (eq 30, section 4's first simulation).

    f_n = k_e · penetration (+ b_e · penetration rate) while penetrating, zero otherwise;
    f_t = μ |f_n| sgn(v_t) (regularised, see the module docstring).

    Args:
        point: A point of the undeformed surface (3,) [m].
        normal: Unit normal into the wall (3,).
        stiffness: k_e [N/m].
        friction: μ.
        damping: b_e [N s/m] (default 0, as in the paper).
        velocity_scale: v_s [m/s] of the regularised sgn.
    """

    kind = "elastic"
    has_events = False

    def __init__(
        self,
        point: npt.ArrayLike,
        normal: npt.ArrayLike,
        stiffness: float,
        friction: float = 0.0,
        damping: float = 0.0,
        velocity_scale: float = 0.01,
    ):
        super().__init__(point, normal, friction, velocity_scale)
        self.k_e = _number(stiffness, "wall stiffness [N/m]", 0.0, strict=True)
        self.b_e = _number(damping, "wall damping [N s/m]", 0.0, strict=False)

    @property
    def stiffness(self) -> float:
        """k_e [N/m]."""
        return self.k_e

    @property
    def normal_damping(self) -> float:
        """b_e [N s/m]."""
        return self.b_e

    def _law(self) -> tuple[np.ndarray, float, float, float, float, float, int]:
        """The compiled law's parameters: n, n·point, k_e, b_e, μ, v_s and the frozen mode
        (-1 contacts come and go, 1 held in contact, 0 held free).
        """
        frozen = self._frozen
        return self.normal, self._offset, self.k_e, self.b_e, self.mu, self.v_s, -1 if frozen is None else int(frozen)

    @property
    def state_determined(self) -> bool:
        """A spring: the force is the state's."""
        return True

    def force(self, p, vel) -> np.ndarray:
        """F (3,) [N] the robot exerts on the wall at contact position p and velocity vel.

        With v_t = vel - (n·vel) n, f_t = μ f_n v_t / sqrt(|v_t|² + v_s²), so
        F = f_n n + g v_t = (f_n - g n·vel) n + g vel with g = μ f_n / sqrt(|v_t|² + v_s²),
        compiled (:func:`~robust_impedance.loop.kernel.elastic_force`; tests/oracles.py states it
        on Python floats, the tests' oracle).
        """
        return self._force_at(np.asarray(p, dtype=float), np.asarray(vel, dtype=float))

    def _force_at(self, p: np.ndarray, vel: np.ndarray) -> np.ndarray:
        """:meth:`force` of float arrays (3,), compiled."""
        out = np.empty(3)
        if not kernel.elastic_force(*self._law(), p, vel, out):
            return _NO_FORCE
        return out

    def force_reference(self, p, vel) -> np.ndarray:
        """Deprecated (until 0.3): :meth:`force` itself (its Python form is the tests' oracle,
        tests/oracles.py).
        """
        deprecated("ElasticWall.force_reference")
        return self.force(p, vel)

    def contact(self, ps, q, v):
        """Kinematics and the (state-determined) force at (q, q̇)."""
        placement, J, vel = _frame_kinematics(ps, q, v)
        return Contact(placement, J, vel, self._force_at(placement.translation, vel))

    def stage_law(self) -> StageLaw:
        """The compiled law (:func:`~robust_impedance.loop.kernel.elastic_stage`) of
        :meth:`dynamics`'s inner stages.
        """
        return StageLaw(True, self._law())

    def dynamics(self, ps, q, v, tau, mode=None, contact=None):
        """``aba`` under τ - Jᵀ F."""
        if contact is None:  # the integrator's inner stages: the kinematics, then one compiled call
            F = np.empty(3)
            a, pushed = law_stage(ps, q, v, tau, self._law(), np.empty(v.shape[0]), F)
            return a, F if pushed else _NO_FORCE
        J, F = contact.J, contact.force
        if F is _NO_FORCE:
            return pin.aba(ps.model, ps.data, q, v, tau), F
        return pin.aba(ps.model, ps.data, q, v, tau - J.T.dot(F)), F

    def to_dict(self) -> dict:
        """Type, geometry, friction, stiffness and damping."""
        return {**super().to_dict(), "stiffness": self.k_e, "damping": self.b_e}


class RigidWall(_Wall):
    """Rigid wall: the contact point is held on the plane by a constraint (eqs 34-36, section
    4's second simulation), with Coulomb friction that depends on the normal force.

    While in contact, q̈ and the normal force λ solve, together,
    ``M q̈ + h + (n + μ t̂)ᵀ J λ = τ`` and ``nᵀ J q̈ + nᵀ J̇ q̇ = -2ω nᵀ J q̇ - ω² depth``
    (Baumgarte stabilisation with rate ω [1/s]); the friction direction t̂ is folded into the
    constraint force so that f_t = μ |λ| t̂ exactly.

    A unilateral wall (the default) releases the contact when λ would pull (λ < 0) and re-makes
    it, with an inelastic impact, when the point reaches the plane again. A ``bilateral`` one
    is the paper's holonomic constraint Φ(x) = 0 (eq 34): the point stays on the plane and λ
    may take either sign.

    Args:
        point: A point of the plane (3,) [m].
        normal: Unit normal into the wall (3,).
        friction: μ.
        velocity_scale: v_s [m/s] of the regularised sgn.
        baumgarte: ω [1/s] of the drift stabilisation (default 50).
        bilateral: Hold the point on the plane whatever the sign of λ (default False).
    """

    kind = "rigid"

    def __init__(
        self,
        point: npt.ArrayLike,
        normal: npt.ArrayLike,
        friction: float = 0.0,
        velocity_scale: float = 0.01,
        baumgarte: float = 50.0,
        bilateral: bool = False,
    ):
        super().__init__(point, normal, friction, velocity_scale)
        self.omega = _number(baumgarte, "Baumgarte rate [1/s]", 0.0, strict=False)
        if not isinstance(bilateral, bool):
            raise ConfigurationError(f"bilateral must be true or false, got {bilateral!r}")
        self.bilateral = bilateral

    @property
    def stiffness(self) -> float:
        """A rigid wall's: inf."""
        return math.inf

    @property
    def holds(self) -> bool:
        """A bilateral wall holds the point on the plane."""
        return self.bilateral

    def in_contact_at(self, position: np.ndarray, mode: Any) -> bool:
        """The rigid wall's contact is its mode's."""
        return bool(mode is not None and mode.in_contact)

    def initial_mode(self, ps, q, v) -> RigidMode:
        """In contact when the point is on (or in) the plane, or always for a bilateral wall."""
        placement, _, _ = _frame_kinematics(ps, q, v)
        return RigidMode(self.bilateral or self.penetration(placement.translation) >= -1e-9, 1.0)

    def contact(self, ps, q, v):
        """Kinematics; the force depends on the torque (None)."""
        placement, J, vel = _frame_kinematics(ps, q, v)
        return Contact(placement, J, vel, None)

    def _constrained(self, ps: PlantState, q, v, tau, sign: float):
        """q̈, λ, the force direction and the sign used, for the contact held (the KKT system
        of docs/derivations.md D10, friction folded in; the bilateral sign resolved):
        Pinocchio's calls, then :func:`~robust_impedance.loop.kernel.rigid_constraint`
        (tests/oracles.py states it in numpy, the tests' oracle).
        """
        placement, J, drift, a_free, Minv = _held_terms(ps, q, v, tau)
        a, direction = np.empty(v.shape[0]), np.empty(3)
        lam, sign = kernel.rigid_constraint(
            J, drift, placement.translation, v, a_free, Minv, self.normal, self._offset, self.omega, self.mu,
            self.v_s, sign, self.bilateral, a, direction,
        )  # fmt: skip
        return a, lam, direction, sign

    def constrained_reference(self, ps: PlantState, q, v, tau, sign: float):
        """Deprecated (until 0.3): :meth:`_constrained` itself (its numpy form is the tests'
        oracle, tests/oracles.py).
        """
        deprecated("RigidWall.constrained_reference")
        return self._constrained(ps, q, v, tau, sign)

    def dynamics(self, ps, q, v, tau, mode=None, contact=None):
        """Constrained dynamics while in contact (free motion if a one-sided wall would pull)."""
        mode = mode or RigidMode(True, 1.0)
        if not mode.in_contact:
            return pin.aba(ps.model, ps.data, q, v, tau), _NO_FORCE
        a, lam, direction, _ = self._constrained(ps, q, v, tau, mode.sign if self.bilateral else 1.0)
        if not self.bilateral and lam < 0.0 and self._frozen is None:  # the wall would pull: free motion
            return pin.aba(ps.model, ps.data, q, v, tau), _NO_FORCE
        return a, lam * direction

    def commit(self, ps, q, v, tau, mode):
        """Release (a one-sided wall whose multiplier would pull at the new state), impact
        (the point back on the plane, approaching: inelastic, M-weighted), the bilateral
        friction sign; the sensor reads the constraint force at the new state under τ.
        """
        if mode.in_contact:
            _, lam, direction, sign = self._constrained(ps, q, v, tau, mode.sign if self.bilateral else 1.0)
            if not self.bilateral and lam < 0.0 and self._frozen is None:
                return q, v, RigidMode(False, mode.sign), _NO_FORCE
            return q, v, RigidMode(True, sign), lam * direction
        model, data = ps.model, ps.data
        placement, J, vel = _frame_kinematics(ps, q, v)
        if self._frozen is None and self.penetration(placement.translation) >= 0.0 and self.normal @ vel > 0.0:
            # inelastic impact: remove the approaching normal velocity, M-weighted
            Jn = self.normal @ J
            Minv_Jn = np.linalg.solve(pin.crba(model, data, q), Jn)
            v = v - Minv_Jn * (Jn @ v) / (Jn @ Minv_Jn)
            return q, v, RigidMode(True, mode.sign), _NO_FORCE
        return q, v, mode, _NO_FORCE

    def to_dict(self) -> dict:
        """Type, geometry, friction, Baumgarte rate and sidedness."""
        return {**super().to_dict(), "baumgarte": self.omega, "bilateral": self.bilateral}


class RigidMode(NamedTuple):
    """A rigid wall's discrete state, held by the plant.

    Attributes:
        in_contact: Whether the constraint is active.
        sign: Sign of the last normal force (a bilateral wall's friction opposes slip with
            μ |λ|).
    """

    in_contact: bool
    sign: float


ENVIRONMENTS: dict[str, type[Environment]] = {"free": FreeSpace, "elastic": ElasticWall, "rigid": RigidWall}


def environment_from_dict(d: dict) -> Environment:
    """Rebuild an environment from :meth:`Environment.to_dict` output (the constructors'
    own defaults fill what the dict lacks). Deprecated: build the environment with its class.
    """
    deprecated("environment_from_dict")
    d = dict(d)
    kind = d.pop("type", None)
    if kind not in ENVIRONMENTS:
        raise ConfigurationError(f"unknown environment type {kind!r}; valid: {', '.join(ENVIRONMENTS)}")
    try:
        return ENVIRONMENTS[kind](**d)
    except TypeError as exc:
        raise ConfigurationError(f"environment {kind!r}: {exc}") from None


def contact_stiffness(environment: Environment | None) -> float | None:
    """The stiffness the force path sees [N/m] (:attr:`Environment.stiffness`; None for none)."""
    return None if environment is None else environment.stiffness


def constrained_axes(
    environment: Environment | None, force_axes: Iterable[int] | DesiredImpedance | None
) -> tuple[int, ...]:
    """The force axes a bilateral rigid wall holds (the arm cannot leave it); empty otherwise.
    ``force_axes`` as the impedance itself is 0.1's form, deprecated.
    """
    if isinstance(force_axes, DesiredImpedance):
        deprecated("constrained_axes(environment, impedance)")
        force_axes = force_axes.force_axes
    if environment is not None and environment.holds:
        return tuple(force_axes or ())
    return ()


__all__ = [
    "ENVIRONMENTS",
    "Contact",
    "ElasticWall",
    "Environment",
    "FreeSpace",
    "PlantState",
    "RigidMode",
    "RigidWall",
    "StageLaw",
    "Surface",
    "constrained_axes",
    "contact_stiffness",
    "environment_from_dict",
    "law_stage",
]
