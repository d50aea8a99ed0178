"""The scenario schema (:data:`SCHEMA`): every section and key, its kind (the check), unit,
default and meaning; a key that feeds a configuration value takes its default (and, without a
wording of its own, its unit and doc) from that value's field (:func:`_derived`).
"""

from __future__ import annotations

import dataclasses
import inspect
import math
import numbers
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

from robust_impedance.arm.bounds import Uncertainty
from robust_impedance.controllers.contact_task import ContactTask
from robust_impedance.controllers.impedance import compensator_gains
from robust_impedance.controllers.narrowing import NarrowingConfig
from robust_impedance.controllers.references import MinimumJerk
from robust_impedance.controllers.vsmrc_config import VSMRCConfig
from robust_impedance.errors import ConfigurationError
from robust_impedance.loop.environments import ElasticWall, RigidWall
from robust_impedance.loop.faults import Faults
from robust_impedance.loop.simulation import Envelope, Integration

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


def _derived(
    owner: Callable[..., Any], name: str, kind: str, unit: str = "", doc: str = "", choices: tuple[str, ...] = ()
) -> Key:
    """The key of a configuration field or constructor argument ``owner``'s ``name``: its
    default is the owner's own (written once, there), and its unit and doc the field's
    metadata (:func:`robust_impedance._config.setting`) where the scenario's wording gives none.
    """
    default = inspect.signature(owner).parameters[name].default
    if default is inspect.Parameter.empty:
        default = REQUIRED
    meta: Mapping[str, Any] = {}
    if dataclasses.is_dataclass(owner):
        meta = next(f.metadata for f in dataclasses.fields(owner) if f.name == name)
    path = f"{owner.__module__}:{owner.__qualname__}"
    return Key(kind, default, unit or meta.get("unit", ""), doc or meta.get("doc", ""), choices, (path, name))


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
        "armature": Key("numbers", None, "kg m^2", "rotor inertia per joint on M's diagonal (one number or n)"),
    },
    "initial": {
        "q": Key("numbers", None, "rad", "initial joint positions (default: neutral)"),
        "v": Key("numbers", 0.0, "rad/s", "initial joint velocities"),
        "position": Key("numbers", None, "m", "two-link only: initial tip (x, y), solved in closed form"),
        "elbow": Key("string", "down", doc="two-link only: branch for 'position'", choices=("down", "up")),
    },
    "uncertainty": {
        "parameterization": _derived(
            Uncertainty, "parameterization", "string", doc="box parameterisation", choices=("physical", "dynamic")
        ),
        "bodies": Key("table", None, doc="body -> {mass, com, inertia} intervals"),
        "payloads": Key("tables", None, doc="payload intervals: frame, mass, com, inertia"),
        "disturbance": Key("numbers", None, "N m", "bound δf̃ per joint"),
        "nominal": Key("table", None, doc="parameter -> the controller's nominal value"),
        "narrow": Key("bool", False, doc="narrow the box along the run and let the gains follow it (D25, D26)"),
        "narrow_errors": Key(
            "table",
            None,
            "rad, rad/s, N, N m",
            "{position, velocity, force, torque}: bounds on the readings' and the torque's errors, from which each "
            "window's ε follows (default: the [faults]' own; unused with narrow_epsilon)",
        ),
        **{
            f"narrow_{name}": _derived(NarrowingConfig, name, kind)
            for name, kind in (
                ("epsilon", "positive"),
                ("sigmas", "positive"),
                ("window", "count"),
                ("every", "positive"),
                ("latency", "nonneg"),
                ("designs", "index"),
                ("shrink", "positive"),
                ("blend", "nonneg"),
                ("variation", "positive"),
            )
        },  # fmt: skip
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
        "joint_friction": Key(
            "bool", False, doc="with engine = 'mujoco': the URDF's joint friction and damping in MuJoCo's joints"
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
        "friction": _derived(ElasticWall, "friction", "nonneg", doc="Coulomb coefficient μ"),
        "damping": _derived(ElasticWall, "damping", "nonneg", unit="N s/m", doc="b_e of an elastic wall"),
        "velocity_scale": _derived(
            ElasticWall, "velocity_scale", "positive", unit="m/s", doc="v_s of the regularised sgn"
        ),
        "baumgarte": _derived(RigidWall, "baumgarte", "nonneg", unit="1/s", doc="rigid-wall drift stabilisation rate"),
        "bilateral": _derived(
            RigidWall, "bilateral", "bool", doc="rigid wall: hold the point on the plane (eq 34) or let it leave"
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
        "F1": _derived(compensator_gains, "F1", "numbers", unit="1/s", doc="switching gain"),
        "F2": _derived(compensator_gains, "F2", "numbers", doc="switching gain"),
        "D": Key("numbers", None, "N s/m", "gain on s (diagonal; required for vsmrc)"),
        "eps": Key("nonneg", None, "N", "ε (required for vsmrc)"),
        "boundary_layer": _derived(VSMRCConfig, "boundary_layer", "numbers", doc="Δ per task axis"),
        "bound": _derived(VSMRCConfig, "bound", "string", doc="the robust bound", choices=("composed", "lumped")),
        "period": _derived(VSMRCConfig, "period", "positive"),
        "z0": _derived(VSMRCConfig, "z0", "string", doc="compensator start", choices=("surface", "zero")),
        "posture_gain": _derived(VSMRCConfig, "posture_gain", "nonneg", doc="K_ν of the null-space posture velocity"),
        "null_damping": _derived(VSMRCConfig, "null_damping", "nonneg", doc="D_N"),
        "null_boundary_layer": _derived(VSMRCConfig, "null_boundary_layer", "nonneg", doc="Δ_N"),
        "min_singular_value": _derived(VSMRCConfig, "min_singular_value", "positive"),
        "expected_loop_rate_failure": _derived(
            VSMRCConfig,
            "expected_loop_rate_failure",
            "string",
            doc="why the gains are expected to fail the loop-rate check at the start (the paper's continuous-time "
            "gains): the run records a note instead of warning; `check` still fails; ignored with design = 'auto', "
            "whose gains are certified",
        ),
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
        "design_variation": Key(
            "positive",
            None,
            "N m/s",
            "with [faults] noise: scale the designed gains until the torque's total variation a second that the "
            "readings' noise makes stays within this, per joint (docs/derivations.md D22; no rate limit is set); "
            "unset: not",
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
        "torque_limit": _derived(
            VSMRCConfig,
            "torque_limit",
            "numbers_or_string",
            doc="per-joint |τ| limit: 'urdf' (the effort limits), 'none', or numbers",
        ),
        "torque_rate_limit": _derived(
            VSMRCConfig, "torque_rate_limit", "numbers", doc="per-joint |dτ/dt| limit (Franka: 1000)"
        ),
        "anti_windup": _derived(
            VSMRCConfig, "anti_windup", "bool", doc="hold the compensator while a limit changes the torque"
        ),
    },
    "simulation": {
        "substeps": _derived(Integration, "substeps", "count"),
        "sensor_noise": _derived(Faults, "force_noise", "nonneg", doc="σ of Gaussian force noise"),
        "sensor_bias": _derived(Faults, "force_bias", "numbers", doc="force bias per task axis"),
        "seed": _derived(Faults, "seed", "integer", doc="noise seed"),
        "disturbance": Key("table", None, "N m", "{amplitude, frequency, offset}: f̃(t) per joint"),
    },
    "faults": {
        "force_noise": _derived(Faults, "force_noise", "numbers"),
        "moment_noise": _derived(Faults, "moment_noise", "nonneg"),
        "force_bias": _derived(Faults, "force_bias", "numbers"),
        "force_filter": _derived(Faults, "force_filter", "positive"),
        "position_noise": _derived(Faults, "position_noise", "nonneg"),
        "position_resolution": _derived(Faults, "position_resolution", "positive"),
        "velocity_noise": _derived(Faults, "velocity_noise", "nonneg"),
        "velocity": _derived(
            Faults,
            "velocity",
            "string",
            choices=("sensor", "difference"),
        ),
        "velocity_filter": _derived(Faults, "velocity_filter", "positive"),
        "sensing_delay": _derived(Faults, "sensing_delay", "index"),
        "force_delay": _derived(Faults, "force_delay", "index"),
        "actuation_latency": _derived(Faults, "actuation_latency", "nonneg"),
        "drop_rate": _derived(Faults, "drop_rate", "probability"),
        "late_rate": _derived(Faults, "late_rate", "probability"),
        "late_by": _derived(Faults, "late_by", "nonneg"),
        "miss_rate": _derived(Faults, "miss_rate", "probability"),
        "saturate": _derived(Faults, "saturate", "bool"),
        "seed": _derived(Faults, "seed", "integer"),
        "noise": _derived(Faults, "noise", "string", choices=("gaussian", "bounded")),
    },
    "sweep": {
        "samples": Key("index", 16, doc="interior (Sobol) samples of the box", param=(_SWEEP, "samples")),
        "vertices": Key("numbers_or_string", "all", doc="'all' physical vertices, or at most this many"),
        "controllers": Key("any", None, doc="controller types (default vsmrc, vsmrc_no_robust, nominal)"),
        "vary": Key("table", None, doc="'section.key' -> [lo, hi] (Sobol) or [lo, hi, n] (a grid)"),
        "map": Key("any", None, doc="the pass/fail map's two parameters, e.g. ['link2.mass', 'environment.stiffness']"),
        "seed": Key("integer", 0, doc="the sweep's seed", param=(_SWEEP, "seed")),
        "time_limit": Key("positive", None, unit="s", doc="wall-clock limit per sample", param=(_SWEEP, "time_limit")),
        "duration": Key(
            "positive", None, unit="s", doc="run length (default: the scenario's)", param=(_SWEEP, "duration")
        ),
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
        "refuse_impact": Key(
            "bool",
            False,
            doc="refuse an approach_speed whose predicted impact (the box's heaviest plant, the designed B) is past "
            "the allowed one (3 |F_d|, or allowed_impact); by default it is warned",
        ),
        "contact_threshold": _derived(ContactTask, "contact_threshold", "positive"),
        "contact_hold": _derived(ContactTask, "contact_hold", "positive"),
        "ramp_time": _derived(ContactTask, "ramp_time", "positive"),
        "settle_tolerance": _derived(ContactTask, "settle_tolerance", "positive"),
        "settle_hold": _derived(ContactTask, "settle_hold", "positive"),
        "force_filter": _derived(ContactTask, "force_filter", "nonneg"),
        "slide": Key("numbers", None, "m, rad", "the slide's offset per task axis (0 on the normal)"),
        "slide_duration": _derived(ContactTask, "slide_duration", "positive"),
        "release_time": _derived(ContactTask, "release_time", "positive"),
        "retract_speed": _derived(ContactTask, "retract_speed", "positive"),
        "retract_height": _derived(ContactTask, "retract_height", "positive"),
        "approach_distance": _derived(
            ContactTask,
            "approach_distance",
            "positive",
        ),
        "settle_limit": _derived(
            ContactTask,
            "settle_limit",
            "positive",
        ),
        "side_force_limit": _derived(
            ContactTask,
            "side_force_limit",
            "positive",
        ),
    },
    "envelope": {
        "task_error": _derived(Envelope, "task_error", "positive"),
        "rotation_error": _derived(Envelope, "rotation_error", "positive"),
        "torque_factor": _derived(Envelope, "torque_factor", "positive"),
        "joint_limits": _derived(Envelope, "joint_limits", "bool"),
        "velocity_factor": _derived(Envelope, "velocity_factor", "positive"),
        "force_error": _derived(
            Envelope,
            "force_error",
            "positive",
        ),
        "force_factor": _derived(Envelope, "force_factor", "positive"),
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
    "t0": _derived(MinimumJerk, "t0", "number", unit="s", doc="start time"),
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


#: The gains ``[controller] design = "auto"`` picks.
DESIGNED_GAINS = ("D", "eps", "boundary_layer", "null_damping", "null_boundary_layer")
