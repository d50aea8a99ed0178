"""Robot models: any URDF arm as the quantities the paper's controller needs.

A :class:`Robot` holds a Pinocchio model and data, the end-effector frame and the task-space
selection. :meth:`Robot.terms` returns, in one pass, everything of eq 1 and eq 2 at a state:
M(q), the Christoffel-consistent C(q, q̇) (Pinocchio's ``computeCoriolisMatrix``, so that
Ṁ - 2C is skew-symmetric, Property 2), G(q), the task Jacobian J(q), its time variation J̇ and
the task coordinates x, ẋ.

Task coordinates (world axes, SI units): the translational axes ``x, y, z`` are the frame
origin's position in [m]; the rotational axes ``rx, ry, rz`` are the components of the
rotation vector r = log3(R) in [rad] (R = exp3(r), world axes), and their rates are the
components of the frame's angular velocity in world axes [rad/s]. The Jacobian rows are those
of Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian.

Loaders: :func:`load_robot` takes a URDF path, an example-robot-data name (``"panda"``,
``"ur5"``, ...) or ``"planar_two_link"``; :func:`paper_arm` is the bundled arm of section 4.
"""

from __future__ import annotations

import math
import os
import warnings
from collections.abc import Collection, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from robust_impedance._checks import as_vector
from robust_impedance.arm.task_space import (  # noqa: F401 (the module's names, here as before the split)
    _AXES,
    HALF_TURN_MARGIN,
    TASK_PRESETS,
    TaskSpace,
    _as_index,
    _rotation_matrix,
    _rotation_vector,
    _same_frame,
    as_6xn,
    check_rotation_vector,
)
from robust_impedance.arm.urdf_files import (  # noqa: F401 (the module's names, here as before the split)
    _SUPPORTED_JOINTS,
    EXAMPLE_ROBOTS,
    UNBOUNDED,
    PreparedURDF,
    _check_limit,
    _check_origin,
    _link_inertial_problem,
    _renamed,
    bundled_urdf,
    example_robot_data_dir,
    prepare_urdf,
    prepared_urdf,
)
from robust_impedance.errors import RobotLoadError, TaskSpaceError, UnknownNameError

#: Gravity of the paper's section 4 (along -y) [m/s^2].
PAPER_GRAVITY = (0.0, -9.81, 0.0)


#: Pinocchio's default gravity (along -z) [m/s^2].
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)


class Terms(NamedTuple):
    """Everything the controller needs at one state (eqs 1-2), all in SI units.

    Attributes:
        M: Joint-space inertia M(q), shape (n, n) [kg m^2 / kg].
        C: Coriolis matrix C(q, q̇) (Christoffel form), shape (n, n).
        G: Generalized gravity G(q), shape (n,) [N m / N].
        J: Task Jacobian, shape (m, n).
        Jdot: Its time derivative J̇(q, q̇), shape (m, n).
        x: Task coordinates, shape (m,) [m, rad].
        xdot: Task velocity ẋ = J q̇, shape (m,) [m/s, rad/s].
        position: Frame origin in world axes, shape (3,) [m].
        rotation: Frame rotation in world axes, shape (3, 3).
    """

    M: np.ndarray
    C: np.ndarray
    G: np.ndarray
    J: np.ndarray
    Jdot: np.ndarray
    x: np.ndarray
    xdot: np.ndarray
    position: np.ndarray
    rotation: np.ndarray


@dataclass(frozen=True)
class RobotSource:
    """How a robot was built, so it can be rebuilt (for runs on disk, meshcat, URDF export).

    Attributes:
        urdf: Path of the URDF file.
        package_dirs: Directories searched for ``package://`` resources.
        locked_joints: Joints locked out of the model, name -> locked value [rad or m].
        gravity: Gravity vector in world axes [m/s^2].
        name: A short name (the example-robot-data name or the file stem).
    """

    urdf: str
    package_dirs: tuple[str, ...] = ()
    locked_joints: Mapping[str, float] = field(default_factory=dict)
    gravity: tuple[float, float, float] = DEFAULT_GRAVITY
    name: str = ""

    def to_dict(self) -> dict:
        """A JSON-ready dict."""
        return {
            "urdf": self.urdf,
            "package_dirs": list(self.package_dirs),
            "locked_joints": dict(self.locked_joints),
            "gravity": list(self.gravity),
            "name": self.name,
        }

    @classmethod
    def from_dict(cls, d: Mapping) -> RobotSource:
        """Inverse of :meth:`to_dict`."""
        return cls(
            urdf=d["urdf"],
            package_dirs=tuple(d.get("package_dirs", ())),
            locked_joints=dict(d.get("locked_joints", {})),
            gravity=tuple(d.get("gravity", DEFAULT_GRAVITY)),
            name=d.get("name", ""),
        )


class Robot:
    """A fixed-base arm: Pinocchio model and data, end-effector frame, task space.

    Build one with :func:`load_robot` or :func:`paper_arm` rather than directly.

    Args:
        model: A Pinocchio model with nq == nv (revolute and prismatic joints).
        frame: Name of the end-effector frame.
        task: Task-space selection (see :class:`TaskSpace`).
        source: How the model was built (kept for export and replay).

    Attributes:
        model, data: Pinocchio model and its (owned) data.
        frame_id: Index of the end-effector frame.
        task: The :class:`TaskSpace`.
        n: Number of joints.
        m: Task dimension.
        body_names: One name per moving body (the child link of each joint), shape (n,).
        perturbations: The inertial perturbations applied to this copy (see
            :mod:`robust_impedance.arm.inertia`), oldest first.
    """

    def __init__(
        self,
        model: pin.Model,
        frame: str,
        task: str | Sequence[str] | TaskSpace = "position",
        source: RobotSource | None = None,
        perturbations: tuple = (),
    ):
        if model.nq != model.nv:
            raise RobotLoadError(
                f"only arms with nq == nv are supported (revolute/prismatic joints, fixed base); "
                f"this model has nq={model.nq}, nv={model.nv}"
            )
        if model.nv == 0:
            raise RobotLoadError("the model has no moving joint")
        self.model = model
        self.data = model.createData()
        self.frame_id = frame_id(model, frame)
        self.frame = frame
        self.task = TaskSpace(task)
        if self.task.partial_rotation and not self.task.origin_given:  # measured from the neutral orientation
            neutral_data = model.createData()
            pin.framesForwardKinematics(model, neutral_data, pin.neutral(model))
            R0 = self.task.to_frame(np.zeros(3), neutral_data.oMf[self.frame_id].rotation)[1]
            self.task = TaskSpace(self.task.axes, R0, frame=self.task.frame)
        self.n = model.nv
        self.m = self.task.dim
        if self.m > self.n:
            raise TaskSpaceError(
                f"task {list(self.task.axes)} has {self.m} coordinates but the arm has only "
                f"{self.n} joints ({list(model.names)[1:]}): choose at most {self.n} axes"
            )
        self.source = source
        self.perturbations = tuple(perturbations)
        self.joint_names: list[str] = list(model.names)[1:]
        self.body_names: list[str] = _body_names(model)
        self._lwa = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED

    # ------------------------------------------------------------------ construction
    def create_data(self) -> pin.Data:
        """Fresh Pinocchio data for the robot's model: buffers of its own for a second user of
        the same model (the robot's own calls use its ``data``, made this way at construction).
        """
        return self.model.createData()

    def copy(self, model: pin.Model | None = None, **changes) -> Robot:
        """A new Robot (own data) on ``model`` (default: a copy of this one's)."""
        kwargs: dict[str, Any] = dict(
            frame=self.frame, task=self.task, source=self.source, perturbations=self.perturbations
        )
        kwargs.update(changes)
        return Robot(model if model is not None else self.model.copy(), **kwargs)

    def with_task(self, frame: str | None = None, task=None) -> Robot:
        """The same model with another end-effector frame and/or task space."""
        if task is None:  # the same axes; a partial orientation's origin is the new frame's unless given
            task = self.task if frame in (None, self.frame) or self.task.origin_given else self.task.axes
        return self.copy(frame=frame or self.frame, task=task)

    @property
    def name(self) -> str:
        """A short name: the source's, else the model's."""
        return self.source.name if self.source else self.model.name

    @property
    def gravity(self) -> np.ndarray:
        """Gravity in world axes [m/s^2], shape (3,)."""
        return np.array(self.model.gravity.linear)

    def __repr__(self) -> str:
        return (
            f"Robot({self.name!r}, n={self.n}, frame={self.frame!r}, task={list(self.task.axes)}"
            + (f", perturbed x{len(self.perturbations)}" if self.perturbations else "")
            + ")"
        )

    # ------------------------------------------------------------------ checks
    def check_state(self, q, v=None) -> tuple[np.ndarray, np.ndarray | None]:
        """Validate a state: q (and v) of shape (n,), finite. Returns float arrays."""
        q = as_vector(q, self.n, "q")
        if v is not None:
            v = as_vector(v, self.n, "v")
        return q, v

    def neutral(self) -> np.ndarray:
        """Pinocchio's neutral configuration, shape (n,) [rad or m]."""
        return pin.neutral(self.model)

    def random_configuration(self, rng: np.random.Generator) -> np.ndarray:
        """A configuration drawn uniformly within the joint limits (±π where unbounded)."""
        lo = np.where(np.isfinite(self.model.lowerPositionLimit), self.model.lowerPositionLimit, -np.pi)
        hi = np.where(np.isfinite(self.model.upperPositionLimit), self.model.upperPositionLimit, np.pi)
        lo = np.maximum(lo, -np.pi)
        hi = np.minimum(hi, np.pi)
        return rng.uniform(lo, hi)

    # ------------------------------------------------------------------ kinematics, dynamics
    def frame_jacobians(self, q, v) -> tuple[np.ndarray, np.ndarray, pin.SE3]:
        """J (m, n), J̇ (m, n) of the task and the frame placement at (q, q̇), unchecked: one
        ``computeJointJacobiansTimeVariation`` pass (forward kinematics, joint Jacobians and
        their time variation), then the frame's placement, J and J̇ in ``LOCAL_WORLD_ALIGNED``.
        The controllers' hot path; the arrays are fresh.
        """
        model, data, fid = self.model, self.data, self.frame_id
        pin.computeJointJacobiansTimeVariation(model, data, q, v)
        placement = pin.updateFramePlacement(model, data, fid)
        task = self.task
        J6 = as_6xn(pin.getFrameJacobian(model, data, fid, self._lwa))
        Jd6 = as_6xn(pin.getFrameJacobianTimeVariation(model, data, fid, self._lwa))
        if task.partial_rotation or task.frame is not None:
            J, Jd = task.jacobians(J6, Jd6, placement.rotation, v)
            return J, Jd, placement
        idx = task.index
        return J6[idx], Jd6[idx], placement

    def terms(self, q, v, check: bool = True) -> Terms:
        """M, C, G, J, J̇, x, ẋ at (q, q̇), computed by Pinocchio in one pass each.

        Args:
            q (array_like): Joint positions, shape (n,) [rad or m].
            v (array_like): Joint velocities, shape (n,) [rad/s or m/s].
            check: Validate shapes and finiteness (turn off only in a loop that already has).

        Returns:
            :class:`Terms`, fresh arrays (safe to keep).
        """
        if check:
            q, v = self.check_state(q, v)
        J, Jdot, placement = self.frame_jacobians(q, v)
        model, data = self.model, self.data
        M = pin.crba(model, data, q)
        C = pin.computeCoriolisMatrix(model, data, q, v)
        G = pin.computeGeneralizedGravity(model, data, q)
        return Terms(
            M, C, G, J, Jdot, self.task.coordinates(placement), J.dot(v), placement.translation, placement.rotation
        )

    def model_torque(self, q, v, a, b) -> np.ndarray:
        """M(q) a + C(q, q̇) b + G(q), shape (n,) [N m], without forming M or C.

        Three Pinocchio calls: C is Christoffel-form, so C(q, v) b is symmetric in (v, b) and
        polarisation gives rnea(q, (v+b)/2, a) - rnea(q, (v-b)/2, 0) + G(q)
        (docs/derivations.md D3).
        """
        model, data = self.model, self.data
        tau = pin.rnea(model, data, q, 0.5 * (v + b), a)
        tau -= pin.rnea(model, data, q, 0.5 * (v - b), np.zeros(self.n))
        tau += pin.computeGeneralizedGravity(model, data, q)
        return tau

    def dynamic_parameters(self) -> np.ndarray:
        """Pinocchio's dynamic parameters of every body, stacked, shape (10 n,)."""
        return np.concatenate([self.model.inertias[j].toDynamicParameters() for j in range(1, self.n + 1)])

    def forward(self, q) -> pin.SE3:
        """Placement of the end-effector frame at q (world axes)."""
        q, _ = self.check_state(q)
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, self.frame_id).copy()

    def frame_placement(self, frame: str, q=None) -> pin.SE3:
        """World placement of any frame of the model (at q, default neutral)."""
        fid = frame_id(self.model, frame)
        q = self.neutral() if q is None else self.check_state(q)[0]
        pin.forwardKinematics(self.model, self.data, q)
        return pin.updateFramePlacement(self.model, self.data, fid).copy()


#: Which frame a name means when frames of several types share it (a joint and its link).
_FRAME_PREFERENCE = ("OP_FRAME", "BODY", "FIXED_JOINT", "JOINT", "SENSOR")


def frame_id(model: pin.Model, name: str) -> int:
    """Index of the frame called ``name``. When frames of several types share the name (a
    fixed joint and its child link, say), the operational frame is taken, else the link's
    (they are then at one placement), in the order of :data:`_FRAME_PREFERENCE`.

    Raises:
        UnknownNameError: no such frame (listing the frames).
    """
    if not isinstance(name, str):
        raise UnknownNameError("frame", repr(name), [f.name for f in model.frames])
    ids = [i for i, f in enumerate(model.frames) if f.name == name]
    if not ids:
        raise UnknownNameError("frame", name, [f.name for f in model.frames])
    if len(ids) == 1:
        return ids[0]
    rank = {t: k for k, t in enumerate(_FRAME_PREFERENCE)}
    return min(ids, key=lambda i: (rank.get(str(model.frames[i].type).split(".")[-1], len(rank)), i))


_TOOL_HINTS = ("tcp", "tool", "end_effector", "ee", "eef", "hand", "flange", "tip")


def _default_frame(model: pin.Model, urdf: str) -> str:
    """The tool frame of the longest chain: a frame on the deepest moving joint (one whose
    name says tool, tcp, end effector, ... if any, else the last); a branching tree whose
    deepest joints lie on different branches must have its frame named.
    """
    depth = [0] * model.njoints
    for j in range(1, model.njoints):
        depth[j] = depth[model.parents[j]] + 1
    deepest = max(depth)
    ends = [j for j in range(1, model.njoints) if depth[j] == deepest]
    if len(ends) > 1:
        candidates = [
            f.name for f in model.frames if f.parentJoint in ends and str(f.type).endswith(("BODY", "OP_FRAME"))
        ]
        raise RobotLoadError(
            f"{urdf} is a branching tree whose longest chains end at joints {[model.names[j] for j in ends]}: "
            f"name the end-effector frame (frame=...), for example one of {candidates}"
        )
    return tool_frame_on(model, ends[0])


def tool_frame_on(model: pin.Model, joint: int) -> str:
    """The tool frame on a joint: a body or operational frame attached to it whose name says
    tcp, tool, end effector, ... (:data:`_TOOL_HINTS`, in that order; the last such), else the
    last one, else the joint's own name.
    """
    on = [f.name for f in model.frames if f.parentJoint == joint and str(f.type).endswith(("BODY", "OP_FRAME"))]
    for hint in _TOOL_HINTS:
        hinted = [name for name in on if hint in name.lower()]
        if hinted:
            return hinted[-1]
    return on[-1] if on else model.names[joint]


def _default_task(model: pin.Model, fid: int) -> str | tuple[str, ...]:
    """The task axes the frame can move: the full pose with 6 or more joints; else the
    translational axes its Jacobian reaches at a few configurations (a planar arm's plane),
    at most as many as the joints.
    """
    if model.nv >= 6:
        return "pose"
    data = model.createData()
    rng = np.random.default_rng(0)
    bounded = np.isfinite(model.lowerPositionLimit) & np.isfinite(model.upperPositionLimit)
    bounded &= model.upperPositionLimit > model.lowerPositionLimit  # [0, 0] means "no limits given"
    lo = np.where(bounded, np.maximum(model.lowerPositionLimit, -np.pi), -np.pi)
    hi = np.where(bounded, np.minimum(model.upperPositionLimit, np.pi), np.pi)
    reach = np.zeros(3)
    for _ in range(5):
        q = rng.uniform(lo, hi)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacements(model, data)
        J = as_6xn(pin.getFrameJacobian(model, data, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED))[:3]
        reach = np.maximum(reach, np.abs(J).max(axis=1))
    moving = [a for a, r in zip("xyz", reach, strict=True) if r > 1e-9 * max(1.0, reach.max())]
    if len(moving) > model.nv:  # e.g. two joints moving a point in 3-D: the two it moves most along
        moving = [a for _, a in sorted(zip(-reach, "xyz", strict=True))[: model.nv]]
        moving.sort(key="xyz".index)
    if not moving:
        raise RobotLoadError("the end-effector frame does not move with any joint: name another frame")
    return "position" if len(moving) == 3 else tuple(moving)


def _body_names(model: pin.Model) -> list[str]:
    """Name of each moving body: the first BODY frame attached to each joint."""
    names = []
    for j in range(1, model.njoints):
        name = model.names[j]
        for f in model.frames:
            if f.parentJoint == j and f.type == pin.FrameType.BODY:
                name = f.name
                break
        names.append(name)
    return names


def _read_model(urdf: str, locked: Collection[str]) -> tuple[pin.Model, PreparedURDF]:
    prepared = prepare_urdf(urdf, locked)
    try:
        model = pin.buildModelFromXML(prepared.text)
    except (RuntimeError, ValueError) as exc:
        raise RobotLoadError(f"Pinocchio could not build a model from {urdf}: {exc}") from exc
    return model, prepared


def _refuse_moving_unphysical(model: pin.Model, unphysical: Mapping[str, str]) -> None:
    """Refuse a non-physical link that moves in the (reduced) model; one welded to the fixed
    base through locked and fixed joints only has no dynamics (it merges into the world).
    """
    for link, reason in unphysical.items():
        on = [f.parentJoint for f in model.frames if f.name == link and f.type == pin.FrameType.BODY]
        if any(j != 0 for j in on):
            raise RobotLoadError(f"{reason} (it moves with joint {model.names[on[0]]!r})")


def _refuse_massless(model: pin.Model, urdf: str) -> None:
    """Refuse an arm whose M(q) is singular (joints that move no mass or inertia), naming the
    joints and their bodies. Checked at the neutral and two random configurations within ±π:
    the smallest eigenvalue of M must exceed 1e-12 of the largest.
    """
    data = model.createData()
    rng = np.random.default_rng(0)
    for k in range(3):
        q = pin.neutral(model) if k == 0 else rng.uniform(-np.pi, np.pi, model.nq)
        M = np.atleast_2d(pin.crba(model, data, q))
        w, V = np.linalg.eigh(0.5 * (M + M.T))
        null = w <= 1e-12 * max(float(w[-1]), 1e-300)
        if not np.any(null):
            continue
        involved = np.linalg.norm(V[:, null], axis=1) > 0.1  # the joints along M's null space
        joints = [j for j in range(1, model.njoints) if involved[model.joints[j].idx_v]]
        bodies = [f.name for f in model.frames if f.type == pin.FrameType.BODY and f.parentJoint in joints]
        raise RobotLoadError(
            f"{urdf}: joints {[model.names[j] for j in joints]} move no mass or inertia (bodies {bodies}): "
            f"M(q) is singular; give their links an <inertial>, or lock those joints"
        )


def _default_package_dirs(urdf: str) -> list[str]:
    """Where ``package://`` resources of ``urdf`` are looked for: its folder and three parents,
    and example-robot-data's share/ and robots/ folders.
    """
    here = Path(urdf).resolve().parent
    dirs = [str(p) for p in (here, *here.parents[:3])]
    try:  # package://example-robot-data/robots/... resolves from the share/ folder
        erd = example_robot_data_dir()
        dirs += [str(erd.parent.parent), str(erd)]
    except RobotLoadError:  # pragma: no cover
        pass
    return dirs


def _locked(
    locked_joints: Mapping[str, float] | Sequence[str] | None, default: Mapping[str, float]
) -> dict[str, float]:
    """The joints to lock, name -> value [rad or m], checked (None: ``default``)."""
    if locked_joints is None:
        return dict(default)
    if isinstance(locked_joints, Mapping):
        locked = {}
        for k, v in locked_joints.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise RobotLoadError(f"locked joint {k!r}: its value must be a finite number [rad or m], got {v!r}")
            locked[str(k)] = float(v)
        return locked
    if isinstance(locked_joints, str) or not all(isinstance(k, str) for k in locked_joints):
        raise RobotLoadError(f"locked_joints must be joint names or name -> value, got {locked_joints!r}")
    return {str(k): 0.0 for k in locked_joints}


def load_robot(
    source: str | os.PathLike,
    frame: str | None = None,
    task: str | Sequence[str] | TaskSpace | None = None,
    locked_joints: Mapping[str, float] | Sequence[str] | None = None,
    package_dirs: Sequence[str] | None = None,
    gravity: Sequence[float] | None = None,
) -> Robot:
    """Load an arm from a URDF path, an example-robot-data name, or ``"planar_two_link"``.

    Args:
        source: A path to a ``.urdf`` file, one of :data:`EXAMPLE_ROBOTS` (``"panda"``,
            ``"ur5"``, ...), ``"planar_two_link"`` (the paper's arm, :func:`paper_arm`), ``"fr3"`` (bundled).
        frame: End-effector frame (default: the robot's usual tool frame; for a bare URDF, the
            last frame of the model).
        task: Task space (default ``"planar"`` for the two-link arm, ``"pose"`` if the arm has
            6 or more joints, else ``"position"``).
        locked_joints: Joints to lock, as names (locked at 0) or name -> value; for
            example-robot-data arms the default locks the gripper fingers. Pass ``{}`` to lock
            nothing.
        package_dirs: Where ``package://`` resources live (default: the URDF's folder and its
            parents, and example-robot-data's robots/ folder).
        gravity: Gravity in world axes [m/s^2] (default -z; -y for the paper's arm).

    Raises:
        RobotLoadError: missing or malformed URDF, unsupported joints.
        UnknownNameError: unknown robot name, frame or joint (the message lists valid names).
        TaskSpaceError: a task the arm cannot provide.
    """
    src = str(source)
    default_frame = None
    default_locked: dict[str, float] = {}
    name = Path(src).stem
    if src == "planar_two_link":
        urdf = str(bundled_urdf())
        default_frame = "tip"
        gravity = PAPER_GRAVITY if gravity is None else gravity
        task = "planar" if task is None else task
        name = "planar_two_link"
    elif src == "fr3":  # the Franka Research 3 (franka_description's URDF, as franka-sim ships it)
        urdf, default_frame = str(bundled_urdf("fr3")), "link8"
    elif src in EXAMPLE_ROBOTS:
        rel, default_frame, default_locked = EXAMPLE_ROBOTS[src]
        urdf = str(example_robot_data_dir() / rel)
        name = src
    elif src.endswith((".urdf", ".xml")) or os.sep in src or Path(src).exists():
        urdf = src
    else:
        raise UnknownNameError("robot", src, [*EXAMPLE_ROBOTS, "planar_two_link", "fr3", "<path to a .urdf file>"])

    if package_dirs is None:
        package_dirs = _default_package_dirs(urdf)
    locked = _locked(locked_joints, default_locked)
    full, prepared = _read_model(urdf, locked)
    try:
        gravity = tuple(float(g) for g in (DEFAULT_GRAVITY if gravity is None else gravity))
    except (TypeError, ValueError):
        raise TaskSpaceError(f"gravity must be 3 finite numbers [m/s^2], got {gravity!r}") from None
    if len(gravity) != 3 or not np.all(np.isfinite(gravity)):
        raise TaskSpaceError(f"gravity must be 3 finite numbers [m/s^2], got {gravity}")
    full.gravity.linear = np.array(gravity)

    model = lock_joints(full, {prepared.joint_names[k]: v for k, v in locked.items()})

    if model.nv == 0:
        raise RobotLoadError(f"{urdf}: the model has no moving joint")
    _refuse_moving_unphysical(model, prepared.unphysical)
    _refuse_massless(model, urdf)
    if frame is None:
        frame = default_frame or _default_frame(model, urdf)
    if task is None:
        task = _default_task(model, frame_id(model, frame))
    rs = RobotSource(
        urdf=str(Path(urdf).resolve()),
        package_dirs=tuple(package_dirs),
        locked_joints=locked,
        gravity=gravity,
        name=name,
    )
    return Robot(model, frame=frame, task=task, source=rs)


def lock_joints(model: pin.Model, locked: Mapping[str, float]) -> pin.Model:
    """A reduced model with the named joints locked at the given values [rad or m]."""
    if not locked:
        return model
    valid = list(model.names)[1:]
    ids = []
    q_ref = pin.neutral(model)
    for jname, value in locked.items():
        if not model.existJointName(jname):
            raise UnknownNameError("joint", jname, valid)
        jid = model.getJointId(jname)
        j = model.joints[jid]
        if j.nq != 1:
            raise RobotLoadError(f"joint {jname!r} has nq={j.nq}; only 1-DOF joints can be locked at a value")
        q_ref[j.idx_q] = value
        ids.append(jid)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        reduced = pin.buildReducedModel(model, ids, q_ref)
    reduced.gravity = model.gravity
    return reduced


def paper_arm(task: str | Sequence[str] = "planar") -> Robot:
    """The planar two-link arm of section 4 with its actual parameters, gravity along -y.

    Frame ``tip`` is the end of link 2; frame ``surface`` is the paper's surface S at
    x = d = 1 m (see :func:`surface_position`).
    """
    return load_robot("planar_two_link", task=task)


def surface_position(robot: Robot, frame: str = "surface") -> float:
    """The paper's d: x coordinate [m] of the bundled arm's ``surface`` frame."""
    return float(robot.frame_placement(frame).translation[0])


__all__ = [
    "EXAMPLE_ROBOTS",
    "PAPER_GRAVITY",
    "Robot",
    "RobotSource",
    "TaskSpace",
    "Terms",
    "as_6xn",
    "bundled_urdf",
    "frame_id",
    "load_robot",
    "lock_joints",
    "paper_arm",
    "surface_position",
]
