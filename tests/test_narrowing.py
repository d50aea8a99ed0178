"""The gains follow the narrowed box (controllers/narrowing.py, docs/derivations.md D26): the
estimator fed beside the tick, a design certified for each narrowed box, the switch continuous,
the prior on an empty set; and the sub-box of an Uncertainty (Uncertainty.narrowed)."""

from __future__ import annotations

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.loop.series import windowed_variation
from robust_impedance.studies.narrowing import history_of_run

PAPER_PLANTS = [(0.5, 0.05), (1.0, 0.1), (2.0, 0.0), (10.0, 2.0)]


def _paper(plant: tuple[float, float], **changes) -> tuple[ri.scenarios.Built, ri.Run]:
    data = ri.load_scenario("paper_elastic_narrowing").data
    unc = {**data["uncertainty"], **changes.pop("uncertainty", {})}
    scn = {**data, "uncertainty": unc, "plant": {"physical": {"link2.mass": plant[0], "link2.Izz": plant[1]}}}
    scn.update(changes)
    built = ri.build(scn)
    return built, ri.run_scenario(built, progress=False)


def _inside(history, theta: np.ndarray) -> bool:
    slack = 1e-9 * np.maximum(1.0, np.abs(history.hi[0] - history.lo[0]))
    return bool(np.all(history.lo <= theta + slack) and np.all(theta <= history.hi + slack))


# -- the sub-box ---------------------------------------------------------------------------------


def test_a_narrowed_uncertainty_bounds_its_sub_box_only():
    unc = ri.paper_uncertainty(ri.paper_arm(), "physical")
    sub = unc.narrowed([0.4, 0.0], [0.6, 0.2])
    assert np.allclose(sub.center, [0.5, 0.1]) and sub.names == unc.names
    assert np.allclose(sub.physical_lo, [0.4, 0.0]) and np.allclose(sub.physical_hi, [0.6, 0.2])
    rng = np.random.default_rng(0)
    for _ in range(5):  # its bounds: never wider than the prior's, and sound for its own plants
        q, v = rng.uniform(-2, 2, 2), rng.uniform(-1, 1, 2)
        wide, narrow = unc.joint_bounds(q, v), sub.joint_bounds(q, v)
        assert np.all(narrow.dM <= wide.dM + 1e-12) and narrow.dM.max() < 0.5 * wide.dM.max()
        model = sub.nominal_robot()
        for theta in sub.vertices():
            M_true = sub.robot_at(theta).terms(q, v).M
            assert np.all(np.abs(M_true - model.terms(q, v).M) <= narrow.dM + 1e-9)
    with pytest.raises(ri.ConfigurationError, match="sub-box"):
        unc.narrowed([0.4, 0.0], [11.0, 0.2])
    with pytest.raises(ri.ConfigurationError, match="2 finite numbers"):
        unc.narrowed([0.4], [0.6])


def test_the_physical_box_of_a_hull_narrows_its_mass_and_keeps_its_centre_of_mass():
    payload = ri.PayloadUncertainty("panda_hand_tcp", mass=(0.0, 2.0), com=[(-0.05, 0.05)] * 3)
    unc = ri.Uncertainty(ri.load_robot("panda"), payloads=[payload])
    lo, hi = unc.lo.copy(), unc.hi.copy()
    lo[0], hi[0] = 1.2, 1.4
    plo, phi = unc.physical_box(lo, hi)
    assert unc.physical_names[0].endswith(".mass")
    assert (plo[0], phi[0]) == (1.2, 1.4)
    assert np.array_equal(plo[1:], unc.physical_lo[1:]) and np.array_equal(phi[1:], unc.physical_hi[1:])


# -- the paper's box, online ---------------------------------------------------------------------


@pytest.mark.parametrize("plant", PAPER_PLANTS)
def test_paper_elastic_with_the_paper_box_narrowed_settles_within_1_n_and_switches_smoothly(plant):
    """The acceptance: the paper's box (m2 0-10 kg, I2 0-2 kg m²), designed gains, bounded noise
    at the stated bound; without narrowing the same design settles 9.3-12.2 N off (the design's
    gains for the whole box). Measured: 0.012-0.040 N, 64.5-79.3 N m/s at the switches."""
    built, run = _paper(plant)
    assert run.status == "completed"
    m = run.metrics()
    assert m["force_error_settled"][0] <= 1.0
    history = history_of_run(run)
    assert history.switches and history.switches[0] <= 0.5  # the first narrowed design within 0.5 s
    assert not history.empty
    theta = built.uncertainty.coordinates_of(built.plant)
    assert _inside(history, theta)  # sound: the truth in every box the run reported
    sm = built.controller._sm  # each window's ε from the error model covers its error at the truth
    assert np.all(sm.residuals(theta).reshape(sm.window_epsilon.shape) <= sm.window_epsilon)  # measured <= 0.49 ε
    t, tau = run.t, run.tau
    for at in history.switches:  # no chatter at a switch: the blend's 0.3 s and 0.1 s either side
        near = (t >= at - 0.1) & (t <= at + 0.4)
        assert windowed_variation(t[near], tau[near]).max() <= 100.0
        k = int(np.searchsorted(t, at))  # the new gains act from tick k + 1: s and z continuous there
        for series in (run.s, run.z):
            steps = np.abs(np.diff(series, axis=0))
            around = np.vstack([steps[k - 20 : k], steps[k + 1 : k + 21]]).max(axis=0)
            assert np.all(steps[k] <= 2.0 * around + 1e-12)


def test_without_narrowing_the_same_design_is_the_whole_box_s():
    _, run = _paper((0.5, 0.05), uncertainty={"narrow": False})
    assert run.metrics()["force_error_settled"][0] > 5.0  # what narrowing buys (measured 12.2 N)
    assert "narrowing" not in run.info.extra


def test_a_narrowing_run_is_deterministic_and_its_record_round_trips(tmp_path):
    _, a = _paper((1.0, 0.1))
    _, b = _paper((1.0, 0.1))
    assert np.array_equal(a.tau, b.tau) and np.array_equal(a.F, b.F)  # the designs' latency is run time
    kept = a.info.extra["narrowing"]
    assert kept["names"] == ["link2.mass", "link2.Izz"] and len(kept["box_lo"]) == len(kept["t"])
    assert kept["update_seconds"]["max"] > 0
    again = ri.Run.load(a.save(tmp_path / "run"))
    assert again.info.extra["narrowing"]["events"] == kept["events"]
    np.testing.assert_allclose(history_of_run(again).lo, history_of_run(a).lo)


@pytest.mark.parametrize("seed", [3, 8])
def test_random_plants_of_the_paper_box_stay_inside_every_online_box(seed):
    rng = np.random.default_rng(seed)
    plant = tuple(rng.uniform([0.5, 0.05], [10.0, 2.0]))
    built, run = _paper(plant, faults={**ri.load_scenario("paper_elastic_narrowing").data["faults"], "seed": seed})
    assert run.status == "completed"
    history = history_of_run(run)
    assert _inside(history, built.uncertainty.coordinates_of(built.plant))
    assert run.metrics()["force_error_settled"][0] <= 1.0


def test_a_bound_three_times_too_small_falls_back_and_the_gains_it_reports_hold_on_the_true_plant():
    """The noise at 3 × the bound the estimator assumes: the feasible set goes empty (the prior
    gains at once, the estimator restarted); whatever box it reported, the run on the true plant
    completes, its gains certified for that box."""
    faults = {**ri.load_scenario("paper_elastic_narrowing").data["faults"]}
    faults |= {"position_noise": 3e-5, "velocity_noise": 3e-4, "force_noise": 0.15}
    stated = {"position": 1e-5, "velocity": 1e-4, "force": 0.05}  # what the estimator is told: a third
    built, run = _paper((10.0, 2.0), faults=faults, uncertainty={"narrow_errors": stated})
    history = history_of_run(run)
    assert history.empty  # evidence, said
    events = run.info.extra["narrowing"]["events"]
    assert any(e["event"] == "empty" for e in events)
    assert run.status == "completed" and np.all(np.isfinite(run.tau))
    assert np.abs(run.e[:, 1]).max() < 0.01  # the motion held whatever box was believed


# -- bad input -------------------------------------------------------------------------------------


def test_the_error_model_takes_the_faults_bounds_or_k_sigma_and_refuses_what_it_does_not_model():
    from robust_impedance.arm.set_membership import ReadingErrors

    data = ri.load_scenario("paper_elastic_narrowing").data
    errors = ri.build(data).controller.narrowing.errors
    assert errors == ReadingErrors(1e-5, 1e-4, (0.05, 0.05), 0.0)  # bounded: the bounds themselves
    gaussian = {**data["faults"], "noise": "gaussian", "position_resolution": 1e-5}
    built = ri.build({**data, "faults": gaussian, "uncertainty": {**data["uncertainty"], "narrow_sigmas": 4.0}})
    e = built.controller.narrowing.errors
    assert e.velocity == pytest.approx(4e-4) and e.position == pytest.approx(4e-5 + 0.5e-5)
    with pytest.raises(ri.ConfigurationError, match="does not cover .*force_filter"):
        ri.build({**data, "faults": {**data["faults"], "force_filter": 0.01}})
    with pytest.raises(ri.ConfigurationError, match="unknown"):
        ri.build({**data, "uncertainty": {**data["uncertainty"], "narrow_errors": {"speed": 1.0}}})
    legacy = {k: v for k, v in data.items() if k != "faults"} | {"simulation": {"sensor_noise": 0.3}}
    assert ri.build(legacy).controller.narrowing.errors.force == pytest.approx((0.9, 0.9))  # 3 σ of the alias
    rigid = ri.load_scenario("paper_rigid").data
    with pytest.raises(ri.ConfigurationError, match="rigid surface"):
        ri.build({**rigid, "uncertainty": {**rigid["uncertainty"], "narrow": True}})
    stated = ri.build({**data, "uncertainty": {**data["uncertainty"], "narrow_errors": {"velocity": 2e-4}}})
    assert stated.controller.narrowing.errors == ReadingErrors(0.0, 2e-4, 0.0, 0.0)


def test_narrowing_refuses_what_it_cannot_do():
    data = ri.load_scenario("paper_elastic_narrowing").data
    with pytest.raises(ri.ConfigurationError, match="narrow_epsilon"):
        ri.build({**data, "uncertainty": {**data["uncertainty"], "narrow_epsilon": -1.0}})
    with pytest.raises(ri.ConfigurationError, match="narrows a box"):
        ri.build({**data, "uncertainty": {"narrow": True}})
    with pytest.raises(ri.ConfigurationError, match="VSMRC"):
        ri.build(data, controller="nominal")
    with pytest.raises(ri.ConfigurationError, match="designs"):
        ri.NarrowingConfig(epsilon=0.01, designs=-1)
    with pytest.raises(ri.ConfigurationError, match="give epsilon"):
        ri.NarrowingConfig()
    with pytest.raises(ri.ConfigurationError, match="did not narrow"):
        history_of_run(ri.run_scenario("paper_elastic", duration=0.01, progress=False))


# -- a Panda's payload, online ---------------------------------------------------------------------


def test_a_panda_carrying_1_3_kg_narrows_online_with_late_readings_and_moves_on_the_narrowed_gains():
    """panda_narrowing: the FR3's 3-tick-old readings, each going with the torque of its own tick
    (the config's age); the payload interval within 1.3 ± 0.1 kg within 2 s."""
    built = ri.build("panda_narrowing")
    run = ri.run_scenario(built, progress=False)
    assert run.status == "completed" and built.controller.narrowing.age == 3
    theta = built.uncertainty.coordinates_of(built.plant)
    sm = built.controller._sm  # the error model's ε (4.5e-4 N m s median) covers the error at the truth
    assert np.all(sm.residuals(theta).reshape(sm.window_epsilon.shape) <= sm.window_epsilon)  # measured 0.66 ε
    history = history_of_run(run)
    lo, hi = history.interval("payload@panda_hand_tcp.mass")
    assert np.all(lo <= 1.3) and np.all(1.3 <= hi)
    at = np.flatnonzero(history.t <= 2.0)[-1]
    assert 1.2 <= lo[at] and hi[at] <= 1.4
    assert history.switches  # the gains of the narrowed box


# -- the check, and a robot ------------------------------------------------------------------------


def test_the_check_predicts_the_narrowing_scenario_s_accuracy_and_certifies_its_prior():
    report = ri.check_scenario("paper_elastic_narrowing")
    assert report.ok  # the prior's certificate
    assert report.accuracy is not None and report.accuracy.ok  # with narrowing: 0.0045 N (the prior alone: 1 N, past)
    assert report.certified == {"link2.mass": (0.0, 10.0), "link2.Izz": (0.0, 2.0)}


def test_a_real_time_robot_link_refuses_narrowing_and_a_simulated_one_narrows():
    from robust_impedance.hardware.preflight import PreflightError

    def link(realtime: bool) -> ri.SimulatedLink:
        b = ri.build("paper_elastic_narrowing")
        b.run_plant.reset(b.q0, b.v0, 0.0)
        out = ri.SimulatedLink(b.run_plant, b.controller.period)
        out.realtime = realtime
        return out

    with pytest.raises(PreflightError, match="not on a real-time link"):
        ri.run_on_robot("paper_elastic_narrowing", link(True), say=lambda _: None)
    run = ri.run_on_robot("paper_elastic_narrowing", link(False), duration=0.5, say=lambda _: None)
    assert run.status == "completed" and history_of_run(run).switches


def test_hand_gains_follow_the_box_too_and_the_blend_keeps_the_torque_rate_limit():
    """paper_elastic's own gains (not designed) on each narrowed box (the same D, ε, Δ, the box's
    bounds about its centre), a 2000 N m/s torque-rate limit: the switch's blend never steps the
    torque past it."""
    data = ri.load_scenario("paper_elastic").data
    scn = {
        **data,
        "uncertainty": {**data["uncertainty"], "narrow": True, "narrow_epsilon": 5e-3},
        "controller": {**data["controller"], "torque_rate_limit": 2000.0},
        "faults": {"noise": "bounded", "position_noise": 1e-5, "velocity_noise": 1e-4, "force_noise": 0.05, "seed": 1},
        "plant": {"physical": {"link2.mass": 2.0, "link2.Izz": 0.5}},
    }
    run = ri.run_scenario(scn, progress=False)
    assert run.status == "completed" and history_of_run(run).switches
    assert np.abs(np.diff(run.tau, axis=0)).max() <= 2000.0 * 1e-3 * (1 + 1e-9)
    assert run.metrics()["force_error_settled"][0] <= 1.0  # measured 0.005 N


def _dropped(at: float) -> ri.Run:
    """panda_narrowing with its 1.3 kg payload gone from the plant at ``at`` [s]."""
    built = ri.build("panda_narrowing")
    model, bare = built.run_plant.robot.model, built.reference.model
    j = model.frames[model.getFrameId("panda_hand_tcp")].parentJoint
    without = bare.inertias[j].copy()  # the arm without its payload

    def drop(t, q):
        if t >= at:
            model.inertias[j] = without

    return ri.run_scenario(built, progress=False, callback=drop)


def test_a_tool_dropped_mid_run_empties_the_set_the_prior_takes_over_and_the_box_narrows_again():
    run = _dropped(1.0)
    assert run.status == "completed"
    history = history_of_run(run)
    assert len(history.empty) == 1 and 1.0 < history.empty[0] <= 1.11  # the first narrowing after the drop
    events = [e["event"] + ":" + e.get("to", "") for e in run.info.extra["narrowing"]["events"]]
    assert events == ["switch:narrowed", "empty:", "switch:prior", "switch:narrowed"]
    lo, hi = history.interval("payload@panda_hand_tcp.mass")
    assert lo[-1] <= 0.0 + 1e-9 and hi[-1] < 0.05  # the box around no payload (measured [0, 0.018] kg)
    before = history.t < 1.0
    assert np.all(lo[before] <= 1.3) and np.all(1.3 <= hi[before])


def test_an_empty_set_within_a_blend_runs_the_blend_back_without_a_step():
    """The payload dropped at 0.35 s, within the first switch's blend (0.30-0.60 s): the empty set
    at 0.40 s runs the blend back toward the prior from where it is (no step: 0.09 N m a tick at
    most there, against 0.96 N m when the plant itself changes at 0.35 s)."""
    run = _dropped(0.35)
    events = [(round(e["t"], 3), e["event"]) for e in run.info.extra["narrowing"]["events"]]
    assert events[:3] == [(0.301, "switch"), (0.401, "empty"), (0.401, "switch")]
    near = (run.t[1:] > 0.39) & (run.t[1:] < 0.42)
    assert np.abs(np.diff(run.tau, axis=0)).max(axis=1)[near].max() < 0.2
