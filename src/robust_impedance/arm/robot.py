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
from importlib import resources
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np
import pinocchio as pin

from robust_impedance._checks import as_vector
from robust_impedance.arm.physical import check_physical
from robust_impedance.errors import RobotLoadError, RobustImpedanceError, TaskSpaceError, UnknownNameError

#: Gravity of the paper's section 4 (along -y) [m/s^2].
PAPER_GRAVITY = (0.0, -9.81, 0.0)
#: Pinocchio's default gravity (along -z) [m/s^2].
DEFAULT_GRAVITY = (0.0, 0.0, -9.81)

_AXES = ("x", "y", "z", "rx", "ry", "rz")
TASK_PRESETS: dict[str, tuple[str, ...]] = {
    "planar": ("x", "y"),
    "position": ("x", "y", "z"),
    "pose": _AXES,
}


def _as_index(idx: np.ndarray):
    """A slice when the indices are consecutive (views, no copies), else the index array."""
    if idx.size and np.all(np.diff(idx) == 1):
        return slice(int(idx[0]), int(idx[-1]) + 1)
    return idx


def as_6xn(J: np.ndarray) -> np.ndarray:
    """A frame Jacobian (or its time variation) as (6, n): Pinocchio gives a one-joint arm's
    as a vector of 6.
    """
    return J if J.ndim == 2 else J.reshape(6, 1)


class TaskSpace:
    """A selection of task coordinates among ``x, y, z, rx, ry, rz`` (world axes).

    Args:
        axes: A preset name (``"planar"``, ``"position"``, ``"pose"``) or a sequence of axis
            names, in the order the task vector uses them.
        origin: For a partial orientation task (one or two rotation axes), the rotation R_c
            (3, 3) its rotation-vector coordinates are measured from, in the task's frame
            (default identity; a :class:`Robot` uses the frame's orientation at its neutral
            configuration).
        frame: The task's frame R_s (3, 3): a constant rotation whose columns are the task
            frame's axes in world axes (a contact task's surface frame, docs/derivations.md
            D24). Every task quantity is then expressed in it: positions R_sᵀ p, orientations
            R_sᵀ R, velocities and Jacobian rows R_sᵀ J, forces R_sᵀ F. Default (None): the
            world axes themselves, at no cost. Axes a task leaves out must be the frame's own
            (a planar task's frame turns about the missing axis).

    Attributes:
        axes: The axis names, shape (m,).
        rows: Their row indices in a 6-D ``LOCAL_WORLD_ALIGNED`` frame Jacobian.
        dim: m, the task dimension.
        frame: R_s (3, 3), or None (world axes).
    """

    def __init__(
        self,
        axes: str | Sequence[str] | TaskSpace = "planar",
        origin: np.ndarray | None = None,
        frame: np.ndarray | None = None,
    ):
        if isinstance(axes, TaskSpace):
            if origin is None and axes.origin_given:
                origin = axes.origin
            if frame is None:
                frame = axes.frame
            axes = axes.axes
        if isinstance(axes, str):
            if axes not in TASK_PRESETS:
                raise TaskSpaceError(
                    f"unknown task preset {axes!r}; presets: {sorted(TASK_PRESETS)}, "
                    f"or a list of axes among {list(_AXES)}"
                )
            axes = TASK_PRESETS[axes]
        try:
            axes = tuple(axes)
        except TypeError:
            raise TaskSpaceError(
                f"task must be a preset ({', '.join(sorted(TASK_PRESETS))}) or a list of axes among {list(_AXES)}, "
                f"got {axes!r}"
            ) from None
        bad = [a for a in axes if a not in _AXES]
        if bad or not axes:
            raise TaskSpaceError(f"task axes must be a non-empty subset of {list(_AXES)}, got {list(axes)}")
        if len(set(axes)) != len(axes):
            raise TaskSpaceError(f"task axes repeat: {list(axes)}")
        self.axes: tuple[str, ...] = axes
        self.rows = np.array([_AXES.index(a) for a in axes], dtype=int)
        self.dim = len(axes)
        lo, hi = int(self.rows.min()), int(self.rows.max())
        contiguous = hi - lo + 1 == self.dim and np.all(np.diff(self.rows) == 1)
        #: Index into 6-D quantities: a slice when contiguous (no copy), else the rows.
        self.index = slice(lo, hi + 1) if contiguous else self.rows
        self.translational = self.rows < 3
        self.has_rotation = bool(np.any(~self.translational))
        #: One or two rotation axes: rotation-vector coordinates with analytic Jacobian rows
        #: (all three: log3(R R_dᵀ) errors and angular-velocity rows; docs/derivations.md D13).
        self.partial_rotation = 0 < int(np.count_nonzero(~self.translational)) < 3
        #: R_c (3, 3): a partial orientation task's coordinates are those of log3(R R_cᵀ)
        #: (the robot sets it to the frame's orientation at its neutral configuration).
        self.origin_given: bool = origin is not None
        self.origin: np.ndarray = np.eye(3) if origin is None else _rotation_matrix(origin)
        self._originT = self.origin.T.copy()
        # where the translational / rotational axes sit in the task vector and in 3-vectors
        self._tr_pos = _as_index(np.flatnonzero(self.translational))
        self._tr_rows = _as_index(self.rows[self.translational])
        self._rot_pos = _as_index(np.flatnonzero(~self.translational))
        self._rot_rows = _as_index(self.rows[~self.translational] - 3)
        self._desired_rotation = (b"", np.eye(3))  # cache: (r_d bytes, R_dᵀ)
        #: The error's layout for the compiled tick (m, 2): per task coordinate (kind, row) with
        #: kind 0 e = p[row] - x_d (translation), 1 e = r[row] (a full orientation's r =
        #: log3(R R_dᵀ)), 2 e = r[row] - x_d (a partial one's r = log3(R R_cᵀ)):
        #: :meth:`error_at` with r from :meth:`rotation_error`.
        kind = np.where(self.translational, 0, 2 if self.partial_rotation else 1)
        self.error_layout = np.ascontiguousarray(np.column_stack([kind, self.rows % 3]).astype(np.int64))
        #: How the error's rotation vector is read: 0 no rotation axes, 1 log3(R R_dᵀ) (all
        #: three), 2 log3(R R_cᵀ) (one or two, R_cᵀ = :attr:`origin_transpose`).
        self.error_mode = 0 if not self.has_rotation else (2 if self.partial_rotation else 1)
        self._no_rotation = np.zeros(3)
        self.frame: np.ndarray | None = None
        self._frameT: np.ndarray | None = None
        self._frame6T: np.ndarray | None = None  # blockdiag(R_sᵀ, R_sᵀ): a 6-D Jacobian's rows in one product
        if frame is not None:
            R_s = _rotation_matrix(frame, "a task's frame")
            if not np.array_equal(R_s, np.eye(3)):
                self._check_frame(R_s)
                self.frame = R_s
                self._frameT = R_s.T.copy()
                self._frame6T = np.zeros((6, 6))
                self._frame6T[:3, :3] = self._frame6T[3:, 3:] = self._frameT

    def _check_frame(self, R_s: np.ndarray) -> None:
        """Refuse a frame that turns a translational axis the task leaves out into the ones it
        keeps (a planar task's coordinates would then depend on the z it does not control; on
        a planar arm its Jacobian would lose rank). Rotation coordinates may be turned freely:
        one or two of them are then the rotation-vector components about the frame's axes.
        """
        kept = set(self.rows.tolist())
        for k in range(3):
            if k in kept or not self.translational.any():
                continue
            if not np.allclose(R_s[:, k], np.eye(3)[k], atol=1e-9):
                raise TaskSpaceError(
                    f"the task's frame turns the world's {_AXES[k]} axis, which the task {list(self.axes)} leaves "
                    f"out, into the ones it keeps: a task without all three translational axes takes a frame "
                    f"that turns about its missing axis only, got {np.round(R_s, 6).tolist()}"
                )

    @property
    def origin_transpose(self) -> np.ndarray:
        """R_cᵀ (3, 3) of :attr:`origin` (read-only use)."""
        return self._originT

    def __repr__(self) -> str:
        if self.frame is not None:
            return f"TaskSpace({list(self.axes)!r}, frame={np.round(self.frame, 6).tolist()!r})"
        return f"TaskSpace({list(self.axes)!r})"

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, TaskSpace)
            and other.axes == self.axes
            and (not self.partial_rotation or np.array_equal(other.origin, self.origin))
            and _same_frame(other.frame, self.frame)
        )

    def to_frame(self, position: np.ndarray, rotation: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """A frame's world position (3,) [m] and rotation (3, 3) in the task's frame: R_sᵀ p,
        R_sᵀ R (the same arrays without a :attr:`frame`).
        """
        FT = self._frameT
        if FT is None:
            return position, rotation
        return FT.dot(position), FT.dot(rotation)

    def vector_to_frame(self, vector: np.ndarray) -> np.ndarray:
        """A world vector (3,) (a force [N], a velocity, a direction) in the task's frame:
        R_sᵀ u (the same array without a :attr:`frame`).
        """
        FT = self._frameT
        return vector if FT is None else FT.dot(vector)

    def frame_axis(self, axis: int) -> np.ndarray:
        """The world direction (3,) of translational task axis ``axis`` (an index into the task
        vector): a column of :attr:`frame` (a world axis without one).
        """
        if not self.translational[axis]:
            raise TaskSpaceError(f"task axis {self.axes[axis]!r} is not translational")
        k = int(self.rows[axis])
        return np.eye(3)[k] if self.frame is None else self.frame[:, k].copy()

    def coordinates(self, placement: pin.SE3) -> np.ndarray:
        """Task coordinates x of a frame placement (world), shape (m,): [m] and [rad], in
        the task's frame.
        """
        return self.coordinates_at(placement.translation, placement.rotation)

    def coordinates_at(self, position: np.ndarray, rotation: np.ndarray) -> np.ndarray:
        """:meth:`coordinates` of a frame at ``position`` (3,) [m] with ``rotation`` (3, 3),
        world axes (a fresh array (m,)).
        """
        if self._frameT is not None:
            position, rotation = self.to_frame(position, rotation)
        if not self.has_rotation:  # the position's components (a fresh array)
            return position[self._tr_rows].copy()
        six = np.empty(6)
        six[:3] = position
        if self.partial_rotation:
            six[3:] = _rotation_vector(rotation.dot(self._originT))
        else:
            six[3:] = pin.log3(rotation)
        return six[self.index]

    def force_components(self, force: np.ndarray) -> np.ndarray:
        """The task components (m,) of a world-axis force (3,) [N]: its translational axes,
        zero on the orientation axes (a contact point exerts no moment).
        """
        if self._frameT is not None:
            force = self._frameT.dot(force)
        if not self.has_rotation:
            return force[self._tr_rows].copy()
        out = np.zeros(self.dim)
        out[self._tr_pos] = force[self._tr_rows]
        return out

    def error(self, x: np.ndarray, rotation: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        """Task error e = x - x_d, shape (m,) (docs/derivations.md D13).

        Translational components are differences of positions [m]. Orientation, when the task
        lists all three rotation axes: the components of log3(R R_dᵀ) in world axes [rad]
        with R_d = exp3(r_d), and the task rates are the world angular velocity. When it
        lists one or two (a *partial* orientation task): the differences of the listed
        rotation-vector coordinates r = log3(R R_cᵀ) [rad] (R_c: :attr:`origin`), whose rates
        are exactly J q̇ with the analytic Jacobian rows of :meth:`jacobians`; the desired
        rotation is then R_d = exp3(r̃) R_c with r̃ = r_d on the listed axes and r̃ = r (the
        arm's own) on the free ones, so e = 0 exactly when x = x_d.

        Args:
            x: Measured task coordinates, shape (m,) (in the task's frame).
            rotation: Measured frame rotation R, shape (3, 3) (world axes).
            x_d: Desired task coordinates, shape (m,).
        """
        position = np.zeros(3)
        position[self._tr_rows] = x[self._tr_pos]
        if self._frameT is not None:
            rotation = self._frameT.dot(rotation)
        return self.error_local(position, rotation, x_d)

    def error_at(self, position: np.ndarray, rotation: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        """Task error e (m,) from the frame's world position (3,) [m] and rotation (3, 3)
        directly, as :meth:`error` (one log3 for an orientation task, none otherwise). For a
        full orientation R_dᵀ of the last r_d is kept, so a constant desired orientation costs
        no exp3 (not thread-safe: give each thread its own robot).
        """
        if self._frameT is not None:
            position, rotation = self.to_frame(position, rotation)
        return self.error_local(position, rotation, x_d)

    def error_local(self, position: np.ndarray, rotation: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        """:meth:`error_at` of a position and rotation already in the task's frame
        (:meth:`to_frame`).
        """
        if not self.has_rotation:
            return position[self._tr_rows] - x_d
        e = np.empty(self.dim)
        e[self._tr_pos] = position[self._tr_rows] - x_d[self._tr_pos]
        e[self._rot_pos] = self._rotation_error(rotation, x_d)[self._rot_rows]
        if self.partial_rotation:
            e[self._rot_pos] -= x_d[self._rot_pos]
        return e

    def rotation_error(self, rotation: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        """The rotation vector (3,) [rad] that :attr:`error_layout` reads: log3(R R_dᵀ) for a
        full orientation (R_dᵀ cached as in :meth:`error_at`), the rotation-vector coordinates
        log3(R R_cᵀ) for a partial one, zeros for a task without rotation axes; R the world
        rotation, taken into the task's frame.
        """
        if self._frameT is not None:
            rotation = self._frameT.dot(rotation)
        return self._rotation_error(rotation, x_d)

    def _rotation_error(self, rotation: np.ndarray, x_d: np.ndarray) -> np.ndarray:
        """:meth:`rotation_error` of a rotation already in the task's frame."""
        if not self.has_rotation:
            return self._no_rotation
        if self.partial_rotation:
            return _rotation_vector(rotation.dot(self._originT))
        r_d = x_d[self._rot_pos]
        key, RdT = self._desired_rotation
        if key != r_d.tobytes():  # R_dᵀ is recomputed only when r_d changes
            r3 = np.zeros(3)
            r3[self._rot_rows] = r_d
            RdT = pin.exp3(r3).T.copy()
            self._desired_rotation = (r_d.tobytes(), RdT)
        return pin.log3(rotation.dot(RdT))

    def jacobians(
        self, J6: np.ndarray, Jdot6: np.ndarray, rotation: np.ndarray, v: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """The task's J (m, n) and J̇ (m, n) from the frame's 6-D ``LOCAL_WORLD_ALIGNED`` ones.

        Translational rows and a full orientation's rows are taken as they are (world linear
        and angular velocity). A partial orientation task's rotation rows are those of the
        rotation vector r = log3(R): ṙ = Jlog3(R) Rᵀ ω, so J_r = A J_ω with A = Jlog3(R) Rᵀ,
        and J̇_r = Ȧ J_ω + A J̇_ω with Ȧ = Hlog3(R, Rᵀ ω) Rᵀ - Jlog3(R) [Rᵀ ω]× Rᵀ
        (docs/derivations.md D13). With a :attr:`frame`, J6, J̇6 and R are first taken into
        it (R_sᵀ on the linear and the angular rows, R_sᵀ R; D24).
        """
        T6 = self._frame6T
        if T6 is not None:
            J6, Jdot6 = T6.dot(J6), T6.dot(Jdot6)
        if not self.partial_rotation:
            return J6[self.index], Jdot6[self.index]
        if T6 is not None:
            rotation = self._frameT.dot(rotation)  # type: ignore[union-attr]
        Jw, Jwd = J6[3:], Jdot6[3:]
        E = rotation.dot(self._originT)  # R R_cᵀ: its world angular velocity is the frame's
        ET = E.T
        w_loc = ET.dot(Jw.dot(v))
        Jl = pin.Jlog3(E)
        A = Jl.dot(ET)
        Adot = (pin.Hlog3(E, w_loc) - Jl.dot(pin.skew(w_loc))).dot(ET)
        J = np.empty((self.dim, J6.shape[1]))
        Jd = np.empty_like(J)
        J[self._tr_pos] = J6[self._tr_rows]
        Jd[self._tr_pos] = Jdot6[self._tr_rows]
        J[self._rot_pos] = A.dot(Jw)[self._rot_rows]
        Jd[self._rot_pos] = (Adot.dot(Jw) + A.dot(Jwd))[self._rot_rows]
        return J, Jd


def _same_frame(a: np.ndarray | None, b: np.ndarray | None) -> bool:
    """Whether two task frames are the same (None: the world's axes)."""
    if a is None or b is None:
        return a is None and b is None
    return bool(np.array_equal(a, b))


#: Closest a partial orientation task may come to a half-turn [rad] (the rotation-vector chart's cut).
HALF_TURN_MARGIN = 0.02


def _rotation_matrix(value: Any, what: str = "a task's origin") -> np.ndarray:
    try:
        R = np.array(value, dtype=float).reshape(3, 3)
    except (TypeError, ValueError):
        raise TaskSpaceError(f"{what} must be a 3x3 rotation matrix, got {value!r}") from None
    if not (np.all(np.isfinite(R)) and np.allclose(R @ R.T, np.eye(3), atol=1e-9) and np.linalg.det(R) > 0):
        raise TaskSpaceError(f"{what} must be a rotation matrix (orthonormal, det +1), got {R.tolist()}")
    return R


def _rotation_vector(rotation: np.ndarray) -> np.ndarray:
    """log3(R) (3,) [rad], refusing the neighbourhood of a half-turn where the chart is cut."""
    return check_rotation_vector(pin.log3(rotation))


def check_rotation_vector(r: np.ndarray) -> np.ndarray:
    """Return r (3,) [rad] itself, or raise :class:`TaskSpaceError` within ``HALF_TURN_MARGIN`` of a
    half-turn, where a partial orientation task's rotation-vector coordinates jump.
    """
    if r.dot(r) > (math.pi - HALF_TURN_MARGIN) ** 2:
        raise TaskSpaceError(
            f"the frame's orientation is {math.sqrt(r.dot(r)):.4f} rad from the task's origin (its orientation at "
            f"the neutral configuration), within {HALF_TURN_MARGIN} rad of a half-turn, where the rotation-vector "
            f"coordinates of a partial orientation task jump; list all three rotation axes (rx, ry, rz), or give "
            f"TaskSpace(axes, origin=R) nearer the orientations the arm takes"
        )
    return r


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
            q: Joint positions, shape (n,) [rad or m].
            v: Joint velocities, shape (n,) [rad/s or m/s].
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
    on_end = [f.name for f in model.frames if f.parentJoint == ends[0] and str(f.type).endswith(("BODY", "OP_FRAME"))]
    for hint in _TOOL_HINTS:
        hinted = [name for name in on_end if hint in name.lower()]
        if hinted:
            return hinted[-1]
    return on_end[-1] if on_end else model.names[ends[0]]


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


# ---------------------------------------------------------------------- locating URDFs
#: Arms from example-robot-data: name -> (URDF path under robots/, default frame, locked joints)
EXAMPLE_ROBOTS: dict[str, tuple[str, str, dict[str, float]]] = {
    "panda": (
        "panda_description/urdf/panda.urdf",
        "panda_hand_tcp",
        {"panda_finger_joint1": 0.0, "panda_finger_joint2": 0.0},
    ),
    "ur3": ("ur_description/urdf/ur3_robot.urdf", "tool0", {}),
    "ur5": ("ur_description/urdf/ur5_robot.urdf", "tool0", {}),
    "ur10": ("ur_description/urdf/ur10_robot.urdf", "tool0", {}),
    "xarm7": ("xarm_description/urdf/xarm7.urdf", "link_eef", {}),
    "z1": ("z1_description/urdf/z1.urdf", "gripperStator", {"jointGripper": 0.0}),
    # TIAGo Pro's left arm (7 joints): the base, torso, head, grippers and the right arm locked
    "tiago_pro": (
        "tiago_pro_description/robots/tiago_pro.urdf",
        "arm_left_tool_link",
        {
            "wheel_front_right_joint": 0.0,
            "wheel_front_left_joint": 0.0,
            "wheel_rear_right_joint": 0.0,
            "wheel_rear_left_joint": 0.0,
            "torso_lift_joint": 0.0,
            "head_1_joint": 0.0,
            "head_2_joint": 0.0,
            "gripper_left_inner_finger_left_joint": 0.0,
            "gripper_left_finger_joint": 0.0,
            "gripper_left_fingertip_left_joint": 0.0,
            "gripper_left_inner_finger_right_joint": 0.0,
            "gripper_left_outer_finger_right_joint": 0.0,
            "gripper_left_fingertip_right_joint": 0.0,
            "arm_right_1_joint": 0.0,
            "arm_right_2_joint": 0.0,
            "arm_right_3_joint": 0.0,
            "arm_right_4_joint": 0.0,
            "arm_right_5_joint": 0.0,
            "arm_right_6_joint": 0.0,
            "arm_right_7_joint": 0.0,
            "gripper_right_inner_finger_left_joint": 0.0,
            "gripper_right_finger_joint": 0.0,
            "gripper_right_fingertip_left_joint": 0.0,
            "gripper_right_inner_finger_right_joint": 0.0,
            "gripper_right_outer_finger_right_joint": 0.0,
            "gripper_right_fingertip_right_joint": 0.0,
        },
    ),
}


def example_robot_data_dir() -> Path:
    """The ``robots/`` folder of the installed example-robot-data distribution."""
    try:
        dist = distribution("example-robot-data")
    except PackageNotFoundError as exc:  # pragma: no cover - a dependency
        raise RobotLoadError("example-robot-data is not installed: pip install example-robot-data") from exc
    for sub in ("cmeel.prefix/share/example-robot-data/robots", "share/example-robot-data/robots"):
        path = Path(str(dist.locate_file(sub)))
        if path.is_dir():
            return path
    raise RobotLoadError("could not find the robots/ folder of example-robot-data")


def bundled_urdf(name: str = "planar_two_link") -> Path:
    """Path of a URDF bundled with robust_impedance (the repository's ``urdf/NAME.urdf``,
    shipped in the package as ``robust_impedance/_urdf``), found through ``importlib.resources``.
    """
    fname = f"{name}.urdf"
    res = resources.files("robust_impedance") / "_urdf" / fname
    if not res.is_file():
        raise RobotLoadError(f"bundled URDF {fname!r} not found in the installed package (robust_impedance/_urdf)")
    return Path(str(res))


#: URDF joint types an arm may have (a fixed base): continuous joints become revolute ones.
_SUPPORTED_JOINTS = ("revolute", "continuous", "prismatic", "fixed")
#: Bound given to a continuous joint turned revolute [rad] (no limit in practice).
UNBOUNDED = 1e9


class PreparedURDF(NamedTuple):
    """A URDF's text as the library builds its models from (:func:`prepare_urdf`).

    Attributes:
        text: The URDF text.
        joint_names: Each locked joint's name inside ``text`` (the URDF's, unless it had to
            change: a locked joint named as a link is renamed ``NAME__locked``).
    """

    text: str
    joint_names: dict[str, str]
    unphysical: dict[str, str]


def prepared_urdf(urdf: str, locked: Collection[str] = ()) -> str:
    """The text of :func:`prepare_urdf` (locked joints keep their names unless they clash with a
    link's), refusing any link with a non-physical inertia.
    """
    prepared = prepare_urdf(urdf, locked)
    for message in prepared.unphysical.values():
        raise RobotLoadError(message)
    return prepared.text


def prepare_urdf(urdf: str, locked: Collection[str] = ()) -> PreparedURDF:
    """The URDF text of ``urdf`` as the library builds its models from, after checks.

    Checks (each refusal names the joint or link): well-formed XML with a ``<robot>`` root;
    only revolute, continuous, prismatic and fixed joints (a floating, planar or other joint
    is refused: the library's arms have a fixed base and one-DOF joints); no ``<mimic>``
    joint unless it is among the ``locked`` ones (they would load as independent joints);
    no joint with a zero axis; every link's
    inertial readable. Links whose inertia is not physical (mass >= 0, principal moments >= 0,
    triangle inequality) are listed in :attr:`PreparedURDF.unphysical`: :func:`load_robot`
    refuses those that move once the locked joints are locked.

    A ``<mimic>`` tag on a fixed joint is inert and dropped. A locked joint named as a link
    is renamed inside the text (Pinocchio's reduction would find two frames of that name);
    :attr:`PreparedURDF.joint_names` says how.

    Continuous joints (Pinocchio's nq = 2, nv = 1 unbounded revolute joints) become revolute
    joints with limits ±:data:`UNBOUNDED`: the same dynamics, and the joint angle [rad] is
    the configuration users give and see (docs/derivations.md D14).

    Raises:
        RobotLoadError: missing, unreadable or malformed file, or a refusal above.
    """
    path = Path(urdf)
    if not path.is_file():
        raise RobotLoadError(f"URDF file not found: {urdf}")
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise RobotLoadError(f"cannot read URDF {urdf}: {exc}") from exc
    # Check well-formedness first: urdfdom reports malformed XML only on stderr.
    from lxml import etree

    try:
        root = etree.fromstring(text.encode())
    except etree.XMLSyntaxError as exc:
        raise RobotLoadError(f"malformed URDF {urdf}: {exc}") from exc
    if root.tag != "robot":
        raise RobotLoadError(f"malformed URDF {urdf}: root element is <{root.tag}>, expected <robot>")
    changed = False
    names = [j.get("name", "?") for j in root.findall("joint")]
    for name in locked:
        if name not in names:
            raise UnknownNameError("joint", name, names)
    for joint in root.findall("joint"):  # the robot's joints (not a <transmission>'s)
        name, kind = joint.get("name", "?"), joint.get("type", "?")
        if kind not in _SUPPORTED_JOINTS:
            raise RobotLoadError(
                f"{urdf}: joint {name!r} is {kind!r}; robust_impedance supports fixed-base arms with "
                f"{', '.join(_SUPPORTED_JOINTS)} joints"
            )
        mimic = joint.find("mimic")
        if mimic is not None and kind == "fixed":  # inert on a joint that cannot move
            joint.remove(mimic)
            changed = True
        elif mimic is not None and name not in locked:
            raise RobotLoadError(
                f"{urdf}: joint {name!r} mimics {joint.find('mimic').get('joint')!r}; mimic joints are not supported "
                f"(lock it with locked_joints, or remove the <mimic> tag to make it an independent joint)"
            )
        axis = joint.find("axis")
        if kind != "fixed" and axis is not None:
            try:
                xyz = np.array([float(x) for x in axis.get("xyz", "1 0 0").split()])
            except ValueError:
                raise RobotLoadError(f"{urdf}: joint {name!r} has an unreadable axis {axis.get('xyz')!r}") from None
            if xyz.shape != (3,) or not np.linalg.norm(xyz) > 1e-12:
                raise RobotLoadError(f"{urdf}: joint {name!r} has a zero (or malformed) axis {axis.get('xyz')!r}")
        if kind in ("revolute", "prismatic") and joint.find("limit") is None:
            raise RobotLoadError(
                f"{urdf}: joint {name!r} is {kind} but has no <limit> (lower, upper, effort, velocity): add one, "
                "or make it continuous (revolute without limits)"
            )
        _check_origin(urdf, f"joint {name!r}", joint.find("origin"))
        if kind in ("revolute", "prismatic"):
            _check_limit(urdf, name, joint.find("limit"))
        if kind == "continuous":
            joint.set("type", "revolute")
            limit = joint.find("limit")
            if limit is None:
                limit = etree.SubElement(joint, "limit", effort="0", velocity="0")
            limit.set("lower", repr(-UNBOUNDED))
            limit.set("upper", repr(UNBOUNDED))
            changed = True
    link_names = {link.get("name") for link in root.findall("link")}
    inside = {name: name for name in locked}
    for joint in root.findall("joint"):
        # A locked joint named as a link: Pinocchio's reduction then finds two frames of that
        # name and refuses; the joint disappears from the model, so its name inside may change.
        name = joint.get("name")
        if name in inside and name in link_names:
            inside[name] = _renamed(name, link_names | set(names))
            joint.set("name", inside[name])
            changed = True
    unphysical = {}
    for link in root.findall("link"):
        reason = _link_inertial_problem(urdf, link)
        if reason:
            unphysical[link.get("name", "?")] = reason
    return PreparedURDF(etree.tostring(root, encoding="unicode") if changed else text, inside, unphysical)


def _renamed(name: str, taken: Collection[str]) -> str:
    """A name for a locked joint that clashes with a link's (``NAME__locked``, numbered if taken)."""
    new, k = f"{name}__locked", 2
    while new in taken:
        new, k = f"{name}__locked{k}", k + 1
    return new


def _link_inertial_problem(urdf: str, link) -> str | None:
    """Why a link's inertia is not physical (None when it is); an unreadable one is refused."""
    inertial = link.find("inertial")
    if inertial is None:
        return None
    name = link.get("name", "?")
    try:
        mass = float(inertial.find("mass").get("value"))
        i = inertial.find("inertia")
        get = {k: float(i.get(k, "0")) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
    except (AttributeError, TypeError, ValueError):
        mass_el, inertia_el = inertial.find("mass"), inertial.find("inertia")
        said = [f"mass {mass_el.get('value')!r}" if mass_el is not None else "no <mass>"]
        said.append(f"inertia {dict(inertia_el.attrib)!r}" if inertia_el is not None else "no <inertia>")
        raise RobotLoadError(f"{urdf}: link {name!r} has an unreadable <inertial> ({', '.join(said)})") from None
    I = np.array(
        [
            [get["ixx"], get["ixy"], get["ixz"]],
            [get["ixy"], get["iyy"], get["iyz"]],
            [get["ixz"], get["iyz"], get["izz"]],
        ]
    )
    try:
        check_physical(mass, np.zeros(3), I, f"link {name!r}", tol=1e-7)
    except RobustImpedanceError as exc:
        return f"{urdf}: {exc}"
    return None


def _check_limit(urdf: str, joint: str, limit: Any) -> None:
    """Refuse a joint ``<limit>`` that is unreadable, not finite where given, with lower above
    upper, or a negative effort or velocity (Pinocchio would load it and the envelope and the
    actuator limits would read nonsense).
    """
    values = {}
    for key in ("lower", "upper", "effort", "velocity"):
        text = limit.get(key)
        if text is None:
            continue
        try:
            values[key] = float(text)
        except ValueError:
            raise RobotLoadError(f"{urdf}: joint {joint!r} has an unreadable <limit {key}={text!r}>") from None
        if math.isnan(values[key]):
            raise RobotLoadError(f"{urdf}: joint {joint!r} has <limit {key}={text!r}>: not a number")
    lo, hi = values.get("lower", 0.0), values.get("upper", 0.0)
    if lo > hi:
        raise RobotLoadError(f"{urdf}: joint {joint!r} has <limit lower={lo:g} upper={hi:g}>: lower is above upper")
    for key in ("effort", "velocity"):
        if values.get(key, 0.0) < 0:
            raise RobotLoadError(f"{urdf}: joint {joint!r} has a negative <limit {key}={values[key]:g}>")


def _check_origin(urdf: str, owner: str, origin: Any) -> None:
    """Refuse an ``<origin>`` whose xyz or rpy is not three finite numbers (urdfdom says only
    "not a valid URDF model").
    """
    if origin is None:
        return
    for key in ("xyz", "rpy"):
        text = origin.get(key)
        if text is None:
            continue
        try:
            values = [float(x) for x in text.split()]
        except ValueError:
            values = []
        if len(values) != 3 or not all(math.isfinite(v) for v in values):
            raise RobotLoadError(f"{urdf}: {owner}'s origin {key}={text!r} must be three finite numbers")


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
            ``"ur5"``, ...), or ``"planar_two_link"`` (the paper's arm, see :func:`paper_arm`).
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
    elif src in EXAMPLE_ROBOTS:
        rel, default_frame, default_locked = EXAMPLE_ROBOTS[src]
        urdf = str(example_robot_data_dir() / rel)
        name = src
    elif src.endswith((".urdf", ".xml")) or os.sep in src or Path(src).exists():
        urdf = src
    else:
        raise UnknownNameError("robot", src, [*EXAMPLE_ROBOTS, "planar_two_link", "<path to a .urdf file>"])

    if package_dirs is None:
        here = Path(urdf).resolve().parent
        package_dirs = [str(p) for p in (here, *here.parents[:3])]
        try:  # package://example-robot-data/robots/... resolves from the share/ folder
            erd = example_robot_data_dir()
            package_dirs += [str(erd.parent.parent), str(erd)]
        except RobotLoadError:  # pragma: no cover
            pass
    if locked_joints is None:
        locked = dict(default_locked)
    elif isinstance(locked_joints, Mapping):
        locked = {}
        for k, v in locked_joints.items():
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise RobotLoadError(f"locked joint {k!r}: its value must be a finite number [rad or m], got {v!r}")
            locked[str(k)] = float(v)
    elif isinstance(locked_joints, str) or not all(isinstance(k, str) for k in locked_joints):
        raise RobotLoadError(f"locked_joints must be joint names or name -> value, got {locked_joints!r}")
    else:
        locked = {str(k): 0.0 for k in locked_joints}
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
