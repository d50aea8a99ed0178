"""The robot seam (robust_impedance.hardware): the library's plants behind it, the real-time loop's
endings, the pre-flight's refusals, the FR3 link's force and error mapping."""

from __future__ import annotations

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.errors import RobotError
from robust_impedance.hardware.franka import robot_error, wrench_in_task
from robust_impedance.hardware.preflight import PreflightError
from robust_impedance.hardware.robot_run import run_on_robot
from robust_impedance.hardware.runner import RobotRunOptions
from robust_impedance.hardware.simulated import SimulatedLink
from robust_impedance.studies.scenarios.loading import Scenario


def _link(name: str = "fr3_hold", **kw) -> SimulatedLink:
    b = ri.build(name)
    b.run_plant.reset(b.q0, b.v0, 0.0)
    return SimulatedLink(b.run_plant, b.controller.period, **kw)


def _quiet(text: str) -> None:
    pass


def test_wrench_in_task_rotates_force_and_moment_into_the_task_frame() -> None:
    angle = 0.4
    R = np.array([[1, 0, 0], [0, np.cos(angle), -np.sin(angle)], [0, np.sin(angle), np.cos(angle)]])
    task = ri.TaskSpace(("x", "y", "z", "rx", "ry", "rz"), frame=R)
    w = np.array([1.0, 2.0, 3.0, 0.1, 0.2, 0.3])
    got = wrench_in_task(task, w)
    np.testing.assert_allclose(got, np.concatenate([R.T @ w[:3], R.T @ w[3:]]), atol=1e-12)
    position = ri.TaskSpace(("x", "z"))
    np.testing.assert_allclose(wrench_in_task(position, w), [1.0, 3.0])


def test_libfranka_errors_become_robot_errors_with_their_reason() -> None:
    franka = pytest.importorskip("pylibfranka")
    reflex = robot_error(franka.ControlException('motion aborted by reflex! ["joint_velocity_violation"]'))
    assert reflex.kind == "reflex" and "joint_velocity_violation" in reflex.reason
    lost = robot_error(franka.ControlException('aborted! ["communication_constraints_violation"]'))
    assert lost.kind == "communication"
    assert robot_error(franka.NetworkException("connection lost")).kind == "network"


def test_a_hold_behind_the_seam_completes_with_a_controlled_stop_and_its_timing() -> None:
    run = run_on_robot("fr3_hold", _link(), RobotRunOptions(), duration=0.3, say=_quiet)
    assert run.status == "completed"
    assert len(run) == 301 + 400  # the control ticks, then 0.2 s blend + 0.2 s hold
    timing = run.info.extra["timing"]
    assert timing["on_time"] == 1.0 and timing["compute_p99_9"] > 0
    assert np.isfinite(run.series["compute_time"][:301]).all()
    assert np.all(np.isfinite(run.e)) and np.abs(run.e[:301, :3]).max() < 1e-3
    assert np.abs(run.e[301:, :3]).max() < 1e-2  # the joint hold, on the plant's unknown payload
    assert any("controlled stop" in note for note in run.info.extra["stop"])
    assert run.info.extra["preflight"]["checked"] is True


def test_the_robot_stopping_the_motion_is_recorded_and_recovered() -> None:
    link = _link(stop_at=(0.1, RobotError("reflex", "cartesian_reflex")))
    run = run_on_robot("fr3_hold", link, RobotRunOptions(), duration=0.3, say=_quiet)
    assert run.status == "robot_stopped" and "cartesian_reflex" in run.info.error
    assert run.info.extra["robot_error"] == {"kind": "reflex", "reason": "cartesian_reflex"}
    assert link.recoveries == 1 and not link.finished  # no torque after the robot's own stop
    assert 95 <= len(run) <= 101


def test_leaving_the_envelope_is_a_controlled_stop_with_its_reason() -> None:
    scn = ri.load_scenario("fr3_move")
    scn = Scenario({**scn.data, "envelope": {"torque_factor": 0.3}}, scn.origin)
    link = _link("fr3_move")
    run = run_on_robot(scn, link, RobotRunOptions(), duration=2.0, say=_quiet)
    assert run.status == "left_envelope" and "left the envelope" in run.info.error and "torque" in run.info.error
    assert link.finished  # motion_finished sent after the hold


def test_missed_cycles_are_late_ticks_the_controller_integrates() -> None:
    run = run_on_robot("fr3_hold", _link(missed={50, 51, 120}), RobotRunOptions(), duration=0.3, say=_quiet)
    assert run.status == "completed"
    assert run.info.extra["timing"]["late_ticks"] == 3.0
    assert np.nanmax(run.series["interval"]) == pytest.approx(2e-3)


def test_gains_that_fail_the_check_are_refused_before_any_torque() -> None:
    from robust_impedance.studies.scenarios.runs import frozen_scenario

    frozen = frozen_scenario(ri.build("fr3_hold"))  # the designed gains, written out
    ctl = frozen["controller"]
    ctl["D"] = [50.0 * float(d) for d in np.atleast_1d(ctl["D"])]  # far past the loop-rate limit
    scn = Scenario(frozen, ri.load_scenario("fr3_hold").origin)
    link = _link()
    with pytest.raises(PreflightError, match="refused before any torque"):
        run_on_robot(scn, link, RobotRunOptions(), duration=0.3, say=_quiet)
    assert link.plant.t == 0.0  # the plant never stepped: no torque


def test_the_journal_keeps_the_robot_run(tmp_path) -> None:
    journal = tmp_path / "hold.npz"
    run = run_on_robot("fr3_hold", _link(), RobotRunOptions(journal=journal), duration=0.3, say=_quiet)
    saved = ri.Run.load(journal)
    assert len(saved) == len(run) and "compute_time" in saved.series
