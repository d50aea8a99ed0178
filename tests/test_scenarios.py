"""The paper's two simulations, nominal against perturbed, the Panda wall scenario, the Run
record, scenario-file errors, divergence and interruption."""

import json

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.loop.simulation import Run, simulate
from robust_impedance.studies.scenarios import ScenarioError, build, load_scenario, run_scenario


@pytest.fixture(scope="module")
def elastic():
    return run_scenario("paper_elastic", progress=False)


@pytest.fixture(scope="module")
def rigid():
    return run_scenario("paper_rigid", progress=False)


def test_paper_elastic(elastic):
    t = elastic.t
    assert elastic.status == "completed" and t[-1] == pytest.approx(3.0)
    assert np.abs(elastic.e[:, 1]).max() <= 2e-3  # |y - y_d|
    after = t >= 1.5
    assert np.abs(elastic.F[after, 0] - 40.0).max() <= 0.02 * 40.0
    assert np.all(np.abs(elastic.s) <= np.array([0.03, 0.05]))
    # the force reference is the desired one of eq 32, x_fd = d + F_fd / k_e
    np.testing.assert_allclose(elastic.x_d[after, 0], 1.0 + 40.0 / 4000.0)
    # the friction the robot drags along the wall is mu |f_n| while sliding
    sliding = (t > 0.6) & (t < 1.2)
    np.testing.assert_allclose(elastic.F[sliding, 1], 0.2 * elastic.F[sliding, 0], rtol=0.02)


def test_paper_rigid(rigid):
    t = rigid.t
    assert np.abs(rigid.e[:, 1]).max() <= 2e-3
    assert np.abs(rigid.F[t >= 1.0, 0] - 40.0).max() <= 0.5
    assert np.abs(rigid.F[t >= 2.0, 0] - 40.0).max() <= 1e-4
    assert np.abs(rigid.e[t >= 1.0, 0]).max() < 1e-6  # on the surface (Baumgarte)


def test_rigid_wall_bilateral_paper_and_one_sided_variant(rigid):
    """paper_rigid is the paper's bilateral constraint (eq 34): the tip never leaves and the
    force pulls briefly at the start. On the one-sided variant the model error pulls the tip
    off at the start (F_d is still near 0 and s inside its boundary layer); it comes back with
    impacts, never pulls, then holds the force the same."""
    t, Fx = rigid.t, rigid.F[:, 0]
    assert rigid.info.plant.environment["bilateral"] is True
    assert np.abs(rigid.e[:, 0]).max() < 1e-6 and Fx.min() < -1.0
    run = run_scenario("paper_rigid_onesided", progress=False)
    assert run.info.plant.environment["bilateral"] is False
    t, Fx = run.t, run.F[:, 0]
    assert np.any(Fx[t < 0.6] == 0.0) and np.all(Fx >= 0.0)
    assert np.abs(Fx[t >= 1.0] - 40.0).max() <= 0.5
    assert np.abs(run.e[:, 1]).max() <= 2e-3


def test_no_chattering_with_boundary_layer(elastic):
    """Torque total variation (a chattering measure) stays small with the boundary layer;
    with the pure sign function it is many times larger: the measure does see chattering."""
    tv = np.array(elastic.metrics()["tau_total_variation"])
    assert np.all(tv < 100.0)  # [N m/s]; one 1 N m flip per 1 ms tick would be 2000
    scn = load_scenario("paper_elastic")
    scn.data["controller"] = dict(scn.data["controller"], boundary_layer=[0.0, 0.0])
    sgn = run_scenario(scn, duration=1.0, progress=False)
    tv_sgn = np.array(sgn.metrics()["tau_total_variation"])
    assert tv_sgn.sum() > 5 * tv.sum()


@pytest.fixture(scope="module")
def comparison():
    runs = {}
    for ctl in ("vsmrc", "vsmrc_no_robust", "nominal"):
        for plant in ("true", "exact"):
            runs[ctl, plant] = run_scenario("paper_elastic", ctl, plant, progress=False)
    return runs


def _errors(run):
    after = run.t >= 1.5
    return np.abs(run.e[:, 1]).max(), np.abs(run.F[after, 0] - run.F_d[after, 0]).max()


def test_vsmrc_beats_nominal_on_perturbed_plant(comparison):
    y_v, f_v = _errors(comparison["vsmrc", "true"])
    y_n, f_n = _errors(comparison["nominal", "true"])
    assert y_v < 0.2 * y_n and f_v < 0.2 * f_n


def test_the_robust_term_and_D_s_each_account_for_part(comparison):
    """Without its robust term (T_d = ε = 0) VSMRC keeps D s: that alone is about ten times
    better than the nominal controller on the perturbed plant, and the robust term halves it."""
    y_v, _ = _errors(comparison["vsmrc", "true"])
    y_d, _ = _errors(comparison["vsmrc_no_robust", "true"])
    y_n, _ = _errors(comparison["nominal", "true"])
    assert y_v < 0.6 * y_d and y_d < 0.2 * y_n
    assert np.all(comparison["vsmrc_no_robust", "true"].delta_T == 0.0)


def test_both_near_equal_on_exact_plant(comparison):
    v, n = comparison["vsmrc", "exact"], comparison["nominal", "exact"]
    y_v, f_v = _errors(v)
    y_n, f_n = _errors(n)
    assert y_v < 1e-4 and y_n < 1e-4 and f_v < 0.05 and f_n < 0.05
    assert np.abs(v.e - n.e).max() < 1e-4


def test_panda_wall_settles_and_tracks():
    run = run_scenario("panda_wall", progress=False)
    assert run.status == "completed"
    after = run.t >= 2.5
    z = run.metadata["force_axes"][0]
    assert np.abs(run.F[after, z] - (-15.0)).max() < 0.5  # presses 15 N on the table
    motion = [i for i in range(6) if i != z]
    assert np.abs(run.e[:, motion[:2]]).max() < 2e-3  # x, y within 2 mm while sliding 15 cm
    assert np.abs(run.e[:, 3:]).max() < 0.01  # orientation within 0.01 rad
    assert run.x[-1, 1] - run.x[0, 1] == pytest.approx(0.15, abs=2e-3)


def test_run_save_load_round_trip(elastic, tmp_path):
    path = elastic.save(tmp_path / "run")
    assert path.suffix == ".npz" and not list(tmp_path.glob("*.tmp"))
    back = Run.load(path)
    assert back.info == elastic.info
    assert dict(back.metadata) == json.loads(json.dumps(dict(elastic.metadata), default=lambda o: o.tolist()))
    for k, v in elastic.series.items():
        np.testing.assert_array_equal(back.series[k], v)
    assert back.metrics() == elastic.metrics()
    assert back.metadata["versions"]["pinocchio"]
    with pytest.raises(ri.RobustImpedanceError, match="not found"):
        Run.load(tmp_path / "missing.npz")
    (tmp_path / "junk.npz").write_text("junk")
    with pytest.raises(ri.RobustImpedanceError, match="not a robust_impedance run"):
        Run.load(tmp_path / "junk.npz")


def test_metrics_reaching_time(elastic):
    m = elastic.metrics()
    assert m["reaching_time"] == 0.0  # starts on the sliding surface (z0 = "surface")
    assert m["t_max"] == 0.0


def test_scenario_errors(tmp_path):
    bad = tmp_path / "bad.toml"
    bad.write_text(
        "duration = 1.0\n[robot]\nsource = 'planar_two_link'\n[impedance]\nMm=[1,1]\nBm=[1,1]\nKm=[1,1]\n"
        "[controller]\nA=[-1,-1]\nD=[1,1]\nepss=1.0\n"
    )
    with pytest.raises(ScenarioError, match=r"\[controller\] epss.*valid keys.*eps"):
        load_scenario(bad)
    bad.write_text(
        "duration = 1.0\n[robot]\nsource = 'planar_two_link'\n[impedance]\nMm=[1,1]\nBm=[1,1]\nKm=[1,1]\n"
        "[controller]\nA=[-1,-1]\nD=[1,1]\n"
    )
    with pytest.raises(ScenarioError, match=r"\[controller\] eps: is required"):
        build(bad)
    bad.write_text(
        "duration = 1.0\n[robot]\nsource = 'planar_two_link'\n[impedance]\nMm=[1,1,1]\nBm=[1,1]\nKm=[1,1]\n"
        "[controller]\nA=[-1,-1]\nD=[1,1]\neps=1\n"
    )
    with pytest.raises(ScenarioError, match=r"\[impedance\] Mm: must have 2 entries"):
        build(bad)
    bad.write_text("duration = [\n")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(bad)
    bad.write_text("[robot]\nsource = 'planar_two_link'\n")
    with pytest.raises(ScenarioError, match="duration: is required"):
        load_scenario(bad)
    with pytest.raises(ScenarioError, match="shipped: .*paper_elastic"):
        load_scenario("paper_elasticc")
    data = load_scenario("paper_elastic").data
    data["impedance"] = dict(data["impedance"], force_axes=["w"])
    with pytest.raises(ScenarioError, match="force_axes"):
        build(data)
    data = load_scenario("paper_elastic").data
    data["uncertainty"] = {"bodies": {"link2": {"mass": [5.0, 1.0]}}}
    with pytest.raises(ScenarioError, match=r"\[uncertainty\].*lo > hi"):
        build(data)


def test_divergence_keeps_the_record():
    data = load_scenario("panda_wall").data
    data["controller"] = dict(
        data["controller"],
        D=[200.0, 200.0, 200.0, 20.0, 20.0, 20.0],  # unstable at 1 ms
        torque_limit="none",
        expected_loop_rate_failure="unstable at 1 ms on purpose",
    )  # (the effort limits would hold it to a bounded chatter)
    b = build(data)
    loose = ri.loop.simulation.Envelope(np.inf, np.inf, np.inf, joint_limits=False)  # let it diverge
    with pytest.raises(ri.SimulationDiverged, match="diverged at t =") as err:
        options = b.run_options(duration=0.5, progress=False, envelope=loose)
        simulate(b.plant, b.controller, options, environment=b.environment, integration=b.integration)
    run = err.value.run
    assert run is not None and run.status == "diverged" and 0 < len(run) < 500
    assert np.all(np.isfinite(run.q))
    stopped = run_scenario(data, duration=0.5, progress=False)  # the default envelope stops it first
    assert stopped.status == "left_envelope" and len(stopped) <= len(run)


def test_interrupt_keeps_what_was_computed():
    b = build("paper_elastic")

    def stop(t, q):
        if t >= 0.1:
            raise KeyboardInterrupt

    run = simulate(
        b.plant,
        b.controller,
        ri.RunOptions(duration=1.0, q0=b.q0, callback=stop, progress=False),
        environment=b.environment,
    )
    assert run.status == "interrupted"
    assert 90 <= len(run) <= 101 and np.all(np.isfinite(run.tau))


def test_sensor_noise_and_disturbance():
    data = load_scenario("paper_elastic").data
    data["simulation"] = {
        "sensor_noise": 0.5,
        "sensor_bias": [0.2, 0.0],
        "seed": 3,
        "disturbance": {"amplitude": [2.0, 1.0], "frequency": 2.0},
    }
    data["uncertainty"] = dict(data["uncertainty"], disturbance=[2.0, 1.0])
    run = run_scenario(data, duration=1.0, progress=False)
    noise = run.F_meas[:, 0] - run.F[:, 0]
    assert 0.3 < noise.std() < 0.7 and abs(noise.mean() - 0.2) < 0.1
    assert np.abs(run.e[:, 1]).max() < 2e-3  # still tracks, with the disturbance bound in δT


@pytest.mark.parametrize("m2, I2", [(10.0, 2.0), (10.0, 0.0), (0.0, 2.0), (2.5, 0.5), (8.0, 1.5)])
def test_paper_elastic_robust_across_the_box(m2, I2):
    """The same controller (model m̂2 = 5, Î2 = 1) on plants at the box's corners and inside it
    keeps the paper scenario's tracking and force (the corner m2 = I2 = 0 is a massless link,
    whose M is singular: no plant to simulate)."""
    b = build("paper_elastic")
    theta = np.array([m2, I2])
    assert b.uncertainty.names == ["link2.mass", "link2.Izz"]
    plant = b.uncertainty.robot_at(theta)
    options = b.run_options(duration=2.0, progress=False)
    run = simulate(plant, b.controller, options, environment=b.environment, integration=b.integration)
    t = run.t
    assert np.abs(run.e[:, 1]).max() <= 2e-3
    assert np.abs(run.F[t >= 1.5, 0] - 40.0).max() <= 0.02 * 40.0
    assert np.all(np.abs(run.s) <= np.array([0.03, 0.05]))


def test_a_shortened_run_settles_over_its_second_half():
    """--duration shorter than the scenario's settle_time: the metrics' settled window is the
    run's second half (as a sweep's shortened samples), not empty (NaN)."""
    run = ri.run_scenario("paper_elastic", duration=0.3, progress=False)
    m = run.metrics()
    assert m["settle_time"] == pytest.approx(0.15)
    assert np.all(np.isfinite(m["force_error_settled"]))
    from robust_impedance.studies.scenarios.build import settle_for

    full = load_scenario("paper_elastic")
    assert settle_for(full.get("", "settle_time"), 3.0) == full.get("", "settle_time") == 1.5


def test_the_robot_s_armature_is_the_controller_s_model_and_the_plant_s():
    """[robot] armature: the motors' reflected inertia on M's diagonal (a URDF has none)."""
    from robust_impedance.studies.scenarios.loading import Scenario

    b = ri.build("fr3_hold")
    np.testing.assert_allclose(b.reference.model.armature, 0.195)
    np.testing.assert_allclose(b.nominal.model.armature, 0.195)
    np.testing.assert_allclose(b.plant.model.armature, 0.195)
    q = b.q0
    M = b.nominal.terms(q, np.zeros(7)).M
    without = b.nominal.copy(model=b.nominal.model.copy())
    without.model.armature[:] = 0.0
    np.testing.assert_allclose(M - without.terms(q, np.zeros(7)).M, 0.195 * np.eye(7), atol=1e-12)
    scn = ri.load_scenario("fr3_hold")
    bad = Scenario({**scn.data, "robot": {**scn.section("robot"), "armature": -0.1}}, scn.origin)
    with pytest.raises(ri.ConfigurationError, match="armature"):
        ri.build(bad)
