"""From a :class:`Scenario` to the objects of a run, and running it."""

from __future__ import annotations

from robust_impedance.studies.scenarios.builder import (  # noqa: F401 (the module's names, here as before the split)
    CONTROLLERS,
    Built,
    _conditions,
    _controller,
    _custom_controller,
    _left_out,
    _raised_box,
    _run_plant,
    build,
    controller_factory,
    narrowed_for_tolerance,
    predict_accuracy,
    tolerance_of,
    trade,
)
from robust_impedance.studies.scenarios.design_cache import (  # noqa: F401 (the module's names, here as before the split)
    _DESIGNS,
    DESIGN_CACHE_SIZE,
    _designed_controller,
    _landing_cause,
    _rate_fit,
    clear_design_cache,
    design_key,
    force_path_stiffness,
)
from robust_impedance.studies.scenarios.reading import (  # noqa: F401 (the module's names, here as before the split)
    _disturbance,
    _envelope,
    _faults,
    _floats,
    _given_or,
    _path,
    _required,
    reading_ages,
    settle_for,
)
from robust_impedance.studies.scenarios.runs import (  # noqa: F401 (the module's names, here as before the split)
    compare,
    compare_runs,
    frozen_scenario,
    run_scenario,
)
from robust_impedance.studies.scenarios.scenario_arm import (  # noqa: F401 (the module's names, here as before the split)
    _heaviest,
    _initial_state,
    _plant,
    _plant_at_point,
    scenario_robot,
    scenario_uncertainty,
    two_link_ik,
)
from robust_impedance.studies.scenarios.scenario_task import (  # noqa: F401 (the module's names, here as before the split)
    _TASK_KEYS,
    _TILT_WARNING,
    SETTLE_SIGMAS,
    ExpectedSurface,
    _designed_speed,
    _elastic_stiffness,
    _environment,
    _impedance,
    _landing_past_effort,
    _predicted,
    _profile,
    _settle_above_noise,
    _task,
    _task_frame,
    expected_surface,
)
