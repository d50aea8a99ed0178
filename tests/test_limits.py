"""Actuator limits applied last: never exceeded, recorded beside the demand, the URDF's effort
by default; anti-windup holds the compensator while the torque is limited."""

import warnings

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.studies.scenarios import build, load_scenario


def test_torque_and_rate_limits_are_never_exceeded():
    data = load_scenario("panda_wall").data
    data = {
        **data,
        "controller": {**data["controller"], "torque_limit": [40.0] * 4 + [6.0] * 3, "torque_rate_limit": 200.0},
        "simulation": {"substeps": 1, "sensor_noise": 2.0},
        # the 2 N noise through a 6 N m wrist whips joint 6 past 1.5x its velocity limit
        # (3.9 rad/s at 0.5 s): a real run's stop, off here to test the torque limits alone
        "envelope": {"joint_limits": False},
    }
    run = ri.run_scenario(data, duration=0.6)
    assert run.status == "completed"
    lim = np.array([40.0] * 4 + [6.0] * 3)
    assert np.all(np.abs(run.tau) <= lim + 1e-12)
    rate = np.abs(np.diff(run.tau, axis=0)) / np.diff(run.t)[:, None]
    assert rate.max() <= 200.0 * (1 + 1e-9)
    assert run.limited.any() and np.all((run.limited == 1) == (run.tau != run.tau_cmd))
    assert np.abs(run.tau_cmd).max() > 6.0  # the demand went past the wrist's limit


def test_the_urdf_effort_is_the_default_and_missing_ones_warn(two_link):
    b = build("panda_wall")
    np.testing.assert_array_equal(b.controller.torque_limit, [87.0] * 4 + [12.0] * 3)
    arm = two_link.copy()
    arm.model.effortLimit = np.array([0.0, 50.0])
    x0 = arm.terms(np.array([0.3, 1.2]), np.zeros(2)).x
    imp = ri.DesiredImpedance(np.eye(2), 40 * np.eye(2), 400 * np.eye(2), np.zeros((2, 2)), ri.Constant(x0))
    with pytest.warns(ri.errors.RobustImpedanceWarning, match=r"\['joint1'\] have no effort limit"):
        ctl = ri.NominalImpedanceController(arm, imp)
    assert ctl.torque_limit[0] == np.inf and ctl.torque_limit[1] == 50.0
    assert ri.NominalImpedanceController(two_link, imp, torque_limit=None).torque_limit is None
    with pytest.raises(ri.ConfigurationError, match="torque_rate_limit must be > 0"):
        ri.NominalImpedanceController(two_link, imp, torque_rate_limit=-1)


def _saturated_rigid(anti_windup: bool, limit=(127.0, 16.0), window=(0.0, 0.8)):
    """paper_rigid (A = diag(0, -10): z_x integrates the force error without leak) with its
    torque limited (by default to 80 % of the clean run's peak for the first 0.8 s), then lifted."""
    b = build("paper_rigid")
    ctl = b.controller
    ctl.anti_windup = anti_windup
    plant = ri.PinocchioPlant(b.plant, b.environment, max_step=ctl.period / 2)
    plant.reset(b.q0)
    meas = plant.sense()
    ctl.reset(0.0, meas.q, meas.v, meas.F)
    rec = ri.Recorder(b.plant, ri.RunInfo(b.plant.task.axes, ctl.describe(), plant.describe()), capacity=2000)
    for k in range(2001):
        t = k * ctl.period
        ctl.torque_limit = np.array(limit) if window[0] <= t < window[1] else None
        meas = plant.sense()
        tau, d = ctl.compute(t, meas.q, meas.v, meas.F, diagnostics=True)
        s = plant.state()
        rec.record(t, s.q, s.v, tau, meas.F, d, F=plant.force(tau), x=s.x, position=s.position)
        plant.step(tau, ctl.period)
    return rec.run("completed")


def test_anti_windup_holds_the_pure_integrators_while_limited():
    """With anti-windup the integrating compensator axis (A_xx = 0) does not move on a tick
    whose torque was limited; the leaky one (A_yy = -10) and the no-anti-windup variant do."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        aw, no_aw = _saturated_rigid(True), _saturated_rigid(False)
    limited = aw.limited.any(axis=1)
    assert limited[aw.t < 0.8].sum() > 700 and not limited[aw.t > 0.81].any()
    held = np.flatnonzero(limited[:-1])
    np.testing.assert_array_equal(aw.z[held + 1, 0], aw.z[held, 0])  # the integrator held
    assert np.abs(np.diff(no_aw.z[: held[-1], 0])).max() > 0  # without it, it winds
    after = (aw.t > 1.3) & (aw.t < 2.0)  # 0.5-1.2 s after the limit is lifted
    err_aw = np.abs(aw.F[after, 0] - aw.F_d[after, 0]).max()
    err_no = np.abs(no_aw.F[after, 0] - no_aw.F_d[after, 0]).max()
    assert err_aw < err_no  # 1.16 N against 1.62 N: it recovers sooner


def test_anti_windup_recovers_within_its_stated_time_and_the_variant_without_does_not():
    """The elbow limited to 90 % of its steady torque (20.1 N m) for 0.8 s while the arm holds
    40 N on the wall: the force falls short, z_x (A_xx = 0) would integrate the shortfall.
    Measured: peak |F - F_d| after the lift 8.6 N with anti-windup, 289 N without; back within
    1 N 0.11 s after the lift with it, 0.26 s without."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        runs = {aw: _saturated_rigid(aw, (np.inf, 0.9 * 20.1), window=(1.0, 1.8)) for aw in (True, False)}
    stated = 0.15  # s: anti-windup's recovery time to 1 N
    for aw, run in runs.items():
        err = np.abs(run.F[:, 0] - run.F_d[:, 0])
        assert run.limited[(run.t >= 1.0) & (run.t < 1.8)].any()
        lifted = run.t >= 1.8
        recovered = run.t[np.flatnonzero(err > 1.0)[-1]] - 1.8
        if aw:
            assert recovered < stated and err[lifted].max() < 20.0
        else:
            assert recovered > stated and err[lifted].max() > 100.0


def test_an_unreachable_goal_leaves_the_envelope_and_the_cli_says_so(tmp_path, capsys):
    from robust_impedance.cli import main
    from robust_impedance.studies.scenarios.schema import dump_toml

    d = load_scenario("panda_wall").data
    d = {
        **d,
        "impedance": {
            **d["impedance"],
            "motion": {**d["impedance"]["motion"], "goal_offset": [0.0, 2.0, 0.0, 0.0, 0.0]},
        },
    }
    run = ri.run_scenario(d)
    # the first breach: the shoulder racing past its velocity limit, before the torque demand
    assert run.status == "left_envelope" and "panda_joint2 speed" in run.info.error
    d_no_joints = {**d, "envelope": {"joint_limits": False}}
    run2 = ri.run_scenario(d_no_joints)
    assert run2.status == "left_envelope" and "past 10x its effort limit" in run2.info.error
    assert run.t[-1] < 3.0 and len(run) > 100  # stopped at the first breach, the record kept
    path = tmp_path / "far.toml"
    path.write_text(dump_toml(d))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet", "--no-html"]) == 3
    assert "stopped: left the envelope" in capsys.readouterr().err
    for name in ri.scenarios.list_scenarios():  # the defaults flag none of the shipped scenarios
        short = ri.run_scenario(name, duration=0.5)  # (a contact task cut short is unfinished, not stopped)
        assert short.status == "completed" or (short.status == "unfinished" and "unfinished:" in short.info.error)


def test_a_force_error_of_hundreds_of_newtons_leaves_the_envelope(tmp_path, capsys):
    """paper_rigid with a 20-tick force delay ran to 2030 N of force error and ended
    "completed": the envelope's force criterion (10x the task's force scale, the largest
    |F_d| of the reference: 400 N here) stops it, the CLI exits 3."""
    from robust_impedance.cli import main
    from robust_impedance.studies.scenarios.schema import dump_toml

    d = {**load_scenario("paper_rigid").data, "faults": {"force_delay": 20}}
    run = ri.run_scenario(d)
    assert run.status == "left_envelope" and "force error" in run.info.error and "400 N" in run.info.error
    fa = list(run.info.force_axes)
    err = np.abs(run.series["F"] - run.series["F_d"])[:, fa].max(axis=1)
    assert err[-1] > 400.0 and err[:-1].max() <= 400.0  # stopped at the first tick past it
    # a bound stated in [envelope]: the first tick past 50 N
    tight = ri.run_scenario({**d, "envelope": {"force_error": 50.0}})
    assert tight.status == "left_envelope" and "past 50 N" in tight.info.error and len(tight) < len(run)
    path = tmp_path / "late.toml"
    path.write_text(dump_toml({**d, "duration": 2.0}))
    assert main(["run", str(path), "--out", str(tmp_path / "o"), "--quiet", "--no-html"]) == 3
    assert "force error" in capsys.readouterr().err
    with pytest.raises(ri.ConfigurationError, match="force_error must be a number > 0"):
        ri.Envelope(force_error=-1.0)
