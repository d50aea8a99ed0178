"""MuJoCo as a second plant: its terms equal Pinocchio's; with the library's analytic wall it
reproduces the library's own simulator, for VSMRC and the nominal baseline."""

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.studies.scenarios import build, load_scenario

mujoco = pytest.importorskip("mujoco", reason="the MuJoCo plant needs the [mujoco] extra (pip install mujoco)")

import robust_impedance.loop.mujoco_plant  # noqa: E402, F401
from robust_impedance.loop.mujoco_plant import MujocoPlant, compile_model, terms_check  # noqa: E402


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
    assert run.info.extra.get("loop_rate") == ref.info.extra.get("loop_rate")  # checked for the same wall


def test_a_rigid_wall_is_refused_on_mujoco():
    data = load_scenario("paper_rigid").data
    with pytest.raises(ri.ConfigurationError, match=r"\[plant\] engine.*rigid wall is a constraint"):
        ri.run_scenario({**data, "plant": {"engine": "mujoco"}}, duration=0.01)


def _push(plant, robot, q0, force, duration=0.4, hold_y=True):
    """Open loop: gravity compensation plus Jᵀ (force along the wall's normal, and a stiff PD on
    the tangent when ``hold_y``) for ``duration`` [s]; the tip's depth (m,) per 1 ms tick."""
    import pinocchio as pin

    model, data = robot.model, robot.model.createData()
    plant.reset(q0)
    depth = []
    for _ in range(int(round(duration / 1e-3))):
        s = plant.state()
        pin.computeJointJacobians(model, data, s.q)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, robot.frame_id, pin.LOCAL_WORLD_ALIGNED)[:3]
        vel = J @ s.v
        tangent = -2000.0 * s.position[1] - 200.0 * vel[1] if hold_y else 0.0
        tau = pin.computeGeneralizedGravity(model, data, s.q) + J.T @ np.array([force, tangent, 0.0])
        plant.step(tau, 1e-3)
        depth.append(plant.state().position[0] - 1.0)
    return np.array(depth)


@pytest.mark.parametrize("options", [{"condim": 1}, {"cone": "elliptic"}, {"cone": "pyramidal"}])
def test_mujocos_contact_has_the_target_static_stiffness(options):
    """At rest under a steady push, MuJoCo's contact holds f = K δ (D18), for each cone."""
    from robust_impedance.loop.mujoco_plant import MujocoContact

    b = build("paper_elastic")
    plant = MujocoPlant(b.plant, b.environment, max_step=1e-3, contact=MujocoContact(damping=300.0, **options))
    for force in (10.0, 40.0):
        depth = _push(plant, b.plant, b.q0, force, duration=1.5)[-1]
        F = plant.sense().F[0]
        assert abs(F - force) < 1e-3 * force  # at rest: the push
        assert abs(F / depth - 4000.0) < 1e-3 * 4000.0  # 4000.0 N/m measured (3999.9 pyramidal)


def test_mujocos_soft_contact_moves_the_arm_as_the_analytic_wall():
    """Open loop, the same push: MuJoCo's contact and the library's wall give the same depth
    over time (an undamped spring on the arm), because the default small impedance adds only
    d/(1 - d) of the body's mass. A near-rigid impedance (d = 0.99) makes the arm look 99 times
    heavier along the normal: the same push then creeps in (the previous default's failure)."""
    from robust_impedance.loop.mujoco_plant import MujocoContact

    b = build("paper_elastic")
    wall = ri.ElasticWall(point=[1.0, 0.0, 0.0], normal=[1.0, 0.0, 0.0], stiffness=4000.0)
    reference = _push(ri.PinocchioPlant(b.plant, wall, max_step=1e-3), b.plant, b.q0, 40.0)
    soft = MujocoPlant(b.plant, wall, max_step=1e-3, contact=MujocoContact(condim=1))
    assert soft.contact.added_mass(wall, soft.contact_mass) < 0.0011 * soft.contact_mass
    depth = _push(soft, b.plant, b.q0, 40.0)
    assert np.abs(depth - reference).max() < 0.02 * np.abs(reference).max()  # 0.8 % (7.9 % at d = 0.01)
    stiff = MujocoPlant(b.plant, wall, max_step=1e-3, contact=MujocoContact(condim=1, impedance=0.99))
    assert np.abs(_push(stiff, b.plant, b.q0, 40.0) - reference).max() > 0.3 * np.abs(reference).max()


def test_mujocos_elliptic_friction_is_coulombs_while_sliding():
    """paper_elastic's tip slides along the wall: MuJoCo's friction is μ f_n (0.200), the
    analytic wall's regularised law too; the runs stay within 1 mm and the normal force
    within 1 N of each other."""
    data = load_scenario("paper_elastic").data
    ref = ri.run_scenario(data)
    run = ri.run_scenario({**data, "plant": {"engine": "mujoco", "contact": "mujoco"}})
    sliding = (run.t > 0.5) & (run.t < 1.2)
    np.testing.assert_allclose(np.abs(run.F[sliding, 1]) / run.F[sliding, 0], 0.2, rtol=0, atol=2e-3)
    assert np.abs(run.x - ref.x).max() < 1e-3  # 0.04 mm measured
    assert np.abs(run.F[:, 0] - ref.F[:, 0]).max() < 1.0


def test_mujocos_own_contact_runs_and_reads_the_force_on_the_wall():
    data = load_scenario("paper_elastic").data
    plant = {"engine": "mujoco", "contact": "mujoco", "mujoco_contact": {"condim": 1}}
    run = ri.run_scenario({**data, "plant": {**data.get("plant", {}), **plant}})
    assert run.status == "completed" and run.info.plant.integrator["contact"]["mujoco"]["condim"] == 1
    after = run.t >= run.info.settle_time
    assert np.all(run.F[after, 0] > 1.0)  # in contact on every tick, pushing into the wall (+x)
    assert np.abs(run.F[after, 0] - run.F_d[after, 0]).max() < 0.2  # 0.067 N measured (library: 0.067)
    plant = MujocoPlant(build(data).plant, build(data).environment, contact=ri.loop.mujoco_plant.MujocoContact())
    xml = plant.mjcf()
    assert 'name="wall"' in xml and 'name="ee_sphere"' in xml and "ee_wall" in xml
    again = mujoco.MjModel.from_xml_string(xml)  # the MJCF carries the tuned contact, not a placeholder
    np.testing.assert_allclose(again.pair_solref[0], plant.contact_solver["solref"], rtol=1e-5)
    np.testing.assert_allclose(again.pair_solreffriction[0], plant.contact_solver["solreffriction"], rtol=1e-5)
    with pytest.raises(ri.ConfigurationError, match=r"\[plant\] contact: MuJoCo's contact goes with engine"):
        ri.run_scenario({**data, "plant": {"contact": "mujoco"}}, duration=0.01)


@pytest.mark.parametrize("name", ["paper_elastic", "panda_wall"])
def test_designed_gains_hold_the_force_on_mujocos_contact(name):
    """The issue's acceptance: designed gains on MuJoCo's contact (elliptic friction) hold
    |F - F_d| <= 1 N after settling, with contact force on every tick."""
    data = load_scenario(name).data
    gains = ("D", "eps", "boundary_layer", "null_damping", "null_boundary_layer")
    controller = {**{k: v for k, v in data["controller"].items() if k not in gains}, "design": "auto"}
    if name == "paper_elastic":
        controller["certify"] = {"link2.mass": [0.5, 10.0], "link2.Izz": [0.05, 2.0]}
    run = ri.run_scenario({**data, "controller": controller, "plant": {"engine": "mujoco", "contact": "mujoco"}})
    f = 0 if name == "paper_elastic" else 2
    after = run.t >= run.info.settle_time
    assert run.status == "completed" and np.all(np.abs(run.F[after, f]) > 1.0)
    assert np.abs(run.F[after, f] - run.F_d[after, f]).max() <= 1.0  # 0.61 N, 0.099 N (library 0.60, 0.099)
    assert max(run.metrics()["tau_total_variation"]) < 100.0
    assert run.info.extra["loop_rate"]["ok"]  # checked along its path for the contact's stiffness


def test_the_check_sees_mujocos_contact_stiffness():
    data = load_scenario("paper_elastic").data
    plant = {"engine": "mujoco", "contact": "mujoco", "mujoco_contact": {"stiffness": 1e5}}
    assert ri.check_scenario(data, certificate=False, accuracy=False).stiffness == 4000.0
    assert ri.check_scenario({**data, "plant": plant}, certificate=False, accuracy=False).stiffness == 1e5


def test_a_bilateral_wall_on_mujocos_contact_is_said_to_be_one_sided():
    from robust_impedance.loop.mujoco_plant import MujocoContact

    b = build("paper_rigid")  # bilateral (eq 34)
    from robust_impedance.errors import RobustImpedanceWarning

    with pytest.warns(RobustImpedanceWarning, match="one-sided spring of 100000 N/m"):
        MujocoPlant(b.plant, b.environment, contact=MujocoContact())


def test_the_old_solimp_option_is_deprecated_not_broken():
    from robust_impedance.loop.mujoco_plant import MujocoContact

    with pytest.warns(DeprecationWarning, match="impedance"):
        c = MujocoContact(solimp=(0.02, 0.02, 0.001, 0.5, 2.0))
    assert c.impedance == 0.02
    with pytest.raises(ri.ConfigurationError, match="constant impedance"), pytest.warns(DeprecationWarning):
        MujocoContact(solimp=(0.9, 0.95, 0.001, 0.5, 2.0))
    with pytest.raises(ri.ConfigurationError, match="impedance must be in"):
        MujocoContact(impedance=1.0)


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


def test_panda_touch_lands_and_holds_on_mujocos_contact():
    """The contact task on MuJoCo's own contact (#23): it lands, holds |F - F_d| <= 2 N after
    settling, and never loses the contact from the first touch to the release."""
    data = load_scenario("panda_touch").data
    run = ri.run_scenario({**data, "plant": {**data["plant"], "engine": "mujoco", "contact": "mujoco"}})
    m = run.metrics()
    assert run.status == "completed" and run.info.plant.engine.startswith("mujoco")
    assert m["off_surface_ticks"] == 0 and m["bounces"] == 0 and m["impact_peak"] <= 15.0
    assert m["force_error_settled"][2] <= 2.0  # over the pressing phases after settling: 0.11 N


def test_the_urdf_s_joint_friction_and_damping_go_into_mujoco_s_joints_when_asked():
    robot = ri.load_robot("fr3")  # franka_description's <dynamics damping="0.003" friction="0.2"/>
    bare, _ = compile_model(robot)
    assert not np.any(bare.dof_frictionloss) and not np.any(bare.dof_damping)
    m, _ = compile_model(robot, joint_friction=True)
    np.testing.assert_allclose(m.dof_frictionloss, 0.2)
    np.testing.assert_allclose(m.dof_damping, 0.003)
    # a torque below the friction loss barely moves a joint at rest (MuJoCo's friction loss is a
    # soft constraint: it creeps), where the frictionless joint turns freely; gravity compensated
    robot.model.armature[:] = 0.195
    q = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.785])
    G = robot.terms(q, np.zeros(7)).G
    moved = []
    for friction in (True, False):
        plant = MujocoPlant(robot, joint_friction=friction)
        plant.reset(q)
        plant.step(G + np.r_[0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.15], 0.2)
        moved.append(abs(plant.state().q[6] - q[6]))
    assert moved[0] < 0.05 * moved[1], moved  # 0.15 N m for 0.2 s: 15 mrad free


def test_joint_friction_is_for_the_mujoco_plant_only():
    scn = load_scenario("fr3_hold")
    bad = ri.scenarios.loading.Scenario(
        {**scn.data, "plant": {**scn.section("plant"), "joint_friction": True}}, scn.origin
    )
    with pytest.raises(ri.ConfigurationError, match="joint_friction"):
        build(bad)
