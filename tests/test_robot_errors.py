"""Every bad input to the robot layer raises the project's documented error."""

import numpy as np
import pytest

import robust_impedance as ri


def test_missing_urdf(tmp_path):
    with pytest.raises(ri.RobotLoadError, match="not found"):
        ri.load_robot(str(tmp_path / "nope.urdf"))


def test_malformed_urdf(tmp_path):
    bad = tmp_path / "bad.urdf"
    bad.write_text("<robot name='x'><link name='a'></robot>")
    with pytest.raises(ri.RobotLoadError, match="malformed"):
        ri.load_robot(str(bad))
    notrobot = tmp_path / "notrobot.urdf"
    notrobot.write_text("<html/>")
    with pytest.raises(ri.RobotLoadError, match="expected <robot>"):
        ri.load_robot(str(notrobot))
    empty = tmp_path / "empty.urdf"
    empty.write_text("<robot name='x'><link name='a'/></robot>")
    with pytest.raises(ri.RobotLoadError, match="no moving joint"):
        ri.load_robot(str(empty))


def test_unknown_robot_name():
    with pytest.raises(ri.UnknownNameError, match="panda"):
        ri.load_robot("pandaa")


def test_unknown_frame_lists_valid():
    with pytest.raises(ri.UnknownNameError) as err:
        ri.load_robot("planar_two_link", frame="hand")
    assert "'tip'" in str(err.value) and err.value.kind == "frame"
    assert isinstance(err.value, ri.RobustImpedanceError)


def test_unknown_locked_joint():
    with pytest.raises(ri.UnknownNameError, match="panda_joint1"):
        ri.load_robot("panda", locked_joints=["finger"])


def test_bad_state(two_link):
    with pytest.raises(ri.ShapeError, match=r"\(2,\)"):
        two_link.terms([0.1, 0.2, 0.3], [0.0, 0.0])
    with pytest.raises(ri.ShapeError):
        two_link.terms([0.1, 0.2], np.zeros((2, 1)))
    with pytest.raises(ri.NonFiniteError):
        two_link.terms([np.nan, 0.2], [0.0, 0.0])
    with pytest.raises(ri.NonFiniteError):
        two_link.terms([0.1, 0.2], [np.inf, 0.0])


def test_task_the_arm_cannot_provide(two_link):
    with pytest.raises(ri.TaskSpaceError, match="only 2 joints"):
        two_link.with_task(task="position")
    with pytest.raises(ri.TaskSpaceError, match="subset"):
        ri.TaskSpace(["x", "w"])
    with pytest.raises(ri.TaskSpaceError, match="preset"):
        ri.TaskSpace("planr")


def test_bad_perturbations(two_link):
    with pytest.raises(ri.InertialParameterError, match="mass"):
        ri.perturbed(two_link, set={"link2": {"mass": -1.0}})
    with pytest.raises(ri.InertialParameterError, match="triangle"):
        ri.perturbed(two_link, set={"link2": {"inertia": np.diag([0.1, 0.1, 5.0])}})
    with pytest.raises(ri.UnknownNameError, match="link2"):
        ri.perturbed(two_link, scale={"link3": 2.0})
    with pytest.raises(ri.UnknownNameError, match="tip"):
        ri.perturbed(two_link, payload=ri.Payload("hand", 1.0))
    with pytest.raises(ri.InertialParameterError, match="base"):
        ri.perturbed(two_link, payload=ri.Payload("surface", 1.0))
