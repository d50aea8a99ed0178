"""What a scenario asks of the arm: the environment, the desired impedance and its profiles,
the contact task in the surface's frame, and the predictions a contact task is checked by
(``[environment]``, ``[impedance]``, ``[task]``).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import NamedTuple

import numpy as np

from robust_impedance._checks import warn
from robust_impedance.arm.bounds import Uncertainty
from robust_impedance.arm.robot import Robot, TaskSpace
from robust_impedance.controllers import Controller
from robust_impedance.controllers.contact_task import (
    ContactTask,
    approach_speed_for,
    impact_prediction,
    landing_terms,
    surface_frame,
)
from robust_impedance.controllers.impedance import (
    DesiredImpedance,
    constrained_impedance,
    hybrid_impedance,
)
from robust_impedance.controllers.limits import urdf_effort
from robust_impedance.controllers.references import Constant, MinimumJerk, Trajectory
from robust_impedance.errors import RobustImpedanceError, RobustImpedanceWarning
from robust_impedance.loop.environments import (
    ElasticWall,
    Environment,
    FreeSpace,
    RigidWall,
)
from robust_impedance.loop.faults import Faults
from robust_impedance.studies.scenarios.reading import _floats
from robust_impedance.studies.scenarios.scenario_arm import _heaviest
from robust_impedance.studies.scenarios.schema import PROFILE, Scenario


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
            force_block = (np.diag(Mm[f]), np.diag(Bm[f]), np.diag(Km[f]))
            motion_block = (np.diag(Mm[p]), np.diag(Bm[p]), np.diag(Km[p]))
            return hybrid_impedance(m, f, Ke, surface, force, motion_p, force_block, motion_block)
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
#: The guards' default limits in units of |F_d|: the allowed impact and the side force.
GUARD_FORCES = 3.0


def allowed_impact(scn: Scenario, force: float) -> tuple[float, bool]:
    """The impact a contact task of pressing ``force`` [N] allows [N] (``[task] allowed_impact``,
    else :data:`GUARD_FORCES` |F_d|), and whether the scenario gave it.
    """
    given = scn.get("task", "allowed_impact")
    return (float(given), True) if given is not None else (GUARD_FORCES * abs(float(force)), False)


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
            else GUARD_FORCES * abs(float(scn.get("task", "force"))),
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
        warn(
            f"[task] settle_tolerance {task.settle_tolerance:g} N is below {SETTLE_SIGMAS:g} σ of the force reading "
            f"the task's events read ({sigma:g} N of noise, force_filter {task.force_filter:g} s): raised to "
            f"{floor:.3g} N (a force_filter lowers it)",
            RobustImpedanceWarning,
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
            warn(
                f"[task]: the task axis {name} is {tilt:.1f} deg from the surface normal: the force held along {name} "
                "is not the normal force, and the slide is not in the surface's plane (frame = 'surface' turns the "
                "task's axes onto the surface)",
                RobustImpedanceWarning,
            )
        return robot
    frame = surface_frame(push, surface.normal)
    if np.array_equal(frame, np.eye(3)):
        return robot
    try:
        return robot.with_task(task=TaskSpace(robot.task.axes, frame=frame))
    except RobustImpedanceError as exc:
        raise scn.error("[task] normal", f"the surface {tilt:.1f} deg from the task axis {name}: {exc}") from None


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
) -> None:
    """The controller's task with its landing predicted, with the impedance the controller
    holds (a design may have raised B along the normal) and the box's heaviest plant (every
    parameter at its upper end: the largest apparent inertia along the normal, the payload's
    included), so that the prediction holds over the box. Says when the approach force B v_a
    the design leaves exceeds the press force, or the predicted impact the allowed one
    (:func:`allowed_impact`), with the speed that fits; refuses the latter with ``[task]
    refuse_impact``.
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
        warn(
            f"[task]: the approach force B v_a = {damping:g} x {task.approach_speed:g} = {approach:.3g} N (B along the "
            f"normal as designed) exceeds the press force |F_d| = {abs(task.force):g} N: the tool lands harder than it "
            f"presses; approach at most {abs(task.force) / damping:.3g} m/s (the design raised B with M_m where the "
            "contact is too fast for the period: a softer surface or a shorter period keeps it low)",
            RobustImpedanceWarning,
        )
    peak = predicted.peak if predicted.peak == predicted.peak else max(approach, abs(task.force))
    past = _landing_past_effort(heavy, q0, normal, task, peak)
    if past:
        warn(f"[task]: {past}", RobustImpedanceWarning)
    allowed, given = allowed_impact(scn, task.force)
    if predicted.peak == predicted.peak and predicted.peak > allowed * (1 + 1e-9):
        fits = approach_speed_for(allowed, heavy, q0, normal, damping, stiffness or math.inf, rendered)
        text = (
            f"with B = {damping:g} N s/m along the normal as designed and the box's heaviest plant "
            f"(Λ_n = {predicted.apparent_inertia:.3g} kg), the predicted impact at approach_speed = "
            f"{task.approach_speed:.3g} m/s is {predicted.peak:.3g} N, past "
            + (
                f"allowed_impact = {allowed:g} N"
                if given
                else f"the allowed {allowed:g} N ({GUARD_FORCES:g} |F_d|, the default)"
            )
            + f"; approach at most {fits:.3g} m/s for it"
        )
        if scn.get("task", "refuse_impact"):
            raise scn.error("[task] approach_speed", text + " (refused: refuse_impact = true)")
        warn(f"[task]: {text} (refuse_impact = true refuses it)", RobustImpedanceWarning)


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
