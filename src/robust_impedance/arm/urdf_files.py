"""Where an arm's URDF comes from and what is done to it before Pinocchio reads it: the
example-robot-data arms by name, the bundled planar two-link, and the preparation of a file
(unsupported joints, locked joints, missing limits and inertials checked and said).
"""

from __future__ import annotations

import math
from collections.abc import Collection
from importlib import resources
from importlib.metadata import PackageNotFoundError, distribution
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from robust_impedance.arm.physical import check_physical
from robust_impedance.errors import RobotLoadError, RobustImpedanceError, UnknownNameError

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


def _prepare_joint(urdf: str, joint: Any, locked: Collection[str], etree: Any) -> bool:
    """One joint of :func:`prepare_urdf`, checked and prepared in place (an inert ``<mimic>``
    dropped, a continuous joint made revolute with ±:data:`UNBOUNDED` limits); whether the text
    changed.

    Raises:
        RobotLoadError: an unsupported kind, a mimic joint not locked, a zero axis, a missing
            or malformed limit or origin.
    """
    changed = False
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
    return changed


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
        changed = _prepare_joint(urdf, joint, locked, etree) or changed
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
