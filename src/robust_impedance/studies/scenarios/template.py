"""A commented scenario for your own arm (``robust-impedance init URDF_OR_NAME``).

From the URDF alone: the arm is the longest serial chain of moving joints (a gripper's, a
hand's and wheels' joints are tools and a base, not the arm; a chain ends where the tree
branches, so a mobile manipulator's torso and head are locked with the rest), its tool frame
the chain's tip (a frame whose name says tcp, tool, end effector, ..., else the last), the
task the full pose with six or more joints. The start configuration is the most dexterous of
a fixed sample inside the joint ranges (the largest smallest singular value of the task
Jacobian, the tool above the base); the box is ±20 % of the last three links' masses and a
payload at the tool of up to a tenth of the arm's mass (2 kg at most); the gains are designed
for the 1 ms loop (``design = "auto"``). Two tasks: a pose hold in free space, and a touch (a
contact task on an elastic table 2 cm below the tool: approach, press 10 N, slide 5 cm,
release). The text is the user's to edit: every section says what it is and its units.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pinocchio as pin

from robust_impedance.arm.robot import load_robot, tool_frame_on
from robust_impedance.arm.urdf_files import EXAMPLE_ROBOTS, example_robot_data_dir
from robust_impedance.errors import ConfigurationError, RobotLoadError, UnknownNameError

#: Joints that are a tool's or a base's, not the arm's (locked by the template): by name.
TOOL_JOINTS = re.compile(r"finger|gripper|hand|thumb|wheel|caster", re.IGNORECASE)

#: The template's tasks.
TASKS = ("hold", "touch")


@dataclass(frozen=True)
class ArmChain:
    """The arm a URDF holds, as the template reads it.

    Attributes:
        source: What ``[robot] source`` says (an example-robot-data name or the URDF's path).
        urdf: The URDF file.
        joints: The chain's joints, base to tip.
        frame: The tool frame at the tip.
        locked: Every other moving joint -> the value it is locked at [rad or m].
    """

    source: str
    urdf: Path
    joints: tuple[str, ...]
    frame: str
    locked: dict[str, float]


def resolve_urdf(source: str) -> tuple[str, Path]:
    """``(what [robot] source says, the URDF file)`` of a URDF path or a robot name: one of
    the library's example-robot-data arms, or any other example-robot-data URDF by its file's
    name (``kinova``: ``kinova_description/robots/kinova.urdf``, ``so100``; then the source is
    the path). A folder's name with several URDFs (``so_arm``) is refused naming them.

    Raises:
        UnknownNameError: neither a file nor a known name.
    """
    path = Path(source).expanduser()
    if path.suffix.lower() == ".urdf" or path.is_file():
        if not path.is_file():
            raise RobotLoadError(f"no URDF file at {path}")
        return str(path.resolve()), path.resolve()
    if source in EXAMPLE_ROBOTS:
        return source, example_robot_data_dir() / EXAMPLE_ROBOTS[source][0]
    files = {
        p.stem: p for sub in ("robots", "urdf") for p in example_robot_data_dir().glob(f"*_description/{sub}/*.urdf")
    }
    if source in files:
        return str(files[source]), files[source]
    within = sorted(p.stem for p in files.values() if p.parent.parent.name == f"{source}_description")
    if within:
        raise UnknownNameError("robot", source, within)  # a folder's name: its URDFs by name
    raise UnknownNameError("robot", source, [*sorted({*EXAMPLE_ROBOTS, *files}), "<path to a .urdf file>"])


def _moving(model: pin.Model) -> list[bool]:
    """Per joint: whether it is the arm's to move (a tool's or base's joint, and every joint
    below one, is not).
    """
    tool = [False] * model.njoints  # a tool's joint, or one below a tool's
    for j in range(1, model.njoints):
        tool[j] = tool[model.parents[j]] or TOOL_JOINTS.search(model.names[j]) is not None
    return [j > 0 and not tool[j] for j in range(model.njoints)]


def _chains(model: pin.Model) -> list[list[int]]:
    """Each serial chain of moving joints that ends at a leaf: from the leaf back to where the
    tree branches (a joint with two or more moving children) or to the base.
    """
    moving = _moving(model)
    children: dict[int, list[int]] = {j: [] for j in range(model.njoints)}
    for j in range(1, model.njoints):
        if moving[j]:
            children[model.parents[j]].append(j)
    chains = []
    for leaf in (j for j in range(1, model.njoints) if moving[j] and not children[j]):
        chain = [leaf]
        parent = model.parents[leaf]
        while parent != 0 and len(children[parent]) == 1:
            chain.append(parent)
            parent = model.parents[parent]
        chains.append(chain[::-1])
    return chains


def arm_chain(source: str, frame: str | None = None) -> ArmChain:
    """The arm of ``source`` (a URDF path or a robot name), its tool frame (``frame`` if
    given) and the joints locked around it (:data:`TOOL_JOINTS`, the other branches).

    Raises:
        RobotLoadError, UnknownNameError: the file or the name; a URDF without moving joints.
    """
    written, urdf = resolve_urdf(source)
    try:
        model = pin.buildModelFromUrdf(str(urdf))
    except Exception as exc:  # noqa: BLE001 (Pinocchio's parser raises bare RuntimeErrors)
        raise RobotLoadError(f"cannot read {urdf}: {exc}") from None
    chains = _chains(model)
    if not chains:
        raise RobotLoadError(f"{urdf} has no moving joint outside a gripper, hand or base")
    chain = max(chains, key=len)  # the first of the longest
    names = tuple(model.names[j] for j in chain)
    locked = {}
    for j in range(1, model.njoints):
        if j in chain:
            continue
        lo, hi = model.lowerPositionLimit[model.idx_qs[j]], model.upperPositionLimit[model.idx_qs[j]]
        value = 0.0 if not (np.isfinite(lo) and np.isfinite(hi) and hi > lo) else float(np.clip(0.0, lo, hi))
        locked[model.names[j]] = value
    tip = frame if frame is not None else tool_frame_on(model, chain[-1])
    return ArmChain(written, urdf, names, tip, locked)


def start_configuration(robot, seed: int = 0, samples: int = 400) -> np.ndarray:
    """The most dexterous of ``samples`` configurations inside the middle 70 % of every joint's
    range (within ±π: one turn for a joint without limits): the largest smallest singular value of the task
    Jacobian, among those that hold the tool 5 cm above the arm's base (the first joint's origin)
    when any does.
    """
    model = robot.model
    rng = np.random.default_rng(seed)
    lo, hi = model.lowerPositionLimit.copy(), model.upperPositionLimit.copy()
    bounded = np.isfinite(lo) & np.isfinite(hi) & (hi > lo)
    lo, hi = np.where(bounded, lo, -np.pi), np.where(bounded, hi, np.pi)
    lo, hi = np.maximum(lo, -np.pi), np.minimum(hi, np.pi)  # a continuous joint's huge "limits": one turn
    mid, half = 0.5 * (lo + hi), 0.35 * (hi - lo)
    base = None
    best: dict[bool, tuple[float, np.ndarray | None]] = {True: (-1.0, None), False: (-1.0, None)}  # above or not
    for _ in range(samples):
        q = rng.uniform(mid - half, mid + half)
        J, _, placement = robot.frame_jacobians(q, np.zeros(robot.n))
        if base is None:
            d = model.createData()
            pin.forwardKinematics(model, d, q)
            base = d.oMi[1].translation.copy()
        above = float(np.asarray(placement.translation)[2] - base[2]) >= 0.05
        sigma = float(np.linalg.svd(J, compute_uv=False).min())
        if sigma > best[above][0]:
            best[above] = (sigma, q)
    q_best = best[True][1] if best[True][1] is not None else best[False][1]  # (a planar arm's tool is never above)
    return np.asarray(q_best)


def _number(value: float, digits: int = 4) -> str:
    """A TOML float (always with a point or an exponent)."""
    text = f"{float(value):.{digits}g}" if abs(float(value)) >= 1e-12 else "0.0"
    return text if any(c in text for c in ".eninf") else text + ".0"


def _numbers(values: Sequence[float] | np.ndarray, digits: int = 4) -> str:
    return "[" + ", ".join(_number(v, digits) for v in values) + "]"


def _per_axis(axes: Sequence[str], translational: float, rotational: float) -> list[float]:
    return [translational if a in ("x", "y", "z") else rotational for a in axes]


def template(source: str, frame: str | None = None, task: str = "hold") -> tuple[str, ArmChain]:
    """The scenario text for the arm of ``source`` (a URDF path or a robot name) and what the
    template read of it: ``task`` ``"hold"`` (a pose hold in free space) or ``"touch"`` (a
    contact task on an elastic table 2 cm below the tool).

    Raises:
        ConfigurationError: an unknown task; RobotLoadError, UnknownNameError: the arm.
    """
    if task not in TASKS:
        raise ConfigurationError(f"task must be one of {', '.join(TASKS)}, got {task!r}")
    chain = arm_chain(source, frame)
    robot = load_robot(chain.source, frame=chain.frame, locked_joints=chain.locked)
    q0 = start_configuration(robot)
    axes = list(robot.task.axes)
    m = len(axes)
    tip = robot.frame_jacobians(q0, np.zeros(robot.n))[2].translation
    masses = [float(robot.model.inertias[j].mass) for j in range(1, robot.model.njoints)]
    payload = max(0.2, min(2.0, round(0.1 * sum(masses), 1)))
    bodies = list(robot.body_names[-3:])
    stem = re.sub(r"[^A-Za-z0-9_]+", "_", Path(chain.urdf).stem)
    name = f"{stem}_{task}"
    locked = "\n".join(f"{k} = {_number(v)}" for k, v in chain.locked.items())
    lines = [
        f"# {robot.n}-joint arm of {chain.urdf.name}, written by `robust-impedance init`: edit what you know.",
        f"# The arm: the longest serial chain, {chain.joints[0]} .. {chain.joints[-1]}; its tool frame {chain.frame}.",
        "# Run it with `robust-impedance check THIS.toml` (the loop-rate certificate of the designed",
        "# gains over the box) and `robust-impedance run THIS.toml` (figures, metrics, a replay).",
        f'name = "{name}"',
        f'description = "{stem}: '
        + (
            "a pose hold with an unknown payload"
            if task == "hold"
            else "touch a table: approach, press 10 N, slide 5 cm, release"
        )
        + ', designed gains"',
        f"duration = {2.0 if task == 'hold' else 5.0}      # [s]",
        f"settle_time = {1.0 if task == 'hold' else 2.6}   # [s] the metrics' settled window starts here",
        "",
        "[robot]",
        f'source = "{chain.source}"',
        f'frame = "{chain.frame}"        # the tool frame (robust-impedance init --frame NAME to choose another)',
        "task = " + ('"pose"' if m == 6 else '"position"' if axes == ["x", "y", "z"] else str(axes).replace("'", '"')),
    ]
    if locked:
        lines += ["[robot.locked_joints]   # not the arm's: a tool's, a base's, another branch's [rad or m]", locked]
    lines += [
        "",
        "[initial]               # the most dexterous of a sample inside the joint ranges [rad or m]",
        f"q = {_numbers(q0)}",
        "",
        "[uncertainty]           # what the controller does not know: ±20 % of the last links' masses, a payload",
        'parameterization = "physical"',
    ]
    for body in bodies:
        lines += [f"[uncertainty.bodies.{body}]", 'mass = "±20%"']
    lines += [
        "[[uncertainty.payloads]]",
        f'frame = "{chain.frame}"',
        f"mass = [0.0, {_number(payload)}]   # [kg]",
        "",
        "[plant]                 # the simulated arm, inside the box: a heavier last link and a payload",
        f"scale = {{ {bodies[-1]} = {{ mass = 1.1 }} }}",
        "[[plant.payload]]",
        f'frame = "{chain.frame}"',
        f"mass = {_number(0.75 * payload, 3)}   # [kg]",
        "",
    ]
    lines += _task_lines(task, axes, tip)
    return "\n".join(lines) + "\n", chain


def _task_lines(task: str, axes: list[str], tip: np.ndarray) -> list[str]:
    """The environment, impedance, task, controller and simulation sections of ``task``."""
    m = len(axes)
    lines: list[str] = []
    Mm, Bm, Km = _per_axis(axes, 2.0, 1.0), _per_axis(axes, 60.0, 30.0), _per_axis(axes, 450.0, 225.0)
    A = [-10.0] * m
    if task == "hold":
        lines += [
            "[environment]",
            'type = "free"',
            "",
            "[impedance]             # per task axis [kg, N s/m, N/m]; rotations [kg m², N m s/rad, N m/rad]",
            'form = "general"',
            f"Mm = {_numbers(Mm)}",
            f"Bm = {_numbers(Bm)}",
            f"Km = {_numbers(Km)}",
            "[impedance.motion]      # hold the start pose (a goal_offset per axis [m, rad] moves it)",
            'start = "initial"',
            f"goal_offset = {_numbers([0.0] * m)}",
            "duration = 1.0",
        ]
    else:
        if "z" not in axes:
            raise ConfigurationError(f"a touch needs the task's z axis; this arm's task is {axes}")
        k = axes.index("z")
        Bm[k], Km[k], A[k] = 300.0, 0.0, 0.0
        slide = [0.0] * m
        slide[axes.index("y")] = 0.05 if "y" in axes else 0.0
        lines += [
            "[environment]           # a one-sided elastic table 2 cm below the tool, world axes [m]",
            'type = "elastic"',
            f"point = {_numbers([tip[0], tip[1], tip[2] - 0.02], 6)}",
            "normal = [0.0, 0.0, -1.0]   # the direction the tool pushes",
            "stiffness = 2e4         # [N/m]",
            "friction = 0.1",
            "",
            "[impedance]             # hybrid: force on z (K_m = 0), the desired impedance on the rest",
            'form = "hybrid"',
            'force_axes = ["z"]',
            f"Mm = {_numbers(Mm)}",
            f"Bm = {_numbers(Bm)}",
            f"Km = {_numbers(Km)}",
            "",
            "[task]                  # approach at 10 mm/s, press 10 N, slide 5 cm along y, release, lift off",
            'axis = "z"',
            "force = -10.0           # [N], the push's sign",
            "approach_speed = 0.01   # [m/s]",
            f"slide = {_numbers(slide)}   # [m, rad]",
            "slide_duration = 1.0    # [s]",
        ]
    lines += [
        "",
        "[controller]            # VSMRC with gains designed for the 1 ms loop over the box",
        'type = "vsmrc"',
        f"A = {_numbers(A)}" + ("   # 0 on the normal: the force error is integrated" if task == "touch" else ""),
        'design = "auto"',
        'bound = "lumped"',
        "period = 0.001          # [s]",
        "",
        "[simulation]",
        "substeps = 4",
    ]
    return lines
