"""MuJoCo as a second plant: the same :class:`~robust_impedance.arm.robot.Robot` (its kinematics,
its perturbed inertials and payloads, locked joints already removed) compiled into MuJoCo
through its model-editing API (``mujoco.MjSpec``), and the :class:`~robust_impedance.loop.plants.Plant`
contract on it. Optional: ``pip install 'robust_impedance[mujoco]'`` (MuJoCo 4).

The model is built from the Pinocchio model, not from the URDF file, which avoids the URDF
importer's traps (fused fixed-joint bodies, inertia from geoms, rebalanced inertias, imported
joint damping, meshes): one MuJoCo body per Pinocchio joint, at the joint's placement, with
that joint's inertia (mass, COM, full tensor at the COM: every fixed child already merged in),
a hinge or slide along the joint's axis, the armature of the Robot and no damping, friction
loss, stiffness or limits; the end-effector frame is a site. :func:`terms_check` compares the
two engines' M, C q̇ + G, J and J̇ at random states.

Contact, by default, is the library's analytic wall (an :class:`~robust_impedance.loop.environments.ElasticWall`,
or free space) applied at every stage of the plant's own RK4 at ``max_step``, with MuJoCo's
forward dynamics (``mj_forward``: qacc from qpos, qvel and qfrc_applied): both engines then run
the same physics, and differ only in how they compute the arm's dynamics
(docs/derivations.md D18).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from robust_impedance._checks import as_vector, warn
from robust_impedance.arm.robot import Robot, as_6xn
from robust_impedance.compat import deprecated
from robust_impedance.errors import (
    ConfigurationError,
    RobustImpedanceWarning,
    SimulationDiverged,
)
from robust_impedance.loop.environments import Environment, FreeSpace
from robust_impedance.loop.plants import Measurement, Plant, TrueState
from robust_impedance.loop.record import PlantInfo

#: Inertia added to the diagonal of a body whose tensor at the COM is singular (a point mass)
#: [kg m^2]: MuJoCo refuses a singular one; its effect on the dynamics is below 1e-12.
POINT_MASS_INERTIA = 1e-12


@dataclass(frozen=True)
class MujocoContact:
    """MuJoCo's own contact for a wall (instead of the library's analytic one).

    The wall is a plane geom, the end-effector a sphere of ``radius`` at its site; the plane is
    moved ``radius`` into the wall, so that contact begins where the analytic wall's does.
    MuJoCo integrates with its RK4 at the plant's step. The force reading is the sum of the
    contact forces on the sphere (``mj_contactForce``), as the force the robot exerts on the
    wall, in world axes.

    MuJoCo's soft constraint with a constant impedance d acts on the arm as a spring and a
    damper along the normal, and adds an apparent mass 1/R to the arm's own there (R = (1 - d)/d
    · Â, Â MuJoCo's compile-time inverse inertia of the sphere's body). A small d keeps that
    mass small: d/(1 - d) of MuJoCo's body mass m̂ = 1/Â, 0.1 % at the default d = 0.001 (m̂ is
    an average over directions, and may be several times the arm's apparent mass along the
    normal). The contact is then the analytic wall's spring on the true arm, and the plant sets
    ``solref`` for the target stiffness and damping (docs/derivations.md D18). A d near 1 would
    make the arm look 1/(1 - d) times heavier along the normal: the force then creeps.

    Attributes:
        radius: Of the end-effector sphere [m].
        stiffness: The contact's static stiffness K [N/m] (default: the elastic wall's k_e, or
            1e5 for a rigid wall).
        damping: Its normal damping [N s/m] (default: the elastic wall's b_e; for a rigid wall
            2 √(K m̂), critical for MuJoCo's body mass m̂ = 1/Â).
        impedance: MuJoCo's constraint impedance d, held constant at any depth (``solimp =
            (d, d, ...)``); in (0, 1).
        friction: Sliding friction coefficient μ (default: the wall's μ).
        friction_damping: The friction's slope c [N s/m] below the cone (elliptic cone): the
            friction is -c v_t up to μ f_n, a saturated-linear regularisation of Coulomb's law
            where the analytic wall's is μ f_n v_t / √(|v_t|² + v_s²) (slope μ f_n / v_s at rest:
            set c to that for the force you expect). Default 2 √(K m̂).
        cone: ``"elliptic"`` (the default: the friction rows have their own damping,
            ``solreffriction``, so the friction's slope is set apart from the normal's) or
            ``"pyramidal"`` (MuJoCo's default: the pyramid's edges share the normal's reference,
            so its friction is tied to the normal damping; only the normal spring is tuned).
        impratio: MuJoCo's R_normal / R_friction. Default: (1 - d)/d for the elliptic cone,
            which makes the friction rows' R_t equal to Â; 1 (MuJoCo's) for the pyramidal one.
            A larger one makes the friction rows near-rigid: they then hold the applied
            tangential force too (stiction) and chatter where the tip stops; a smaller one lets
            the elliptic cone's coupling move the normal force while the tip slides.
        condim: 3 (normal and sliding friction) or 1 (frictionless: the normal force alone).
    """

    radius: float = 0.005
    stiffness: float | None = None
    damping: float | None = None
    impedance: float = 0.001
    friction: float | None = None
    friction_damping: float | None = None
    cone: str = "elliptic"
    impratio: float | None = None
    condim: int = 3
    solimp: tuple[float, ...] | None = None  # deprecated: use impedance

    def __post_init__(self) -> None:
        if self.solimp is not None:
            deprecated("MujocoContact(solimp=...)")
            if len(self.solimp) != 5 or self.solimp[0] != self.solimp[1]:
                raise ConfigurationError(
                    f"MuJoCo contact: solimp {self.solimp!r} is not a constant impedance (d, d, width, mid, power); "
                    "the plant's tuning holds for a constant one only: set impedance = d"
                )
            object.__setattr__(self, "impedance", float(self.solimp[0]))  # a frozen dataclass
            object.__setattr__(self, "solimp", None)
        for name in ("radius", "stiffness", "damping", "friction", "friction_damping", "impratio"):
            v = getattr(self, name)
            if v is not None and not (isinstance(v, (int, float)) and math.isfinite(v) and v >= 0):
                raise ConfigurationError(f"MuJoCo contact: {name} must be a finite number >= 0, got {v!r}")
        if not self.radius > 0:
            raise ConfigurationError(f"MuJoCo contact: radius must be > 0 [m], got {self.radius!r}")
        if not (isinstance(self.impedance, (int, float)) and 1e-4 <= self.impedance <= 0.9999):
            raise ConfigurationError(
                f"MuJoCo contact: impedance must be in [0.0001, 0.9999] (MuJoCo's range), got {self.impedance!r}"
            )
        if self.impratio is not None and not self.impratio > 0:
            raise ConfigurationError(f"MuJoCo contact: impratio must be > 0, got {self.impratio!r}")
        if self.cone not in ("pyramidal", "elliptic"):
            raise ConfigurationError(f"MuJoCo contact: cone must be 'pyramidal' or 'elliptic', got {self.cone!r}")
        if self.condim not in (1, 3):
            raise ConfigurationError(f"MuJoCo contact: condim must be 1 or 3, got {self.condim!r}")

    def targets(self, wall: Any, mass: float) -> tuple[float, float, float, float]:
        """(K [N/m], B [N s/m], μ, friction damping [N s/m]) for this wall and MuJoCo's body
        mass ``mass`` [kg] (1/Â).
        """
        surface = wall.surface
        elastic = surface is not None and not surface.rigid
        K = self.stiffness if self.stiffness is not None else (float(surface.stiffness) if elastic else 1e5)
        if self.damping is not None:
            B = self.damping
        elif elastic:
            B = float(surface.damping)
        else:
            B = 2.0 * math.sqrt(K * mass)
        mu = self.friction if self.friction is not None else float(surface.friction)
        Bf = self.friction_damping if self.friction_damping is not None else 2.0 * math.sqrt(K * mass)
        return K, B, mu, Bf

    def resolved(self, wall: Any, mass: float = 1.0) -> tuple[float, float, float]:
        """Deprecated: (-solref[0], -solref[1], μ) of :meth:`solver`."""
        deprecated("MujocoContact.resolved")
        sol = self.solver(wall, mass)
        return -sol["solref"][0], -sol["solref"][1], sol["friction"]

    def _impratio(self) -> float:
        if self.impratio is not None:
            return float(self.impratio)
        d = float(self.impedance)  # elliptic: the friction rows' R_t equal to Â; pyramidal: MuJoCo's default
        return (1.0 - d) / d if self.cone == "elliptic" else 1.0

    def _normal_regulariser(self, mu: float) -> float:
        """The normal's regulariser R in units of Â: (1 - d)/d for a frictionless or elliptic
        contact; for a pyramidal one, its 2 (condim - 1) edges share R = 2 μ²/impratio ·
        (1 - d)/d · Â (1 + μ²) and their normal forces add up.
        """
        d = float(self.impedance)
        if self.condim == 3 and mu > 0.0 and self.cone == "pyramidal":
            return mu * mu * (1.0 - d) * (1.0 + mu * mu) / (d * self._impratio() * (self.condim - 1))
        return (1.0 - d) / d

    def added_mass(self, wall: Any, mass: float) -> float:
        """The apparent mass [kg] MuJoCo's soft normal adds to the arm's along the wall's normal:
        1/R, for MuJoCo's body mass ``mass`` [kg] (1/Â) (docs/derivations.md D18).
        """
        return mass / self._normal_regulariser(self.targets(wall, mass)[2])

    def solver(self, wall: Any, mass: float) -> dict[str, Any]:
        """MuJoCo's parameters for the targets: ``solref`` and ``solreffriction`` (direct,
        negative), ``solimp``, ``impratio``, ``friction`` and ``condim``, for MuJoCo's body mass
        ``mass`` [kg] (docs/derivations.md D18).
        """
        K, B, mu, Bf = self.targets(wall, mass)
        d = float(self.impedance)
        inv = 1.0 / mass  # Â: MuJoCo's diagonal approximation (the world's side adds nothing)
        impratio = self._impratio()
        frictional = self.condim == 3 and mu > 0.0
        # at rest f_n = (-solref[0]) r / (d R) and its damping (-solref[1]) ṙ / (d R)
        scale = d * self._normal_regulariser(mu) * inv
        return {
            "solref": [-K * scale, -B * scale],
            # elliptic friction rows: K = 0, B = -solreffriction[1]/d, R_t = (1 - d)/d · Â / impratio;
            # they give f_t ≈ -B v_t / (A_t + R_t) up to the cone μ f_n, A_t ≈ Â
            "solreffriction": [0.0, -d * Bf * inv * (1.0 + (1.0 - d) / (d * impratio))]
            if frictional and self.cone == "elliptic"
            else [0.0, 0.0],
            "solimp": [d, d, 0.001, 0.5, 2.0],
            "impratio": impratio,
            "friction": mu if frictional else 0.0,
            "condim": self.condim if frictional else 1,
        }


def _mujoco():
    try:
        import mujoco
    except ImportError:
        raise ConfigurationError("the MuJoCo plant needs MuJoCo: pip install 'robust_impedance[mujoco]'") from None
    return mujoco


def _quat(R: np.ndarray) -> list[float]:
    q = pin.Quaternion(R)
    return [q.w, q.x, q.y, q.z]


def _axis(model: pin.Model, data: pin.Data, j: int) -> tuple[str, np.ndarray]:
    """The joint's type (hinge or slide) and unit axis in its own frame."""
    S = np.asarray(data.joints[j].S, dtype=float).reshape(6, -1)
    if S.shape[1] != 1:
        raise ConfigurationError(
            f"joint {model.names[j]!r} ({model.joints[j].shortname()}) has {S.shape[1]} degrees of freedom: "
            "the MuJoCo plant takes revolute and prismatic joints"
        )
    lin, ang = S[:3, 0], S[3:, 0]
    if np.linalg.norm(ang) > 1e-12 and np.linalg.norm(lin) < 1e-12:
        return "hinge", ang / np.linalg.norm(ang)
    if np.linalg.norm(lin) > 1e-12 and np.linalg.norm(ang) < 1e-12:
        return "slide", lin / np.linalg.norm(lin)
    raise ConfigurationError(f"joint {model.names[j]!r} is neither a pure rotation nor a pure translation")


def model_spec(robot: Robot, wall: Any = None, contact: MujocoContact | None = None, joint_friction: bool = False):
    """A ``mujoco.MjSpec`` of the robot (its current inertials), a site ``ee`` at its end-effector
    frame; with ``contact``, the ``wall`` a plane geom and the end-effector a sphere (MuJoCo's
    contact on); with ``joint_friction``, the URDF's ``model.friction`` [N m] and ``model.damping``
    [N m s/rad] as MuJoCo's friction loss and damping. ``spec.to_xml()`` gives the MJCF.
    """
    mj = _mujoco()
    model = robot.model
    data = model.createData()
    pin.forwardKinematics(model, data, pin.neutral(model))
    spec = mj.MjSpec()
    spec.modelname = robot.name
    spec.option.gravity = np.asarray(model.gravity.linear, dtype=float)
    if contact is None:
        spec.option.disableflags |= int(mj.mjtDisableBit.mjDSBL_CONTACT)  # contact is the wall's (analytic)
    spec.compiler.inertiafromgeom = mj.mjtInertiaFromGeom.mjINERTIAFROMGEOM_FALSE
    bodies: dict[int, Any] = {0: spec.worldbody}
    for j in range(1, model.njoints):
        if model.joints[j].nv == 0:
            continue
        placement = model.jointPlacements[j]
        body = bodies[model.parents[j]].add_body(
            name=f"body_{model.names[j]}", pos=placement.translation, quat=_quat(placement.rotation)
        )
        inertia = model.inertias[j]
        I = np.asarray(inertia.inertia, dtype=float)
        mass = float(inertia.mass)
        if mass <= 0.0:
            mass, I = 1e-9, np.eye(3) * POINT_MASS_INERTIA  # a massless link: MuJoCo needs some mass
        elif np.linalg.eigvalsh(I)[0] <= POINT_MASS_INERTIA:
            I = I + np.eye(3) * POINT_MASS_INERTIA
        body.explicitinertial = True
        body.mass = mass
        body.ipos = np.asarray(inertia.lever, dtype=float)
        body.fullinertia = [I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]]
        kind, axis = _axis(model, data, j)
        iv = model.joints[j].idx_v
        body.add_joint(
            name=model.names[j],
            type=mj.mjtJoint.mjJNT_HINGE if kind == "hinge" else mj.mjtJoint.mjJNT_SLIDE,
            axis=axis,
            armature=float(model.armature[iv]),
            damping=float(model.damping[iv]) if joint_friction else 0.0,
            frictionloss=float(model.friction[iv]) if joint_friction else 0.0,
            stiffness=0.0,
            limited=mj.mjtLimited.mjLIMITED_FALSE,
        )
        bodies[j] = body
    frame = model.frames[robot.frame_id]
    fp = frame.placement
    bodies[frame.parentJoint].add_site(name="ee", pos=fp.translation, quat=_quat(fp.rotation))
    if contact is not None:
        # One explicit pair (the geoms collide with nothing else), its solref for the body
        # weight MuJoCo computes at compile time (contact_body_mass): set below, after a compile.
        sol = contact.solver(wall, 1.0)
        spec.option.integrator = mj.mjtIntegrator.mjINT_RK4
        spec.option.cone = mj.mjtCone.mjCONE_PYRAMIDAL if contact.cone == "pyramidal" else mj.mjtCone.mjCONE_ELLIPTIC
        spec.option.impratio = sol["impratio"]
        bodies[frame.parentJoint].add_geom(
            name="ee_sphere", type=mj.mjtGeom.mjGEOM_SPHERE, size=[contact.radius, 0, 0], pos=fp.translation,
            mass=0.0, contype=0, conaffinity=0,
        )  # fmt: skip
        n = np.asarray(wall.normal, dtype=float)
        z = -n  # the plane's outward normal (its z axis) points out of the wall
        x = np.cross(z, [1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.cross(z, [0.0, 1.0, 0.0])
        x /= np.linalg.norm(x)
        R = np.column_stack((x, np.cross(z, x), z))
        spec.worldbody.add_geom(
            name="wall", type=mj.mjtGeom.mjGEOM_PLANE, size=[0, 0, 1], pos=np.asarray(wall.point) + contact.radius * n,
            quat=_quat(R), contype=0, conaffinity=0,
        )  # fmt: skip
        spec.add_pair(
            name="ee_wall", geomname1="ee_sphere", geomname2="wall", condim=sol["condim"],
            friction=[max(sol["friction"], 1e-5), max(sol["friction"], 1e-5), 0.0, 0.0, 0.0],
            solref=sol["solref"], solreffriction=sol["solreffriction"], solimp=sol["solimp"],
        )  # fmt: skip
        pair = spec.pair("ee_wall")
        tuned = contact.solver(wall, contact_body_mass(spec.compile()))
        pair.solref, pair.solreffriction = tuned["solref"], tuned["solreffriction"]
    return spec


def contact_body_mass(m: Any) -> float:
    """MuJoCo's body mass m̂ = 1/Â [kg] of the end-effector site's body (its ``body_invweight0``,
    compile-time and configuration-independent), which MuJoCo's contact regulariser uses (D18).
    """
    mj = _mujoco()
    body = int(m.site_bodyid[mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, "ee")])
    return 1.0 / float(m.body_invweight0[body, 0])


def compile_model(
    robot: Robot, wall: Any = None, contact: MujocoContact | None = None, joint_friction: bool = False
) -> tuple[Any, Any]:
    """The compiled ``(MjModel, MjData)``, checked: one DOF per joint in the Robot's order, its
    armature, no stiffness, and the URDF's damping and friction loss with ``joint_friction``
    (none without).
    """
    mj = _mujoco()
    spec = model_spec(robot, wall, contact, joint_friction)
    m = spec.compile()
    if m.nv != robot.n:
        raise ConfigurationError(f"the MuJoCo model has {m.nv} DOF, the robot {robot.n}")
    names = [mj.mj_id2name(m, mj.mjtObj.mjOBJ_JOINT, i) for i in range(m.njnt)]
    if names != list(robot.joint_names):
        raise ConfigurationError(f"the MuJoCo joints {names} are not the robot's {list(robot.joint_names)}")
    arm = np.asarray(robot.model.armature, dtype=float)
    if not np.allclose(m.dof_armature, arm, rtol=0, atol=1e-15):
        raise ConfigurationError(f"MuJoCo's armature {m.dof_armature} is not the robot's {arm}")
    damping = np.asarray(robot.model.damping, dtype=float) if joint_friction else np.zeros(robot.n)
    friction = np.asarray(robot.model.friction, dtype=float) if joint_friction else np.zeros(robot.n)
    joints_as_asked = np.allclose(m.dof_damping, damping) and np.allclose(m.dof_frictionloss, friction)
    if not joints_as_asked or np.any(m.jnt_stiffness):
        raise ConfigurationError("MuJoCo's joints' damping, friction loss or stiffness are not what was asked for")
    return m, mj.MjData(m)


class MujocoPlant(Plant):
    """The arm in MuJoCo, integrated by RK4 against the library's analytic wall, or on
    MuJoCo's own contact.

    Args:
        robot: The "true" arm (the perturbed plant): compiled as :func:`model_spec` says.
        environment: Free space or an :class:`~robust_impedance.loop.environments.ElasticWall`
            (the analytic wall; a rigid wall is a constraint only the library's own plant
            solves); with ``contact``, an elastic or a rigid wall made a MuJoCo plane.
        max_step: Largest RK4 step [s].
        disturbance: f̃(t) (n,) [N m], subtracted from the applied torque.
        max_speed: Joint speed [rad/s] beyond which a step raises :class:`SimulationDiverged`.
        contact: MuJoCo's own contact (:class:`MujocoContact`) instead of the analytic wall.
        joint_friction: The URDF's joint friction [N m] and damping [N m s/rad] in MuJoCo's
            joints (friction loss and damping; the controller's model has neither).
    """

    environment: Environment  # a plant of the library always has one (FreeSpace by default)

    def __init__(
        self,
        robot: Robot,
        environment: Environment | None = None,
        max_step: float = 5e-4,
        disturbance: Callable[[float], np.ndarray] | None = None,
        max_speed: float = 1e3,
        contact: MujocoContact | None = None,
        joint_friction: bool = False,
    ):
        env = environment or FreeSpace()
        if contact is not None and env.surface is None:
            raise ConfigurationError(f"MuJoCo's contact needs a plane to touch, not {type(env).__name__}")
        if contact is not None and env.holds:
            warn(
                "MuJoCo's contact is one-sided: the bilateral rigid wall becomes a one-sided spring of "
                f"{contact.targets(env, 1.0)[0]:g} N/m the tip can leave",
                RobustImpedanceWarning,
            )
        if contact is None and not env.state_determined:
            raise ConfigurationError(
                f"the MuJoCo plant takes free space or an elastic wall (a force set by the contact point's state), not "
                f"{type(env).__name__} (a rigid wall is a constraint only the library's own plant solves)"
            )
        if not (isinstance(max_step, (int, float)) and math.isfinite(max_step) and max_step > 0):
            raise ConfigurationError(f"max_step must be a finite number > 0 [s], got {max_step!r}")
        self._mj = _mujoco()
        self.robot = robot
        self.n, self.m = robot.n, robot.m
        self.task = robot.task
        self.environment = env
        self.max_step = float(max_step)
        self.disturbance = disturbance
        self.max_speed = float(max_speed)
        self.contact = contact
        self.joint_friction = bool(joint_friction)
        self.mj_model, self.mj_data = compile_model(robot, env, contact, self.joint_friction)
        self._site = self._mj.mj_name2id(self.mj_model, self._mj.mjtObj.mjOBJ_SITE, "ee")
        self._sphere = self._mj.mj_name2id(self.mj_model, self._mj.mjtObj.mjOBJ_GEOM, "ee_sphere")
        self._jacp = np.zeros((3, self.n))
        self._elastic = env if env.touches and env.state_determined else None  # the analytic law MuJoCo applies
        self._t = 0.0
        self._q = robot.neutral()
        self._v = np.zeros(self.n)
        self._reading = Measurement(self._q, self._v, np.zeros(self.m))
        self._F3 = np.zeros(3)
        self._tau = np.zeros(self.n)  # the torque held over the last step (MuJoCo's contact force depends on it)
        if contact is not None:  # what model_spec tuned the contact for (D18)
            self.contact_mass = contact_body_mass(self.mj_model)
            self.contact_solver = contact.solver(env, self.contact_mass)

    # ------------------------------------------------------------------ MuJoCo's dynamics
    def _stage(self, q: np.ndarray, v: np.ndarray, tau: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """q̈ and the wall's force (3,) [N] at (q, q̇) under τ: the analytic wall from the site's
        position and velocity, then MuJoCo's forward dynamics with τ - Jᵀ F applied.
        """
        mj, m, d = self._mj, self.mj_model, self.mj_data
        d.qpos[:] = q
        d.qvel[:] = v
        elastic = self._elastic
        if elastic is not None:
            mj.mj_kinematics(m, d)
            mj.mj_comPos(m, d)
            mj.mj_jacSite(m, d, self._jacp, None, self._site)
            F = elastic.force(d.site_xpos[self._site].copy(), self._jacp @ v)
            d.qfrc_applied[:] = tau - self._jacp.T @ F
        else:
            F = _NO_FORCE
            d.qfrc_applied[:] = tau
        mj.mj_forward(m, d)
        return d.qacc.copy(), np.asarray(F, dtype=float)

    def _applied(self, tau: np.ndarray, t: float) -> np.ndarray:
        return tau if self.disturbance is None else tau - self.disturbance(t)

    # ------------------------------------------------------------------ the contract
    def reset(self, q0: npt.ArrayLike, v0: npt.ArrayLike | None = None, t0: float = 0.0) -> None:
        """Start at (q0, q̇0) at t0 [s]."""
        self._q = as_vector(q0, self.n, "q0").copy()
        self._v = np.zeros(self.n) if v0 is None else as_vector(v0, self.n, "v0").copy()
        self._t = float(t0)
        self._tau = np.zeros(self.n)
        self._arrive(initial=True)

    @property
    def contact_stiffness(self) -> float | None:
        """The stiffness the force path sees [N/m]: MuJoCo's contact's, or the analytic wall's
        (None in free space).
        """
        if self.contact is not None:
            return self.contact.targets(self.environment, self.contact_mass)[0]
        return self.environment.stiffness

    @property
    def t(self) -> float:
        """The plant's time [s]."""
        return self._t

    def state(self) -> TrueState:
        """The true state now (the site's placement from MuJoCo's kinematics)."""
        mj, m, d = self._mj, self.mj_model, self.mj_data
        d.qpos[:] = self._q
        mj.mj_kinematics(m, d)
        R = d.site_xmat[self._site].reshape(3, 3).copy()
        p = d.site_xpos[self._site].copy()
        return TrueState(self._t, self._q, self._v, self.task.coordinates(pin.SE3(R, p)), p, R)

    def sense(self) -> Measurement:
        """q, q̇ and the wall's force at the current state."""
        return self._reading

    def force(self, tau: np.ndarray) -> np.ndarray:
        """The true force (m,) [N] now (the analytic elastic wall's depends on the state only;
        MuJoCo's contact force on the torque too).
        """
        if self.contact is not None:
            return self.task.force_components(self._contact_force(tau))
        return self.task.force_components(self._F3)

    def step(self, tau: np.ndarray, duration: float) -> None:
        """RK4 over ``duration`` [s] with τ held, in ceil(duration / max_step) equal steps."""
        if not duration > 0.0:
            if duration == 0.0:
                return
            raise ConfigurationError(f"step duration must be >= 0 s, got {duration!r}")
        count = max(1, math.ceil(duration / self.max_step - 1e-9))
        h = duration / count
        n = self.n
        q, v, t = self._q, self._v, self._t
        if self.contact is not None:
            self._step_contact(tau, count, h)
            return
        for i in range(count):
            ti = t + i * h
            x = np.concatenate((q, v))
            k1a = self._stage(q, v, self._applied(tau, ti))[0]
            k1 = np.concatenate((v, k1a))
            x2 = x + 0.5 * h * k1
            k2 = np.concatenate((x2[n:], self._stage(x2[:n], x2[n:], self._applied(tau, ti + 0.5 * h))[0]))
            x3 = x + 0.5 * h * k2
            k3 = np.concatenate((x3[n:], self._stage(x3[:n], x3[n:], self._applied(tau, ti + 0.5 * h))[0]))
            x4 = x + h * k3
            k4 = np.concatenate((x4[n:], self._stage(x4[:n], x4[n:], self._applied(tau, ti + h))[0]))
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
            q, v = x[:n], x[n:]
        self._q, self._v, self._t = q, v, t + duration
        self._arrive()

    def _step_contact(self, tau: np.ndarray, count: int, h: float) -> None:
        """MuJoCo's own RK4 and contact, with τ (minus f̃) applied."""
        mj, m, d = self._mj, self.mj_model, self.mj_data
        d.qpos[:], d.qvel[:] = self._q, self._v
        m.opt.timestep = h
        for i in range(count):
            d.qfrc_applied[:] = self._applied(tau, self._t + i * h)
            mj.mj_step(m, d)
        self._q, self._v, self._t = d.qpos.copy(), d.qvel.copy(), self._t + count * h
        self._tau = np.asarray(tau, dtype=float)
        self._arrive()

    def _contact_force(self, tau: np.ndarray) -> np.ndarray:
        """The force (3,) [N] the end-effector sphere exerts on the wall at the current state
        under τ: the sum of its contacts' forces (world axes).
        """
        mj, m, d = self._mj, self.mj_model, self.mj_data
        d.qpos[:], d.qvel[:] = self._q, self._v
        d.qfrc_applied[:] = tau
        mj.mj_forward(m, d)
        total = np.zeros(3)
        local = np.zeros(6)
        for i in range(d.ncon):
            c = d.contact[i]
            if self._sphere not in (c.geom1, c.geom2):
                continue
            mj.mj_contactForce(m, d, i, local)
            world = c.frame.reshape(3, 3).T @ local[:3]  # the force on geom2 from geom1, world axes
            total += world if c.geom1 == self._sphere else -world  # what the sphere exerts on the wall
        return total

    def _arrive(self, initial: bool = False) -> None:
        """At a new state: the divergence check (after a step) and the force reading."""
        if not initial:
            speed = float(np.linalg.norm(self._v))
            if not (speed <= self.max_speed and np.all(np.isfinite(self._q))):
                raise SimulationDiverged(f"the MuJoCo plant diverged at t = {self._t:.4f} s (|v| = {speed:.3g} rad/s)")
        if self.contact is not None:
            self._F3 = self._contact_force(self._tau)
        else:
            self._F3 = self._stage(self._q, self._v, np.zeros(self.n))[1]
        self._reading = Measurement(self._q, self._v, self.task.force_components(self._F3))

    def describe(self) -> PlantInfo:
        """Engine (with MuJoCo's version), the arm, the environment, the integrator."""
        robot = self.robot
        return PlantInfo(
            engine=f"mujoco {self._mj.__version__}",
            robot=robot.source.to_dict() if robot.source else {"name": robot.name},
            frame=robot.frame,
            perturbations=tuple(repr(p) for p in robot.perturbations),
            environment=self.environment.to_dict(),
            integrator={
                "method": "rk4 (MuJoCo's forward dynamics per stage)" if self.contact is None else "MuJoCo's rk4",
                "max_step": self.max_step,
                "joint_friction": self.joint_friction,
                "contact": "analytic"
                if self.contact is None
                else {
                    "mujoco": {k: v for k, v in dataclasses.asdict(self.contact).items() if k != "solimp"},
                    "solver": dict(self.contact_solver),  # what MuJoCo was given (D18)
                    "body_mass": self.contact_mass,
                },
            },
            sensors={},
        )

    def mjcf(self) -> str:
        """The MJCF text of the compiled model."""
        return model_spec(self.robot, self.environment, self.contact, self.joint_friction).to_xml()


_NO_FORCE = np.zeros(3)
_NO_FORCE.flags.writeable = False


def terms_check(robot: Robot, samples: int = 5, seed: int = 0) -> dict[str, float]:
    """The largest relative difference (max |Δ| / max(1, max |Pinocchio's|)) between Pinocchio
    and MuJoCo, over random states, of M (``mj_fullM``), C q̇ + G (``qfrc_bias``), the
    end-effector's J (``mj_jacSite``, linear and angular, world axes) and J̇ (``mj_jacDot``).
    """
    mj = _mujoco()
    m, d = compile_model(robot)
    site = mj.mj_name2id(m, mj.mjtObj.mjOBJ_SITE, "ee")
    model, data = robot.model, robot.model.createData()
    rng = np.random.default_rng(seed)
    worst = {"M": 0.0, "bias": 0.0, "J": 0.0, "Jdot": 0.0}
    lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    def rel(a: np.ndarray, b: np.ndarray) -> float:
        return float(np.max(np.abs(a - b)) / max(1.0, float(np.max(np.abs(b)))))

    for _ in range(samples):
        q = pin.randomConfiguration(model, -np.pi * np.ones(model.nq), np.pi * np.ones(model.nq))
        v = rng.uniform(-2.0, 2.0, model.nv)
        d.qpos[:], d.qvel[:] = q, v
        mj.mj_forward(m, d)
        M_mj = np.zeros((m.nv, m.nv))
        mj.mj_fullM(m, d, M_mj)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        worst["M"] = max(worst["M"], rel(M_mj, M))
        worst["bias"] = max(worst["bias"], rel(d.qfrc_bias.copy(), pin.rnea(model, data, q, v, np.zeros(model.nv))))
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        pin.updateFramePlacements(model, data)
        J = as_6xn(pin.getFrameJacobian(model, data, robot.frame_id, lwa))
        Jdot = as_6xn(pin.getFrameJacobianTimeVariation(model, data, robot.frame_id, lwa))
        jacp, jacr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mj.mj_jacSite(m, d, jacp, jacr, site)
        worst["J"] = max(worst["J"], rel(np.vstack((jacp, jacr)), J))
        jdp, jdr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
        mj.mj_jacDot(m, d, jdp, jdr, d.site_xpos[site], m.site_bodyid[site])
        worst["Jdot"] = max(worst["Jdot"], rel(np.vstack((jdp, jdr)), Jdot))
    return worst


__all__ = ["MujocoContact", "MujocoPlant", "compile_model", "contact_body_mass", "model_spec", "terms_check"]
