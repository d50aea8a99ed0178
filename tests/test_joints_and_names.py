"""Arms the other tests do not pick: continuous joints, trees, fixed joints mid-chain,
massless links, duplicate names; and the URDFs that must be refused at load, each naming
what is wrong."""

import textwrap

import numpy as np
import pinocchio as pin
import pytest

import robust_impedance as ri

ERD = ri.arm.robot.example_robot_data_dir()
INERTIAL = "<inertial><mass value='1'/><inertia ixx='0.01' iyy='0.01' izz='0.01' ixy='0' ixz='0' iyz='0'/></inertial>"
KINOVA = str(ERD / "kinova_description/robots/kinova.urdf")


def _urdf(tmp_path, joints: str, links: str = "", name="arm.urdf"):
    """A small URDF: base -> l1 -> l2 (revolute z, y) unless ``joints`` says otherwise."""
    inertial = (
        "<inertial><mass value='1'/><inertia ixx='0.01' iyy='0.01' izz='0.01' ixy='0' ixz='0' iyz='0'/></inertial>"
    )
    body = f"""<robot name='arm'>
      <link name='base'/>
      <link name='l1'>{inertial}</link>
      <link name='l2'>{inertial}</link>
      <link name='l3'>{inertial}</link>
      {links}
      {joints}
    </robot>"""
    path = tmp_path / name
    path.write_text(textwrap.dedent(body))
    return str(path)


CHAIN = """
  <joint name='j1' type='revolute'><parent link='base'/><child link='l1'/><axis xyz='0 0 1'/>
    <limit lower='-3' upper='3' effort='10' velocity='2'/></joint>
  <joint name='j2' type='revolute'><parent link='l1'/><child link='l2'/><origin xyz='0.5 0 0'/><axis xyz='0 0 1'/>
    <limit lower='-3' upper='3' effort='10' velocity='2'/></joint>
  <joint name='j3' type='revolute'><parent link='l2'/><child link='l3'/><origin xyz='0.4 0 0'/><axis xyz='0 1 0'/>
    <limit lower='-3' upper='3' effort='10' velocity='2'/></joint>
"""


def test_continuous_joints_are_angles_everywhere(tmp_path):
    arm = ri.load_robot(KINOVA)
    assert arm.model.nq == arm.model.nv == arm.n == 6  # three continuous joints among six
    q0 = np.array([0.2, 2.9, 1.3, -2.07, 1.4, 0.0])
    x0 = arm.terms(q0, np.zeros(6)).x
    imp = ri.DesiredImpedance(
        np.diag([2.0] * 3 + [0.2] * 3),
        np.diag([60.0] * 3 + [6.0] * 3),
        np.diag([450.0] * 3 + [45.0] * 3),
        np.zeros((6, 6)),
        ri.MinimumJerk(x0, x0 + [0.03, 0.0, 0.0, 0.0, 0.0, 0.0], 0.5),
    )
    ctl = ri.VSMRCController(
        arm,
        imp,
        ri.compensator_gains(imp, -10 * np.eye(6)),
        D=np.diag([100.0] * 3 + [1.0] * 3),
        eps=0.0,
        boundary_layer=0.05,
    )
    run = ri.simulate(arm, ctl, duration=0.6, q0=q0, progress=False)
    assert run.status == "completed" and run.q.shape == (601, 6)
    assert np.abs(run.e[:, :3]).max() < 2e-3 and np.abs(run.x[-1, 0] - x0[0] - 0.03) < 1e-3
    np.testing.assert_allclose(run.q[0], q0)  # the run file holds the angles given
    # a continuous joint turns past ±π without a jump: angles, not a wrapped configuration
    q_far = q0 + np.array([4.0, 0, 0, 0, 0, 0])
    np.testing.assert_allclose(
        arm.forward(q_far).translation, arm.forward(q_far - 2 * np.pi * np.eye(6)[0]).translation, atol=1e-12
    )
    path = run.save(tmp_path / "kinova.npz")
    pytest.importorskip("meshcat")
    from robust_impedance.viz.meshcat import export_html, visual_models

    model, _ = visual_models(ri.Run.load(path).info.plant.robot and arm.source)
    assert model.nq == 6
    assert export_html(ri.Run.load(path), tmp_path / "kinova.html").stat().st_size > 10_000


def test_z1_loads_though_a_joint_and_a_link_share_a_name():
    z1 = ri.load_robot("z1")
    assert z1.frame == "gripperStator" and z1.model.frames[z1.frame_id].type == pin.FrameType.BODY
    payload = ri.perturbed(z1, payload=[ri.Payload("gripperStator", mass=0.5)])
    assert payload.model.inertias[z1.model.frames[z1.frame_id].parentJoint].mass > 0.5
    unc = ri.Uncertainty(z1, payloads=[ri.PayloadUncertainty("gripperStator", mass=(0.0, 1.0))])
    assert unc.names == ["payload@gripperStator.mass"]
    assert z1.with_task(frame="gripperStator", task="position").m == 3


def test_double_pendulum_is_not_offered_as_an_arm():
    assert "double_pendulum" not in ri.EXAMPLE_ROBOTS
    with pytest.raises(ri.UnknownNameError, match="double_pendulum"):
        ri.load_robot("double_pendulum")


def test_every_offered_arm_can_move_its_default_task():
    rng = np.random.default_rng(3)
    for name in ri.EXAMPLE_ROBOTS:
        arm = ri.load_robot(name)
        J = arm.terms(arm.random_configuration(rng), np.zeros(arm.n)).J
        assert np.linalg.matrix_rank(J) == arm.m, name


def test_default_task_follows_the_plane_of_a_planar_arm():
    arm = ri.load_robot(str(ERD / "double_pendulum_description/urdf/double_pendulum_continuous.urdf"))
    assert arm.task.axes == ("y", "z")  # it turns about x


def test_branching_tree_needs_its_frame_named(tmp_path):
    tree = (
        CHAIN
        + """
  <joint name='j2b' type='revolute'><parent link='l1'/><child link='l2b'/><origin xyz='0 0.5 0'/><axis xyz='0 0 1'/>
    <limit lower='-3' upper='3' effort='10' velocity='2'/></joint>
  <joint name='j3b' type='revolute'><parent link='l2b'/><child link='l3b'/><axis xyz='0 1 0'/>
    <limit lower='-3' upper='3' effort='10' velocity='2'/></joint>
"""
    )
    extra = f"<link name='l2b'>{INERTIAL}</link><link name='l3b'/>"
    path = _urdf(tmp_path, tree, extra)
    with pytest.raises(ri.RobotLoadError, match="branching tree.*name the end-effector frame"):
        ri.load_robot(path)
    arm = ri.load_robot(path, frame="l3")
    assert arm.n == 5 and arm.task.axes == ("x", "y")  # l3 sits on j3's axis: j1, j2 move it in the plane


def test_fixed_joint_mid_chain_merged_body_is_named_by_any_of_its_links(tmp_path):
    mid = (
        CHAIN.replace("<parent link='l2'/><child link='l3'/>", "<parent link='l2c'/><child link='l3'/>")
        + """
  <joint name='fix' type='fixed'><parent link='l2'/><child link='l2c'/><origin xyz='0.1 0 0'/></joint>
"""
    )
    half = INERTIAL.replace("'1'", "'0.5'")
    extra = f"<link name='l2c'>{half}</link>"
    arm = ri.load_robot(_urdf(tmp_path, mid, extra))
    assert arm.n == 3
    by_link = ri.Uncertainty(arm, bodies={"l2c": {"mass": "±10%"}})
    by_first = ri.Uncertainty(arm, bodies={"l2": {"mass": "±10%"}})
    assert by_link.names == by_first.names and by_link.lo == pytest.approx(by_first.lo)
    assert by_first.lo[0] == pytest.approx(0.9 * 1.5)  # the merged body: 1 kg + 0.5 kg
    with pytest.raises(ri.InertialParameterError, match="listed twice"):
        ri.Uncertainty(arm, bodies={"l2": {"mass": "±10%"}, "l2c": {"mass": "±5%"}})


def test_massless_links_work(tmp_path):
    chain = CHAIN
    links = ""
    path = _urdf(tmp_path, chain, links).replace("arm.urdf", "arm.urdf")
    text = (
        open(path)
        .read()
        .replace(
            f"<link name='l2'>{INERTIAL}</link>",
            "<link name='l2'/>",
        )
    )
    open(path, "w").write(text)
    arm = ri.load_robot(path)
    M = arm.terms(np.array([0.1, 0.5, 0.3]), np.zeros(3)).M
    assert np.all(np.isfinite(M)) and np.linalg.eigvalsh(M).min() > 0


@pytest.mark.parametrize(
    ("change", "match"),
    [
        (("j2' type='revolute'", "j2' type='floating'"), "joint 'j2' is 'floating'"),
        (("j2' type='revolute'", "j2' type='planar'"), "joint 'j2' is 'planar'"),
        (
            ("<origin xyz='0.5 0 0'/><axis xyz='0 0 1'/>", "<origin xyz='0.5 0 0'/><axis xyz='0 0 0'/>"),
            "joint 'j2' has a zero",
        ),
        (
            ("<link name='l2'><inertial><mass value='1'/>", "<link name='l2'><inertial><mass value='-2'/>"),
            "link 'l2'.*mass",
        ),
        (
            (
                "<link name='l2'><inertial><mass value='1'/><inertia ixx='0.01' iyy='0.01' izz='0.01'",
                "<link name='l2'><inertial><mass value='1'/><inertia ixx='0.01' iyy='0.01' izz='0.05'",
            ),
            "link 'l2'.*triangle",
        ),
        (("<axis xyz='0 1 0'/>", "<axis xyz='0 1 0'/><mimic joint='j2'/>"), "joint 'j3' mimics 'j2'"),
    ],
)
def test_urdfs_refused_at_load_naming_the_joint_or_link(tmp_path, change, match):
    path = _urdf(tmp_path, CHAIN)
    text = open(path).read()
    assert change[0] in text
    open(path, "w").write(text.replace(change[0], change[1], 1))
    with pytest.raises(ri.RobotLoadError, match=match):
        ri.load_robot(path)


def test_locked_mimic_joint_is_accepted(tmp_path):
    path = _urdf(tmp_path, CHAIN.replace("<axis xyz='0 1 0'/>", "<axis xyz='0 1 0'/><mimic joint='j2'/>"))
    assert ri.load_robot(path, locked_joints=["j3"]).n == 2


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"gravity": "down"}, "gravity must be 3 finite numbers"),
        ({"locked_joints": {"panda_finger_joint1": "open"}}, "must be a finite number"),
        ({"locked_joints": "panda_finger_joint1"}, "joint names or name -> value"),
        ({"task": 3}, "task"),
        ({"frame": 7}, "unknown frame"),
    ],
)
def test_bad_load_arguments_are_the_library_error(kwargs, match):
    with pytest.raises(ri.RobustImpedanceError, match=match):
        ri.load_robot("panda", **kwargs)
