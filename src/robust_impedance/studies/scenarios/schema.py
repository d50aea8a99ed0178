"""Reading and checking scenario files (TOML), against one typed schema.

:data:`SCHEMA` describes every section and key: its kind (the check), unit, default and
meaning. The loader checks a file against it (every error names the file, the section and
the key, says what is allowed and what was given), and the builder takes its defaults from
it (:meth:`Scenario.get`), so a default is written once; where a key feeds a constructor
argument, the schema names it (:attr:`Key.param`) and a test checks that the two defaults
agree.
"""

from __future__ import annotations

import copy
import math
import numbers
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from robust_impedance.errors import ConfigurationError

#: A key without a default: the scenario must give it.
REQUIRED: Any = type("Required", (), {"__repr__": lambda self: "REQUIRED"})()


class ScenarioError(ConfigurationError):
    """A malformed or incomplete scenario: names the file and the key."""


@dataclass(frozen=True)
class Key:
    """One scenario key.

    Attributes:
        kind: Its check: ``number``, ``positive`` (> 0), ``nonneg`` (>= 0), ``probability`` (0 to 1), ``count``
            (integer >= 1), ``index`` (integer >= 0), ``integer``, ``string``, ``bool``, ``numbers`` (a number or a list
            of numbers), ``numbers_or_string``, ``table``, ``tables`` (a list of tables),
            ``any``.
        default: The value when the key is absent (:data:`REQUIRED`: none).
        unit: SI unit of the value.
        doc: What it is.
        choices: The allowed values of a string key (empty: any).
        param: ``(object, argument)`` whose default must equal ``default`` (checked by the
            tests), e.g. ``("robust_impedance.loop.environments:ElasticWall", "friction")``.
    """

    kind: str
    default: Any = None
    unit: str = ""
    doc: str = ""
    choices: tuple[str, ...] = ()
    param: tuple[str, str] | tuple[()] = ()

    def accepts(self, value: Any) -> bool:
        """Whether ``value`` passes this key's kind check (its choices apart)."""
        return bool(_CHECKS[self.kind][0](value))

    @property
    def expected(self) -> str:
        """What the kind takes, in words, with the unit (``a finite number > 0 [N/m]``)."""
        return _CHECKS[self.kind][1] + (f" [{self.unit}]" if self.unit else "")


_ENV = "robust_impedance.loop.environments"
_VSMRC = "robust_impedance.controllers.vsmrc:VSMRCController"
_SIM = "robust_impedance.loop.simulation:simulate"
_GAINS = "robust_impedance.controllers.impedance:compensator_gains"
_FAULTS = "robust_impedance.loop.faults:Faults"
_ENVELOPE = "robust_impedance.loop.simulation:Envelope"
_TASK = "robust_impedance.controllers.contact_task:ContactTask"
_SWEEP = "robust_impedance.studies.sweeps:SweepOptions"

#: section -> key -> :class:`Key`; "" is the top level. A key not listed is an error.
SCHEMA: dict[str, dict[str, Key]] = {
    "": {
        "name": Key("string", None, doc="short name (default: the file's stem)"),
        "extends": Key(
            "string",
            None,
            doc="a scenario this one varies (a shipped name or a path relative to this file): "
            "its tables are merged under this file's, key by key ([controller] design = 'auto' "
            "replaces the base's hand gains, and hand gains the base's design; a [plant] with "
            "'at' replaces the base's [plant] whole)",
        ),
        "unset": Key(
            "any",
            None,
            doc="with extends: dotted keys of the base to remove before merging, e.g. "
            "['task.approach_speed'] (to give allowed_impact instead)",
        ),
        "description": Key("string", "", doc="one line"),
        "duration": Key("positive", REQUIRED, "s", "run length"),
        "settle_time": Key("nonneg", None, "s", "start of the metrics' 'settled' window (default: half the run)"),
    },
    "robot": {
        "source": Key("string", REQUIRED, doc="URDF path, example-robot-data name or 'planar_two_link'"),
        "frame": Key("string", None, doc="end-effector frame (default: the arm's tool frame)"),
        "task": Key("any", None, doc="task axes: a list of x, y, z, rx, ry, rz, or a preset"),
        "locked_joints": Key("any", None, "rad", "joint names, or name -> value"),
        "gravity": Key("numbers", None, "m/s^2", "gravity, 3 numbers"),
        "package_dirs": Key("any", None, doc="folders for package:// paths"),
    },
    "initial": {
        "q": Key("numbers", None, "rad", "initial joint positions (default: neutral)"),
        "v": Key("numbers", 0.0, "rad/s", "initial joint velocities"),
        "position": Key("numbers", None, "m", "two-link only: initial tip (x, y), solved in closed form"),
        "elbow": Key("string", "down", doc="two-link only: branch for 'position'", choices=("down", "up")),
    },
    "uncertainty": {
        "parameterization": Key(
            "string",
            "physical",
            doc="box parameterisation",
            choices=("physical", "dynamic"),
            param=("robust_impedance.arm.bounds:Uncertainty", "parameterization"),
        ),
        "bodies": Key("table", None, doc="body -> {mass, com, inertia} intervals"),
        "payloads": Key("tables", None, doc="payload intervals: frame, mass, com, inertia"),
        "disturbance": Key("numbers", None, "N m", "bound δf̃ per joint"),
        "nominal": Key("table", None, doc="parameter -> the controller's nominal value"),
    },
    "plant": {
        "set": Key("table", None, doc="body -> {mass, com, inertia}"),
        "scale": Key("table", None, doc="body -> factor"),
        "payload": Key("tables", None, doc="payloads: frame, mass [kg], com [m], inertia [kg m^2]"),
        "engine": Key(
            "string",
            "pinocchio",
            doc="the physics: the library's RK4 on Pinocchio, or MuJoCo (the [mujoco] extra)",
            choices=("pinocchio", "mujoco"),
        ),
        "contact": Key(
            "string",
            "analytic",
            doc="with engine = 'mujoco': the library's analytic wall, or MuJoCo's own contact",
            choices=("analytic", "mujoco"),
        ),
        "mujoco_contact": Key(
            "table", None, doc="MuJoCo's contact options (robust_impedance.loop.mujoco_plant.MujocoContact)"
        ),
        "at": Key(
            "string",
            "reference",
            doc="the robot as loaded, or a corner of the physical box",
            choices=("reference", "vertex"),
        ),
        "corner": Key(
            "table",
            None,
            doc="with at = 'vertex': physical parameter -> 'lower' or 'upper' "
            "(default: every one 'upper'); names as Uncertainty.physical_names",
        ),
        "physical": Key(
            "table",
            None,
            doc="the plant at a point of the physical box: every parameter of "
            "Uncertainty.physical_names -> its value (how a sweep's sample is written)",
        ),
    },
    "environment": {
        "type": Key("string", "free", doc="what the arm touches", choices=("free", "elastic", "rigid")),
        "point": Key("numbers_or_string", "initial", "m", "a point of the surface, or 'initial' (the start tip)"),
        "normal": Key("numbers", None, doc="unit normal into the wall (required for a wall)"),
        "stiffness": Key("positive", None, "N/m", "k_e of an elastic wall (required for one)"),
        "friction": Key("nonneg", 0.0, doc="Coulomb coefficient μ", param=(f"{_ENV}:ElasticWall", "friction")),
        "damping": Key("nonneg", 0.0, "N s/m", "b_e of an elastic wall", param=(f"{_ENV}:ElasticWall", "damping")),
        "velocity_scale": Key(
            "positive", 0.01, "m/s", "v_s of the regularised sgn", param=(f"{_ENV}:ElasticWall", "velocity_scale")
        ),
        "baumgarte": Key(
            "nonneg", 50.0, "1/s", "rigid-wall drift stabilisation rate", param=(f"{_ENV}:RigidWall", "baumgarte")
        ),
        "bilateral": Key(
            "bool",
            False,
            doc="rigid wall: hold the point on the plane (eq 34) or let it leave",
            param=(f"{_ENV}:RigidWall", "bilateral"),
        ),
    },
    "impedance": {
        "form": Key("string", "general", doc="the impedance's form", choices=("hybrid", "constrained", "general")),
        "force_axes": Key("any", None, doc="task axes under force control (hybrid, constrained)"),
        "Mm": Key("numbers", REQUIRED, "kg", "desired inertia (diagonal per task axis)"),
        "Bm": Key("numbers", REQUIRED, "N s/m", "desired damping"),
        "Km": Key("numbers", REQUIRED, "N/m", "desired stiffness"),
        "Kf": Key("numbers", 0.0, doc="general form only: force gain (diagonal)"),
        "stiffness": Key("numbers", None, "N/m", "hybrid: K_e (default: the elastic wall's)"),
        "surface": Key("numbers", None, "m", "surface coordinate per force axis (default: the wall's)"),
        "force": Key("table", None, "N", "F_fd profile on the force axes"),
        "motion": Key("table", None, "m", "x_pd profile on the motion axes"),
    },
    "controller": {
        "type": Key("string", "vsmrc", doc="vsmrc, nominal, or 'package.module:factory' for your own"),
        "A": Key("numbers", None, "1/s", "compensator matrix (diagonal; required for vsmrc)"),
        "F1": Key("numbers", 0.0, "1/s", "switching gain", param=(_GAINS, "F1")),
        "F2": Key("numbers", 1.0, doc="switching gain", param=(_GAINS, "F2")),
        "D": Key("numbers", None, "N s/m", "gain on s (diagonal; required for vsmrc)"),
        "eps": Key("nonneg", None, "N", "ε (required for vsmrc)"),
        "boundary_layer": Key("numbers", 0.0, "m/s", "Δ per task axis", param=(_VSMRC, "boundary_layer")),
        "bound": Key(
            "string", "composed", doc="the robust bound", choices=("composed", "lumped"), param=(_VSMRC, "bound")
        ),
        "period": Key("positive", 1e-3, "s", "control period", param=(_VSMRC, "period")),
        "z0": Key("string", "surface", doc="compensator start", choices=("surface", "zero"), param=(_VSMRC, "z0")),
        "posture_gain": Key(
            "nonneg", 1.0, "1/s", "K_ν of the null-space posture velocity", param=(_VSMRC, "posture_gain")
        ),
        "null_damping": Key("nonneg", 10.0, "N m s/rad", "D_N", param=(_VSMRC, "null_damping")),
        "null_boundary_layer": Key("nonneg", 0.05, "rad/s", "Δ_N", param=(_VSMRC, "null_boundary_layer")),
        "min_singular_value": Key("positive", 1e-3, doc="smallest σ(J) accepted", param=(_VSMRC, "min_singular_value")),
        "options": Key("table", None, doc="keyword arguments of a 'package.module:factory' controller"),
        "design": Key(
            "string",
            None,
            doc="'auto': D, eps, boundary_layer and the null-space gains designed for "
            "the period, the box, the delay and the contact (robust_impedance.analysis.loop_rate)",
            choices=("auto",),
        ),
        "design_delay": Key(
            "count",
            None,
            "ticks",
            "age of the force reading the design allows for (default: 1 + the [faults] force reading's delay)",
        ),
        "design_state_delay": Key(
            "index",
            None,
            "ticks",
            "age of the joint readings the design allows for (default: [faults] sensing_delay, else 0)",
        ),
        "design_velocity_noise": Key(
            "nonneg", 0.0, "rad/s", "σ of the velocity readings the design allows for (a bilateral wall's normal gain)"
        ),
        "design_force_noise": Key("positive", 0.25, "N", "the contact-force noise σ that velocity noise may cause"),
        "design_tolerance": Key(
            "pair",
            None,
            "N, m",
            "[force, motion]: the settled force error and peak motion error the design aims for over the "
            "certified box (default [1, 0.005]); given without certify, the design narrows the box until it "
            "meets them and names the plants it leaves out (docs/derivations.md D19)",
        ),
        "design_rate_sigmas": Key(
            "positive",
            None,
            doc="with a torque_rate_limit and [faults] noise: scale the designed gains until this many standard "
            "deviations of the per-tick torque step the readings' noise makes fit the rate limit "
            "(docs/derivations.md D22); unset: not",
        ),
        "design_gain_margin": Key(
            "nonneg",
            1.25,
            doc="the whole loop's one-tick certificate must hold with the designed gains times this over the "
            "certified box (docs/derivations.md D19); 0: the per-loop design only",
        ),
        "certify": Key(
            "any",
            None,
            doc="the sub-box the loop-rate check (and the design) certify: box parameter -> [lo, hi], or 'box' for "
            "the stated box as it is (design_tolerance then judges it, never narrows it; default: the stated box, "
            "narrowed to meet a design_tolerance)",
        ),
        "torque_limit": Key(
            "numbers_or_string",
            "urdf",
            "N m",
            "per-joint |τ| limit: 'urdf' (the effort limits), 'none', or numbers",
            param=(_VSMRC, "torque_limit"),
        ),
        "torque_rate_limit": Key(
            "numbers", None, "N m/s", "per-joint |dτ/dt| limit (Franka: 1000)", param=(_VSMRC, "torque_rate_limit")
        ),
        "anti_windup": Key(
            "bool", True, doc="hold the compensator while a limit changes the torque", param=(_VSMRC, "anti_windup")
        ),
    },
    "simulation": {
        "substeps": Key("count", 2, doc="RK4 plant steps per control period", param=(_SIM, "substeps")),
        "sensor_noise": Key("nonneg", 0.0, "N", "σ of Gaussian force noise", param=(_SIM, "sensor_noise")),
        "sensor_bias": Key("numbers", None, "N", "force bias per task axis", param=(_SIM, "sensor_bias")),
        "seed": Key("integer", 0, doc="noise seed", param=(_SIM, "seed")),
        "disturbance": Key("table", None, "N m", "{amplitude, frequency, offset}: f̃(t) per joint"),
    },
    "faults": {
        "force_noise": Key(
            "numbers", 0.0, "N", "σ on the force axes, or one σ per task axis", param=(_FAULTS, "force_noise")
        ),
        "moment_noise": Key("nonneg", 0.0, "N m", "σ on the moment axes", param=(_FAULTS, "moment_noise")),
        "force_bias": Key("numbers", None, "N", "bias per task axis", param=(_FAULTS, "force_bias")),
        "force_filter": Key(
            "positive", None, "Hz", "F/T first-order low-pass cut-off", param=(_FAULTS, "force_filter")
        ),
        "position_noise": Key("nonneg", 0.0, "rad", "σ on q", param=(_FAULTS, "position_noise")),
        "position_resolution": Key(
            "positive",
            None,
            "rad",
            "one encoder count (2π / counts per revolution)",
            param=(_FAULTS, "position_resolution"),
        ),
        "velocity_noise": Key("nonneg", 0.0, "rad/s", "σ on q̇", param=(_FAULTS, "velocity_noise")),
        "velocity": Key(
            "string",
            "sensor",
            doc="q̇ from the sensor, or differenced from q",
            choices=("sensor", "difference"),
            param=(_FAULTS, "velocity"),
        ),
        "velocity_filter": Key(
            "positive", None, "Hz", "differenced q̇ low-pass cut-off", param=(_FAULTS, "velocity_filter")
        ),
        "sensing_delay": Key("index", 0, "ticks", "delay of every reading", param=(_FAULTS, "sensing_delay")),
        "force_delay": Key(
            "index", None, "ticks", "the force reading's delay (default: sensing_delay)", param=(_FAULTS, "force_delay")
        ),
        "actuation_latency": Key("nonneg", 0.0, "s", "tick to torque on the arm", param=(_FAULTS, "actuation_latency")),
        "drop_rate": Key(
            "probability", 0.0, doc="probability a tick's readings are lost", param=(_FAULTS, "drop_rate")
        ),
        "late_rate": Key("probability", 0.0, doc="probability a tick is late", param=(_FAULTS, "late_rate")),
        "late_by": Key("nonneg", 0.0, "s", "how late a late tick is", param=(_FAULTS, "late_by")),
        "miss_rate": Key("probability", 0.0, doc="probability a tick is missed", param=(_FAULTS, "miss_rate")),
        "saturate": Key("bool", False, doc="the arm clips τ at its URDF effort", param=(_FAULTS, "saturate")),
        "seed": Key("integer", 0, doc="seed of the fault generators", param=(_FAULTS, "seed")),
    },
    "sweep": {
        "samples": Key("index", 16, doc="interior (Sobol) samples of the box", param=(_SWEEP, "samples")),
        "vertices": Key("numbers_or_string", "all", doc="'all' physical vertices, or at most this many"),
        "controllers": Key("any", None, doc="controller types (default vsmrc, vsmrc_no_robust, nominal)"),
        "vary": Key("table", None, doc="'section.key' -> [lo, hi] (Sobol) or [lo, hi, n] (a grid)"),
        "map": Key("any", None, doc="the pass/fail map's two parameters, e.g. ['link2.mass', 'environment.stiffness']"),
        "seed": Key("integer", 0, doc="the sweep's seed", param=(_SWEEP, "seed")),
        "time_limit": Key("positive", None, "s", "wall-clock limit per sample", param=(_SWEEP, "time_limit")),
        "duration": Key("positive", None, "s", "run length (default: the scenario's)", param=(_SWEEP, "duration")),
    },
    "task": {
        "type": Key("string", "contact", doc="the task", choices=("contact",)),
        "axis": Key("string", REQUIRED, doc="the surface normal's task axis (a force axis), e.g. 'z'"),
        "point": Key(
            "numbers", None, "m", "a point of the surface the task expects, world axes (default: the environment's)"
        ),
        "normal": Key(
            "numbers",
            None,
            "",
            "the direction the arm pushes the expected surface in, world axes (default: the environment's normal)",
        ),
        "frame": Key(
            "string",
            "surface",
            doc="the task's axes: 'surface' turns them so that axis lies along the normal (the slide in the "
            "surface's plane); 'world' keeps the world's",
            choices=("surface", "world"),
        ),
        "force": Key("number", REQUIRED, "N", "the pressing force F_d on the axis (its sign: the push)"),
        "approach_speed": Key("positive", None, "m/s", "approach speed (or allowed_impact)"),
        "allowed_impact": Key("positive", None, "N", "sets the approach speed on an elastic surface"),
        "contact_threshold": Key(
            "positive", 1.0, "N", "force that counts as contact", param=(_TASK, "contact_threshold")
        ),
        "contact_hold": Key("positive", 0.002, "s", "how long contact must hold", param=(_TASK, "contact_hold")),
        "ramp_time": Key("positive", 0.2, "s", "the press ramp", param=(_TASK, "ramp_time")),
        "settle_tolerance": Key("positive", 0.5, "N", "|F - F_d| settled", param=(_TASK, "settle_tolerance")),
        "settle_hold": Key("positive", 0.05, "s", "how long settled before the slide", param=(_TASK, "settle_hold")),
        "force_filter": Key(
            "nonneg", 0.0, "s", "low-pass time constant of the force the events read", param=(_TASK, "force_filter")
        ),
        "slide": Key("numbers", None, "m, rad", "the slide's offset per task axis (0 on the normal)"),
        "slide_duration": Key("positive", 1.0, "s", "the slide", param=(_TASK, "slide_duration")),
        "release_time": Key("positive", 0.2, "s", "the release ramp", param=(_TASK, "release_time")),
        "retract_speed": Key("positive", 0.02, "m/s", "retract speed", param=(_TASK, "retract_speed")),
        "retract_height": Key("positive", 0.02, "m", "how far the tool retracts", param=(_TASK, "retract_height")),
        "approach_distance": Key(
            "positive",
            None,
            "m",
            "how far an approach may go (approach_distance / approach_speed seconds) before the tool retracts, "
            "outcome 'no contact' (default: twice the start gap to the surface along its normal, and 1 cm)",
            param=(_TASK, "approach_distance"),
        ),
        "settle_limit": Key(
            "positive", 2.0, "s", "how long the press may take to settle after its ramp", param=(_TASK, "settle_limit")
        ),
        "side_force_limit": Key(
            "positive",
            None,
            "N",
            "largest |F| on the other translational axes (an obstacle): past it the task releases and retracts, "
            "outcome 'side force' (default: 3 |force|)",
            param=(_TASK, "side_force_limit"),
        ),
    },
    "envelope": {
        "task_error": Key("positive", 0.25, "m", "largest translational task error", param=(_ENVELOPE, "task_error")),
        "rotation_error": Key(
            "positive", 1.0, "rad", "largest rotational task error", param=(_ENVELOPE, "rotation_error")
        ),
        "torque_factor": Key(
            "positive", 10.0, doc="largest commanded |τ| as a multiple of effort", param=(_ENVELOPE, "torque_factor")
        ),
        "joint_limits": Key("bool", True, doc="stop at the URDF joint limits", param=(_ENVELOPE, "joint_limits")),
        "velocity_factor": Key(
            "positive", 1.5, doc="multiple of the velocity limit that stops a run", param=(_ENVELOPE, "velocity_factor")
        ),
        "force_error": Key(
            "positive",
            None,
            "N",
            "largest |F - F_d| on a force axis (default: force_factor x the largest |F_d|)",
            param=(_ENVELOPE, "force_error"),
        ),
        "force_factor": Key(
            "positive",
            10.0,
            doc="multiple of the task's force scale that stops a run",
            param=(_ENVELOPE, "force_factor"),
        ),
    },
}

#: The keys of an ``[impedance.force]`` or ``[impedance.motion]`` profile.
PROFILE: dict[str, Key] = {
    "profile": Key("string", "minimum_jerk", doc="the profile", choices=("minimum_jerk", "constant")),
    "start": Key("numbers_or_string", "initial", doc="start value, or 'initial'"),
    "goal": Key("numbers_or_string", None, doc="goal value"),
    "goal_offset": Key("numbers", None, doc="goal as an offset from the start"),
    "value": Key("numbers_or_string", "initial", doc="constant profile's value"),
    "duration": Key("positive", 1.0, "s", "minimum-jerk duration"),
    "t0": Key("number", 0.0, "s", "start time", param=("robust_impedance.controllers.references:MinimumJerk", "t0")),
}
PROFILE_KEYS = set(PROFILE)


def _is_number(x: Any) -> bool:
    return isinstance(x, numbers.Real) and not isinstance(x, bool)


def _numbers(x: Any) -> bool:
    return (_is_number(x) and math.isfinite(x)) or (
        isinstance(x, list) and bool(x) and all(_is_number(v) and math.isfinite(v) for v in x)
    )


_CHECKS: dict[str, tuple[Any, str]] = {
    "number": (lambda x: _is_number(x) and math.isfinite(x), "a finite number"),
    "positive": (lambda x: _is_number(x) and math.isfinite(x) and x > 0, "a finite number > 0"),
    "nonneg": (lambda x: _is_number(x) and math.isfinite(x) and x >= 0, "a finite number >= 0"),
    "probability": (lambda x: _is_number(x) and math.isfinite(x) and 0 <= x <= 1, "a probability, 0 to 1"),
    "count": (lambda x: isinstance(x, int) and not isinstance(x, bool) and x >= 1, "an integer >= 1"),
    "integer": (lambda x: isinstance(x, int) and not isinstance(x, bool), "an integer"),
    "index": (lambda x: isinstance(x, int) and not isinstance(x, bool) and x >= 0, "an integer >= 0"),
    "string": (lambda x: isinstance(x, str), "a string"),
    "bool": (lambda x: isinstance(x, bool), "true or false"),
    "numbers": (_numbers, "a number or a list of finite numbers"),
    "pair": (
        lambda x: isinstance(x, list) and len(x) == 2 and all(_is_number(v) and math.isfinite(v) and v > 0 for v in x),
        "two finite numbers > 0",
    ),
    "numbers_or_string": (lambda x: isinstance(x, str) or _numbers(x), "a string or numbers"),
    "table": (lambda x: isinstance(x, dict), "a table"),
    "tables": (lambda x: isinstance(x, list) and all(isinstance(v, dict) for v in x), "a list of tables ([[...]])"),
    "any": (lambda x: True, "anything"),
}


@dataclass
class Scenario:
    """A parsed scenario: ``data`` is the TOML content, ``origin`` where it came from."""

    data: dict
    origin: str = "<dict>"

    @property
    def name(self) -> str:
        """The scenario's name (its ``name`` key, else the file's stem)."""
        return str(self.data.get("name") or Path(self.origin).stem)

    @property
    def folder(self) -> Path:
        """The folder relative paths in the scenario refer to (its file's; the current one for a dict)."""
        return Path(self.origin).parent if self.origin != "<dict>" else Path.cwd()

    def section(self, name: str) -> dict:
        """A copy of one section's table (empty if absent)."""
        return dict(self.data.get(name, {}))

    def error(self, where: str, message: str) -> ScenarioError:
        """The error for a key: names the file and the key."""
        return ScenarioError(f"scenario {self.origin}: {where}: {message}")

    def get(self, section: str, key: str, default: Any = ...) -> Any:
        """The value of ``[section] key``: as given, else ``default`` if passed, else the
        schema's default (an error naming the key if it has none).
        """
        sec = self.data if section == "" else self.data.get(section, {})
        where = f"[{section}] {key}" if section else key
        if key in sec:
            return sec[key]
        if default is not ...:
            return default
        spec = SCHEMA.get(section, {}).get(key)
        if spec is None or spec.default is REQUIRED:
            raise self.error(where, "is required")
        return spec.default

    def with_overrides(self, **top: Any) -> Scenario:
        """A copy with top-level keys replaced."""
        data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in self.data.items()}
        data.update(top)
        return Scenario(data, self.origin)


def _check_value(scn: Scenario, where: str, spec: Key, value: Any) -> None:
    test, what = _CHECKS[spec.kind]
    if not test(value):
        unit = f" [{spec.unit}]" if spec.unit else ""
        raise scn.error(where, f"must be {what}{unit} ({spec.doc}), got {value!r}")
    if spec.choices and value not in spec.choices:
        raise scn.error(where, f"must be one of {', '.join(spec.choices)}, got {value!r}")


def _check(scn: Scenario) -> None:
    top = SCHEMA[""]
    sections = sorted(set(SCHEMA) - {""})
    for key, value in scn.data.items():
        if key in top:
            _check_value(scn, key, top[key], value)
        elif key in SCHEMA:
            if not isinstance(value, dict):
                raise scn.error(f"[{key}]", f"must be a table (a [{key}] section), got {value!r}")
            valid = SCHEMA[key]
            for sub, v in value.items():
                if sub not in valid:
                    raise scn.error(f"[{key}] {sub}", f"unknown key; valid keys: {', '.join(sorted(valid))}")
                _check_value(scn, f"[{key}] {sub}", valid[sub], v)
        else:
            raise scn.error(
                key,
                f"unknown key or section; valid sections: {', '.join(sections)}; "
                f"valid top-level keys: {', '.join(sorted(top))}",
            )
    for key in top:
        if top[key].default is REQUIRED and key not in scn.data:
            raise scn.error(key, "is required")
    for sec in ("robot", "impedance"):
        if sec not in scn.data:
            raise scn.error(f"[{sec}]", "section is required")
    for sub in ("force", "motion"):
        prof = scn.data.get("impedance", {}).get(sub)
        if isinstance(prof, dict):
            for k, v in prof.items():
                if k not in PROFILE:
                    raise scn.error(f"[impedance.{sub}] {k}", f"unknown key; valid keys: {', '.join(sorted(PROFILE))}")
                _check_value(scn, f"[impedance.{sub}] {k}", PROFILE[k], v)


def _data_dir():
    return resources.files("robust_impedance.studies.scenarios") / "data"


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.name[:-5] for p in _data_dir().iterdir() if p.name.endswith(".toml"))


def load_scenario(source: str | Path | Mapping) -> Scenario:
    """A scenario from a shipped name (``"paper_elastic"``), a ``.toml`` path, or a dict.

    Raises:
        ScenarioError: missing or unreadable file, TOML syntax, unknown sections or keys
            (listing the valid ones), values of the wrong kind, missing required keys.
    """
    if isinstance(source, Mapping):
        scn = Scenario(dict(source))
    else:
        src = str(source)
        path = Path(src)
        if not path.is_file() and not src.endswith(".toml"):
            shipped = _data_dir() / f"{src}.toml"
            if not shipped.is_file():
                raise ScenarioError(
                    f"unknown scenario {src!r}; shipped: {', '.join(list_scenarios())}, or a path to a .toml file"
                )
            path = Path(str(shipped))
        scn = Scenario(_read(path), str(path))
    scn = _extended(scn, () if scn.origin == "<dict>" else (str(Path(scn.origin).resolve()),))
    _check(scn)
    return scn


def _read(path: Path) -> dict:
    """A scenario file's TOML content."""
    if not path.is_file():
        raise ScenarioError(f"scenario file not found: {path}")
    try:
        return tomllib.loads(path.read_text(encoding="utf-8"))
    except UnicodeDecodeError as exc:
        raise ScenarioError(f"scenario {path}: not UTF-8 text (TOML files are UTF-8): {exc}") from None
    except OSError as exc:
        raise ScenarioError(f"scenario {path}: cannot be read: {exc}") from None
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"scenario {path}: not valid TOML: {exc}") from exc


def _extended(scn: Scenario, seen: tuple[str, ...]) -> Scenario:
    """The scenario with its ``extends`` base merged under it (tables key by key, recursively;
    other values replaced; the base's ``name`` not inherited). Bases may extend bases.
    """
    ref = scn.data.get("extends")
    if ref is None:
        if "unset" in scn.data:
            raise scn.error("unset", "removes keys of a base scenario: it goes with extends")
        return scn
    if not isinstance(ref, str):
        raise scn.error("extends", f"must be a string (a shipped name or a path), got {ref!r}")
    if ref.endswith(".toml"):
        path = Path(ref) if Path(ref).is_absolute() else scn.folder / ref
    else:
        path = Path(str(_data_dir() / f"{ref}.toml"))
        if not path.is_file():
            raise scn.error("extends", f"unknown scenario {ref!r}; shipped: {', '.join(list_scenarios())}")
    key = str(path.resolve())
    if key in seen:
        raise scn.error("extends", f"scenarios extend each other in a cycle: {' -> '.join((*seen, key))}")
    base = _extended(Scenario(_read(path), str(path)), (*seen, key))
    data = {k: v for k, v in base.data.items() if k not in ("name", "extends")}
    own = {k: v for k, v in scn.data.items() if k not in ("extends", "unset")}
    data = _unset(scn, data, scn.data.get("unset", []))
    plant = own.get("plant")
    if isinstance(plant, Mapping) and plant.get("at") is not None:
        data = {k: v for k, v in data.items() if k != "plant"}  # the vertex, whatever the base's plant says
    return Scenario(_merge(_without_replaced_gains(data, own), own), scn.origin)


def _unset(scn: Scenario, base: dict, keys: Any) -> dict:
    """The base without the dotted keys of ``unset`` (``"task.approach_speed"``, ``"plant"``):
    how an extending scenario removes what it cannot override (a base's ``approach_speed``
    under its own ``allowed_impact``).

    Raises:
        ScenarioError: ``unset`` is not a list of dotted names, or names a key the base lacks.
    """
    if not isinstance(keys, list) or not all(isinstance(k, str) and k for k in keys):
        raise scn.error(
            "unset", f"must be a list of dotted keys of the base, e.g. ['task.approach_speed'], got {keys!r}"
        )
    out = copy.deepcopy(base)
    for dotted in keys:
        *path, last = dotted.split(".")
        table: Any = out
        for part in path:
            table = table.get(part) if isinstance(table, dict) else None
        if not isinstance(table, dict) or last not in table:
            raise scn.error("unset", f"{dotted!r} is not a key of the base scenario")
        del table[last]
    return out


#: The gains ``[controller] design = "auto"`` picks.
DESIGNED_GAINS = ("D", "eps", "boundary_layer", "null_damping", "null_boundary_layer")


def _without_replaced_gains(base: dict, own: dict) -> dict:
    """The base without the gains the extending scenario replaces: its ``design = "auto"``
    drops the base's hand gains; its own hand gains drop the base's ``design``.
    """
    mine, theirs = own.get("controller"), base.get("controller")
    if not (isinstance(mine, dict) and isinstance(theirs, dict)):
        return base
    if mine.get("design") is not None:
        theirs = {k: v for k, v in theirs.items() if k not in DESIGNED_GAINS}
    elif any(k in mine for k in DESIGNED_GAINS):
        theirs = {k: v for k, v in theirs.items() if k != "design"}
    return {**base, "controller": theirs}


def _merge(base: Mapping[str, Any], over: Mapping[str, Any]) -> dict[str, Any]:
    out = dict(base)
    for key, value in over.items():
        if isinstance(value, Mapping) and isinstance(out.get(key), Mapping):
            out[key] = _merge(out[key], value)
        else:
            out[key] = value
    return out


def dump_toml(data: Mapping[str, Any]) -> str:
    """TOML text of a scenario dict (tables, arrays of tables, numbers, strings, booleans and
    lists of them): how a scenario with frozen gains is written (``robust-impedance check --write``).
    """
    import json

    def value(v: Any) -> str:
        if isinstance(v, bool):
            return "true" if v else "false"
        if isinstance(v, (int, float, str)):
            return json.dumps(v)
        if isinstance(v, (list, tuple)):
            return "[" + ", ".join(value(x) for x in v) + "]"
        if isinstance(v, Mapping):
            return "{ " + ", ".join(f"{json.dumps(str(k))} = {value(x)}" for k, x in v.items()) + " }"
        raise ScenarioError(f"cannot write {type(v).__name__} {v!r} as TOML")

    lines: list[str] = []

    def table(prefix: str, d: Mapping[str, Any]) -> None:
        scalars = {k: v for k, v in d.items() if not isinstance(v, Mapping) and not _tables(v)}
        if prefix:
            lines.append(f"\n[{prefix}]")
        lines.extend(f"{json.dumps(str(k))} = {value(v)}" for k, v in scalars.items())
        for k, v in d.items():
            name = f"{prefix}.{json.dumps(str(k))}" if prefix else json.dumps(str(k))
            if isinstance(v, Mapping):
                table(name, v)
            elif _tables(v):
                for item in v:
                    lines.append(f"\n[[{name}]]")
                    lines.extend(f"{json.dumps(str(kk))} = {value(vv)}" for kk, vv in item.items())

    table("", data)
    return "\n".join(lines) + "\n"


def _tables(v: Any) -> bool:
    return isinstance(v, list) and bool(v) and all(isinstance(x, Mapping) for x in v)
