"""Typed configuration values (not part of the public API).

Each component's configuration is one frozen dataclass (docs/architecture.md, "Each
component's configuration and its run-time data"). Its fields carry, in their metadata, what
a reader and the scenario schema need: the unit, the valid range, the doc line and the TOML
key (:func:`setting`); :func:`settings` reads them back, so the schema, the docs' key tables
and the checks come from one place.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Callable
from typing import Any, NamedTuple


class Setting(NamedTuple):
    """One field of a configuration value, as its metadata states it."""

    name: str
    default: Any  # dataclasses.MISSING: required
    unit: str
    range: str
    doc: str
    key: str | None  # the scenario file's key (None: not a scenario key)


def setting(
    default: Any = dataclasses.MISSING,
    *,
    doc: str,
    unit: str = "",
    range: str = "",
    key: str | None = None,
    factory: Callable[[], Any] | None = None,
    **options: Any,
) -> Any:
    """A dataclass field with its unit, valid range, doc and scenario key in its metadata
    (``options``: the other arguments of :func:`dataclasses.field`, ``compare`` say).
    """
    meta = {"doc": doc, "unit": unit, "range": range, "key": key}
    if factory is not None:
        return dataclasses.field(default_factory=factory, metadata=meta, **options)
    return dataclasses.field(default=default, metadata=meta, **options)


def settings(config_type: type) -> tuple[Setting, ...]:
    """The fields of a configuration dataclass, each with what :func:`setting` recorded."""
    out = []
    for f in dataclasses.fields(config_type):
        default = f.default
        if f.default_factory is not dataclasses.MISSING:
            default = f.default_factory()
        md = f.metadata
        out.append(Setting(f.name, default, md.get("unit", ""), md.get("range", ""), md.get("doc", ""), md.get("key")))
    return tuple(out)
