"""The loop's stages, each on its own (loop/stages.py), and the loop they make."""

from dataclasses import replace

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.controllers.limits import effort_limit, limited_torque, rate_limit, urdf_effort
from robust_impedance.loop.faults import Actuation, Sensing
from robust_impedance.loop.plants import Measurement, PinocchioPlant
from robust_impedance.loop.simulation import RunOptions, run_loop
from robust_impedance.loop.stages import Clock, IdealActuation, IdealSensing, stages


def test_ideal_sensing_passes_the_reading_through():
    reading = Measurement(np.ones(2), np.zeros(2), np.array([1.0, 2.0]))
    assert IdealSensing().read(reading, 0.3) is reading and IdealSensing.exact


def test_ideal_actuation_holds_the_torque_one_period(two_link):
    plant = PinocchioPlant(two_link, max_step=5e-4)
    twin = PinocchioPlant(two_link, max_step=5e-4)
    q0 = np.array([0.3, 0.6])
    plant.reset(q0)
    twin.reset(q0)
    stage = IdealActuation(plant, 1e-3)
    tau = np.array([3.0, -1.0])
    assert stage.send(0.0, tau) is tau and stage.applied is tau
    stage.advance(1e-3)
    twin.step(tau, 1e-3)
    assert plant.t == twin.t and np.array_equal(plant.state().q, twin.state().q)


def test_the_clock_ticks_on_time_without_timing_faults_and_draws_with_them():
    clock = Clock(0.5, 1e-3, 10)
    assert [clock.at(k) for k in range(3)] == [0.5, 0.5 + 1e-3, 0.5 + 2e-3]
    faults = ri.Faults(miss_rate=0.5, late_rate=0.5, late_by=2e-4, seed=3)
    ticks = 200
    late = Clock(0.0, 1e-3, ticks, faults, np.random.default_rng(3))
    times = [late.at(k) for k in range(ticks)]
    missed = [k for k, t in enumerate(times) if t is None]
    delayed = [k for k, t in enumerate(times) if t is not None and t != pytest.approx(k * 1e-3, abs=1e-12)]
    assert times[0] == 0.0 and times[-1] is not None  # neither the first nor the last tick is missed
    assert 60 < len(missed) < 140 and len(delayed) > 20
    assert all(times[k] == pytest.approx(k * 1e-3 + 2e-4) for k in delayed)
    with pytest.raises(ValueError, match="event generator"):
        Clock(0.0, 1e-3, 10, faults)


def test_stages_are_ideal_without_faults_and_faulted_with_them(two_link):
    plant = PinocchioPlant(two_link)
    s, a = stages(ri.Faults(), plant, 1e-3)
    assert isinstance(s, IdealSensing) and isinstance(a, IdealActuation)
    s, a = stages(ri.Faults(force_noise=0.5), plant, 1e-3)
    assert isinstance(s, Sensing) and isinstance(a, Actuation) and not s.exact


def test_the_limits_stage_saturates_and_rate_limits(two_link):
    lim = np.array([10.0, 5.0])
    tau = np.array([3.0, -1.0])
    assert limited_torque(tau, lim) is tau  # nothing limited: the same array
    np.testing.assert_array_equal(limited_torque(np.array([30.0, -7.0]), lim), [10.0, -5.0])
    prev = np.zeros(2)
    out = limited_torque(np.array([3.0, -1.0]), lim, np.array([1000.0, 1000.0]), prev, 1e-3)
    np.testing.assert_allclose(out, [1.0, -1.0])
    first = limited_torque(np.array([3.0, -1.0]), lim, np.array([1000.0, 1000.0]), prev, float("nan"))
    np.testing.assert_array_equal(first, [3.0, -1.0])  # no rate step at a run's first tick
    effort = urdf_effort(two_link)
    assert effort.shape == (2,) and np.all(effort > 0)
    np.testing.assert_array_equal(effort_limit(two_link, "urdf"), effort)
    assert effort_limit(two_link, None) is None and effort_limit(two_link, "none") is None
    with pytest.raises(ri.ConfigurationError, match="torque_limit"):
        effort_limit(two_link, "max")
    with pytest.raises(ri.ConfigurationError, match="torque_rate_limit"):
        rate_limit(two_link, -1.0)


def test_run_loop_with_options_is_simulate(two_link):
    b = ri.build("paper_elastic")
    opts = RunOptions(duration=0.2, faults=ri.Faults(force_noise=0.3, seed=4))
    ref = ri.simulate(b.plant, b.controller, replace(opts, q0=b.q0, v0=b.v0), environment=b.environment)
    plant = PinocchioPlant(b.plant, b.environment, max_step=b.controller.period / 2)
    again = run_loop(plant, b.controller, b.q0, b.v0, opts, {"substeps": 2})
    for key in ("q", "tau", "F_meas", "s"):
        np.testing.assert_array_equal(ref.series[key], again.series[key])
    with pytest.raises(ri.ConfigurationError, match="given in options"):
        ri.simulate(b.plant, b.controller, b.environment, duration=0.5, options=opts)
    with pytest.raises(ri.ConfigurationError, match="duration"):
        RunOptions(duration=-1.0)
    with pytest.raises(ri.ConfigurationError, match="envelope"):
        RunOptions(envelope="tight")  # type: ignore[arg-type]


def test_the_recorders_compiled_row_is_numpys_assignment_for_any_array_like(two_link, rng):
    """Float arrays go through the compiled row (loop/kernel.row_writer), anything else through
    numpy's assignment: lists, strided and read-only views and ints for t give the same run,
    bit for bit, growing past the capacity (float32 to its rounding); a value of the wrong size
    is a ShapeError naming its series either way.
    """
    from robust_impedance.controllers.base import Diagnostics
    from robust_impedance.errors import ShapeError
    from robust_impedance.loop.plants import TrueState
    from robust_impedance.loop.record import SERIES_TABLE, Recorder

    n, m = two_link.n, two_link.m
    ticks = []
    for k in range(40):
        d = Diagnostics.blank(float(k), n, m)._replace(s=rng.normal(size=m), robust=rng.normal(size=n), envelope=0.5)
        if k % 3 == 0:
            d = d.with_limits(rng.normal(size=n), (rng.random(n) > 0.5).astype(float))
        arrays = [rng.normal(size=s) for s in (n, n, n, m)]
        extra = dict(F=rng.normal(size=m), x=rng.normal(size=m), position=rng.normal(size=3), e=rng.normal(size=m))
        ticks.append((k, arrays, d, extra))

    def recorded(convert):
        rec = Recorder(two_link, capacity=4)  # grows four times
        for k, arrays, d, extra in ticks:
            q, v, tau, F_meas = (convert(a, k) for a in arrays)
            got = {key: convert(a, k) for key, a in extra.items()}
            state = TrueState(convert(float(k), k), q, v, got["x"], got["position"])
            rec.record(state, tau, F_meas, d, F=got["F"], e=got["e"])
        return rec.run("completed")

    def wide(a):
        out = np.zeros(2 * len(a))
        out[::2] = a
        return out[::2]

    def frozen(a):
        a = np.array(a)
        a.flags.writeable = False
        return a

    as_is = recorded(lambda a, k: a)
    others = {
        "lists": lambda a, k: a.tolist() if isinstance(a, np.ndarray) else a,
        "float32": lambda a, k: a.astype(np.float32) if isinstance(a, np.ndarray) else a,
        "strided": lambda a, k: wide(a) if isinstance(a, np.ndarray) else a,
        "read-only": lambda a, k: frozen(a) if isinstance(a, np.ndarray) else a,
        "int t": lambda a, k: (k if k % 2 else np.int64(k)) if not isinstance(a, np.ndarray) else a,
    }
    for label, convert in others.items():
        run = recorded(convert)
        for name in SERIES_TABLE:
            got, want = getattr(run, name), getattr(as_is, name)
            if label == "float32":  # the values rounded to float32, each where it belongs
                np.testing.assert_allclose(got, want, rtol=1e-7, atol=0.0, err_msg=f"{label}: {name}")
            else:
                np.testing.assert_array_equal(got, want, err_msg=f"{label}: {name}")
    assert len(as_is) == 40 and np.array_equal(as_is.t, np.arange(40.0))
    rec = Recorder(two_link)
    with pytest.raises(ShapeError, match="v"):
        rec.record(TrueState(0.0, np.zeros(n), np.zeros(n + 1), None, None), np.zeros(n), np.zeros(m))
    with pytest.raises(ShapeError, match="position"):
        rec.record(TrueState(0.0, np.zeros(n), np.zeros(n), np.zeros(m), [0.0, 1.0]), np.zeros(n), np.zeros(m))
    assert len(rec) == 0


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf, 1e200])
def test_a_non_finite_torque_stops_the_run_with_its_record(bad):
    """The loop's check of the controller's torque (|τ|² finite): NaN, ±inf, or a torque whose
    square overflows stops the run at that tick, the ticks before it kept (no torque limit
    here: the URDF's effort limits would clip all but NaN).
    """
    data = ri.load_scenario("paper_elastic").data
    b = ri.build({**data, "controller": {**data["controller"], "torque_limit": "none"}})
    ctl = b.controller
    tick = ctl.tick

    def broken(t, q, v, F, diagnostics):
        tau, d = tick(t, q, v, F, diagnostics)
        if t > 0.0045:
            tau = tau.copy()
            tau[1] = bad
        return tau, d

    ctl.tick = broken
    with pytest.raises(ri.SimulationDiverged, match="non-finite torque at t = 0.0050") as info:
        ri.run_scenario(b, duration=0.02)
    assert info.value.run is not None and len(info.value.run) == 5
