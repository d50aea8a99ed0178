"""MuJoCo as a second plant: its terms equal Pinocchio's; with the library's analytic wall it
reproduces the library's own simulator, for VSMRC and the nominal baseline."""

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.scenarios import build, load_scenario

mujoco = pytest.importorskip("mujoco", reason="the MuJoCo plant needs the [mujoco] extra (pip install mujoco)")

import robust_impedance.mujoco_plant  # noqa: E402, F401
from robust_impedance.mujoco_plant import MujocoPlant, compile_model, terms_check  # noqa: E402


@pytest.mark.parametrize("name", ["planar_two_link", "ur5", "panda"])
def test_terms_agree_with_pinocchio(name):
    robot = ri.paper_arm() if name == "planar_two_link" else ri.load_robot(name)
    worst = terms_check(robot, samples=5)
    assert max(worst.values()) < 1e-9, worst  # 1e-15 measured


def test_the_perturbed_plant_compiles_with_its_payload_and_inertials():
    b = build("panda_wall")  # a 1.5 kg tool and heavier wrist links than the loaded Panda
    m, _ = compile_model(b.plant)
    masses = [b.plant.model.inertias[j].mass for j in range(1, b.plant.model.njoints)]
    np.testing.assert_allclose(m.body_mass[1:], masses, rtol=0, atol=1e-12)
    ref_mass = sum(b.reference.model.inertias[j].mass for j in range(1, b.reference.model.njoints))
    assert m.body_mass.sum() - ref_mass > 1.5  # the tool and the heavier wrist are in MuJoCo's model
    assert max(terms_check(b.plant, samples=3).values()) < 1e-9
    xml = MujocoPlant(b.plant).mjcf()
    again = mujoco.MjModel.from_xml_string(xml)
    assert again.nv == 7 and np.allclose(again.body_mass, m.body_mass)


@pytest.mark.parametrize("name", ["paper_elastic", "panda_wall"])
@pytest.mark.parametrize("controller", ["vsmrc", "nominal"])
def test_mujoco_with_the_analytic_wall_reproduces_the_library(name, controller):
    ref = ri.run_scenario(name, controller=controller)
    data = load_scenario(name).data
    on_mj = {**data, "plant": {**data.get("plant", {}), "engine": "mujoco"}}
    run = ri.run_scenario(on_mj, controller=controller)
    assert run.status == ref.status == "completed"
    assert run.info.plant.engine.startswith("mujoco 4")
    assert np.abs(run.x - ref.x).max() < 1e-9  # 1e-15 m measured (6e-11 on the Panda's nominal run)
    assert np.abs(run.F - ref.F).max() < 1e-6  # 3e-12 N measured
    assert np.abs(run.tau - ref.tau).max() < 1e-6


def test_a_rigid_wall_is_refused_on_mujoco():
    data = load_scenario("paper_rigid").data
    with pytest.raises(ri.ConfigurationError, match=r"\[plant\] engine.*rigid wall is a constraint"):
        ri.run_scenario({**data, "plant": {"engine": "mujoco"}}, duration=0.01)


def test_mujocos_own_contact_runs_and_reads_the_force_on_the_wall():
    data = load_scenario("paper_elastic").data
    plant = {"engine": "mujoco", "contact": "mujoco", "mujoco_contact": {"condim": 1}}
    run = ri.run_scenario({**data, "plant": {**data.get("plant", {}), **plant}})
    assert run.status == "completed" and run.info.plant.integrator["contact"]["mujoco"]["condim"] == 1
    after = run.t >= run.info.settle_time
    assert np.all(run.F[after, 0] > 1.0)  # in contact on every tick, pushing into the wall (+x)
    assert np.abs(run.F[after, 0] - run.F_d[after, 0]).max() < 5.0  # 3.99 N measured (frictionless)
    xml = MujocoPlant(build(data).plant, build(data).environment, contact=ri.mujoco_plant.MujocoContact()).mjcf()
    assert 'name="wall"' in xml and 'name="ee_sphere"' in xml
    with pytest.raises(ri.ConfigurationError, match=r"\[plant\] contact: MuJoCo's contact goes with engine"):
        ri.run_scenario({**data, "plant": {"contact": "mujoco"}}, duration=0.01)


def test_designed_gains_hold_contact_on_mujocos_contact():
    """MuJoCo's soft contact acts like a constraint within a tick: with it, the design takes the
    stiff limit for the force path. panda_wall then never loses the table after settling
    (measured 2.5 N, torque variation 26 N m/s; designed for its 5000 N/m wall it chatters, 58 N)."""
    data = load_scenario("panda_wall").data
    gains = ("D", "eps", "boundary_layer", "null_damping", "null_boundary_layer")
    controller = {**{k: v for k, v in data["controller"].items() if k not in gains}, "design": "auto"}
    plant = {**data["plant"], "engine": "mujoco", "contact": "mujoco"}
    run = ri.run_scenario({**data, "controller": controller, "plant": plant})
    after = run.t >= run.info.settle_time
    assert run.status == "completed" and np.all(np.abs(run.F[after, 2]) > 1.0)
    assert np.abs(run.F[after, 2] - run.F_d[after, 2]).max() < 5.0
    assert max(run.metrics()["tau_total_variation"]) < 100.0


def test_a_mujoco_run_replays_and_plots_as_any_other(tmp_path):
    pytest.importorskip("meshcat")
    from robust_impedance.viz.figures import plot_run
    from robust_impedance.viz.meshcat import export_html

    data = load_scenario("paper_elastic").data
    run = ri.run_scenario({**data, "plant": {"engine": "mujoco"}}, duration=0.1)
    path = run.save(tmp_path / "mj.npz")
    again = ri.Run.load(path)
    assert again.info.plant.engine.startswith("mujoco")
    html = export_html(again, tmp_path / "mj.html").read_text()
    assert "meshcat" in html.lower() and len(html) > 10_000
    assert all(p.is_file() for p in plot_run(again, tmp_path / "figs"))
