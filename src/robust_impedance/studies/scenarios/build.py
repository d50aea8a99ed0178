"""From a :class:`Scenario` to the objects of a run, and running it."""

from __future__ import annotations

import importlib
import itertools
import json
import math
import os
import warnings
from collections import OrderedDict
from collections.abc import Callable, Iterator
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from robust_impedance._checks import number
from robust_impedance.analysis.design import Design, DesignConfig
from robust_impedance.arm.bounds import PayloadUncertainty, Uncertainty, certified_box
from robust_impedance.arm.inertia import Payload, perturbed
from robust_impedance.arm.robot import Robot, TaskSpace, load_robot
from robust_impedance.controllers import Controller, NominalImpedanceController, VSMRCConfig, VSMRCController
from robust_impedance.controllers.contact_task import (
    ContactTask,
    approach_speed_for,
    impact_prediction,
    landing_terms,
    surface_frame,
)
from robust_impedance.controllers.impedance import (
    CompensatorGains,
    DesiredImpedance,
    compensator_gains,
    constrained_impedance,
    hybrid_impedance,
)
from robust_impedance.controllers.limits import rate_limit, urdf_effort
from robust_impedance.controllers.references import Constant, MinimumJerk, Trajectory
from robust_impedance.errors import ConfigurationError, RobustImpedanceError, RobustImpedanceWarning
from robust_impedance.loop.certificate import Certificate, box_plants
from robust_impedance.loop.environments import (
    ElasticWall,
    Environment,
    FreeSpace,
    RigidWall,
    constrained_axes,
    contact_stiffness,
)
from robust_impedance.loop.faults import Faults
from robust_impedance.loop.mujoco_plant import MujocoContact, MujocoPlant
from robust_impedance.loop.plants import PinocchioPlant, Plant
from robust_impedance.loop.record import ScenarioInfo
from robust_impedance.loop.run_check import outside_certified
from robust_impedance.loop.simulation import Envelope, Integration, Run, RunOptions, fold_faults, run_loop
from robust_impedance.studies.accuracy import DEFAULT_TOLERANCE, Accuracy, chosen_plants, run_accuracy
from robust_impedance.studies.designed import design_and_controller
from robust_impedance.studies.scenarios.schema import DESIGNED_GAINS, PROFILE, Scenario, ScenarioError, load_scenario


@dataclass
class Built:
    """Everything a scenario run needs.

    Attributes:
        scenario: The source scenario.
        reference: The robot as loaded (relative intervals refer to it).
        nominal: The controller's model.
        plant: The simulated "true" arm.
        uncertainty: The bounds (None if the scenario states none).
        impedance, gains: Desired impedance and compensator gains.
        controller: The controller.
        environment: The environment.
        q0, v0: Initial state.
        sim: Keyword arguments for :func:`simulate` with ``plant`` (a Robot).
        run_plant: The plant a scenario run steps: the library's Pinocchio plant of ``plant``,
            or MuJoCo's (``[plant] engine``), built from ``[plant]`` and ``[simulation]``.
        options: The run's options (duration, faults, envelope) for
            :func:`~robust_impedance.loop.simulation.run_loop` with ``run_plant``.
        integrator: What the record adds to ``run_plant``'s integrator description.
        uncertified: The corners of the stated box a ``design_tolerance`` left out of the
            certified box (:func:`narrowed_for_tolerance`).
    """

    scenario: Scenario
    reference: Robot
    nominal: Robot
    plant: Robot
    uncertainty: Uncertainty | None
    impedance: DesiredImpedance
    gains: CompensatorGains | None
    controller: Controller
    environment: Environment
    q0: np.ndarray
    v0: np.ndarray
    sim: dict
    run_plant: Plant
    options: RunOptions
    integrator: dict
    uncertified: tuple[str, ...] = ()

    @property
    def integration(self) -> Integration:
        """How :func:`simulate` integrates a plant of a Robot as the scenario says (``[simulation]``)."""
        return Integration(int(self.sim["substeps"]), self.sim["disturbance"])

    def run_options(self, **changes: Any) -> RunOptions:
        """The run's options from the scenario's start state, with ``changes``."""
        return replace(self.options, q0=self.q0, v0=self.v0, **changes)


def _required(scn: Scenario, section: str, key: str, why: str) -> Any:
    value = scn.get(section, key)
    if value is None:
        raise scn.error(f"[{section}] {key}", f"is required {why}")
    return value


def _floats(scn: Scenario, section: str, key: str, size: int | None, default: Any = ...) -> np.ndarray:
    value = scn.get(section, key, default)
    if value is None:
        raise scn.error(f"[{section}] {key}", "is required")
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise scn.error(f"[{section}] {key}", f"must be numbers, got {value!r}") from None
    if size is not None:
        if arr.ndim == 0:
            arr = np.full(size, float(arr))
        if arr.shape != (size,):
            raise scn.error(f"[{section}] {key}", f"must have {size} entries, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise scn.error(f"[{section}] {key}", f"must be finite, got {value!r}")
    return arr


def _path(scn: Scenario, value: str) -> str:
    """A path given in a scenario, resolved against the scenario's folder."""
    p = Path(value).expanduser()
    return str(p if p.is_absolute() else scn.folder / p)


def scenario_robot(scn: Scenario) -> Robot:
    """The scenario's arm as loaded (``[robot]``): the reference relative intervals refer to."""
    source = scn.get("robot", "source")
    if source.endswith((".urdf", ".xml")) or "/" in source or os.sep in source:
        source = _path(scn, source)  # a file, not a robot's name
    dirs = scn.get("robot", "package_dirs")
    if dirs is not None:
        if isinstance(dirs, str) or not isinstance(dirs, list) or not all(isinstance(d, str) for d in dirs):
            raise scn.error("[robot] package_dirs", f"must be a list of folders, got {dirs!r}")
        dirs = [_path(scn, d) for d in dirs]
    try:
        return load_robot(
            source,
            frame=scn.get("robot", "frame"),
            task=scn.get("robot", "task"),
            locked_joints=scn.get("robot", "locked_joints"),
            package_dirs=dirs,
            gravity=scn.get("robot", "gravity"),
        )
    except RobustImpedanceError as exc:
        raise scn.error("[robot]", str(exc)) from exc


def _initial_state(scn: Scenario, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    ini = scn.section("initial")
    if "q" in ini:
        q0 = _floats(scn, "initial", "q", robot.n)
    elif "position" in ini:
        if robot.n != 2 or robot.name != "planar_two_link":
            raise scn.error("[initial] position", "is for the planar two-link arm; give [initial] q for other arms")
        q0 = two_link_ik(robot, _floats(scn, "initial", "position", 2), scn.get("initial", "elbow"))
    else:
        q0 = robot.neutral()
    v0 = _floats(scn, "initial", "v", robot.n)
    return q0, v0


def two_link_ik(robot: Robot, tip: np.ndarray, elbow: str = "down") -> np.ndarray:
    """Closed-form inverse kinematics of the planar two-link arm (link lengths read from the
    model): q with the tip at (x, y); ``elbow="down"`` takes q2 > 0.
    """
    if elbow not in ("down", "up"):
        raise RobustImpedanceError(f"elbow must be 'down' or 'up', got {elbow!r}")
    L1 = float(robot.model.jointPlacements[2].translation[0])
    L2 = float(robot.frame_placement(robot.frame, np.zeros(2)).translation[0]) - L1
    x, y = tip
    c2 = (x * x + y * y - L1 * L1 - L2 * L2) / (2 * L1 * L2)
    if abs(c2) > 1:
        raise RobustImpedanceError(f"tip position {tip.tolist()} is out of reach (L1={L1}, L2={L2})")
    q2 = np.arccos(c2) * (1 if elbow == "down" else -1)
    q1 = np.arctan2(y, x) - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2))
    return np.array([q1, q2])


def scenario_uncertainty(scn: Scenario, robot: Robot) -> Uncertainty | None:
    """The scenario's ``[uncertainty]`` box about ``robot`` (None when it states none)."""
    u = scn.section("uncertainty")
    if not u:
        return None
    payloads = []
    for i, p in enumerate(scn.get("uncertainty", "payloads") or []):
        try:
            payloads.append(PayloadUncertainty(p["frame"], p.get("mass", (0.0, 0.0)), p.get("com"), p.get("inertia")))
        except (KeyError, TypeError) as exc:
            raise scn.error(f"[uncertainty] payloads[{i}]", f"needs frame and mass intervals ({exc})") from None
    try:
        return Uncertainty(
            robot,
            bodies=scn.get("uncertainty", "bodies"),
            payloads=payloads,
            disturbance=scn.get("uncertainty", "disturbance"),
            nominal=scn.get("uncertainty", "nominal"),
            parameterization=scn.get("uncertainty", "parameterization"),
        )
    except RobustImpedanceError as exc:
        raise scn.error("[uncertainty]", str(exc)) from exc


def _plant(scn: Scenario, reference: Robot, unc: Uncertainty | None, q0: np.ndarray) -> Robot:
    at = scn.get("plant", "at")
    corner = scn.get("plant", "corner")
    point = scn.get("plant", "physical")
    if point is not None:
        return _plant_at_point(scn, unc, point, q0)
    if corner is not None and at != "vertex":
        raise scn.error("[plant] corner", "goes with at = 'vertex'")
    if at == "vertex":
        if unc is None:
            raise scn.error("[plant] at", "'vertex' needs an [uncertainty] section")
        try:  # a corner of the physical box (every parameter at its upper end unless named)
            base = unc.robot_at_physical(unc.corner(corner or "upper"))
        except RobustImpedanceError as exc:
            raise scn.error(
                "[plant] corner" if corner else "[plant] at", f"that corner is not a physical plant: {exc}"
            ) from None
        M = base.terms(q0, np.zeros(base.n)).M
        eig = np.linalg.eigvalsh(M)
        if not eig[0] > 1e-9 * max(1.0, eig[-1]):
            raise scn.error(
                "[plant] at",
                f"that corner's mass matrix is singular at the start (eigenvalues "
                f"{np.round(eig, 9).tolist()}): it is not a plant that can be simulated",
            )
    elif at == "reference":
        base = reference
    else:
        raise scn.error("[plant] at", f"must be 'reference' or 'vertex', got {at!r}")
    payloads = []
    for i, pl in enumerate(scn.get("plant", "payload") or []):
        try:
            payloads.append(Payload(pl["frame"], pl["mass"], pl.get("com", (0.0, 0.0, 0.0)), pl.get("inertia")))
        except (KeyError, TypeError) as exc:
            raise scn.error(f"[plant] payload[{i}]", f"needs frame and mass ({exc})") from None
    try:
        return perturbed(base, set=scn.get("plant", "set"), scale=scn.get("plant", "scale"), payload=payloads)
    except RobustImpedanceError as exc:
        raise scn.error("[plant]", str(exc)) from exc


def _plant_at_point(scn: Scenario, unc: Uncertainty | None, point: dict, q0: np.ndarray) -> Robot:
    """``[plant] physical``: the plant at a point of the physical box (every parameter named)."""
    where = "[plant] physical"
    others = [k for k in ("set", "scale", "payload", "corner") if scn.get("plant", k) is not None]
    if others or scn.get("plant", "at") != "reference":
        raise scn.error(where, f"gives the whole plant: not with {', '.join(others) or 'at'}")
    if unc is None:
        raise scn.error(where, "needs an [uncertainty] section (its box)")
    names = unc.physical_names
    missing, unknown = sorted(set(names) - set(point)), sorted(set(point) - set(names))
    if missing or unknown:
        raise scn.error(where, f"must name each of {', '.join(names)} (missing {missing}, unknown {unknown})")
    values = [point[k] for k in names]
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in values):
        raise scn.error(where, f"values must be finite numbers, got {values}")
    try:
        robot = unc.robot_at_physical(values)
    except RobustImpedanceError as exc:
        raise scn.error(where, f"not a physical plant: {exc}") from None
    eig = np.linalg.eigvalsh(robot.terms(q0, np.zeros(robot.n)).M)
    if not eig[0] > 1e-9 * max(1.0, eig[-1]):
        raise scn.error(where, f"the mass matrix is singular at the start (eigenvalues {np.round(eig, 9).tolist()})")
    return robot


def _environment(scn: Scenario, robot: Robot, q0: np.ndarray) -> Environment:
    kind = scn.get("environment", "type")
    if kind == "free":
        return FreeSpace()
    point = scn.get("environment", "point")
    if point == "initial":
        point = robot.forward(q0).translation
    else:
        point = _floats(scn, "environment", "point", 3)
    normal = _floats(scn, "environment", "normal", 3)
    try:
        if kind == "elastic":
            return ElasticWall(
                point,
                normal,
                float(scn.get("environment", "stiffness")),
                scn.get("environment", "friction"),
                scn.get("environment", "damping"),
                scn.get("environment", "velocity_scale"),
            )
        if kind == "rigid":
            return RigidWall(
                point,
                normal,
                scn.get("environment", "friction"),
                scn.get("environment", "velocity_scale"),
                scn.get("environment", "baumgarte"),
                scn.get("environment", "bilateral"),
            )
    except RobustImpedanceError as exc:
        raise scn.error("[environment]", str(exc)) from exc
    raise scn.error("[environment] type", f"must be free, elastic or rigid, got {kind!r}")


def _profile(scn: Scenario, key: str, dim: int, initial: np.ndarray) -> Trajectory:
    where = f"[impedance.{key}]"
    prof = scn.data.get("impedance", {}).get(key)
    if prof is None:
        return Constant(initial)
    if not isinstance(prof, dict):
        raise scn.error(where, f"must be a table, got {prof!r}")
    kind = prof.get("profile", PROFILE["profile"].default)

    def vec(name, default=...):
        value = prof.get(name, default)
        if value is ...:
            raise scn.error(f"{where} {name}", "is required")
        if isinstance(value, str):
            if value != "initial":
                raise scn.error(f"{where} {name}", f"must be numbers or 'initial', got {value!r}")
            return initial.copy()
        arr = np.atleast_1d(np.asarray(value, dtype=float))
        if arr.shape != (dim,):
            raise scn.error(f"{where} {name}", f"must have {dim} entries, got {arr.size}")
        return arr

    if kind == "constant":
        return Constant(vec("value", "initial"))
    if kind != "minimum_jerk":
        raise scn.error(f"{where} profile", f"must be minimum_jerk or constant, got {kind!r}")
    start = vec("start", "initial")
    if "goal_offset" in prof:
        goal = start + vec("goal_offset")
    else:
        goal = vec("goal")
    try:
        return MinimumJerk(
            start,
            goal,
            float(prof.get("duration", PROFILE["duration"].default)),
            float(prof.get("t0", PROFILE["t0"].default)),
        )
    except RobustImpedanceError as exc:
        raise scn.error(where, str(exc)) from exc


def _impedance(scn: Scenario, robot: Robot, q0: np.ndarray, env: Environment) -> DesiredImpedance:
    m = robot.m
    axes = list(robot.task.axes)
    imp = scn.section("impedance")
    form = scn.get("impedance", "form")
    Mm, Bm, Km = (_floats(scn, "impedance", k, m) for k in ("Mm", "Bm", "Km"))
    x0 = robot.terms(q0, np.zeros(robot.n)).x
    if form == "general":
        Kf = _floats(scn, "impedance", "Kf", m, 0.0)
        motion = _profile(scn, "motion", m, x0)
        force = _profile(scn, "force", m, np.zeros(m))
        try:
            return DesiredImpedance(np.diag(Mm), np.diag(Bm), np.diag(Km), np.diag(Kf), motion, force)
        except RobustImpedanceError as exc:
            raise scn.error("[impedance]", str(exc)) from exc
    names = imp.get("force_axes")
    if not isinstance(names, list) or not names or any(a not in axes for a in names):
        raise scn.error("[impedance] force_axes", f"must list task axes among {axes}, got {names!r}")
    f = np.array(sorted(axes.index(a) for a in names))
    p = np.setdiff1d(np.arange(m), f)
    if "surface" in imp:
        surface = _floats(scn, "impedance", "surface", f.size)
    elif env.surface is not None and np.all(robot.task.rows[f] < 3):
        surface = robot.task.vector_to_frame(env.surface.point)[robot.task.rows[f]]
    else:
        raise scn.error("[impedance] surface", "is required (no wall to take it from)")
    force = _profile(scn, "force", f.size, np.zeros(f.size))
    motion_p = _profile(scn, "motion", p.size, x0[p]) if p.size else None
    try:
        if form == "hybrid":
            if "stiffness" in imp:
                Ke = _floats(scn, "impedance", "stiffness", f.size)
            elif env.surface is not None and not env.surface.rigid:
                Ke = np.full(f.size, env.surface.stiffness)
            else:
                raise scn.error("[impedance] stiffness", "is required (the environment is not an elastic wall)")
            return hybrid_impedance(
                m,
                f,
                Ke,
                surface,
                force,
                motion_p,
                np.diag(Mm[f]),
                np.diag(Bm[f]),
                np.diag(Km[f]),
                np.diag(Mm[p]),
                np.diag(Bm[p]),
                np.diag(Km[p]),
            )
        if form == "constrained":
            return constrained_impedance(
                m, f, surface, force, motion_p, np.diag(Mm[f]), np.diag(Mm[p]), np.diag(Bm[p]), np.diag(Km[p]),
                Bm1=np.diag(Bm[f]),
            )  # fmt: skip
    except RobustImpedanceError as exc:
        raise scn.error("[impedance]", str(exc)) from exc
    raise scn.error("[impedance] form", f"must be hybrid, constrained or general, got {form!r}")


#: The [task] keys that are ContactTask's numbers, as they are.
_TASK_KEYS = (
    "contact_threshold", "contact_hold", "ramp_time", "settle_tolerance", "settle_hold", "slide_duration",
    "release_time", "retract_speed", "retract_height", "force_filter", "settle_limit",
)  # fmt: skip
#: A task axis more than this from the surface normal is said [deg] (its force is not the normal's).
_TILT_WARNING = 1.0


def _task(
    scn: Scenario, robot: Robot, q0: np.ndarray, env: Environment, imp: DesiredImpedance, unc: Uncertainty | None = None
) -> ContactTask | None:
    """The scenario's ``[task]`` (None without one), its approach speed from ``allowed_impact``
    on an elastic surface, and its predicted landing (docs/derivations.md D20).
    """
    if "task" not in scn.data:
        return None
    if scn.section("impedance").get("force") is not None:
        raise scn.error(
            "[impedance.force]",
            "a contact task sets F_d itself (approach, press ramp, release): remove the force profile, or the [task]",
        )
    axes = list(robot.task.axes)
    name = scn.get("task", "axis")
    if name not in axes:
        raise scn.error("[task] axis", f"must be a task axis among {axes}, got {name!r}")
    axis = axes.index(name)
    speed, allowed = scn.get("task", "approach_speed"), scn.get("task", "allowed_impact")
    if (speed is None) == (allowed is None):
        raise scn.error("[task]", "give approach_speed [m/s] or allowed_impact [N] (one of them)")
    surface = expected_surface(scn, env)
    damping = float(imp.Bm[axis, axis])
    stiffness = _elastic_stiffness(env)
    distance = scn.get("task", "approach_distance")
    side_limit = scn.get("task", "side_force_limit")
    if distance is None:  # twice the expected start gap along the normal and 1 cm (the approach starts from rest)
        distance = 2.0 * max(surface.gap(robot.forward(q0).translation), 0.0) + 0.01
    try:
        if allowed is not None:  # over the box: its heaviest plant has the largest apparent inertia
            if env.surface is None:
                raise scn.error(
                    "[task] allowed_impact", "needs the surface's stiffness: an [environment] wall or table"
                )
            speed = approach_speed_for(
                float(allowed), _heaviest(robot, unc), q0, surface.normal, damping, stiffness or math.inf,
                float(imp.Mm[axis, axis]),
            )  # fmt: skip
        slide = scn.get("task", "slide")
        keys = _TASK_KEYS
        task = ContactTask(
            axis,
            float(scn.get("task", "force")),
            float(speed),
            slide=() if slide is None else tuple(np.atleast_1d(np.asarray(slide, dtype=float)).tolist()),
            approach_distance=float(distance),
            side_force_limit=float(side_limit)
            if side_limit is not None
            else 3.0 * abs(float(scn.get("task", "force"))),
            side_axes=tuple(int(i) for i in np.flatnonzero(robot.task.translational) if int(i) != axis),
            **{k: float(scn.get("task", k)) for k in keys},  # type: ignore[arg-type]
        )
        task.check(imp)  # the scenario's impedance (a design only raises B along the normal)
    except RobustImpedanceError as exc:
        raise scn.error("[task]", str(exc)) from None
    return task


#: A contact task's settle tolerance is at least this many σ of the force reading its events see.
SETTLE_SIGMAS = 3.0


def _settle_above_noise(ctl: Controller, faults: Faults, robot: Robot) -> None:
    """Raise the controller's contact task's settle tolerance to :data:`SETTLE_SIGMAS` σ of the
    force reading its events read (the faults' noise on the task's axis through its
    ``force_filter``: a backward-Euler low-pass of gain a = T / (tc + T) leaves σ sqrt(a / (2 - a))),
    and say so: a tolerance below the noise never settles.
    """
    task = ctl.task
    if task is None:
        return
    sigma = float(faults.force_sigmas(robot.task.translational)[task.axis])
    if sigma <= 0.0:
        return
    a = ctl.period / (task.force_filter + ctl.period)
    floor = SETTLE_SIGMAS * sigma * math.sqrt(a / (2.0 - a))
    if floor > task.settle_tolerance:
        warnings.warn(
            f"[task] settle_tolerance {task.settle_tolerance:g} N is below {SETTLE_SIGMAS:g} σ of the force reading "
            f"the task's events read ({sigma:g} N of noise, force_filter {task.force_filter:g} s): raised to "
            f"{floor:.3g} N (a force_filter lowers it)",
            RobustImpedanceWarning,
            stacklevel=4,
        )
        ctl.task = replace(task, settle_tolerance=floor)


class ExpectedSurface(NamedTuple):
    """The surface a contact task expects (``[task] point`` and ``normal``, else the
    environment's): where it plans its approach, apart from where the table really is.

    Attributes:
        point: A point of the surface (3,) [m], world axes.
        normal: The unit direction the arm pushes it in (3,), world axes.
    """

    point: np.ndarray
    normal: np.ndarray

    def gap(self, position: np.ndarray) -> float:
        """The distance [m] from ``position`` (3,) to the surface along the normal (> 0 before it)."""
        return float(self.normal.dot(self.point - position))


def _elastic_stiffness(env: Environment) -> float | None:
    """An elastic surface's stiffness [N/m]; None for a rigid one or none."""
    surface = env.surface
    return None if surface is None or surface.rigid else surface.stiffness


def expected_surface(scn: Scenario, env: Environment) -> ExpectedSurface:
    """The scenario's task's expected surface (:class:`ExpectedSurface`).

    Raises:
        ScenarioError: no surface to expect (no wall and no ``[task] point`` and ``normal``),
            or a zero normal.
    """
    wall = env.surface
    given = {k: scn.get("task", k) for k in ("point", "normal")}
    if wall is None and any(v is None for v in given.values()):
        raise scn.error(
            "[task]",
            "a contact task needs a wall or a table ([environment] type elastic or rigid), or the surface it expects "
            "([task] point and normal)",
        )
    point = _floats(scn, "task", "point", 3) if given["point"] is not None else wall.point  # type: ignore[union-attr]
    normal = _floats(scn, "task", "normal", 3) if given["normal"] is not None else wall.normal  # type: ignore[union-attr]
    size = float(np.linalg.norm(normal))
    if not size > 0:
        raise scn.error("[task] normal", f"must be a non-zero direction, got {normal.tolist()}")
    return ExpectedSurface(np.asarray(point, dtype=float), normal / size)


def _task_frame(scn: Scenario, robot: Robot, env: Environment) -> Robot:
    """The scenario's arm with its contact task's frame (docs/derivations.md D24): with
    ``[task] frame = "surface"`` (the default) the task's axes turned (:func:`surface_frame`)
    so that the task axis lies along the expected surface's normal and the slide in its plane;
    ``"world"`` keeps the world's and warns when the axis is tilted from the normal (the force
    held along it is then not the normal force). The arm as it is without a ``[task]``.

    Raises:
        ScenarioError: a rotational axis, a push away from the surface (exit 2), or a frame
            the task's axes cannot take (a planar task on a surface tilted out of its plane).
    """
    if "task" not in scn.data:
        return robot
    axes = list(robot.task.axes)
    name = scn.get("task", "axis")
    if name not in axes:
        raise scn.error("[task] axis", f"must be a task axis among {axes}, got {name!r}")
    if name not in ("x", "y", "z"):
        raise scn.error(
            "[task] axis", f"must be a translational axis (x, y or z) along the surface normal, got {name!r}"
        )
    surface = expected_surface(scn, env)
    sign = math.copysign(1.0, float(scn.get("task", "force")))
    push = sign * robot.task.frame_axis(axes.index(name))
    along = float(push.dot(surface.normal))
    if along <= 0.0:
        nearest = "xyz"[int(np.argmax(np.abs(robot.task.vector_to_frame(surface.normal))))]
        fix = (
            "flip the force's sign"
            if along < -math.sin(math.radians(45.0))
            else f"name the task axis nearest the normal ({nearest}) and give the force the sign that pushes along it"
        )
        raise scn.error(
            "[task] force",
            f"F_d = {float(scn.get('task', 'force')):g} N along {name} pushes away from the surface (its normal, the "
            f"direction the arm pushes in, is {np.round(surface.normal, 4).tolist()}, "
            f"{math.degrees(math.acos(max(-1.0, min(1.0, along)))):.1f} deg from the push): {fix}",
        )
    tilt = math.degrees(math.acos(min(along, 1.0)))
    if scn.get("task", "frame") == "world":
        if tilt > _TILT_WARNING:
            warnings.warn(
                f"[task]: the task axis {name} is {tilt:.1f} deg from the surface normal: the force held along {name} "
                "is not the normal force, and the slide is not in the surface's plane (frame = 'surface' turns the "
                "task's axes onto the surface)",
                RobustImpedanceWarning,
                stacklevel=4,
            )
        return robot
    frame = surface_frame(push, surface.normal)
    if np.array_equal(frame, np.eye(3)):
        return robot
    try:
        return robot.with_task(task=TaskSpace(robot.task.axes, frame=frame))
    except RobustImpedanceError as exc:
        raise scn.error("[task] normal", f"the surface {tilt:.1f} deg from the task axis {name}: {exc}") from None


def _heaviest(robot: Robot, unc: Uncertainty | None) -> Robot:
    """The box's heaviest plant (every parameter at its upper end: the largest apparent inertia
    along any direction, the payload's included), or ``robot`` without a box (or where that
    corner is no plant).
    """
    if unc is None:
        return robot
    try:
        return unc.robot_at(unc.hi)
    except RobustImpedanceError:
        return robot


def _designed_speed(
    scn: Scenario, ctl: Controller, robot: Robot, q0: np.ndarray, env: Environment, unc: Uncertainty | None
) -> float | None:
    """The approach speed ``allowed_impact`` gives with the impedance the controller holds (a
    design may have raised B and M_m along the normal) and the box's heaviest plant, when it
    is slower than the task's (the speed was first taken from the scenario's B); else None.
    """
    task = ctl.task
    k = _elastic_stiffness(env)
    if task is None or "task" not in scn.data or k is None:
        return None
    allowed = scn.get("task", "allowed_impact")
    if allowed is None:
        return None
    heavy = _heaviest(robot, unc)
    i = task.axis
    normal = expected_surface(scn, env).normal
    damping, rendered = float(ctl.impedance.Bm[i, i]), float(ctl.impedance.Mm[i, i])
    speed = approach_speed_for(float(allowed), heavy, q0, normal, damping, k, rendered)
    return speed if speed < task.approach_speed * (1.0 - 1e-9) else None


def _predicted(
    scn: Scenario,
    ctl: Controller,
    robot: Robot,
    q0: np.ndarray,
    env: Environment,
    unc: Uncertainty | None,
    allowed: Any = None,
) -> None:
    """The controller's task with its landing predicted, with the impedance the controller
    holds (a design may have raised B along the normal) and the box's heaviest plant (every
    parameter at its upper end: the largest apparent inertia along the normal, the payload's
    included), so that the prediction holds over the box. Says when the approach force B v_a
    the design leaves exceeds the press force, or the predicted impact the allowed one.
    """
    task = ctl.task
    if task is None:
        return
    normal = expected_surface(scn, env).normal
    heavy = _heaviest(robot, unc)
    damping = float(ctl.impedance.Bm[task.axis, task.axis])
    stiffness = _elastic_stiffness(env)
    rendered = float(ctl.impedance.Mm[task.axis, task.axis])
    predicted = impact_prediction(heavy, q0, normal, task.approach_speed, damping, stiffness, rendered)
    ctl.task = replace(task, predicted=predicted)
    approach = damping * task.approach_speed
    if approach > abs(task.force):
        warnings.warn(
            f"[task]: the approach force B v_a = {damping:g} x {task.approach_speed:g} = {approach:.3g} N (B along the "
            f"normal as designed) exceeds the press force |F_d| = {abs(task.force):g} N: the tool lands harder than it "
            f"presses; approach at most {abs(task.force) / damping:.3g} m/s (the design raised B with M_m where the "
            "contact is too fast for the period: a softer surface or a shorter period keeps it low)",
            RobustImpedanceWarning,
            stacklevel=4,
        )
    peak = predicted.peak if predicted.peak == predicted.peak else max(approach, abs(task.force))
    past = _landing_past_effort(heavy, q0, normal, task, peak)
    if past:
        warnings.warn(f"[task]: {past}", RobustImpedanceWarning, stacklevel=4)
    if allowed is not None and predicted.peak == predicted.peak and predicted.peak > float(allowed) * (1 + 1e-9):
        warnings.warn(
            f"[task]: with B = {damping:g} N s/m along the normal as designed and the box's heaviest plant "
            f"(Λ_n = {predicted.apparent_inertia:.3g} kg), the predicted impact at {task.approach_speed:.3g} m/s is "
            f"{predicted.peak:.3g} N, past allowed_impact = {float(allowed):g} N",
            RobustImpedanceWarning,
            stacklevel=4,
        )


def _landing_past_effort(heavy: Robot, q0: np.ndarray, normal: np.ndarray, task: ContactTask, peak: float) -> str:
    """What the landing asks of a joint past its URDF effort limit, in words ("" when none):
    the peak force ``peak`` [N] on the surface with the weight of the box's heaviest plant at
    the start. Where the arm saturates the loop does not render the impedance it was certified
    for.
    """
    effort = urdf_effort(heavy)
    if not np.isfinite(effort).any():
        return ""
    weight, per_newton = landing_terms(heavy, q0, normal)
    need = np.abs(weight + per_newton * peak)
    over = np.flatnonzero(need > effort)
    if not over.size:
        return ""
    j = int(over[np.argmax(need[over] / effort[over])])
    room = (effort[j] - abs(weight[j])) / max(abs(per_newton[j]), 1e-12)  # the force the joint has left [N]
    speed = task.approach_speed * room / peak if room > 0 else 0.0  # the peak scales with the speed
    return (
        f"the landing's {peak:.3g} N at approach_speed = {task.approach_speed:g} m/s needs {need[j]:.3g} N m at "
        f"joint {heavy.joint_names[j]} (the box's heaviest plant's weight included), past its URDF effort limit "
        f"{effort[j]:.3g} N m: the arm may saturate while it lands, and there the loop does not render the "
        "certified impedance; " + (f"approach at most about {speed:.2g} m/s" if speed > 0 else "it cannot press here")
    )


def force_path_stiffness(scn: Scenario, env: Environment | None) -> float | None:
    """The contact stiffness the force path sees [N/m]: MuJoCo's contact's when the scenario
    uses it (a spring of its own stiffness, docs/derivations.md D18), else the environment's
    (an elastic wall's k_e, inf for a rigid one, None in free space).
    """
    if scn.get("plant", "contact") == "mujoco" and env is not None:
        try:
            return MujocoContact(**(scn.get("plant", "mujoco_contact") or {})).targets(env, 1.0)[0]
        except TypeError as exc:
            raise scn.error("[plant] mujoco_contact", str(exc)) from None
    return contact_stiffness(env)


def _given_or(value: Any, default: int) -> int:
    return default if value is None else int(value)


def reading_ages(scn: Scenario) -> tuple[int, int]:
    """How old the scenario's readings are [ticks], from its ``[faults]``: the force reading's,
    1 (on a constraint the sensor reads the force under the previous torque, D11) plus its
    delay (``force_delay``, else ``sensing_delay``); the joint readings', ``sensing_delay``.
    What the design allows for by default, and what the check checks.
    """
    sensing, late = int(scn.get("faults", "sensing_delay")), scn.get("faults", "force_delay")
    return 1 + (sensing if late is None else int(late)), sensing


def _designed_controller(scn, kind, nominal, imp, unc, A, F1, F2, common, env, q0, v0):
    """``design = "auto"``: gains for the loop rate (:func:`~robust_impedance.studies.designed.designed_controller`),
    sized on the scenario's own run on the controller's model.
    """
    common = dict(common)
    period, uncertainty = common.pop("period"), common.pop("uncertainty")
    common.setdefault("certify", scn.get("controller", "certify"))
    common["stiffness"] = force_path_stiffness(scn, env)
    ages = common["reading_ages"]  # the scenario's (reading_ages); the design allows for them unless told otherwise
    key = design_key(scn, kind)
    if common.get("task") is not None:  # a slower approach (allowed_impact with the designed B) is another design
        key += f"|approach_speed={common['task'].approach_speed!r}"
    try:
        config = DesignConfig(
            A,
            F1,
            F2,
            period=period,
            delay=_given_or(scn.get("controller", "design_delay"), ages[0]),
            state_delay=_given_or(scn.get("controller", "design_state_delay"), ages[1]),
            stiffness=common.pop("stiffness"),
            certify=common.pop("certify"),
            velocity_noise=float(scn.get("controller", "design_velocity_noise")),
            force_noise=float(scn.get("controller", "design_force_noise")),
            q0=q0,
            v0=v0,
            duration=float(scn.get("", "duration")),
            substeps=int(scn.get("simulation", "substeps")),
            gain_margin=float(scn.get("controller", "design_gain_margin")) or None,
            no_robust=uncertainty is None and kind == "vsmrc_no_robust",
            rate_fit=_rate_fit(scn, nominal, common.get("torque_rate_limit")),
            controller=common,
        )
        ctl, made = design_and_controller(nominal, imp, config, unc, env, known=_DESIGNS.get(key))
    except ConfigurationError as exc:  # a contact task's landing may be the cause: say so
        cause = _landing_cause(scn, common.get("task"), nominal, imp, unc, env, q0)
        raise ConfigurationError(str(exc) + cause) from exc
    _DESIGNS[key] = made
    _DESIGNS.move_to_end(key)
    while len(_DESIGNS) > DESIGN_CACHE_SIZE:
        _DESIGNS.popitem(last=False)
    return ctl, ctl.gains


def _landing_cause(
    scn: Scenario, task: ContactTask | None, robot: Robot, imp: DesiredImpedance, unc: Uncertainty | None,
    env: Environment, q0: np.ndarray,
) -> str:  # fmt: skip
    """What a refused design of a contact task says of its landing: the predicted impact
    with the scenario's impedance and the box's heaviest plant when it is past the allowed
    one (``allowed_impact``, default 3 |F_d|): the approach is too fast for the loop; "" else.
    """
    if task is None or env.surface is None:
        return ""
    i = task.axis
    damping, rendered = float(imp.Bm[i, i]), float(imp.Mm[i, i])
    normal = expected_surface(scn, env).normal
    heavy = _heaviest(robot, unc)
    p = impact_prediction(heavy, q0, normal, task.approach_speed, damping, _elastic_stiffness(env), rendered)
    allowed = scn.get("task", "allowed_impact")
    allowed = float(allowed) if allowed is not None else 3.0 * abs(task.force)
    if p.peak == p.peak:
        if p.peak <= allowed:
            return ""
        what = f"a predicted impact of {p.peak:.3g} N (allowed {allowed:g} N)"
    else:
        what = f"an impulse of {p.impulse:.3g} N s on the rigid surface (Λ_n = {p.apparent_inertia:.3g} kg)"
        if p.impulse <= allowed * 0.01:  # what the allowed force gives over the 10 ms of a landing
            return ""
    past = _landing_past_effort(heavy, q0, normal, task, p.peak) if p.peak == p.peak else ""
    return (
        f". The task lands at approach_speed = {task.approach_speed:g} m/s, {what} before the design raises "
        "the damping: a landing that fast is past what the loop holds; approach slower (or give allowed_impact)"
        + (f"; and {past}" if past else "")
    )


def _rate_fit(scn: Scenario, nominal: Robot, rate: Any) -> tuple[np.ndarray, float, np.ndarray, float] | None:
    """``design_rate_sigmas``' fit of the gains to the torque-rate limit: (the limit (n,)
    [N m/s], the [faults]' velocity noise [rad/s] and force noise per task axis (m,), the σ
    count); None without the key, a rate limit or noise.
    """
    sigmas = scn.get("controller", "design_rate_sigmas")
    limit = rate_limit(nominal, rate)
    faults = _faults(scn)
    if sigmas is None or limit is None or faults is None:
        return None
    sigma_F = faults.force_sigmas(nominal.task.translational)
    if not (faults.velocity_noise > 0 or np.any(sigma_F > 0)):
        return None
    return limit, float(faults.velocity_noise), sigma_F, float(sigmas)


#: How many designs (``design = "auto"``) a process keeps (:func:`design_key`).
DESIGN_CACHE_SIZE = 32
_DESIGNS: OrderedDict[str, Design] = OrderedDict()


def design_key(scn: Scenario, kind: str) -> str:
    """What a ``design = "auto"`` depends on, as a key: the scenario without its plant (but for
    the MuJoCo contact the force path is designed for), its envelope, its simulation options
    and its faults (but for the readings' ages). A build of the same scenario on another plant
    (compare's exact plant, a sweep's samples, the check) then reuses the design and its
    sizing run: the same inputs give the same gains, so the figures are unchanged.
    :func:`clear_design_cache` forgets them.
    """
    data = scn.data
    skip = ("name", "description", "plant", "envelope", "sweep", "faults", "simulation")
    kept: dict[str, Any] = {k: v for k, v in data.items() if k not in skip}
    plant, faults = data.get("plant") or {}, data.get("faults") or {}
    kept["plant"] = {k: plant[k] for k in ("engine", "contact", "mujoco_contact") if k in plant}
    rate_fit = "design_rate_sigmas" in (data.get("controller") or {})  # the design then reads the noise
    noise = ("force_noise", "moment_noise", "velocity_noise") if rate_fit else ()
    kept["faults"] = {k: faults[k] for k in ("sensing_delay", "force_delay", *noise) if k in faults}
    return json.dumps([kind, str(scn.origin), kept], sort_keys=True, default=repr)


def clear_design_cache() -> None:
    """Forget the designs this process has made (:func:`design_key`)."""
    _DESIGNS.clear()


def _controller(
    scn: Scenario,
    kind: str,
    nominal: Robot,
    imp: DesiredImpedance,
    unc: Uncertainty | None,
    env: Environment | None = None,
    q0: np.ndarray | None = None,
    v0: np.ndarray | None = None,
    task: ContactTask | None = None,
) -> tuple[Controller, CompensatorGains | None]:
    m = nominal.m
    period = float(scn.get("controller", "period"))
    try:
        if kind not in CONTROLLERS:
            return _custom_controller(scn, kind, nominal, imp, unc, period), None
        if kind == "nominal":
            ctl: Controller = NominalImpedanceController(
                nominal,
                imp,
                min_singular_value=scn.get("controller", "min_singular_value"),
                period=period,
                torque_limit=scn.get("controller", "torque_limit"),
                torque_rate_limit=scn.get("controller", "torque_rate_limit"),
                task=task,
            )
            return ctl, None
        A, F1, F2 = (np.diag(_floats(scn, "controller", k, m)) for k in ("A", "F1", "F2"))
        if task is not None and A[task.axis, task.axis] != 0.0:  # integral action on the normal (D20)
            warnings.warn(
                f"[controller] A on the contact task's normal axis is {A[task.axis, task.axis]:g}: set to 0, so the "
                "compensator integrates the normal force error (no steady error: docs/derivations.md D20)",
                RobustImpedanceWarning,
                stacklevel=4,
            )
            A[task.axis, task.axis] = 0.0
        common = dict(
            uncertainty=None if kind == "vsmrc_no_robust" else unc,
            bound=scn.get("controller", "bound"),
            period=period,
            z0=scn.get("controller", "z0"),
            posture_gain=scn.get("controller", "posture_gain"),
            min_singular_value=scn.get("controller", "min_singular_value"),
            torque_limit=scn.get("controller", "torque_limit"),
            torque_rate_limit=scn.get("controller", "torque_rate_limit"),
            anti_windup=scn.get("controller", "anti_windup"),
            reading_ages=reading_ages(scn),  # what the check at the start assumes
            task=task,
        )
        if scn.get("controller", "certify") is not None and unc is not None and kind != "vsmrc_no_robust":
            common["certify"] = scn.get("controller", "certify")
        if scn.get("controller", "design") == "auto":
            given = [k for k in DESIGNED_GAINS if k in scn.section("controller")]
            if given:
                picks = ", ".join(DESIGNED_GAINS)
                raise scn.error("[controller] design", f"'auto' picks {picks}; do not give {given} too")
            ctl, gains = _designed_controller(scn, kind, nominal, imp, unc, A, F1, F2, common, env, q0, v0)
            return ctl, gains
        gains = compensator_gains(imp, A, F1, F2)
        uncertainty = common.pop("uncertainty")
        config = VSMRCConfig(
            gains,
            D=np.diag(_floats(scn, "controller", "D", m)),
            eps=0.0 if kind == "vsmrc_no_robust" else float(_required(scn, "controller", "eps", "for vsmrc")),
            boundary_layer=_floats(scn, "controller", "boundary_layer", m),
            null_damping=scn.get("controller", "null_damping"),
            null_boundary_layer=scn.get("controller", "null_boundary_layer"),
            constrained_axes=constrained_axes(env, imp.force_axes),  # (the design finds them itself)
            **common,
        )
        return VSMRCController(nominal, imp, config, uncertainty), gains
    except ScenarioError:
        raise
    except RobustImpedanceError as exc:
        raise scn.error("[controller]", str(exc)) from exc


def controller_factory(spec: str) -> Callable[..., Controller]:
    """The factory named ``"package.module:name"`` (a scenario's custom ``[controller] type``).

    Raises:
        ConfigurationError: not of that form, or the module or the name cannot be imported.
    """
    module, sep, name = spec.partition(":")
    if not sep or not module or not name:
        raise ConfigurationError(
            f"controller type must be one of {', '.join(CONTROLLERS)} or 'package.module:factory', got {spec!r}"
        )
    try:
        factory = getattr(importlib.import_module(module), name)
    except ImportError as exc:
        raise ConfigurationError(f"controller factory {spec!r}: cannot import {module!r}: {exc}") from None
    except AttributeError:
        raise ConfigurationError(f"controller factory {spec!r}: {module!r} has no {name!r}") from None
    if not callable(factory):
        raise ConfigurationError(f"controller factory {spec!r} is not callable")
    return factory


def _custom_controller(
    scn: Scenario, kind: str, nominal: Robot, imp: DesiredImpedance, unc: Uncertainty | None, period: float
) -> Controller:
    """``factory(robot, impedance, period=..., uncertainty=..., **[controller.options])``."""
    try:
        factory = controller_factory(kind)
    except ConfigurationError as exc:
        raise scn.error("[controller] type", str(exc)) from None
    options = scn.get("controller", "options") or {}
    ctl = factory(nominal, imp, period=period, uncertainty=unc, **options)
    if not isinstance(ctl, Controller):
        raise scn.error("[controller] type", f"{kind!r} returned a {type(ctl).__name__}, not a Controller")
    return ctl


def _disturbance(scn: Scenario, n: int):
    d = scn.get("simulation", "disturbance")
    if d is None:
        return None
    if not isinstance(d, dict):
        raise scn.error("[simulation] disturbance", "must be a table {amplitude, frequency, offset}")
    try:
        amp = np.broadcast_to(np.asarray(d.get("amplitude", 0.0), float), (n,)).copy()
        off = np.broadcast_to(np.asarray(d.get("offset", 0.0), float), (n,)).copy()
    except (TypeError, ValueError):
        raise scn.error(
            "[simulation] disturbance", f"amplitude and offset must be one number or {n} (one per joint) [N m]"
        ) from None
    w = 2 * np.pi * float(d.get("frequency", 1.0))
    return lambda t: off + amp * np.sin(w * t)


def _faults(scn: Scenario) -> Faults | None:
    """The ``[faults]`` section (None when absent); ``[simulation] sensor_noise``,
    ``sensor_bias`` and ``seed`` are its legacy aliases (folded in by :func:`simulate`).
    """
    section = scn.section("faults")
    if not section:
        return None
    try:
        return Faults.from_mapping(section)
    except ConfigurationError as exc:
        raise scn.error("[faults]", str(exc)) from None


def _envelope(scn: Scenario) -> Envelope | None:
    """The ``[envelope]`` section (None when absent: the defaults)."""
    section = scn.section("envelope")
    if not section:
        return None
    try:
        return Envelope(**section)
    except ConfigurationError as exc:
        raise scn.error("[envelope]", str(exc)) from None


def build(scenario, controller: str | None = None, plant: str = "true") -> Built:
    """Build the run's objects.

    Args:
        scenario: A :class:`Scenario`, a shipped name or a path.
        controller: ``"vsmrc"``, ``"vsmrc_no_robust"`` (the same with T_d = ε = 0), ``"nominal"``
            or ``"package.module:factory"`` (default: the scenario's ``[controller] type``).
        plant: ``"true"`` (the scenario's plant) or ``"exact"`` (the controller's own model).
    """
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    scn, left_out = narrowed_for_tolerance(scn, controller)
    if left_out:
        box = ", ".join(f"{k} in [{a:.4g}, {b:.4g}]" for k, (a, b) in scn.section("controller")["certify"].items())
        warnings.warn(
            f"design_tolerance: the design certifies {box}, which meets it; left uncertified: {', '.join(left_out)}",
            RobustImpedanceWarning,
            stacklevel=2,
        )
    reference = scenario_robot(scn)
    q0, v0 = _initial_state(scn, reference)
    env = _environment(scn, reference, q0)
    reference = _task_frame(scn, reference, env)  # a contact task's axes on its surface (D24)
    unc = scenario_uncertainty(scn, reference)
    nominal = unc.nominal_robot() if unc is not None else reference
    if plant == "true":
        true_plant = _plant(scn, reference, unc, q0)
    elif plant == "exact":
        true_plant = nominal
    else:
        raise scn.error("plant", f"must be 'true' or 'exact', got {plant!r}")
    imp = _impedance(scn, reference, q0, env)
    task = _task(scn, reference, q0, env, imp, unc)
    kind = controller or scn.get("controller", "type")
    ctl, gains = _controller(scn, kind, nominal, imp, unc, env, q0, v0, task)
    slower = _designed_speed(scn, ctl, reference, q0, env, unc)
    if task is not None and slower is not None:  # the design raised B (or M_m): approach slower, designed again
        task = replace(task, approach_speed=slower)
        try:
            task.check(ctl.impedance)
        except RobustImpedanceError as exc:
            raise scn.error("[task] allowed_impact", str(exc)) from None
        ctl, gains = _controller(scn, kind, nominal, imp, unc, env, q0, v0, task)
    _predicted(scn, ctl, reference, q0, env, unc, scn.get("task", "allowed_impact") if "task" in scn.data else None)
    sim = dict(
        substeps=scn.get("simulation", "substeps"),
        sensor_noise=float(scn.get("simulation", "sensor_noise")),
        sensor_bias=scn.get("simulation", "sensor_bias"),
        seed=scn.get("simulation", "seed"),
        disturbance=_disturbance(scn, reference.n),
        duration=float(scn.get("", "duration")),
    )
    for key, value in (("faults", _faults(scn)), ("envelope", _envelope(scn))):
        if value is not None:  # only what the scenario states
            sim[key] = value
    run_plant, integrator = _run_plant(scn, true_plant, env, ctl.period, int(sim["substeps"]), sim["disturbance"])
    try:
        faults = fold_faults(sim.get("faults"), sim["sensor_noise"], sim["sensor_bias"], sim["seed"], reference.m)
    except ConfigurationError as exc:
        raise scn.error("[simulation]", str(exc)) from None
    options = RunOptions(duration=sim["duration"], faults=faults, envelope=sim.get("envelope") or Envelope())
    _settle_above_noise(ctl, faults, reference)
    outside = outside_certified(ctl, true_plant)
    if outside:
        warnings.warn(f"the plant is outside the certified box: {outside}", RobustImpedanceWarning, stacklevel=2)
    return Built(
        scn, reference, nominal, true_plant, unc, imp, gains, ctl, env, q0, v0, sim, run_plant, options, integrator,
        tuple(left_out),
    )  # fmt: skip


def _run_plant(
    scn: Scenario, arm: Robot, env: Environment, period: float, substeps: int, disturbance: Any
) -> tuple[Plant, dict]:
    """The plant a run steps (``[plant] engine``, ``contact``) and what its record's integrator
    description adds.
    """
    engine, contact = scn.get("plant", "engine"), scn.get("plant", "contact")
    if contact != "analytic" and engine != "mujoco":
        raise scn.error("[plant] contact", "MuJoCo's contact goes with engine = 'mujoco'")
    if engine != "mujoco":
        return PinocchioPlant(arm, env, max_step=period / substeps, disturbance=disturbance), {"substeps": substeps}
    try:
        options = scn.get("plant", "mujoco_contact") or {}
        return MujocoPlant(
            arm,
            env,
            max_step=period / substeps,
            disturbance=disturbance,
            contact=MujocoContact(**options) if contact == "mujoco" else None,
        ), {}
    except TypeError as exc:
        raise scn.error("[plant] mujoco_contact", str(exc)) from None
    except RobustImpedanceError as exc:
        raise scn.error("[plant] engine", str(exc)) from None


# ---------------------------------------------------------------------- the accuracy a design buys
def tolerance_of(scn: Scenario) -> tuple[float, float]:
    """The scenario's ``[controller] design_tolerance`` ([force N, motion m]), else the default."""
    given = scn.get("controller", "design_tolerance")
    if given is None:
        return DEFAULT_TOLERANCE
    f, m = (float(x) for x in given)
    return f, m


def predict_accuracy(built: Built, certificate: Certificate | None = None, count: int = 4) -> Accuracy:
    """The settled force error and the peak motion error of the scenario's controller over its
    certified box (docs/derivations.md D19): runs of the scenario (with its faults: delays,
    noise, bias, as the real loop would read) on the box's
    vertices (:func:`~robust_impedance.studies.accuracy.chosen_plants` picks ``count``), against
    ``design_tolerance``.
    """
    b = built
    ctl = b.controller
    spec = ctl.loop_spec()
    box = spec.certify_box if spec is not None else None
    plants, _ = box_plants(b.uncertainty, box)
    chosen = chosen_plants(plants or [("the model", b.nominal, True)], certificate, count)
    force = list(b.impedance.force_axes or ())
    trans = b.reference.task.translational
    motion = [i for i in range(b.reference.m) if trans[i] and i not in force]
    settle = settle_for(b.scenario.get("", "settle_time"), b.options.duration)
    opts = RunOptions(duration=b.options.duration, settle_time=settle, faults=b.options.faults)
    subs = int(b.sim["substeps"])
    rows = [run_accuracy(ctl, lab, rob, b.environment, b.q0, b.v0, opts, subs, force, motion) for lab, rob, _ in chosen]
    return Accuracy(tuple(rows), tolerance_of(b.scenario), _conditions(b))


def _conditions(b: Built) -> str:
    """The readings of the scenario's runs, as the accuracy report says them: their real ages
    and the faults' noise (σ) and bias.
    """
    force_age, joint_age = reading_ages(b.scenario)
    f = b.options.faults
    parts = [f"force reading {force_age} tick(s) old", f"joint readings {joint_age} tick(s) old"]
    noise = np.atleast_1d(np.asarray(f.force_noise, dtype=float))
    if np.any(noise > 0):
        parts.append(f"force noise σ {float(noise.max()):g} N")
    if f.velocity_noise > 0:
        parts.append(f"velocity noise σ {f.velocity_noise:g} rad/s")
    if f.position_noise > 0:
        parts.append(f"position noise σ {f.position_noise:g} rad")
    if f.force_bias is not None and np.any(np.asarray(f.force_bias) != 0):
        parts.append(f"force bias {np.abs(np.asarray(f.force_bias, dtype=float)).max():g} N")
    return ", ".join(parts)


def _raised_box(unc: Uncertainty, fraction: float) -> dict[str, list[float]]:
    """The box with each lower end raised ``fraction`` of the way to the nominal point (the
    light corner is what costs the gains): a ``certify`` table.
    """
    (lo, hi), _ = certified_box(unc, None)  # type: ignore[misc]
    c = unc.center
    free = np.flatnonzero(hi > lo)
    return {unc.names[i]: [float(lo[i] + fraction * max(c[i] - lo[i], 0.0)), float(hi[i])] for i in free}


def _left_out(unc: Uncertainty, certify: dict[str, list[float]]) -> list[str]:
    """The corners of the stated box outside the ``certify`` sub-box, as labels."""
    names = list(unc.names)
    lo, hi = unc.lo, unc.hi
    free = [i for i in range(len(names)) if hi[i] > lo[i]]
    out = []
    for bits in itertools.product((0, 1), repeat=len(free)):
        point = {names[i]: (hi[i] if b else lo[i]) for i, b in zip(free, bits, strict=True)}
        if any(not (certify.get(k, [-math.inf, math.inf])[0] - 1e-12 <= v) for k, v in point.items()):
            out.append("{" + ", ".join(f"{k}={v:.4g}" for k, v in point.items()) + "}")
    return out


def narrowed_for_tolerance(scn: Scenario, kind: str | None = None, steps: int = 5) -> tuple[Scenario, list[str]]:
    """With ``design = "auto"``, a ``design_tolerance`` and no ``certify``: the scenario whose
    ``certify`` is the largest sub-box (the lower ends raised toward the nominal point, by
    bisection) whose design meets the tolerance, and the corners of the stated box it leaves
    out (docs/derivations.md D19). The scenario itself when it already meets it.
    """
    ctl = scn.section("controller")
    if ctl.get("design") != "auto" or ctl.get("design_tolerance") is None or ctl.get("certify") is not None:
        return scn, []
    unc = scenario_uncertainty(scn, scenario_robot(scn))
    if unc is None:
        return scn, []

    def variant(fraction: float) -> Scenario:
        data = {**scn.data, "controller": {**ctl, "certify": _raised_box(unc, fraction)}}
        return Scenario(data, scn.origin)

    def meets(s: Scenario) -> bool:
        try:
            return predict_accuracy(build(s, kind, plant="exact")).meets
        except ScenarioError:
            return False

    if meets(variant(0.0)):  # the whole stated box meets it
        return scn, []
    lo, hi = 0.0, 1.0
    if not meets(variant(hi)):
        warnings.warn(
            "design_tolerance: even the box's upper half (every lower end raised to the nominal point) does not "
            "meet it; the design certifies the whole box",
            RobustImpedanceWarning,
            stacklevel=3,
        )
        return scn, []
    for _ in range(steps):
        mid = 0.5 * (lo + hi)
        lo, hi = (lo, mid) if meets(variant(mid)) else (mid, hi)
    chosen = variant(hi)
    return chosen, _left_out(unc, chosen.section("controller")["certify"])


def trade(built: Built) -> list[tuple[str, Accuracy | str]]:
    """What another choice would give when the prediction is past the tolerance: a narrower
    ``certify`` (the lower ends raised halfway to the nominal point), half the period, and a
    lighter nominal point (a quarter of the way up from the box's lower end): each as
    (label, its predicted accuracy, or why it could not be designed).
    """
    scn = built.scenario
    unc = built.uncertainty
    ctl = scn.section("controller")
    if unc is None or ctl.get("design") != "auto":
        return []
    options: list[tuple[str, dict]] = []
    narrow = _raised_box(unc, 0.5)
    options.append(("certify " + ", ".join(f"{k} in [{a:.3g}, {b:.3g}]" for k, (a, b) in narrow.items()),
                    {**scn.data, "controller": {**ctl, "certify": narrow}}))  # fmt: skip
    period = float(scn.get("controller", "period"))
    options.append((f"period {0.5 * period * 1e3:g} ms", {**scn.data, "controller": {**ctl, "period": 0.5 * period}}))
    names = unc.physical_names
    if names:
        plo, phi = unc.physical_lo, unc.physical_hi
        point = {k: float(a + 0.25 * (b - a)) for k, a, b in zip(names, plo, phi, strict=True)}
        unc_sec = {**scn.section("uncertainty"), "nominal": point}
        options.append(("nominal " + ", ".join(f"{k}={v:.3g}" for k, v in point.items()),
                        {**scn.data, "uncertainty": unc_sec}))  # fmt: skip
    out: list[tuple[str, Accuracy | str]] = []
    for label, data in options:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore", RobustImpedanceWarning)
                out.append((label, predict_accuracy(build(Scenario(data, scn.origin), plant="exact"))))
        except RobustImpedanceError as exc:
            out.append((label, str(exc)))
    return out


def settle_for(settle_time: float | None, duration: float) -> float | None:
    """The metrics' settling time [s] for a run of ``duration`` [s]: the scenario's, or half the
    run when a shortened run would end before it (its "settled" window would be empty).
    """
    if settle_time is not None and settle_time >= duration:
        return 0.5 * float(duration)
    return settle_time


def run_scenario(
    scenario,
    controller: str | None = None,
    plant: str = "true",
    duration: float | None = None,
    progress: bool | None = None,
    callback=None,
    journal: str | os.PathLike | None = None,
) -> Run:
    """Build and simulate a scenario (a name, a path, a :class:`Scenario`, or a :class:`Built`
    one: then ``controller`` and ``plant`` are its own); the Run's metadata holds the scenario
    and the choices.

    Raises:
        SimulationDiverged: with the partial run in ``exc.run``.
    """
    b = scenario if isinstance(scenario, Built) else build(scenario, controller, plant)
    if isinstance(scenario, Built) and (controller is not None or plant != "true"):
        raise ConfigurationError("a built scenario runs its own controller and plant: build it with them")
    kind = b.scenario.get("controller", "type") if controller is None else controller
    info = ScenarioInfo(b.scenario.name, b.scenario.origin, b.scenario.data, kind, plant)
    length = b.options.duration if duration is None else number(duration, "duration", "s", positive=True)
    settle = settle_for(b.scenario.get("", "settle_time"), length)
    options = replace(
        b.options, duration=length, progress=progress, callback=callback, scenario=info, settle_time=settle,
        journal=journal,
    )  # fmt: skip
    with warnings.catch_warnings():
        if not isinstance(scenario, Built):  # build has said it
            warnings.filterwarnings("ignore", "the plant is outside the certified box", RobustImpedanceWarning)
        return run_loop(b.run_plant, b.controller, b.q0, b.v0, options, b.integrator)


#: The shipped controller types: the paper's VSMRC, the same without its robust term
#: (T_d = ε = 0: D s alone), and the nominal model-based impedance controller.
CONTROLLERS = ("vsmrc", "vsmrc_no_robust", "nominal")


def frozen_scenario(built: Built) -> dict[str, Any]:
    """The scenario's data with its controller's gains written in (``check --write``): each of
    the schema's designed keys (:data:`~robust_impedance.studies.scenarios.schema.DESIGNED_GAINS`)
    from the controller's :class:`~robust_impedance.controllers.vsmrc.LoopSpec`, the design's own
    keys dropped, and M_m, B_m, K_m as the design may have raised them on the force axes.

    Raises:
        ConfigurationError: the controller is not VSMRC (only its gains are designed).
    """
    spec = built.controller.loop_spec()
    if spec is None:
        raise ConfigurationError(f"only VSMRC's gains are designed, not {type(built.controller).__name__}'s")
    values = {f.name: getattr(spec, f.name) for f in fields(spec) if f.name in DESIGNED_GAINS}
    data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in built.scenario.data.items()}
    c = {k: v for k, v in data.get("controller", {}).items() if not k.startswith("design")}
    c.update({k: (v.tolist() if isinstance(v, np.ndarray) else v) for k, v in values.items()})
    data["controller"] = c
    imp = dict(data.get("impedance", {}))
    for key, mat in (
        ("Mm", built.controller.impedance.Mm),
        ("Bm", built.controller.impedance.Bm),
        ("Km", built.controller.impedance.Km),
    ):
        if key in imp:
            imp[key] = np.diag(mat).tolist()
    data["impedance"] = imp
    return data


def compare_runs(scenario, duration: float | None = None, progress: bool | None = None) -> Iterator[tuple[str, Run]]:
    """The scenario with each of :data:`CONTROLLERS`, each on the true and the exact plant, one
    ``("controller/plant", run)`` at a time (a run a library error stopped is its partial
    record; the error itself when it has none). The command line saves each as it comes.
    """
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)
    for ctl in CONTROLLERS:
        for plant in ("true", "exact"):
            try:
                run = run_scenario(scn, ctl, plant, duration=duration, progress=progress)
            except RobustImpedanceError as exc:
                if exc.run is None:
                    raise
                run = exc.run
            yield f"{ctl}/{plant}", run


def compare(scenario, duration: float | None = None, progress: bool | None = None) -> dict[str, Run]:
    """The scenario with each of :data:`CONTROLLERS`, each on the true and the exact plant."""
    return dict(compare_runs(scenario, duration, progress))
