"""Shared fixtures: robots are loaded once per session (URDF parsing is the slow part); each
test file is marked with the layer it tests (docs/architecture.md), so ``pytest -m analysis``
runs that layer's tests.
"""

import os
import warnings

import numpy as np
import pytest

import robust_impedance as ri


@pytest.fixture(scope="session")
def two_link():
    return ri.paper_arm()


@pytest.fixture(scope="session")
def ur5():
    return ri.load_robot("ur5")


@pytest.fixture(scope="session")
def panda():
    return ri.load_robot("panda")


@pytest.fixture
def rng():
    return np.random.default_rng(20261214)


#: The layer each test file is about (a marker of that name; pyproject.toml lists them).
LAYERS = {
    "test_robot.py": "arm",
    "test_configuration.py": "architecture",
    "test_robot_errors.py": "arm",
    "test_bounds.py": "arm",
    "test_set_membership.py": "arm",
    "test_narrowing.py": "studies",
    "test_joints_and_names.py": "arm",
    "test_controller.py": "controllers",
    "test_ticks.py": "controllers",
    "test_fast_paths.py": "controllers",
    "test_kernel.py": "controllers",
    "test_limits.py": "controllers",
    "test_state.py": "controllers",
    "test_sampled.py": "analysis",
    "test_certificate.py": "loop",
    "test_stages.py": "loop",
    "test_faults.py": "loop",
    "test_mujoco.py": "loop",
    "test_real_loop.py": "loop",
    "test_seams.py": "loop",
    "test_correctness.py": "loop",
    "test_scenarios.py": "studies",
    "test_contact_task.py": "studies",
    "test_task_frame.py": "studies",
    "test_studies.py": "studies",
    "test_sweep.py": "studies",
    "test_template.py": "studies",
    "test_docs.py": "architecture",
    "test_viz.py": "viz",
    "test_hardware.py": "hardware",
    "test_franka_sim.py": "hardware",
    "test_cli.py": "cli",
    "test_nothing_lost.py": "cli",
    "test_bad_input.py": "cli",
    "test_examples.py": "cli",
    "test_architecture.py": "architecture",
}


def pytest_collection_modifyitems(config, items):
    for item in items:
        layer = LAYERS.get(item.path.name)
        if layer is not None:
            item.add_marker(getattr(pytest.mark, layer))


def pytest_configure(config):
    """Compile the numba kernels the scenarios share once, in the process that starts the
    suite, before its xdist workers: on a fresh clone each worker (and each CLI subprocess a
    test starts) would otherwise compile the same kernels itself; with the cache on disk
    (``cache=True``) this loads it (about a second).
    """
    if os.environ.get("PYTEST_XDIST_WORKER"):
        return  # a worker: the process that started it compiled them
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the paper's gains fail the loop-rate check: known, beside the point
        for name in ("paper_elastic", "panda_wall"):
            ri.run_scenario(name, progress=False, duration=0.01)
