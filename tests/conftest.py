"""Shared fixtures: robots are loaded once per session (URDF parsing is the slow part)."""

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
