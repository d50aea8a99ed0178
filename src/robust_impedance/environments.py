"""Environments the simulated arm touches: free space, an elastic wall, a rigid wall.

Each computes, for the plant at (q, q̇) with applied joint torque τ (minus any external
disturbance), the joint acceleration q̈ and the force F (3,) [N] that the robot's contact
point exerts on the environment, in world axes (the paper's sign: eq 1 has + Jᵀ F on the
left, the environment pushes back with -F).

Walls are planes placed anywhere: a ``point`` on the undeformed surface and a unit ``normal``
pointing *into* the wall (the direction the robot pushes). Penetration is
``normal · (p - point)``.

Friction (DESIGN.md notes 10-11) is Coulomb, f_t = μ |f_n| sgn(v_t), along the contact
point's tangential velocity v_t, with sgn regularised as v_t / sqrt(|v_t|² + v_s²) with the
stated velocity scale ``v_s`` [m/s] (default 0.01 m/s): a smooth model with no stiction, so
at rest on the wall the friction vanishes.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from .errors import ConfigurationError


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


_LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
_NO_FORCE = np.zeros(3)
_NO_FORCE.flags.writeable = False


def _frame_kinematics(ps: PlantState, q, v) -> tuple[pin.SE3, np.ndarray, np.ndarray]:
    """Contact frame placement, linear Jacobian (3, n) and velocity (3,), world axes: one
    ``computeJointJacobians`` pass (it includes the forward kinematics of q)."""
    model, data, fid = ps.model, ps.data, ps.frame_id
    pin.computeJointJacobians(model, data, q)
    placement = pin.updateFramePlacement(model, data, fid)
    J = pin.getFrameJacobian(model, data, fid, _LWA)[:3]
    return placement, J, J.dot(v)


class Environment:
    """Base class. Subclasses implement :meth:`contact` and :meth:`dynamics`.

    The simulator calls, per control tick, :meth:`contact` at the tick's state (for the
    record and the sensor), :meth:`measure`, then :meth:`dynamics` at each integration stage,
    passing the tick's contact to the first stage so that nothing is computed twice.
    """

    kind = "environment"

    def reset(self, ps: PlantState, q, v) -> None:
        """Called once at the start of a run."""

    def contact(self, ps: PlantState, q, v) -> Contact:
        """The contact point's kinematics (and state-determined force) at (q, q̇)."""
        pin.forwardKinematics(ps.model, ps.data, q)
        return Contact(pin.updateFramePlacement(ps.model, ps.data, ps.frame_id), None, None, _NO_FORCE)

    def dynamics(self, ps: PlantState, q, v, tau, contact: Contact | None = None) -> tuple[np.ndarray, np.ndarray]:
        """q̈ (n,) and F (3,) [N] on the environment, at (q, q̇) under joint torque τ
        (``contact``: this state's :meth:`contact`, if already computed)."""
        raise NotImplementedError

    def after_step(self, ps: PlantState, q, v) -> tuple[np.ndarray, np.ndarray]:
        """Discrete events after a plant step (impacts); returns (q, v)."""
        return q, v

    def measure(self, ps: PlantState, q, v, contact: Contact | None = None) -> np.ndarray:
        """The force (3,) [N] a sensor reads at a control tick, before the tick's torque is
        known: the state's contact force, or for a constraint the last one computed."""
        return np.zeros(3)

    def to_dict(self) -> dict:
        return {"type": self.kind}


class FreeSpace(Environment):
    """No contact: F = 0."""

    kind = "free"

    def dynamics(self, ps, q, v, tau, contact=None):
        return pin.aba(ps.model, ps.data, q, v, tau), _NO_FORCE


class _Wall(Environment):
    def __init__(self, point, normal, friction: float = 0.0, velocity_scale: float = 0.01):
        self.point = np.asarray(point, dtype=float).reshape(3)
        normal = np.asarray(normal, dtype=float).reshape(3)
        norm = np.linalg.norm(normal)
        if not norm > 0 or not np.all(np.isfinite(normal)):
            raise ConfigurationError(f"wall normal must be a non-zero 3-vector, got {normal}")
        self.normal = normal / norm
        if not (np.isfinite(friction) and friction >= 0):
            raise ConfigurationError(f"friction coefficient must be >= 0, got {friction}")
        if not (np.isfinite(velocity_scale) and velocity_scale > 0):
            raise ConfigurationError(f"friction velocity scale must be > 0 m/s, got {velocity_scale}")
        self.mu = float(friction)
        self.v_s = float(velocity_scale)
        self._offset = float(self.normal.dot(self.point))
        self._n = tuple(self.normal.tolist())

    def penetration(self, p) -> float:
        """Depth [m] of point p past the undeformed surface (> 0 inside the wall)."""
        return float(self.normal.dot(p)) - self._offset

    def _slip_direction(self, vel):
        """Regularised sgn of the tangential velocity, (3,)."""
        vt = vel - (self.normal @ vel) * self.normal
        return vt / np.sqrt(vt @ vt + self.v_s * self.v_s)

    def to_dict(self) -> dict:
        return {"type": self.kind, "point": self.point.tolist(), "normal": self.normal.tolist(),
                "friction": self.mu, "velocity_scale": self.v_s}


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

    def __init__(self, point, normal, stiffness: float, friction: float = 0.0, damping: float = 0.0,
                 velocity_scale: float = 0.01):
        super().__init__(point, normal, friction, velocity_scale)
        if not (np.isfinite(stiffness) and stiffness > 0):
            raise ConfigurationError(f"wall stiffness must be > 0 N/m, got {stiffness}")
        if not (np.isfinite(damping) and damping >= 0):
            raise ConfigurationError(f"wall damping must be >= 0 N s/m, got {damping}")
        self.k_e = float(stiffness)
        self.b_e = float(damping)

    def force(self, p, vel) -> np.ndarray:
        """F (3,) [N] the robot exerts on the wall at contact position p and velocity vel.

        With v_t = vel - (n·vel) n, f_t = μ f_n v_t / sqrt(|v_t|² + v_s²), so
        F = f_n n + g v_t = (f_n - g n·vel) n + g vel with g = μ f_n / sqrt(|v_t|² + v_s²).
        Computed on Python floats: these are 3-vectors, and each numpy call would cost more
        than the arithmetic (it runs at every integration stage).
        """
        nx, ny, nz = self._n
        px, py, pz = p.tolist()
        depth = nx * px + ny * py + nz * pz - self._offset
        if depth <= 0.0:
            return _NO_FORCE
        vx, vy, vz = vel.tolist()
        vn = nx * vx + ny * vy + nz * vz
        f_n = self.k_e * depth + self.b_e * vn
        if f_n <= 0.0:
            return _NO_FORCE
        g = 0.0
        if self.mu != 0.0:
            vt2 = max(vx * vx + vy * vy + vz * vz - vn * vn, 0.0)
            g = self.mu * f_n / math.sqrt(vt2 + self.v_s * self.v_s)
        c = f_n - g * vn
        return np.array((c * nx + g * vx, c * ny + g * vy, c * nz + g * vz))

    def contact(self, ps, q, v):
        placement, J, vel = _frame_kinematics(ps, q, v)
        return Contact(placement, J, vel, self.force(placement.translation, vel))

    def dynamics(self, ps, q, v, tau, contact=None):
        if contact is None:  # the integrator's inner stages
            placement, J, vel = _frame_kinematics(ps, q, v)
            F = self.force(placement.translation, vel)
        else:
            J, F = contact.J, contact.force
        if F is _NO_FORCE:
            return pin.aba(ps.model, ps.data, q, v, tau), F
        return pin.aba(ps.model, ps.data, q, v, tau - J.T.dot(F)), F

    def measure(self, ps, q, v, contact=None):
        return (self.contact(ps, q, v) if contact is None else contact).force.copy()

    def to_dict(self) -> dict:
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
        point, normal, friction, velocity_scale: As for :class:`ElasticWall`.
        baumgarte: ω [1/s] of the drift stabilisation (default 50).
        bilateral: Hold the point on the plane whatever the sign of λ (default False).
    """

    kind = "rigid"

    def __init__(self, point, normal, friction: float = 0.0, velocity_scale: float = 0.01, baumgarte: float = 50.0,
                 bilateral: bool = False):
        super().__init__(point, normal, friction, velocity_scale)
        if not (np.isfinite(baumgarte) and baumgarte >= 0):
            raise ConfigurationError(f"Baumgarte rate must be >= 0 1/s, got {baumgarte}")
        if not isinstance(bilateral, bool):
            raise ConfigurationError(f"bilateral must be true or false, got {bilateral!r}")
        self.omega = float(baumgarte)
        self.bilateral = bilateral
        self.in_contact = True
        self._pulling = False
        self._last_F = np.zeros(3)
        self._sign = 1.0  # sign of the last normal force (friction opposes slip with μ|λ|)

    def reset(self, ps, q, v):
        placement, _, _ = _frame_kinematics(ps, q, v)
        self.in_contact = self.bilateral or self.penetration(placement.translation) >= -1e-9
        self._pulling = False
        self._last_F = np.zeros(3)
        self._sign = 1.0

    def contact(self, ps, q, v):
        placement, J, vel = _frame_kinematics(ps, q, v)
        return Contact(placement, J, vel, None)

    def dynamics(self, ps, q, v, tau, contact=None):
        model, data, fid = ps.model, ps.data, ps.frame_id
        if not self.in_contact:
            return pin.aba(model, data, q, v, tau), _NO_FORCE
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        pin.computeJointJacobians(model, data)  # from the placements just computed
        pin.updateFramePlacement(model, data, fid)
        J = pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED)[:3]
        drift_acc = pin.getFrameClassicalAcceleration(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED).linear
        p = data.oMf[fid].translation
        vel = J @ v
        n = self.normal
        M = pin.crba(model, data, q)
        h = pin.nonLinearEffects(model, data, q, v)
        slip = self._slip_direction(vel)
        Jn = n @ J
        nv = model.nv
        K = np.zeros((nv + 1, nv + 1))
        K[:nv, :nv] = M
        K[nv, :nv] = Jn
        rhs = np.empty(nv + 1)
        rhs[:nv] = tau - h
        rhs[nv] = -n @ drift_acc - 2.0 * self.omega * (Jn @ v) - self.omega ** 2 * self.penetration(p)

        def solve(sign):
            direction = n + (sign * self.mu) * slip  # so that the force is λ n + μ |λ| t̂
            K[:nv, nv] = direction @ J
            return np.linalg.solve(K, rhs), direction

        sign = self._sign if self.bilateral else 1.0
        sol, direction = solve(sign)
        lam = sol[nv]
        if self.bilateral:
            if lam * sign < 0.0 and self.mu > 0.0:  # the normal force changed sign: friction too
                sign = -sign
                sol, direction = solve(sign)
                lam = sol[nv]
            self._sign = sign
            self._last_F = lam * direction
            return sol[:nv], self._last_F
        self._pulling = lam < 0.0
        if self._pulling:  # the wall would have to pull: no force, free motion
            self._last_F = np.zeros(3)
            return pin.aba(model, data, q, v, tau), self._last_F
        self._last_F = lam * direction
        return sol[:nv], self._last_F

    def measure(self, ps, q, v, contact=None):
        return self._last_F.copy()

    def after_step(self, ps, q, v):
        if self.in_contact:
            if self._pulling and not self.bilateral:  # the last step's multiplier would pull: release
                self.in_contact = False
            return q, v
        model, data = ps.model, ps.data
        placement, J, vel = _frame_kinematics(ps, q, v)
        if self.penetration(placement.translation) >= 0.0 and self.normal @ vel > 0.0:
            # inelastic impact: remove the approaching normal velocity, M-weighted
            Jn = self.normal @ J
            Minv_Jn = np.linalg.solve(pin.crba(model, data, q), Jn)
            v = v - Minv_Jn * (Jn @ v) / (Jn @ Minv_Jn)
            self.in_contact = True
        return q, v

    def to_dict(self) -> dict:
        return {**super().to_dict(), "baumgarte": self.omega, "bilateral": self.bilateral}


def environment_from_dict(d: dict) -> Environment:
    """Rebuild an environment from :meth:`Environment.to_dict` output."""
    kind = d.get("type")
    if kind == "free":
        return FreeSpace()
    if kind == "elastic":
        return ElasticWall(d["point"], d["normal"], d["stiffness"], d.get("friction", 0.0), d.get("damping", 0.0),
                           d.get("velocity_scale", 0.01))
    if kind == "rigid":
        return RigidWall(d["point"], d["normal"], d.get("friction", 0.0), d.get("velocity_scale", 0.01),
                         d.get("baumgarte", 50.0), bool(d.get("bilateral", False)))
    raise ConfigurationError(f"unknown environment type {kind!r}; valid: free, elastic, rigid")


__all__ = ["Contact", "ElasticWall", "Environment", "FreeSpace", "PlantState", "RigidWall", "environment_from_dict"]
