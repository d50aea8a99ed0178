"""Reading and checking scenario files (TOML), against one typed schema.

:data:`SCHEMA` describes every section and key: its kind (the check), unit, default and
meaning. The loader checks a file against it (every error names the file, the section and
the key, says what is allowed and what was given), and the builder takes its defaults from
it (:meth:`Scenario.get`), so a default is written once: a key that feeds a configuration
field or a constructor argument takes that one's default (:attr:`Key.param` names it).

The schema is :mod:`~robust_impedance.studies.scenarios.keys`, the reading
:mod:`~robust_impedance.studies.scenarios.loading`; this module gives their names, as before.
"""

from __future__ import annotations

from robust_impedance.studies.scenarios.keys import (  # noqa: F401 (the module's names, here as before the split)
    _CHECKS,
    _SWEEP,
    DESIGNED_GAINS,
    PROFILE,
    PROFILE_KEYS,
    REQUIRED,
    SCHEMA,
    Key,
    ScenarioError,
    _derived,
    _is_number,
    _numbers,
)
from robust_impedance.studies.scenarios.loading import (  # noqa: F401 (the module's names, here as before the split)
    Scenario,
    _check,
    _check_value,
    _data_dir,
    _extended,
    _merge,
    _read,
    _tables,
    _unset,
    _without_replaced_gains,
    dump_toml,
    list_scenarios,
    load_scenario,
)
