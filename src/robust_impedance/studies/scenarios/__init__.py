"""Scenarios: a whole experiment (arm, uncertainty, impedance, controller, environment,
references, duration) described as data, so any URDF arm can be run against a wall from a
TOML file without writing Python.

The paper's two simulations (section 4) ship as ``paper_elastic`` and ``paper_rigid``, and a
Panda pressing on and sliding along a table as ``panda_wall``; :func:`load_scenario` takes one
of these names or a path. A run goes scenario -> :func:`build` (robot, bounds, controller,
environment) -> :func:`~robust_impedance.loop.simulation.simulate` -> :class:`Run`.

The project's choice of references for the paper (it prints none; docs/derivations.md D12): the tip starts
at rest on the undeformed surface at y = 0 on the elbow-down branch (q2 > 0); y_d goes
0 -> 0.4 m by a minimum-jerk profile over 1.5 s, then holds; F_fd goes 0 -> 40 N by a
minimum-jerk profile over 0.5 s, then holds (on the elastic wall x_fd = d + F_fd / k_e,
eq 32); 3 s in all; control period 1 ms.
"""

from robust_impedance.studies.scenarios.build import Built, build, compare, compare_runs, run_scenario
from robust_impedance.studies.scenarios.schema import Scenario, ScenarioError, list_scenarios, load_scenario

__all__ = [
    "Built",
    "Scenario",
    "ScenarioError",
    "build",
    "compare",
    "compare_runs",
    "list_scenarios",
    "load_scenario",
    "run_scenario",
]
