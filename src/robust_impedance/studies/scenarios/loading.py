"""Reading a scenario file (TOML) against the schema: :func:`load_scenario` (a shipped name, a
path or a mapping), ``extends`` and ``unset``, every error naming the file, the section and
the key; and :func:`dump_toml`, how a scenario is written back.
"""

from __future__ import annotations

import copy
import tomllib
from collections.abc import Mapping
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any

from robust_impedance.studies.scenarios.keys import (
    _CHECKS,
    DESIGNED_GAINS,
    PROFILE,
    REQUIRED,
    SCHEMA,
    Key,
    ScenarioError,
)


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
    if path.suffix.lower() in (".urdf", ".xacro", ".xml", ".mjcf", ".sdf"):
        raise ScenarioError(
            f"{path} is a robot description, not a scenario: `robust-impedance init {path} > {path.stem}.toml` "
            f"writes a scenario for it (its [robot] source = the file), which `run` and `check` take"
        )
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
