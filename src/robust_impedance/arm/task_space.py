"""The task space of an arm (docs/derivations.md D5): which Cartesian axes of a frame are
controlled, in which frame (a constant rotation of the task: a surface's own), the error of a
pose against a desired one and its rotation-vector conventions.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
import pinocchio as pin

from robust_impedance.errors import TaskSpaceError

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
