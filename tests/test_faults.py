"""The simulated real loop's faults each do what they say: delays shift the readings by exactly
their ticks, a dropped sample repeats the previous reading, noise has its σ and its seed,
filters and differencing are the stated recurrences, latency integrates the held torque for its
time, late and missed ticks keep the plant on the held torque, the arm saturates at its effort.
"""

import math
from dataclasses import replace

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.loop.faults import Faults
from robust_impedance.loop.plants import PinocchioPlant
from robust_impedance.studies.scenarios import build, load_scenario

T = 1e-3


def _run(faults, name="paper_elastic", duration=0.3, **integration):
    b = build(name)
    options = b.run_options(duration=duration, progress=False, faults=faults or Faults(), v0=None)
    how = replace(b.integration, **integration)
    return b, ri.simulate(b.plant, b.controller, options, environment=b.environment, integration=how)


@pytest.mark.parametrize("d", [1, 3])
def test_a_sensing_delay_shifts_every_reading_by_exactly_its_ticks(d):
    _, run = _run(Faults(sensing_delay=d))
    # the elastic wall's force is a function of the state: F[k] is the sensor's reading at tick k
    np.testing.assert_array_equal(run.q_meas[d:], run.q[:-d])
    np.testing.assert_array_equal(run.v_meas[d:], run.v[:-d])
    np.testing.assert_array_equal(run.F_meas[d:], run.F[:-d])
    np.testing.assert_array_equal(run.q_meas[:d], np.repeat(run.q[:1], d, axis=0))  # the first one until then
    assert run.info.faults["sensing_delay"] == d


def test_the_force_may_have_its_own_delay():
    _, run = _run(Faults(force_delay=2))
    np.testing.assert_array_equal(run.q_meas, run.q)
    np.testing.assert_array_equal(run.F_meas[2:], run.F[:-2])


def test_a_dropped_sample_repeats_the_previous_reading():
    _, run = _run(Faults(drop_rate=0.3, seed=4))
    dropped = np.flatnonzero(np.any(run.q_meas != run.q, axis=1))
    assert 0.24 < len(dropped) / len(run) < 0.36  # 301 ticks, σ of the fraction 0.026
    np.testing.assert_array_equal(run.q_meas[dropped], run.q_meas[dropped - 1])
    np.testing.assert_array_equal(run.F_meas[dropped], run.F_meas[dropped - 1])
    kept = np.setdiff1d(np.arange(len(run)), dropped)
    np.testing.assert_array_equal(run.F_meas[kept], run.F[kept])


def test_force_and_moment_noise_have_their_sigma_and_their_seed():
    faults = Faults(force_noise=0.5, moment_noise=0.01, seed=7)
    _, run = _run(faults, "panda_wall", duration=0.6)
    r = run.F_meas - run.F
    trans = np.array([a in "xyz" for a in run.info.task_axes])
    n = r.shape[0] * trans.sum()
    # the sample σ of N normal draws is within 4/sqrt(2N) of σ (relative) with overwhelming odds
    assert abs(r[:, trans].std() / 0.5 - 1) < 4 / math.sqrt(2 * n)
    assert abs(r[:, ~trans].std() / 0.01 - 1) < 4 / math.sqrt(2 * r.shape[0] * (~trans).sum())
    assert abs(r.mean(axis=0)).max() < 4 * 0.5 / math.sqrt(r.shape[0])
    _, again = _run(faults, "panda_wall", duration=0.6)
    np.testing.assert_array_equal(again.F_meas, run.F_meas)  # the seed repeats the run exactly
    _, other = _run(Faults(force_noise=0.5, moment_noise=0.01, seed=8), "panda_wall", duration=0.6)
    assert not np.array_equal(other.F_meas, run.F_meas)


def test_per_axis_force_noise_and_bias():
    _, run = _run(Faults(force_noise=(0.0, 0.2), force_bias=(1.0, -2.0), seed=1))
    r = run.F_meas - run.F
    np.testing.assert_allclose(r[:, 0], 1.0, atol=1e-12)
    assert abs(r[:, 1].mean() + 2.0) < 4 * 0.2 / math.sqrt(len(run))
    assert abs(r[:, 1].std() / 0.2 - 1) < 4 / math.sqrt(2 * len(run))


def test_the_legacy_sensor_keys_are_aliases_of_the_faults():
    data = load_scenario("paper_elastic").data
    legacy = {**data, "simulation": {**data.get("simulation", {}), "sensor_noise": 0.3, "seed": 5}}
    run = ri.run_scenario(legacy, duration=0.2)
    assert run.info.faults["force_noise"] == [0.3, 0.3] and run.info.faults["seed"] == 5
    new = {**data, "faults": {"force_noise": [0.3, 0.3], "seed": 5}}
    np.testing.assert_array_equal(ri.run_scenario(new, duration=0.2).F_meas, run.F_meas)
    assert run.metadata["sensor_noise"] == 0.3  # the 0.1 mapping still says it
    both = {**data, "simulation": {"sensor_noise": 0.3}, "faults": {"force_noise": 0.1}}
    with pytest.raises(ri.ConfigurationError, match="force_noise is given twice"):
        ri.run_scenario(both, duration=0.1)


def test_encoder_quantisation_and_position_noise():
    res = 2 * math.pi / 2**14
    _, run = _run(Faults(position_resolution=res))
    counts = run.q_meas / res
    np.testing.assert_allclose(counts, np.round(counts), atol=1e-9)
    assert np.abs(run.q_meas - run.q).max() <= res / 2 + 1e-15
    _, noisy = _run(Faults(position_noise=1e-4, seed=2))
    r = (noisy.q_meas - noisy.q).ravel()
    assert abs(r.std() / 1e-4 - 1) < 4 / math.sqrt(2 * r.size)


def test_the_differenced_velocity_is_the_stated_recurrence():
    _, raw = _run(Faults(velocity="difference"))
    np.testing.assert_allclose(raw.v_meas[1:], np.diff(raw.q, axis=0) / T, rtol=1e-9, atol=1e-12)
    np.testing.assert_array_equal(raw.v_meas[0], raw.v[0])
    fc = 100.0
    _, filt = _run(Faults(velocity="difference", velocity_filter=fc))
    a = 1 - math.exp(-2 * math.pi * fc * T)
    d = np.diff(filt.q, axis=0) / T
    expected = filt.v_meas[:-1] + a * (d - filt.v_meas[:-1])
    np.testing.assert_allclose(filt.v_meas[1:], expected, rtol=1e-9, atol=1e-12)


def test_the_force_low_pass_is_a_first_order_filter():
    fc = 50.0
    _, run = _run(Faults(force_filter=fc))
    a = 1 - math.exp(-2 * math.pi * fc * T)
    expected = run.F_meas[:-1] + a * (run.F[1:] - run.F_meas[:-1])
    np.testing.assert_allclose(run.F_meas[1:], expected, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(run.F_meas[0], run.F[0])
    # sampled exactly: its step response after k ticks is that of the continuous filter
    assert (1 - a) ** 10 == pytest.approx(math.exp(-2 * math.pi * fc * 10 * T), rel=1e-12)


@pytest.mark.parametrize("latency", [0.4e-3, 1e-3, 2.5e-3])
def test_actuation_latency_integrates_the_held_torque_for_its_time(latency):
    b, run = _run(Faults(actuation_latency=latency), duration=0.05)
    # replay: the same plant, each torque switched in at its tick time + latency
    plant = PinocchioPlant(b.plant, b.environment, max_step=T / int(b.sim["substeps"]))
    plant.reset(b.q0, b.v0)
    switches = [(tk + latency, tau) for tk, tau in zip(run.t, run.tau, strict=True)]
    applied = np.zeros(b.plant.n)
    for k in range(1, len(run)):
        until = run.t[k]
        while switches and switches[0][0] < until:
            at, tau = switches.pop(0)
            if at - plant.t > 1e-12:
                plant.step(applied, at - plant.t)
            applied = tau
        plant.step(applied, until - plant.t)
        np.testing.assert_allclose(plant.state().q, run.q[k], rtol=0, atol=1e-12)
    # and it is not the run without latency
    _, ideal = _run(None, duration=0.05)
    assert np.abs(ideal.q[-1] - run.q[-1]).max() > 1e-6


def test_missed_and_late_ticks_keep_the_plant_on_the_held_torque():
    b, run = _run(Faults(miss_rate=0.1, late_rate=0.1, late_by=0.3e-3, seed=3), duration=0.2)
    dt = np.diff(run.t)
    assert len(run) < 201 and run.t[-1] == pytest.approx(0.2)
    missed = np.isclose(dt, 2 * T) | np.isclose(dt, 2 * T - 0.3e-3) | np.isclose(dt, 2 * T + 0.3e-3)
    late = np.isclose(dt, T + 0.3e-3) | np.isclose(dt, 1.3e-3 + T)
    assert missed.any() and late.any()
    np.testing.assert_allclose(run.interval[1:], dt, rtol=1e-12)  # the controller saw the real gaps
    # each recorded interval, replayed from its start with the held torque, ends where the run did
    plant = PinocchioPlant(b.plant, b.environment, max_step=T / int(b.sim["substeps"]))
    for k in range(1, len(run)):
        plant.reset(run.q[k - 1], run.v[k - 1], run.t[k - 1])
        plant.step(run.tau[k - 1], run.t[k] - run.t[k - 1])
        np.testing.assert_allclose(plant.state().q, run.q[k], rtol=0, atol=1e-12)
        np.testing.assert_allclose(plant.state().v, run.v[k], rtol=0, atol=1e-9)


def test_the_arm_saturates_at_its_own_effort():
    data = load_scenario("paper_elastic").data
    b = build({**data, "controller": {**data["controller"], "torque_limit": "none"}})  # it asks for anything
    arm = b.plant.copy()
    arm.model.effortLimit = np.array([100.0, 3.0])
    run = ri.simulate(
        arm,
        b.controller,
        ri.RunOptions(duration=0.2, q0=b.q0, progress=False, faults=Faults(saturate=True)),
        environment=b.environment,
    )
    assert np.all(np.abs(run.tau) <= [100.0, 3.0])
    assert np.all(np.abs(run.tau_cmd).max(axis=0) > [100.0, 3.0])  # it did ask for more
    clipped = np.abs(run.tau_cmd) > [100.0, 3.0]
    np.testing.assert_array_equal(np.abs(run.tau[clipped]), np.broadcast_to([100.0, 3.0], clipped.shape)[clipped])


def test_bad_faults_are_named():
    with pytest.raises(ri.ConfigurationError, match="drop_rate must be a finite number >= 0 and <= 1"):
        Faults(drop_rate=1.5)
    with pytest.raises(ri.ConfigurationError, match="late_rate needs late_by"):
        Faults(late_rate=0.1)
    with pytest.raises(ri.ConfigurationError, match="velocity_filter filters a differenced velocity"):
        Faults(velocity_filter=10.0)
    with pytest.raises(ri.ConfigurationError, match="sensing_delay must be an integer >= 0"):
        Faults(sensing_delay=-1)
    with pytest.raises(ri.ConfigurationError, match="late_by 0.002 s must be shorter than the period"):
        _run(Faults(late_rate=0.1, late_by=2e-3))
    with pytest.raises(ri.ConfigurationError, match="force_noise has 3 values, the task has 2 axes"):
        _run(Faults(force_noise=(0.1, 0.1, 0.1)))
    data = load_scenario("paper_elastic").data
    with pytest.raises(ri.ConfigurationError, match=r"\[faults\] sensing_dealy.*unknown key"):
        ri.run_scenario({**data, "faults": {"sensing_dealy": 1}})
    with pytest.raises(ri.ConfigurationError, match=r"\[faults\] sensing_delay.*integer >= 0"):
        ri.run_scenario({**data, "faults": {"sensing_delay": 1.5}})


def test_bounded_noise_never_passes_its_bound_and_fills_it():
    """noise = "bounded": every noise uniform within ± its value (the guarantee of a set-membership
    estimator needs a bound; Gaussian noise has none)."""
    faults = Faults(force_noise=0.5, moment_noise=0.01, position_noise=1e-4, velocity_noise=1e-3, noise="bounded")
    _, run = _run(faults, "panda_wall", duration=0.6)
    trans = np.array([a in "xyz" for a in run.info.task_axes])
    r = run.F_meas - run.F
    assert np.abs(r[:, trans]).max() <= 0.5 and np.abs(r[:, trans]).max() > 0.49
    assert np.abs(r[:, ~trans]).max() <= 0.01
    dq, dv = run.q_meas - run.q, run.v_meas - run.v
    assert np.abs(dq).max() <= 1e-4 and np.abs(dv).max() <= 1e-3 and np.abs(dv).max() > 0.98e-3
    assert abs(r[:, trans].std() / (0.5 / math.sqrt(3)) - 1) < 0.05  # uniform: σ = bound / √3
    assert run.info.faults["noise"] == "bounded"
    _, gaussian = _run(replace(faults, noise="gaussian"), "panda_wall", duration=0.6)
    assert np.abs(gaussian.F_meas - gaussian.F)[:, trans].max() > 0.5  # a σ is not a bound
    assert "noise" not in gaussian.info.faults  # the default, recorded as before
    with pytest.raises(ri.ConfigurationError, match="noise"):
        Faults(noise="uniform")
