"""The reference of every scenario key (:func:`key_reference`, ``docs/scenario-keys.md``),
generated from :data:`~robust_impedance.studies.scenarios.schema.SCHEMA`, whose defaults,
units and docs come from the configuration values' fields.
"""

from __future__ import annotations

import json

from robust_impedance.studies.scenarios.schema import PROFILE, REQUIRED, SCHEMA, Key


def _cell(spec: Key) -> tuple[str, str]:
    if spec.default is REQUIRED:
        default = "required"
    elif spec.default is None:
        default = "none"
    else:
        default = f"`{json.dumps(spec.default, default=repr)}`"
    kind = spec.kind + (f" ({' / '.join(spec.choices)})" if spec.choices else "")
    return kind, default


def key_reference() -> str:
    """Markdown tables of every scenario key, section by section: its kind, unit, default and
    meaning, and the configuration field it feeds (``docs/scenario-keys.md`` is this text;
    a test checks that it is current).
    """
    out = [
        "# Scenario keys",
        "",
        "Generated from the scenario schema (`robust_impedance.studies.scenarios.schema.SCHEMA`) by",
        "`robust_impedance.studies.scenarios.key_reference.key_reference()`; do not edit by hand (a test",
        "fails when this file and the schema differ). A key that feeds a configuration value",
        "(`VSMRCConfig`, `Faults`, `ContactTask`, ...) takes its default from that value's field.",
    ]
    for section, keys in [*SCHEMA.items(), ("profile ([impedance.force], [impedance.motion])", PROFILE)]:
        out += [
            "",
            f"## {'[' + section + ']' if section and not section.startswith('profile') else section or 'top level'}",
            "",
        ]
        out += ["| key | kind | unit | default | meaning | from |", "|---|---|---|---|---|---|"]
        for key, spec in keys.items():
            kind, default = _cell(spec)
            source = f"`{spec.param[0].rsplit(':', 1)[-1]}.{spec.param[1]}`" if spec.param else ""
            doc = spec.doc.replace("|", "\\|")
            out.append(f"| `{key}` | {kind} | {spec.unit} | {default} | {doc} | {source} |")
    return "\n".join(out) + "\n"
