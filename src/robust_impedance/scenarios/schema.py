"""Reading and checking scenario files (TOML).

Every error names the file, the key (``[controller] eps``) and what is wrong with it. The
keys, their types and defaults are those of :data:`SCHEMA`; ``robust-impedance run --help``
and the shipped files under ``scenarios/data/`` show them in use.
"""

from __future__ import annotations

import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from ..errors import ConfigurationError

#: section -> {key: description}; a key not listed here is an error.
SCHEMA: dict[str, dict[str, str]] = {
    "": {
        "name": "short name",
        "description": "one line",
        "duration": "run length [s]",
        "settle_time": "start of the 'settled' window for metrics [s]",
    },
    "robot": {
        "source": "URDF path, example-robot-data name or 'planar_two_link'",
        "frame": "end-effector frame",
        "task": "task axes (list of x, y, z, rx, ry, rz) or a preset",
        "locked_joints": "name -> value",
        "gravity": "[m/s^2], 3 numbers",
        "package_dirs": "list of folders",
    },
    "initial": {
        "q": "initial joint positions [rad]",
        "v": "initial joint velocities [rad/s]",
        "elbow": "two-link only: 'down' or 'up' branch for 'position'",
        "position": "two-link only: initial tip (x, y) [m], solved in closed form",
    },
    "uncertainty": {
        "parameterization": "'physical' or 'dynamic'",
        "bodies": "body -> intervals",
        "payloads": "list of payload intervals",
        "disturbance": "δf̃ per joint [N m]",
        "nominal": "parameter -> nominal value",
    },
    "plant": {
        "set": "body -> {mass, com, inertia}",
        "scale": "body -> factor",
        "payload": "list of payloads",
        "at": "'reference' (the robot as loaded) or 'vertex' (the uncertainty box's corner at hi)",
    },
    "environment": {
        "type": "free, elastic or rigid",
        "point": "a point of the surface [m] or 'initial'",
        "normal": "unit normal into the wall",
        "stiffness": "k_e [N/m]",
        "friction": "μ",
        "damping": "b_e [N s/m]",
        "velocity_scale": "v_s of the regularised sgn [m/s]",
        "baumgarte": "rigid-wall drift stabilisation rate [1/s]",
        "bilateral": "rigid wall: hold the point on the plane (the paper's constraint) or let it leave",
    },
    "impedance": {
        "form": "hybrid, constrained or general",
        "force_axes": "task axes under force control",
        "Mm": "desired inertia (diagonal per task axis)",
        "Bm": "desired damping",
        "Km": "desired stiffness",
        "Kf": "general form only: force gain (diagonal)",
        "stiffness": "hybrid: K_e [N/m] (default: the wall's)",
        "surface": "surface coordinate per force axis [m] (default: the wall's)",
        "force": "F_fd profile on the force axes",
        "motion": "x_pd profile on the motion axes",
    },
    "controller": {
        "type": "vsmrc or nominal",
        "A": "compensator matrix (diagonal)",
        "F1": "switching gain",
        "F2": "switching gain",
        "D": "gain on s (diagonal)",
        "eps": "ε [N]",
        "boundary_layer": "Δ per task axis",
        "bound": "composed or lumped",
        "period": "control period [s]",
        "z0": "surface or zero",
        "posture_gain": "K_ν [1/s]",
        "null_damping": "D_N",
        "null_boundary_layer": "Δ_N",
        "min_singular_value": "smallest σ(J) accepted",
    },
    "simulation": {
        "substeps": "RK4 plant steps per control period",
        "sensor_noise": "σ of force noise [N]",
        "sensor_bias": "force bias per task axis [N]",
        "seed": "noise seed",
        "disturbance": "{amplitude, frequency, offset}: f̃(t) per joint [N m]",
    },
}

PROFILE_KEYS = {"profile", "start", "goal", "goal_offset", "duration", "t0", "value"}


class ScenarioError(ConfigurationError):
    """A malformed or incomplete scenario: names the file and the key."""


@dataclass
class Scenario:
    """A parsed scenario: ``data`` is the TOML content, ``origin`` where it came from."""

    data: dict
    origin: str = "<dict>"

    @property
    def name(self) -> str:
        return str(self.data.get("name", Path(self.origin).stem))

    def section(self, name: str) -> dict:
        return dict(self.data.get(name, {}))

    def error(self, where: str, message: str) -> ScenarioError:
        return ScenarioError(f"scenario {self.origin}: {where}: {message}")

    def get(self, section: str, key: str, default: Any = ..., kind: type | tuple | None = None):
        sec = self.data if section == "" else self.data.get(section, {})
        where = f"[{section}] {key}" if section else key
        if key not in sec:
            if default is ...:
                raise self.error(where, "is required")
            return default
        value = sec[key]
        if kind is not None and not isinstance(value, kind):
            names = kind.__name__ if isinstance(kind, type) else " or ".join(k.__name__ for k in kind)
            raise self.error(where, f"must be {names}, got {value!r}")
        return value

    def with_overrides(self, **top) -> Scenario:
        data = {k: (dict(v) if isinstance(v, dict) else v) for k, v in self.data.items()}
        data.update(top)
        return Scenario(data, self.origin)


def _check_keys(scn: Scenario) -> None:
    for key, value in scn.data.items():
        if isinstance(value, dict) and key in SCHEMA:
            valid = SCHEMA[key]
            for sub in value:
                if sub not in valid:
                    raise scn.error(f"[{key}] {sub}", f"unknown key; valid keys: {', '.join(sorted(valid))}")
        elif key not in SCHEMA[""]:
            raise scn.error(
                key, f"unknown key or section; valid: {', '.join(sorted(set(SCHEMA) - {''}) | set(SCHEMA['']))}"
            )
    for sub in ("force", "motion"):
        prof = scn.data.get("impedance", {}).get(sub)
        if isinstance(prof, dict):
            for k in prof:
                if k not in PROFILE_KEYS:
                    raise scn.error(
                        f"[impedance.{sub}] {k}", f"unknown key; valid keys: {', '.join(sorted(PROFILE_KEYS))}"
                    )


def _data_dir():
    return resources.files("robust_impedance.scenarios") / "data"


def list_scenarios() -> list[str]:
    """Names of the shipped scenarios."""
    return sorted(p.name[:-5] for p in _data_dir().iterdir() if p.name.endswith(".toml"))


def load_scenario(source: str | Path | Mapping) -> Scenario:
    """A scenario from a shipped name (``"paper_elastic"``), a ``.toml`` path, or a dict.

    Raises:
        ScenarioError: missing file, TOML syntax, unknown keys (listing the valid ones).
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
        if not path.is_file():
            raise ScenarioError(f"scenario file not found: {src}")
        try:
            data = tomllib.loads(path.read_text())
        except tomllib.TOMLDecodeError as exc:
            raise ScenarioError(f"scenario {path}: not valid TOML: {exc}") from exc
        scn = Scenario(data, str(path))
    _check_keys(scn)
    scn.get("", "duration", kind=(int, float))
    for sec in ("robot", "impedance", "controller"):
        if sec not in scn.data:
            raise scn.error(f"[{sec}]", "section is required")
    return scn
