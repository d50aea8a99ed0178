"""Building a scenario: :func:`build` makes every part of it (:class:`Built`), the controller
from ``[controller]`` (VSMRC, its designed form, the nominal baseline or a user's factory);
and the accuracy a design buys (docs/derivations.md D19: the predicted accuracy against
``design_tolerance``, the box :func:`build` narrows to meet it, the trade between them).
"""

from __future__ import annotations

import importlib
import itertools
import math
import warnings
from collections.abc import Callable
from dataclasses import dataclass, fields, replace
from typing import Any

import numpy as np

from robust_impedance._checks import warn
from robust_impedance.arm.bounds import Uncertainty, certified_box
from robust_impedance.arm.robot import Robot
from robust_impedance.arm.set_membership import ReadingErrors
from robust_impedance.controllers import Controller, NominalImpedanceController, VSMRCConfig, VSMRCController
from robust_impedance.controllers.contact_task import (
    ContactTask,
)
from robust_impedance.controllers.impedance import (
    CompensatorGains,
    DesiredImpedance,
    compensator_gains,
)
from robust_impedance.controllers.narrowing import NarrowingConfig, NarrowingController
from robust_impedance.errors import ConfigurationError, RobustImpedanceError, RobustImpedanceWarning
from robust_impedance.loop.certificate import Certificate, box_plants
from robust_impedance.loop.environments import (
    Environment,
    constrained_axes,
)
from robust_impedance.loop.faults import Faults
from robust_impedance.loop.mujoco_plant import MujocoContact, MujocoPlant
from robust_impedance.loop.plants import PinocchioPlant, Plant
from robust_impedance.loop.run_check import outside_certified
from robust_impedance.loop.simulation import Envelope, Integration, RunOptions, fold_faults
from robust_impedance.studies.accuracy import (
    ACCURACY_PLANTS,
    DEFAULT_TOLERANCE,
    Accuracy,
    chosen_plants,
    run_accuracy,
)
from robust_impedance.studies.scenarios.design_cache import _designed_controller, force_path_stiffness
from robust_impedance.studies.scenarios.reading import (
    _disturbance,
    _envelope,
    _faults,
    _floats,
    _required,
    reading_ages,
    settle_for,
)
from robust_impedance.studies.scenarios.scenario_arm import _initial_state, _plant, scenario_robot, scenario_uncertainty
from robust_impedance.studies.scenarios.scenario_task import (
    _designed_speed,
    _environment,
    _impedance,
    _predicted,
    _settle_above_noise,
    _task,
    _task_frame,
)
from robust_impedance.studies.scenarios.schema import DESIGNED_GAINS, Scenario, ScenarioError, load_scenario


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
        """The run's options from the scenario's start state, with ``changes`` (which may
        change the start state too).
        """
        return replace(self.options, **{"q0": self.q0, "v0": self.v0, **changes})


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
            warn(
                f"[controller] A on the contact task's normal axis is {A[task.axis, task.axis]:g}: set to 0, so the "
                "compensator integrates the normal force error (no steady error: docs/derivations.md D20)",
                RobustImpedanceWarning,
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
            expected_loop_rate_failure=scn.get("controller", "expected_loop_rate_failure"),
            task=task,
        )
        if scn.get("controller", "certify") is not None and unc is not None and kind != "vsmrc_no_robust":
            common["certify"] = scn.get("controller", "certify")
        if scn.get("controller", "design") == "auto":
            given = [k for k in DESIGNED_GAINS if k in scn.section("controller")]
            if given:
                picks = ", ".join(DESIGNED_GAINS)
                raise scn.error("[controller] design", f"'auto' picks {picks}; do not give {given} too")
            ctl, gains = _designed_controller(scn, kind, nominal, imp, unc, (A, F1, F2), common, env, q0, v0)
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
        warn(
            f"design_tolerance: the design certifies {box}, which meets it; left uncertified: {', '.join(left_out)}",
            RobustImpedanceWarning,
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
    _predicted(scn, ctl, reference, q0, env, unc)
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
    if scn.get("uncertainty", "narrow"):
        ctl = _narrowing(scn, kind, ctl, imp, unc, env, (q0, v0), faults)
    outside = outside_certified(ctl, true_plant)
    if outside:
        warn(f"the plant is outside the certified box: {outside}", RobustImpedanceWarning)
    return Built(
        scn, reference, nominal, true_plant, unc, imp, gains, ctl, env, q0, v0, sim, run_plant, options, integrator,
        tuple(left_out),
    )  # fmt: skip


def _narrowing(
    scn: Scenario, kind: str, prior: Controller, imp: DesiredImpedance, unc: Uncertainty | None,
    env: Environment, start: tuple[np.ndarray, np.ndarray], faults: Faults,
) -> Controller:  # fmt: skip
    """``[uncertainty] narrow = true``: the controller whose gains follow the narrowed box
    (:class:`~robust_impedance.controllers.narrowing.NarrowingController`, docs/derivations.md
    D26); each narrowed box's controller is the scenario's own (its design and certificate, or
    its hand gains) on that box, certified whole, about its centre.
    """
    if unc is None:
        raise scn.error("[uncertainty] narrow", "narrows a box: state one ([uncertainty] bodies or payloads)")
    if kind != "vsmrc":
        raise scn.error("[uncertainty] narrow", f"the gains that follow the box are VSMRC's, not {kind!r}'s")
    section = scn.section("uncertainty")
    given = {
        f.name: section[f"narrow_{f.name}"]
        for f in fields(NarrowingConfig)
        if f"narrow_{f.name}" in section and f.name != "errors"  # (the errors: _reading_errors)
    }
    try:
        config = NarrowingConfig(**given, age=reading_ages(scn)[1], errors=ReadingErrors())
        if config.epsilon is None:
            config = replace(config, errors=_reading_errors(scn, prior.robot, config.sigmas, env, faults))
    except ConfigurationError as exc:
        raise scn.error("[uncertainty] narrow", str(exc)) from None

    def designer(box: Uncertainty) -> Controller:
        certify = {n: [float(a), float(b)] for n, a, b in zip(box.names, box.lo, box.hi, strict=True)}
        section = {**scn.section("controller"), "certify": certify}
        if config.variation is not None and "design_rate_sigmas" not in section:  # the noise kept in check
            section.setdefault("design_variation", config.variation)
        data = {**scn.data, "controller": section}
        return _controller(Scenario(data, scn.origin), kind, box.nominal_robot(), imp, box, env, *start, prior.task)[0]

    return NarrowingController(prior, unc, designer, config)  # type: ignore[return-value]  # a registered Controller


def _reading_errors(scn: Scenario, robot: Robot, sigmas: float, env: Environment, faults: Faults) -> ReadingErrors:
    """The reading errors the narrowing's error model takes (D25): ``[uncertainty] narrow_errors``,
    else the ``[faults]``' own (bounded noise: its bounds; Gaussian: ``sigmas`` σ of it; a force
    bias and half an encoder count added; ``[simulation] sensor_noise`` and ``sensor_bias`` as
    the faults they alias; none: exact readings). Faults the model does not cover
    (a filtered or differenced reading's lag, late or dropped readings, the actuation's latency
    and saturation) need ``narrow_epsilon`` or ``narrow_errors`` stated; so does a constraint
    (a rigid surface): its force reading's timing within the tick is not in the model (on
    paper_rigid the error at the truth reached 9 × the model's ε while the force ramped).
    """
    if force_path_stiffness(scn, env) == math.inf:
        raise ConfigurationError(
            "the error model of the window's ε does not cover a rigid surface's force (the constraint's force "
            "reading changes within the tick): state narrow_epsilon [N m s]"
        )
    stated = scn.get("uncertainty", "narrow_errors")
    if stated is not None:
        unknown = set(stated) - set(ReadingErrors._fields)
        if unknown:
            raise ConfigurationError(
                f"narrow_errors: {sorted(unknown)} unknown; give {', '.join(ReadingErrors._fields)}"
            )
        values: dict[str, Any] = {k: tuple(v) if isinstance(v, list) else v for k, v in stated.items()}
        return ReadingErrors(**values).checked()
    f = faults  # the run's, [simulation] sensor_noise and sensor_bias folded in
    lagged = [name for name, on in (
        ("force_filter", f.force_filter is not None), ("velocity = 'difference'", f.velocity == "difference"),
        ("drop_rate", f.drop_rate > 0), ("late_rate", f.late_rate > 0), ("actuation_latency", f.actuation_latency > 0),
        ("saturate", bool(f.saturate)),
    ) if on]  # fmt: skip
    if lagged:
        raise ConfigurationError(
            f"the error model of the window's ε does not cover [faults] {', '.join(lagged)}: state narrow_epsilon "
            "[N m s] or narrow_errors"
        )
    law = 1.0 if f.noise == "bounded" else float(sigmas)
    force = law * f.force_sigmas(robot.task.translational)
    if f.force_bias is not None:
        force = force + np.abs(np.asarray(f.force_bias, dtype=float))
    position = law * f.position_noise + 0.5 * (f.position_resolution or 0.0)
    return ReadingErrors(position, law * f.velocity_noise, tuple(float(x) for x in force), 0.0)


def _run_plant(
    scn: Scenario, arm: Robot, env: Environment, period: float, substeps: int, disturbance: Any
) -> tuple[Plant, dict]:
    """The plant a run steps (``[plant] engine``, ``contact``) and what its record's integrator
    description adds.
    """
    engine, contact = scn.get("plant", "engine"), scn.get("plant", "contact")
    if contact != "analytic" and engine != "mujoco":
        raise scn.error("[plant] contact", "MuJoCo's contact goes with engine = 'mujoco'")
    if scn.get("plant", "joint_friction") and engine != "mujoco":
        raise scn.error("[plant] joint_friction", "the URDF's joint friction goes with engine = 'mujoco'")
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
            joint_friction=bool(scn.get("plant", "joint_friction")),
        ), {}
    except TypeError as exc:
        raise scn.error("[plant] mujoco_contact", str(exc)) from None
    except RobustImpedanceError as exc:
        raise scn.error("[plant] engine", str(exc)) from None


def tolerance_of(scn: Scenario) -> tuple[float, float]:
    """The scenario's ``[controller] design_tolerance`` ([force N, motion m]), else the default."""
    given = scn.get("controller", "design_tolerance")
    if given is None:
        return DEFAULT_TOLERANCE
    f, m = (float(x) for x in given)
    return f, m


def predict_accuracy(built: Built, certificate: Certificate | None = None, count: int = ACCURACY_PLANTS) -> Accuracy:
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
        warn(
            "design_tolerance: even the box's upper half (every lower end raised to the nominal point) does not "
            "meet it; the design certifies the whole box",
            RobustImpedanceWarning,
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


#: The shipped controller types: the paper's VSMRC, the same without its robust term
#: (T_d = ε = 0: D s alone), and the nominal model-based impedance controller.
CONTROLLERS = ("vsmrc", "vsmrc_no_robust", "nominal")
