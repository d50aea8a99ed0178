"""The controller's run state is explicit: snapshot, restore and fork (the tick layer)."""

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.loop.plants import PinocchioPlant
from robust_impedance.studies.scenarios import build


def _inputs(b, ticks: int):
    """The (t, q, q̇, F) a controller sees over ``ticks`` ticks of its scenario's plant."""
    ctl = b.controller.fork()
    plant = PinocchioPlant(b.plant, b.environment, max_step=ctl.period / 2)
    plant.reset(b.q0, b.v0)
    out = []
    for k in range(ticks):
        meas = plant.sense()
        t = k * ctl.period
        tau = ctl.compute(t, meas.q, meas.v, meas.F)
        out.append((t, meas.q.copy(), meas.v.copy(), meas.F.copy()))
        plant.step(tau, ctl.period)
    return out


@pytest.fixture(scope="module", params=["vsmrc", "nominal"])
def paper(request):
    b = build("paper_elastic", controller=request.param)
    return b, _inputs(b, 400)


def test_snapshot_mid_run_restore_gives_bit_equal_torques(paper):
    b, inputs = paper
    ctl = b.controller.fork()
    for t, q, v, F in inputs[:150]:
        ctl.compute(t, q, v, F)
    snap = ctl.snapshot()
    first = [ctl.compute(t, q, v, F) for t, q, v, F in inputs[150:]]
    ctl.restore(snap)
    again = [ctl.compute(t, q, v, F) for t, q, v, F in inputs[150:]]
    ctl.restore(snap)  # the same snapshot a second time: restore took a copy
    third = [ctl.compute(t, q, v, F) for t, q, v, F in inputs[150:]]
    for a, b_, c in zip(first, again, third, strict=True):
        assert np.array_equal(a, b_) and np.array_equal(a, c)
    assert not np.array_equal(first[0], first[-1])  # the run moved on: the test can fail


def test_forks_run_side_by_side_as_one_controller_alone(paper):
    b, inputs = paper
    alone = b.controller.fork()
    ref = [alone.compute(t, q, v, F) for t, q, v, F in inputs]
    one, two = b.controller.fork(), b.controller.fork()
    # interleaved, and the second half a tick behind: each fork keeps its own z, interval, posture
    got_one, got_two = [], []
    for k, (t, q, v, F) in enumerate(inputs):
        got_one.append(one.compute(t, q, v, F))
        if k:
            got_two.append(two.compute(*inputs[k - 1]))
    got_two.append(two.compute(*inputs[-1]))
    for r, a, c in zip(ref, got_one, got_two, strict=True):
        assert np.array_equal(r, a) and np.array_equal(r, c)


def test_snapshot_is_a_deep_copy_and_restore_checks_its_type(paper):
    b, inputs = paper
    ctl = b.controller.fork()
    t, q, v, F = inputs[0]
    ctl.compute(t, q, v, F)
    snap = ctl.snapshot()
    for k in range(1, 20):
        ctl.compute(*inputs[k])
    assert snap.t_last == t and ctl.state.t_last == inputs[19][0]
    assert all(not np.shares_memory(a, b_) for a, b_ in zip(snap.last_in, ctl.state.last_in, strict=True))
    other = build("paper_elastic", controller="nominal" if isinstance(ctl, ri.VSMRCController) else "vsmrc")
    with pytest.raises(ri.ConfigurationError, match="restore takes a"):
        ctl.restore(other.controller.snapshot())


def test_vsmrc_state_holds_what_the_tick_integrates(paper):
    b, inputs = paper
    if not isinstance(b.controller, ri.VSMRCController):
        pytest.skip("the compensator is VSMRC's")
    ctl = b.controller.fork()
    for t, q, v, F in inputs[:10]:
        _, d = ctl.compute(t, q, v, F, diagnostics=True)
    st = ctl.state
    assert isinstance(st, ri.VSMRCState)
    np.testing.assert_array_equal(st.z_prev, d.z)  # the z this tick used
    np.testing.assert_array_equal(ctl.z, st.z)  # the property reads the state
    assert st.reaching is ctl.reaching and st.interval == pytest.approx(ctl.period)
