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
    assert np.abs(run.e[301:, :3]).max() < 1e-6  # the joint hold: the last correction frozen, no sag
    assert "the robot's clock" in run.info.extra["stop"][0]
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
    assert "the robot's clock" in run.info.extra["stop"][0]  # the run's notes kept through the stop
    # the breach is at the first tick, before any torque was written: the blend starts from the zero
    # torque the plant holds (not from the law's τ, 31 N m on joint 2), 1/200 of the way to the hold
    assert np.abs(run.tau[1]).max() < 0.5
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


# -- the FR3 link on a stand-in for libfranka's robot (synthetic states of known pose and wrench) --


class _Time:
    def __init__(self, t: float):
        self.t = t

    def to_sec(self) -> float:
        return self.t


class _State:
    def __init__(self, q, t: float, wrench=(0.0,) * 6, tau_J_d=(0.0,) * 7, gravity=(0.0, 0.0, -9.81)):
        self.q, self.dq = list(q), [0.0] * 7
        self.time = _Time(t)
        self.O_F_ext_hat_K = list(wrench)
        self.control_command_success_rate = 1.0
        self.tau_J_d = list(tau_J_d)
        self.O_ddP_O = list(gravity)


class _Control:
    def __init__(self, robot):
        self.robot = robot

    def readOnce(self):  # noqa: N802 - libfranka's name
        robot = self.robot
        if robot.fail_at is not None and robot.cycle >= robot.fail_at:
            raise robot.franka.ControlException('motion aborted by reflex! ["cartesian_reflex"]')
        robot.cycle += 1
        return _State(robot.q, 1e-3 * robot.cycle, robot.wrench, robot.applied), _Time(1e-3)

    def writeOnce(self, command):  # noqa: N802 - libfranka's name
        self.robot.sent.append((np.array(command.tau_J), bool(command.motion_finished)))
        self.robot.applied = list(command.tau_J)


class _FakeFranka:
    """libfranka's Robot as the link calls it, with a model gravity of its own (the robot's)."""

    def __init__(self, franka, q, model_gravity, wrench=(0.0,) * 6, fail_at=None):
        self.franka, self.q, self.wrench, self.fail_at = franka, q, wrench, fail_at
        self.model_gravity = model_gravity
        self.cycle, self.sent, self.applied, self.recovered = 0, [], [0.0] * 7, 0

    def read_once(self):
        return _State(self.q, 0.0, self.wrench)

    def load_model(self):
        fake = self

        class _Model:
            def gravity(self, state):
                return list(fake.model_gravity)

        return _Model()

    def set_collision_behavior(self, *thresholds):
        self.thresholds = thresholds

    def set_load(self, *load):
        self.load = load

    def start_torque_control(self):
        return _Control(self)

    def automatic_error_recovery(self):
        self.recovered += 1


Q_FR3 = np.array([0.0, -0.3, 0.0, -2.0, 0.0, 1.8, 0.785])


def _franka_link(model_gravity=None, **fake):
    franka = pytest.importorskip("pylibfranka")
    robot = ri.load_robot("fr3")
    ours = robot.terms(Q_FR3, np.zeros(7)).G if model_gravity is None else model_gravity
    stand_in = _FakeFranka(franka, Q_FR3, ours, **fake)
    link = ri.FrankaLink("10.0.0.2", robot, connect=lambda host, mode: stand_in)
    return link, stand_in, robot


def test_the_franka_link_sends_the_torque_less_the_robot_s_gravity_within_its_rate_step() -> None:
    link, robot, model = _franka_link()
    first = link.begin()
    assert first.t == pytest.approx(1e-3) and np.allclose(first.q, Q_FR3)
    g = model.terms(Q_FR3, np.zeros(7)).G
    link.write(g + 0.3)  # a small correction: sent as it is
    np.testing.assert_allclose(robot.sent[-1][0], 0.3, atol=1e-12)
    link.read()
    link.write(g + 5.0)  # a step past half the FR3's rate in one cycle: held to 0.5 N m from the last
    np.testing.assert_allclose(robot.sent[-1][0], 0.8, atol=1e-12)
    assert link.rate_clamped == 1
    link.read()
    link.finish(g + 0.8)
    assert robot.sent[-1][1] is True  # motion_finished
    assert robot.thresholds[0] == [20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0]


def test_the_franka_link_reads_the_wrench_estimate_in_the_task_axes_with_the_library_sign() -> None:
    wrench = (3.0, -2.0, -10.0, 0.1, 0.2, -0.3)  # the robot pushing down on a table: -z, base axes
    link, _, model = _franka_link(wrench=wrench)
    reading = link.begin()
    np.testing.assert_allclose(reading.F, wrench)  # the pose task's axes are the base's
    angle = 0.3
    R = np.array([[np.cos(angle), -np.sin(angle), 0], [np.sin(angle), np.cos(angle), 0], [0, 0, 1]])
    link.robot = model.with_task(task=ri.TaskSpace(("x", "y", "z", "rx", "ry", "rz"), frame=R))
    F = link.read().F
    np.testing.assert_allclose(F[:3], R.T @ np.array(wrench[:3]), atol=1e-12)
    np.testing.assert_allclose(F[3:], R.T @ np.array(wrench[3:]), atol=1e-12)


def test_the_franka_link_refuses_a_urdf_whose_gravity_is_not_the_robot_s() -> None:
    link, robot, model = _franka_link(model_gravity=np.full(7, 3.0) + 0.0)
    with pytest.raises(ri.ConfigurationError, match="not the robot's"):
        link.begin()
    assert robot.sent == []  # no torque


def test_a_reflex_on_the_franka_link_is_a_robot_error_then_recovered() -> None:
    link, robot, _ = _franka_link(fail_at=30)
    b = ri.build("fr3_hold")
    run = ri.run_controller(link, b.controller, ri.RobotRunOptions(duration=1.0))
    assert run.status == "robot_stopped" and "cartesian_reflex" in run.info.error
    assert run.info.extra["robot_error"]["kind"] == "reflex"
    assert robot.recovered == 1 and not robot.sent[-1][1]  # no motion_finished after the robot's own stop
    steps = np.diff(np.array([s for s, _ in robot.sent]), axis=0)
    assert np.abs(steps).max() <= 0.5 + 1e-12  # every command within the rate step


class _Interrupting(SimulatedLink):
    def read(self):
        if self.plant.t >= 0.1:
            self.interrupt_at, self.read = self.plant.t, super().read  # once
            raise KeyboardInterrupt
        return super().read()


def test_ctrl_c_is_a_controlled_stop_and_the_run_is_kept() -> None:
    b = ri.build("fr3_hold")
    b.run_plant.reset(b.q0, b.v0, 0.0)
    link = _Interrupting(b.run_plant, b.controller.period)
    run = run_on_robot("fr3_hold", link, RobotRunOptions(), duration=1.0, say=_quiet)
    assert run.status == "interrupted" and link.finished
    assert any("controlled stop" in note for note in run.info.extra["stop"])
    assert 0.1 + 0.4 - 2e-3 <= run.t[-1] <= 0.1 + 0.4 + 2e-3  # the stop: 0.2 s blend, 0.2 s hold


def test_the_robot_command_runs_a_scenario_behind_the_seam(tmp_path) -> None:
    from robust_impedance.cli import main

    code = main(["robot", "fr3_hold", "--simulated", "--duration", "0.2", "--out", str(tmp_path), "--no-html",
                 "--no-figures", "--quiet"])  # fmt: skip
    assert code == 0
    run = ri.Run.load(tmp_path / "fr3_hold_simulated.npz")
    assert run.status == "completed" and "compute_time" in run.series


def test_the_franka_page_s_python_block_runs() -> None:
    import re
    from pathlib import Path

    page = (Path(__file__).resolve().parents[1] / "docs" / "franka.md").read_text()
    blocks = re.findall(r"^```python\n(.*?)^```", page, re.S | re.M)
    assert len(blocks) == 1
    exec(compile(blocks[0], "docs/franka.md", "exec"), {})  # noqa: S102 - the page's example, as written


def test_a_tick_too_slow_for_the_cycle_is_refused_on_a_real_time_link() -> None:
    from robust_impedance.hardware.preflight import TickTiming, check_timing

    check_timing(TickTiming(3e-5, 8e-5, 1.2e-4, 2e-4, 1990), 1e-3)  # this host's, alone: passes
    with pytest.raises(PreflightError, match="p99.9 is 600 µs"):
        check_timing(TickTiming(3e-5, 4e-4, 6e-4, 9e-4, 1990), 1e-3)
    assert ri.FrankaLink.realtime and not SimulatedLink.realtime


def test_a_simulated_link_s_readings_go_through_the_scenario_s_faults() -> None:
    from robust_impedance.loop.faults import Faults

    b = ri.build("fr3_hold")
    b.run_plant.reset(b.q0, b.v0, 0.0)
    link = SimulatedLink(b.run_plant, b.controller.period, faults=Faults(sensing_delay=2))
    truth = [link.begin().q]
    readings = []
    tau = b.reference.terms(b.q0, np.zeros(7)).G * 0.9  # the arm sags: each tick's q differs
    for _ in range(6):
        link.write(tau)
        readings.append(link.read().q)
        truth.append(b.run_plant.state().q.copy())
    for k in range(2, 6):
        np.testing.assert_array_equal(readings[k], truth[k - 1])  # reading k+1 is the state at k-1
    assert not np.array_equal(truth[3], truth[1])
    with pytest.raises(ri.ConfigurationError, match="faults"):
        SimulatedLink(b.run_plant, 1e-3, faults={"sensing_delay": 2})


def test_the_robot_s_limits_are_the_controller_s_where_tighter_joint_by_joint() -> None:
    from robust_impedance.hardware.link import RobotReading
    from robust_impedance.hardware.preflight import at_robot_start

    scn = ri.load_scenario("fr3_hold")
    own = Scenario(
        {**scn.data, "controller": {**scn.data["controller"], "torque_limit": [50, 90, 50, 90, 5, 20, 5]}}, scn.origin
    )
    start = RobotReading(0.0, np.zeros(7), np.zeros(7), np.zeros(6))
    ctl = at_robot_start(own, start, ((87.0,) * 4 + (12.0,) * 3, 500.0)).data["controller"]
    assert ctl["torque_limit"] == [50.0, 87.0, 50.0, 87.0, 5.0, 12.0, 5.0]
    assert ctl["torque_rate_limit"] == [500.0] * 7  # the scenario's 1000, the robot's 500
    urdf = at_robot_start(scn, start, ((87.0,) * 4 + (12.0,) * 3, None)).data["controller"]
    assert urdf["torque_limit"] == [87.0] * 4 + [12.0] * 3 and urdf["torque_rate_limit"] == 1000.0


def test_a_contact_task_through_the_seam_ends_with_its_outcome() -> None:
    """An arm, a surface and a task the robot issue did not name: panda_touch behind the seam."""
    b = ri.build("panda_touch")
    b.run_plant.reset(b.q0, b.v0, 0.0)
    run = run_on_robot("panda_touch", SimulatedLink(b.run_plant, b.controller.period), RobotRunOptions(), say=_quiet)
    assert run.status == "completed" and run.info.extra["task_outcome"] == "done"
    cut = run_on_robot("panda_touch", _link("panda_touch"), RobotRunOptions(), duration=1.0, say=_quiet)
    assert cut.status == "unfinished" and cut.info.extra["task_outcome"] != "done"  # not "completed"
