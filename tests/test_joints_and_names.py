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
        ri.VSMRCConfig(
            ri.compensator_gains(imp, -10 * np.eye(6)), D=np.diag([100.0] * 3 + [1.0] * 3), eps=0.0, boundary_layer=0.05
        ),
    )
    run = ri.simulate(arm, ctl, ri.RunOptions(duration=0.6, q0=q0, progress=False))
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
    # (l3b has an inertia: a joint that moves none makes M(q) singular and is refused)
    extra = f"<link name='l2b'>{INERTIAL}</link><link name='l3b'>{INERTIAL}</link>"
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


# ---------------------------------------------------------------------- arms that did not load (#24)
def _moving(urdf: str, keep: str) -> dict[str, float]:
    """Lock every moving joint of ``urdf`` whose name does not match ``keep`` (what a user writes)."""
    import re

    joints = re.findall(r"<joint name=\"([^\"]+)\" type=\"(?!fixed)", open(urdf).read())
    return {j: 0.0 for j in joints if not re.fullmatch(keep, j)}


PR2 = str(ERD / "pr2_description/urdf/pr2.urdf")
ROMEO = str(ERD / "romeo_description/urdf/romeo.urdf")
OTHER_ARMS = {
    "talos_left_arm": (str(ERD / "talos_data/robots/talos_left_arm.urdf"), {"gripper_left_joint": 0.0}, 6),
    "so100": (str(ERD / "so_arm_description/urdf/so100.urdf"), {"gripper": 0.0}, 5),
    "pr2_left_arm": (
        PR2,
        _moving(PR2, r"l_(shoulder_pan|shoulder_lift|upper_arm_roll|elbow_flex|forearm_roll|wrist_(flex|roll))_joint"),
        7,
    ),
    "romeo_left_arm": (ROMEO, _moving(ROMEO, r"L(Shoulder|Elbow|Wrist)\w+"), 7),
}


@pytest.mark.filterwarnings("error::robust_impedance.analysis.loop_rate.SampledDataWarning")
@pytest.mark.parametrize("name", sorted(OTHER_ARMS))
def test_arms_that_were_refused_load_and_hold_a_designed_pose_for_1s(name):
    """Talos (a mimic tag on a fixed joint), so100 (a locked joint named as a link), pr2 and
    romeo (a non-physical inertia on a link welded to the base by the locks) load with the locks
    a user writes, and a designed VSMRC holds a pose on each for 1 s."""
    urdf, locked, n = OTHER_ARMS[name]
    arm = ri.load_robot(urdf, locked_joints=locked)
    assert arm.n == n
    q0 = 0.5 * (np.clip(arm.model.lowerPositionLimit, -2, 2) + np.clip(arm.model.upperPositionLimit, -2, 2))
    body = arm.body_names[-1]
    scn = {
        "name": f"{name}_hold",
        "duration": 1.0,
        "robot": {"source": urdf, "locked_joints": locked, "task": "position"},
        "initial": {"q": q0.tolist()},
        "uncertainty": {"parameterization": "physical", "bodies": {body: {"mass": "±20%"}}},
        "environment": {"type": "free"},
        "impedance": {
            "form": "general",
            "Mm": [2.0] * 3,
            "Bm": [60.0] * 3,
            "Km": [450.0] * 3,
            "motion": {"start": "initial", "goal_offset": [0.0] * 3, "duration": 1.0},
        },
        "controller": {"type": "vsmrc", "A": [-10.0] * 3, "design": "auto", "period": 0.001, "torque_limit": "none"},
    }
    run = ri.run_scenario(ri.build(scn))
    assert run.status == "completed"
    e = run.series["e"]
    assert np.all(np.isfinite(e)) and np.abs(e).max() < 0.01  # held within 1 cm


def test_mimic_tag_on_a_fixed_joint_is_inert(tmp_path):
    extra = "<link name='l4'/>"
    fixed = "<joint name='jf' type='fixed'><parent link='l3'/><child link='l4'/><mimic joint='j2'/></joint>"
    arm = ri.load_robot(_urdf(tmp_path, CHAIN + fixed, extra))
    assert arm.n == 3


def test_locked_joint_named_as_a_link_is_locked(tmp_path):
    """Pinocchio's reduction refuses a joint named as a link ("Several frames match"); the
    library renames the joint inside, and the arm is the same as with a distinct name."""
    clash = CHAIN.replace("name='j3'", "name='l3'")
    arm = ri.load_robot(_urdf(tmp_path, clash, name="clash.urdf"), locked_joints={"l3": 0.4})
    ref = ri.load_robot(_urdf(tmp_path, CHAIN), locked_joints={"j3": 0.4})
    q = np.array([0.2, -0.7])
    assert arm.joint_names == ["j1", "j2"]
    np.testing.assert_allclose(arm.terms(q, q).M, ref.terms(q, q).M, rtol=0, atol=1e-15)
    assert arm.source.locked_joints == {"l3": 0.4}
    from robust_impedance.viz.meshcat import visual_models  # the replay's model: the same lock

    assert visual_models(arm.source)[0].nv == 2


def test_non_physical_link_refused_where_it_moves_only(tmp_path):
    """A link welded to the fixed base (every joint to it locked) has no dynamics: its
    inertia is not checked; the same link on a moving joint is refused, naming it."""
    path = _urdf(tmp_path, CHAIN)
    light = "<link name='l1'><inertial><mass value='-1'/>"
    text = open(path).read().replace("<link name='l1'><inertial><mass value='1'/>", light, 1)
    open(path, "w").write(text)
    with pytest.raises(ri.RobotLoadError, match="link 'l1'.*moves with joint 'j1'"):
        ri.load_robot(path)
    # l1 welded to the base by locking j1: it moves nothing, the arm j2, j3 loads
    assert ri.load_robot(path, locked_joints={"j1": 0.0}).n == 2
    with pytest.raises(ri.RobotLoadError, match="link 'l1'"):
        ri.arm.robot.prepared_urdf(path)  # the text alone still names it


def test_massless_chain_refused_at_load_naming_the_joints(tmp_path):
    path = _urdf(tmp_path, CHAIN)
    text = open(path).read().replace(INERTIAL, "")
    open(path, "w").write(text)
    with pytest.raises(ri.RobotLoadError, match=r"joints \['j1', 'j2', 'j3'\] move no mass.*'l1'"):
        ri.load_robot(path)
    # only the last link massless: the last joint moves nothing
    path2 = _urdf(tmp_path, CHAIN, name="tip_massless.urdf")
    text2 = open(path2).read().replace(f"<link name='l3'>{INERTIAL}</link>", "<link name='l3'/>")
    open(path2, "w").write(text2)
    with pytest.raises(ri.RobotLoadError, match=r"joints \['j3'\] move no mass"):
        ri.load_robot(path2)


@pytest.mark.filterwarnings("error::robust_impedance.analysis.loop_rate.SampledDataWarning")
def test_one_joint_arm_loads_with_a_default_task_and_runs(tmp_path):
    """Pinocchio gives a one-joint arm's frame Jacobian as a vector (6,): the default task,
    the terms and a designed run see (6, 1)."""
    path = str(tmp_path / "one.urdf")
    open(path, "w").write(
        f"""<robot name='one'><link name='base'/><link name='l1'>{INERTIAL}</link><link name='tip'/>
      <joint name='j1' type='revolute'><parent link='base'/><child link='l1'/><axis xyz='0 0 1'/>
        <limit lower='-3' upper='3' effort='50' velocity='2'/></joint>
      <joint name='tipj' type='fixed'><parent link='l1'/><child link='tip'/><origin xyz='0.5 0 0'/></joint>
    </robot>"""
    )
    arm = ri.load_robot(path)
    assert arm.n == 1 and arm.m == 1 and arm.task.axes in (("x",), ("y",))
    t = arm.terms(np.array([0.3]), np.array([0.5]))
    assert t.J.shape == (1, 1) and t.Jdot.shape == (1, 1) and t.M.shape == (1, 1)
    # J = d x / d q of the tip at 0.5 m, by finite differences
    h = 1e-7
    x = lambda q: arm.terms(np.array([q]), np.zeros(1)).x[0]  # noqa: E731
    assert t.J[0, 0] == pytest.approx((x(0.3 + h) - x(0.3 - h)) / (2 * h), rel=1e-6)
    axis = arm.task.axes[0]
    scn = {
        "name": "one_hold",
        "duration": 0.5,
        "robot": {"source": path},
        "initial": {"q": [0.3]},
        "uncertainty": {"parameterization": "physical", "bodies": {"l1": {"mass": "±20%"}}},
        "environment": {"type": "free"},
        "impedance": {"form": "general", "Mm": [1.0], "Bm": [30.0], "Km": [225.0]},
        "controller": {"type": "vsmrc", "A": [-10.0], "design": "auto", "period": 0.001},
    }
    run = ri.run_scenario(ri.build(scn))
    assert run.status == "completed" and axis in ("x", "y")
    assert np.abs(run.series["e"]).max() < 1e-3
