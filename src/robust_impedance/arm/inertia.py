"""Per-body inertial parameters: read them, perturb them, write them back out as URDF.

A body is what Pinocchio moves with one joint: the joint's child link plus every link fixed
to it (and the links of locked joints). Its parameters are expressed in the joint frame,
which is the child link's URDF frame:

- ``mass`` [kg];
- ``com``, the centre of mass, shape (3,) [m];
- ``inertia``, the rotational inertia about the centre of mass, shape (3, 3) [kg m^2].

Pinocchio's dynamic parameters of a body (10 numbers, see :func:`dynamic_parameters`) are
``(m, m c_x, m c_y, m c_z, I_xx, I_xy, I_yy, I_xz, I_yz, I_zz)`` with I about the body
origin; M, C and G are linear in them (docs/derivations.md D1).

A perturbed copy (:func:`perturbed`) is how a user builds the "true" plant that differs from
the controller's nominal model; :func:`write_urdf` writes its inertials through yourdfpy so
nominal and perturbed files can be diffed.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from robust_impedance._files import write_atomically
from robust_impedance.arm.physical import check_physical
from robust_impedance.arm.robot import Robot, frame_id, load_robot
from robust_impedance.errors import InertialParameterError, RobotLoadError, UnknownNameError


@dataclass(frozen=True)
class BodyInertia:
    """Mass [kg], centre of mass (3,) [m] and inertia at the COM (3, 3) [kg m^2] of a body,
    in the body's joint frame.
    """

    mass: float
    com: np.ndarray = field(default_factory=lambda: np.zeros(3))
    inertia: np.ndarray = field(default_factory=lambda: np.zeros((3, 3)))

    def __post_init__(self):
        object.__setattr__(self, "mass", float(self.mass))
        object.__setattr__(self, "com", np.asarray(self.com, dtype=float).reshape(3))
        object.__setattr__(self, "inertia", np.asarray(self.inertia, dtype=float).reshape(3, 3))

    @classmethod
    def from_pin(cls, inertia: pin.Inertia) -> BodyInertia:
        """The same body from a ``pin.Inertia``."""
        return cls(inertia.mass, np.array(inertia.lever), np.array(inertia.inertia))

    def to_pin(self) -> pin.Inertia:
        """As a ``pin.Inertia`` (massless bodies included)."""
        return pin.Inertia(self.mass, self.com, self.inertia)

    def check(self, name: str = "body") -> BodyInertia:
        """Raise :class:`InertialParameterError` unless physically consistent."""
        check_physical(self.mass, self.com, self.inertia, name)
        return self

    def __eq__(self, other) -> bool:
        return (
            isinstance(other, BodyInertia)
            and self.mass == other.mass
            and np.array_equal(self.com, other.com)
            and np.array_equal(self.inertia, other.inertia)
        )


def dynamic_parameters(mass: float, com, inertia, rotation=None, translation=None) -> np.ndarray:
    """Pinocchio's 10 dynamic parameters of a rigid body, shape (10,).

    ``(m, m c, I_o)`` with I_o = R I R^T + m (|c|^2 1 - c c^T) the inertia about the frame
    origin (parallel-axis theorem), in the order (xx, xy, yy, xz, yz, zz). Linear in
    (mass, inertia) for a fixed COM, and defined for any symmetric ``inertia`` (so basis
    matrices can be mapped), unlike ``pin.Inertia``.

    Args:
        mass: [kg].
        com: Centre of mass in the body frame, shape (3,) [m].
        inertia: Inertia about the COM in the body frame, shape (3, 3) [kg m^2].
        rotation, translation: Optional placement of the body frame in the frame the
            parameters are expressed in (default identity).
    """
    c = np.asarray(com, dtype=float)
    I = np.asarray(inertia, dtype=float)
    if rotation is not None:
        c = rotation @ c
        I = rotation @ I @ rotation.T
    if translation is not None:
        c = c + translation
    Io = I + mass * (np.dot(c, c) * np.eye(3) - np.outer(c, c))
    return np.array([mass, *(mass * c), Io[0, 0], Io[0, 1], Io[1, 1], Io[0, 2], Io[1, 2], Io[2, 2]])


def inertia_from_parameters(pi) -> pin.Inertia:
    """A ``pin.Inertia`` from 10 dynamic parameters (m, m c, I_o), also for a massless body
    (Pinocchio's ``FromDynamicParameters`` divides by the mass: a zero mass would give NaN).

    Raises:
        InertialParameterError: zero mass with a non-zero first moment m c.
    """
    pi = np.asarray(pi, dtype=float)
    if pi[0] != 0.0:
        return pin.Inertia.FromDynamicParameters(pi)
    if np.any(pi[1:4] != 0.0):
        raise InertialParameterError(f"a body of zero mass cannot have a first moment m c = {pi[1:4].tolist()}")
    xx, xy, yy, xz, yz, zz = pi[4:]
    return pin.Inertia(0.0, np.zeros(3), np.array([[xx, xy, xz], [xy, yy, yz], [xz, yz, zz]]))


def inertials(robot: Robot) -> dict[str, BodyInertia]:
    """Each moving body's parameters, body name -> :class:`BodyInertia` (joint frame)."""
    if not isinstance(robot, Robot):
        raise InertialParameterError(f"inertials() takes a robust_impedance Robot, got {robot!r:.80}")
    return {name: BodyInertia.from_pin(robot.model.inertias[j + 1]) for j, name in enumerate(robot.body_names)}


def body_index(robot: Robot, body: str) -> int:
    """Joint index (1-based, Pinocchio's) of a moving body given by a link or joint name.

    Links joined by fixed joints are merged into one body (Pinocchio sums their inertias
    into their joint's): any of the merged links' names states that body.
    """
    if not isinstance(body, str):
        raise UnknownNameError("body", repr(body), robot.body_names + robot.joint_names)
    if body in robot.body_names:
        return robot.body_names.index(body) + 1
    if body in robot.joint_names:
        return robot.joint_names.index(body) + 1
    for f in robot.model.frames:
        if f.name == body and f.type == pin.FrameType.BODY and f.parentJoint > 0:
            return int(f.parentJoint)
    links = [f.name for f in robot.model.frames if f.type == pin.FrameType.BODY and f.parentJoint > 0]
    raise UnknownNameError("body", body, links + robot.joint_names)


@dataclass(frozen=True)
class Payload:
    """A rigid payload fixed to a frame of the arm (e.g. a tool or a grasped object).

    Attributes:
        frame: Name of the frame it is fixed to.
        mass: [kg].
        com: Its centre of mass in that frame, shape (3,) [m].
        inertia: Its inertia about its COM, shape (3, 3) [kg m^2] (default: a point mass).
    """

    frame: str
    mass: float
    com: Sequence[float] = (0.0, 0.0, 0.0)
    inertia: Sequence[Sequence[float]] | None = None

    def body(self) -> BodyInertia:
        """The payload as a :class:`BodyInertia` in its frame."""
        try:
            inertia = np.zeros((3, 3)) if self.inertia is None else np.asarray(self.inertia, float)
            return BodyInertia(float(self.mass), np.asarray(self.com, float), inertia)
        except (TypeError, ValueError):
            raise InertialParameterError(
                f"payload at {self.frame!r}: mass [kg], com (3,) [m] and inertia (3, 3) [kg m^2] must be numbers, "
                f"got mass={self.mass!r}, com={self.com!r}, inertia={self.inertia!r}"
            ) from None


def _apply_set(base: BodyInertia, spec, name: str) -> BodyInertia:
    if isinstance(spec, BodyInertia):
        return spec
    if not isinstance(spec, Mapping):
        raise InertialParameterError(f"set[{name!r}] must be a BodyInertia or a dict with mass/com/inertia")
    unknown = set(spec) - {"mass", "com", "inertia"}
    if unknown:
        raise InertialParameterError(f"set[{name!r}]: unknown keys {sorted(unknown)}; valid: mass, com, inertia")
    inertia = spec.get("inertia", base.inertia)
    if isinstance(inertia, Mapping):  # components, as the uncertainty's: {zz = 0.1}; the others kept
        tensor = np.array(base.inertia, dtype=float)
        for key, value in inertia.items():
            if key not in _COMPONENTS:
                raise InertialParameterError(
                    f"set[{name!r}]['inertia']: unknown component {key!r}; valid: {', '.join(_COMPONENTS)}"
                )
            i, j = _COMPONENTS[key]
            tensor[i, j] = tensor[j, i] = value
        inertia = tensor
    try:
        return BodyInertia(spec.get("mass", base.mass), spec.get("com", base.com), inertia)
    except (TypeError, ValueError) as exc:
        raise InertialParameterError(
            f"set[{name!r}]: mass [kg] a number, com [m] 3 numbers, inertia [kg m^2] a 3x3 matrix or "
            f"components such as {{zz = 0.1}} ({exc})"
        ) from None


_COMPONENTS = {"xx": (0, 0), "yy": (1, 1), "zz": (2, 2), "xy": (0, 1), "xz": (0, 2), "yz": (1, 2)}


def _apply_scale(base: BodyInertia, spec, name: str) -> BodyInertia:
    if isinstance(spec, (int, float)):
        spec = {"mass": spec, "inertia": spec}
    if not isinstance(spec, Mapping) or set(spec) - {"mass", "inertia"}:
        raise InertialParameterError(
            f"scale[{name!r}] must be a number or a dict with keys mass and/or inertia, got {spec!r}"
        )
    for k, f in spec.items():
        if (
            isinstance(f, bool)
            or not isinstance(f, (int, float, np.integer, np.floating))
            or not np.isfinite(f)
            or f < 0
        ):
            raise InertialParameterError(f"scale[{name!r}][{k!r}] must be a number >= 0, got {f!r}")
    return BodyInertia(base.mass * spec.get("mass", 1.0), base.com, base.inertia * spec.get("inertia", 1.0))


def perturbed(
    robot: Robot,
    set: Mapping[str, BodyInertia | Mapping] | None = None,  # noqa: A002 - the natural name
    scale: Mapping[str, float | Mapping[str, float]] | None = None,
    payload: Payload | Sequence[Payload] | None = None,
) -> Robot:
    """A copy of ``robot`` with other inertial parameters (the "true" plant).

    Args:
        robot: The robot to copy (unchanged).
        set: body -> new parameters: a :class:`BodyInertia`, or a dict with any of ``mass``
            [kg], ``com`` (3,) [m], ``inertia`` (3, 3) [kg m^2] (the others kept).
        scale: body -> factor on mass and inertia (COM kept), or a dict
            ``{"mass": f, "inertia": g}``.
        payload: One or more :class:`Payload` added at frames.

    Bodies are named by their link (see ``robot.body_names``) or their joint. Operations
    apply in the order set, scale, payload.

    Raises:
        UnknownNameError: unknown body or frame.
        InertialParameterError: a result that is not physically consistent.
    """
    model = robot.model.copy()
    ops: list[tuple[str, str, Any]] = []
    for name, spec in (set or {}).items():
        j = body_index(robot, name)
        new = _apply_set(BodyInertia.from_pin(model.inertias[j]), spec, name).check(name)
        model.inertias[j] = new.to_pin()
        ops.append(("set", name, new))
    for name, factor in (scale or {}).items():
        j = body_index(robot, name)
        scaled = _apply_scale(BodyInertia.from_pin(model.inertias[j]), factor, name).check(name)
        model.inertias[j] = scaled.to_pin()
        ops.append(("scale", name, factor))
    payloads = [payload] if isinstance(payload, Payload) else list(payload or [])
    for p in payloads:
        body = p.body().check(f"payload at {p.frame!r}")
        frame = model.frames[frame_id(model, p.frame)]
        if frame.parentJoint == 0:
            raise InertialParameterError(f"payload frame {p.frame!r} is fixed to the base: it would not move")
        model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + frame.placement.act(body.to_pin())
        ops.append(("payload", p.frame, p))
    return robot.copy(model=model, perturbations=robot.perturbations + tuple(ops))


def _link_parameters(link) -> np.ndarray:
    """Dynamic parameters (10,) of a yourdfpy link's inertial, in the link frame."""
    inertial = link.inertial
    if inertial is None or inertial.mass is None:
        return np.zeros(10)
    origin = np.eye(4) if inertial.origin is None else np.asarray(inertial.origin)
    I = np.zeros((3, 3)) if inertial.inertia is None else np.asarray(inertial.inertia)
    local = pin.Inertia(float(inertial.mass), np.zeros(3), I)
    return pin.SE3(origin[:3, :3], origin[:3, 3]).act(local).toDynamicParameters()


def write_urdf(robot: Robot, path: str | Path) -> Path:
    """Write the robot's URDF with its current (possibly perturbed) inertials.

    Each body whose parameters differ from the source file gets its change folded into the
    inertial of its primary link (the joint's child link, whose frame is the body frame);
    everything else (visuals, meshes, joints) is kept as in the source. Dynamic parameters
    are additive, so the re-loaded file has exactly this robot's M, C, G.

    Returns:
        The path written.

    Raises:
        RobotLoadError: the robot has no source URDF.
        InertialParameterError: a change that leaves the primary link non-physical.
    """
    import yourdfpy

    if robot.source is None:
        raise RobotLoadError("this robot was not loaded from a URDF file; nothing to write from")
    src = robot.source
    try:
        urdf = yourdfpy.URDF.load(
            src.urdf,
            build_scene_graph=False,
            load_meshes=False,
            build_collision_scene_graph=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy raises many kinds
        raise RobotLoadError(f"yourdfpy could not read {src.urdf}: {exc}") from exc
    original = load_robot(
        src.urdf,
        frame=robot.frame,
        task=robot.task,
        locked_joints=src.locked_joints,
        package_dirs=src.package_dirs,
        gravity=src.gravity,
    )
    links = {link.name: link for link in urdf.robot.links}
    for j, name in enumerate(robot.body_names, start=1):
        now = robot.model.inertias[j].toDynamicParameters()
        before = original.model.inertias[j].toDynamicParameters()
        if np.allclose(now, before, rtol=0, atol=1e-15):
            continue
        if name not in links:
            raise RobotLoadError(f"body {name!r} has no link of that name in {src.urdf}")
        new = pin.Inertia.FromDynamicParameters(_link_parameters(links[name]) + now - before)
        body = BodyInertia.from_pin(new).check(f"link {name!r} after the change")
        origin = np.eye(4)
        origin[:3, 3] = body.com
        links[name].inertial = yourdfpy.Inertial(origin=origin, mass=body.mass, inertia=body.inertia)
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RobotLoadError(f"cannot write the URDF {path}: {exc}") from None
    text = urdf.write_xml_string()
    write_atomically(path, lambda fh: fh.write(text.encode() if isinstance(text, str) else text))
    return path


__all__ = [
    "BodyInertia",
    "Payload",
    "body_index",
    "check_physical",
    "dynamic_parameters",
    "inertials",
    "perturbed",
    "write_urdf",
]
