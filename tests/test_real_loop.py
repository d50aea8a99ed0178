"""The shipped scenarios in a real loop's conditions: the Franka-like panda_wall variant, the
paper's scenarios under the faults that apply to their arm, paper_rigid with a 2 ms force
delay and designed gains; and scenario variants (``extends``)."""

import warnings

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.cli import main
from robust_impedance.studies.scenarios import build, load_scenario
from robust_impedance.studies.scenarios.schema import ScenarioError

#: The parts of the Franka-like set that apply to the paper's planar arm (its URDF effort is
#: 1000 N m, its task has no moment axis; no rate limit).
PAPER_FAULTS = {"force_noise": 0.5, "velocity_noise": 0.002, "sensing_delay": 1, "saturate": True}


def test_the_franka_variant_completes_through_the_cli(tmp_path):
    scn = load_scenario("panda_wall_franka")
    assert scn.data["faults"]["sensing_delay"] == 1 and scn.data["controller"]["torque_rate_limit"] == 1000.0
    assert scn.data["robot"]["source"] == "panda"  # the rest is panda_wall's
    assert main(["run", "panda_wall_franka", "--out", str(tmp_path), "--quiet", "--no-html"]) == 0
    run = ri.Run.load(next(tmp_path.rglob("*.npz")))
    assert run.status == "completed" and run.info.faults["moment_noise"] == 0.01
    m = run.metrics()
    assert max(m["e_peak"][:3]) < 1e-3 and m["force_error_settled"][2] < 1.0  # 0.17 mm, 0.34 N measured
    assert np.all(np.abs(run.tau) <= [87.0] * 4 + [12.0] * 3)
    rate = np.abs(np.diff(run.tau, axis=0)) / np.diff(run.t)[:, None]
    assert rate.max() <= 1000.0 * (1 + 1e-9)


@pytest.mark.parametrize("name", ["paper_elastic", "paper_rigid"])
def test_the_paper_scenarios_complete_under_the_faults_of_their_arm(name):
    data = {**load_scenario(name).data, "faults": PAPER_FAULTS}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run = ri.run_scenario(data)
    assert run.status == "completed"
    assert np.abs(run.e[:, 1]).max() < 5e-3  # 1.1 mm measured on both
    assert np.any(run.v_meas != run.v)  # the controller saw noisy readings, the record the truth


def test_paper_rigid_with_a_2_ms_force_delay_and_designed_gains():
    """The design allows by default for the force reading's whole age, 1 + the 2 ticks of
    delay: 1.4 N after settling (0.02 N from 2 s); told 2 ticks, 7.6 N (0.24 N from 2 s)."""
    data = load_scenario("paper_rigid").data
    gains = ("D", "eps", "boundary_layer", "null_damping", "null_boundary_layer")
    controller = {k: v for k, v in data["controller"].items() if k not in gains}
    data = {**data, "controller": {**controller, "design": "auto"}, "faults": {"force_delay": 2}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run = ri.run_scenario(data)
        short = ri.run_scenario({**data, "controller": {**data["controller"], "design_delay": 2}})
    assert run.status == short.status == "completed"
    assert run.info.faults["force_delay"] == 2  # (the exact shift is tested on the elastic wall)
    after = run.t >= 2.0
    assert np.abs(run.F[after, 0] - run.F_d[after, 0]).max() <= 0.2  # 0.02 N measured
    assert run.metrics()["force_error_settled"][0] < 0.5 * short.metrics()["force_error_settled"][0]  # 1.4, 7.6 N


def test_a_scenario_extends_another(tmp_path):
    (tmp_path / "base.toml").write_text('extends = "paper_elastic"\nduration = 0.5\n[environment]\nfriction = 0.3\n')
    (tmp_path / "variant.toml").write_text('extends = "base.toml"\n[faults]\nsensing_delay = 1\n')
    scn = load_scenario(tmp_path / "variant.toml")
    paper = load_scenario("paper_elastic").data
    assert scn.name == "variant" and scn.data["duration"] == 0.5
    assert scn.data["environment"] == {**paper["environment"], "friction": 0.3}  # merged key by key
    assert scn.data["impedance"] == paper["impedance"] and scn.data["faults"] == {"sensing_delay": 1}
    (tmp_path / "designed.toml").write_text('extends = "paper_elastic"\n[controller]\ndesign = "auto"\n')
    ctl = load_scenario(tmp_path / "designed.toml").data["controller"]  # the design replaces the hand gains
    assert ctl["design"] == "auto" and not {"D", "eps", "boundary_layer"} & set(ctl)
    assert ctl["A"] == paper["controller"]["A"] and ctl["period"] == paper["controller"]["period"]
    (tmp_path / "hand.toml").write_text('extends = "designed.toml"\n[controller]\nD = [50.0, 50.0]\n')
    ctl = load_scenario(tmp_path / "hand.toml").data["controller"]  # and hand gains the design
    assert "design" not in ctl and ctl["D"] == [50.0, 50.0]
    (tmp_path / "a.toml").write_text('extends = "b.toml"\n')
    (tmp_path / "b.toml").write_text('extends = "a.toml"\n')
    with pytest.raises(ScenarioError, match="in a cycle"):
        load_scenario(tmp_path / "a.toml")
    (tmp_path / "c.toml").write_text('extends = "paper_elastc"\n')
    with pytest.raises(ScenarioError, match="extends: unknown scenario 'paper_elastc'; shipped: .*paper_elastic"):
        load_scenario(tmp_path / "c.toml")
    (tmp_path / "d.toml").write_text('extends = "paper_elastic"\n[faults]\ndelay = 1\n')
    with pytest.raises(ScenarioError, match=r"\[faults\] delay: unknown key"):
        load_scenario(tmp_path / "d.toml")


def test_the_design_can_allow_for_velocity_noise_on_a_bilateral_wall():
    """On paper_rigid's bilateral wall the normal's gain K turns velocity noise into contact
    force (K σ_v ‖J_f‖). Designed for clean readings, the Franka-like faults give 23.0 N; told
    σ_v = 0.002 rad/s, the design lowers D_x from 1395 to 98 and gives 6.2 N (measured)."""
    data = load_scenario("paper_rigid").data
    gains = ("D", "eps", "boundary_layer", "null_damping", "null_boundary_layer")
    controller = {k: v for k, v in data["controller"].items() if k not in gains}
    faults = {**PAPER_FAULTS, "seed": 3}
    errors, Dx = {}, {}
    for sv in (0.0, 0.002):
        c = {**controller, "design": "auto", "design_delay": 2, "design_velocity_noise": sv}
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            run = ri.run_scenario({**data, "controller": c, "faults": faults})
        errors[sv] = run.metrics()["force_error_settled"][0]
        Dx[sv] = run.info.controller.parameters["D"][0]
    assert Dx[0.002] < 0.2 * Dx[0.0] and errors[0.002] < 0.5 * errors[0.0]


def test_the_rate_fit_predicts_the_torque_step_the_readings_noise_makes():
    """rate_limit_scale's model: inside the layers the tick is linear in the readings and
    affine in the gain scale, so the tick-to-tick torque step of independent noise has the
    standard deviation sqrt(2 Σ_k (σ_k G(c)_jk)²). Checked by sampling at a scale between the
    two the model is built from (c = 0.6), and the returned scale is the largest that fits."""
    from robust_impedance.analysis.loop_rate import rate_limit_scale

    b = build("panda_wall")
    ctl = b.controller
    n, m = ctl.n, ctl.m
    sigma_v, sigma_F = 0.002, np.array([0.5] * 3 + [0.01] * 3)
    fit = rate_limit_scale(ctl, b.q0, 1e12, sigma_v, sigma_F, 1.0)  # no limit: the step at c = 1
    probe = ctl.scaled(0.6)
    probe.torque_limit = probe.torque_rate_limit = None
    rng = np.random.default_rng(3)
    steps = []
    with probe.in_layer():
        probe.reset(0.0, b.q0, np.zeros(n))
        start = probe.snapshot()
        for _ in range(400):
            taus = []
            for _ in range(2):
                probe.restore(start)
                taus.append(probe.compute(ctl.period, b.q0, rng.normal(0, sigma_v, n), rng.normal(0, 1, m) * sigma_F))
            steps.append(taus[1] - taus[0])
    sampled = np.std(steps, axis=0)
    joint = int(np.argmax(sampled))
    limit = np.full(n, 1e12)
    limit[joint] = sampled[joint] / ctl.period  # the rate limit the sampled 1-sigma step at c = 0.6 just meets
    at = rate_limit_scale(ctl, b.q0, limit, sigma_v, sigma_F, 1.0)
    assert fit.scale == 1.0
    assert at.joint == joint and at.scale == pytest.approx(0.6, abs=0.1)
