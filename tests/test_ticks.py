"""Time-aware ticks: the compensator integrates the real interval (the exact zero-order hold),
a repeated tick returns what it gave, a tick at or before the previous one with other inputs
is refused naming the times, and a late tick is integrated and flagged."""

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.studies.scenarios import build


@pytest.fixture
def held():
    """paper_rigid's controller (A = diag(0, -10): an integrating compensator) at a frozen state,
    after its references have settled (t >= 1.5 s), so that the compensator's input is constant."""
    b = build("paper_rigid")
    ctl = b.controller
    ctl.torque_limit = None  # the compensator alone (a limited tick would hold it: anti-windup)
    q, v, F = b.q0, np.array([0.05, -0.02]), np.array([12.0, 1.0])
    ctl.reset(2.0, q, v, F)
    return ctl, q, v, F


def test_a_repeated_tick_returns_the_same_torque_and_leaves_z(held):
    ctl, q, v, F = held
    tau0 = ctl.compute(2.0, q, v, F)
    z = ctl.z.copy()
    tau1, rec = ctl.compute(2.0, q.copy(), v.copy(), F.copy(), diagnostics=True)
    np.testing.assert_array_equal(tau0, tau1)
    np.testing.assert_array_equal(ctl.z, z)


def test_other_inputs_at_the_same_time_and_time_going_back_are_refused(held):
    ctl, q, v, F = held
    ctl.compute(2.0, q, v, F)
    with pytest.raises(ri.errors.TimingError, match=r"the same time with other inputs \(t = 2.0 s\)"):
        ctl.compute(2.0, q, v, F + 1.0)
    ctl.compute(2.001, q, v, F)
    with pytest.raises(ri.errors.TimingError, match=r"t = 2.0005 s\) is a time before the previous tick \(t = 2.001 s"):
        ctl.compute(2.0005, q, v, F)


def test_a_late_tick_integrates_the_real_interval_exactly(held):
    """At a frozen state the compensator's input is constant, so one 3-period interval must
    give the z of three 1-period ticks (the exact zero-order hold), not of one period."""
    ctl, q, v, F = held
    b = build("paper_rigid")
    twin = b.controller
    twin.torque_limit = None
    twin.reset(2.0, q, v, F)
    T = ctl.period
    ctl.compute(2.0, q, v, F)
    twin.compute(2.0, q, v, F)
    for k in (1, 2, 3):
        twin.compute(2.0 + k * T, q, v, F)
    _, rec = ctl.compute(2.0 + 3 * T, q, v, F, diagnostics=True)
    np.testing.assert_allclose(rec.z, twin.state.z_prev, rtol=1e-12, atol=1e-12)
    assert rec.interval == pytest.approx(3 * T) and rec.interval > ctl.gap_factor * T  # late: flagged


def test_the_run_records_each_tick_interval():
    run = ri.run_scenario("paper_elastic", duration=0.01)
    assert np.isnan(run.interval[0]) and np.allclose(run.interval[1:], 1e-3)
