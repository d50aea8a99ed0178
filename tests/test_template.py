"""``robust-impedance init``: a commented scenario for any arm, which check and run take as written."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.arm.urdf_files import example_robot_data_dir
from robust_impedance.cli import main
from robust_impedance.studies.scenarios.template import arm_chain, template


def _init(capsys, tmp_path, *argv):
    assert main(["init", *argv]) == 0
    out, err = capsys.readouterr()
    path = tmp_path / "s.toml"
    path.write_text(out)
    return path, err


@pytest.mark.parametrize(
    "source, task",
    [
        ("ur10", "hold"),
        ("tiago", "hold"),  # a mobile manipulator: its arm, the torso, head, hand and wheels locked
        ("kinova_description/robots/kinova.urdf", "touch"),  # a file, continuous joints, a contact task
        ("z1", "hold"),
    ],
)
def test_init_writes_a_scenario_that_check_and_run_take_as_written(source, task, capsys, tmp_path):
    if "/" in source:
        source = str(example_robot_data_dir() / source)
    path, err = _init(capsys, tmp_path, source, "--task", task)
    assert "frame:" in err and "chain" in err
    data = tomllib.loads(path.read_text())
    robot = ri.load_robot(
        data["robot"]["source"], frame=data["robot"]["frame"], locked_joints=data["robot"].get("locked_joints", {})
    )
    q0 = np.array(data["initial"]["q"])
    lo, hi = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    assert np.all(q0 >= np.maximum(lo, -np.pi)) and np.all(q0 <= np.minimum(hi, np.pi))  # inside the ranges
    assert (
        data["controller"]["design"] == "auto" and data["uncertainty"]["payloads"][0]["frame"] == data["robot"]["frame"]
    )
    assert main(["check", str(path)]) == 0
    out = tmp_path / "out"
    short = ["--duration", "0.5"] if task == "hold" else []  # a touch runs its whole task
    assert main(["run", str(path), "--out", str(out), "--quiet", "--no-html", "--no-figures", *short]) == 0
    said = capsys.readouterr().out
    assert "status completed" in said
    if task == "touch":
        assert "contact task outcome: done" in said


def test_the_arm_is_the_longest_serial_chain_and_its_tip():
    tiago = arm_chain("tiago")
    assert tiago.joints == tuple(f"arm_{k}_joint" for k in range(1, 8))
    assert "torso_lift_joint" in tiago.locked and "head_1_joint" in tiago.locked
    assert all(not j.startswith("arm_") for j in tiago.locked)
    assert arm_chain("panda").frame == "panda_hand_tcp" and set(arm_chain("panda").locked) == {
        "panda_finger_joint1",
        "panda_finger_joint2",
    }
    assert arm_chain("ur10").frame == "tool0" and arm_chain("ur10").locked == {}
    assert arm_chain("ur10", frame="wrist_3_link").frame == "wrist_3_link"
    text, _ = template("ur10", frame="wrist_3_link")
    assert 'frame = "wrist_3_link"' in text


def test_init_refuses_what_it_cannot_read_and_run_of_a_urdf_points_to_it(capsys, tmp_path):
    assert main(["init", "no_such_robot"]) == 2
    err = capsys.readouterr().err
    assert "unknown robot 'no_such_robot'" in err and "kinova" in err and "<path to a .urdf file>" in err
    assert main(["init", "so_arm"]) == 2  # a folder of two URDFs: named, not guessed
    assert "valid robots: 'so100', 'so101'" in capsys.readouterr().err
    with pytest.raises(SystemExit) as bad:  # argparse: the valid tasks named
        main(["init", "ur10", "--task", "juggle"])
    assert bad.value.code == 2 and "choose from 'hold', 'touch'" in capsys.readouterr().err
    urdf = example_robot_data_dir() / "z1_description/urdf/z1.urdf"
    assert main(["run", str(urdf), "--out", str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert "not a scenario" in err and f"robust-impedance init {urdf}" in err
