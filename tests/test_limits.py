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


def _windup_decisions(limit, window, ticks):
    """paper_rigid with its torque limited as :func:`_saturated_rigid` limits it: at each
    limited tick, whether anti-windup held the pure integrator (z_x), and whether integrating it
    would have pushed the next tick's demand τ_cmd further past the limit, measured by running
    the next tick twice from the controller's state, z_x integrated and held (the whole law:
    D s, the switching term, q̇_r)."""
    b = build("paper_rigid")
    ctl = b.controller
    plant = ri.PinocchioPlant(b.plant, b.environment, max_step=ctl.period / 2)
    plant.reset(b.q0)
    meas = plant.sense()
    ctl.reset(0.0, meas.q, meas.v, meas.F)
    seen = []
    hold = ctl.hold_integrators

    def spy(excess=None):
        free = ctl.state.z.copy()
        hold(excess)
        seen.append((excess.copy(), free, ctl.state.z_prev.copy(), ctl.state.z.copy()))

    ctl.hold_integrators = spy
    out = []
    for k in range(ticks):
        t = k * ctl.period
        ctl.torque_limit = np.array(limit) if window[0] <= t < window[1] else None
        meas = plant.sense()
        seen.clear()
        tau = ctl.compute(t, meas.q, meas.v, meas.F)
        plant.step(tau, ctl.period)
        if not seen:
            continue
        excess, free, before, after = seen[0]
        nxt, snap = plant.sense(), ctl.snapshot()
        demand = []
        for z in (free, before):
            ctl.restore(snap)
            ctl.state.z = np.array([z[0], after[1]])
            ctl.torque_limit = None
            demand.append(ctl.compute(t + ctl.period, nxt.q, nxt.v, nxt.F, diagnostics=True)[1].tau_cmd)
        ctl.restore(snap)
        deeper = float(np.sign(excess) @ (demand[0] - demand[1])) > 0.0
        out.append((bool(after[0] == before[0]), deeper))
    return out


@pytest.mark.parametrize(
    "limit, window", [((127.0, 16.0), (0.0, 0.8)), ((np.inf, 0.9 * 20.1), (1.0, 1.8))], ids=["landing", "pressing"]
)
def test_anti_windup_holds_a_pure_integrator_where_its_integration_deepens_the_limit(limit, window):
    """Conditional integration with the sign condition (D16): on a limited tick the pure
    integrator (A_xx = 0) is held exactly when integrating it would push the next tick's demand
    further past the limit (measured on the whole law by running that tick both ways), and
    integrates where it would unwind the limit (else a limit the integrator alone could lift is
    held for good: the TIAGo arm's landing below). Landing with the limit at 80 % of the clean
    peak the integration unwinds it on every limited tick; pressing 40 N with the elbow at
    90 % of its steady torque, the shortfall winds it up on most."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        decisions = _windup_decisions(limit, window, int(round((window[1] + 0.05) / 1e-3)))
    assert len(decisions) > 500
    agree = [held == deeper for held, deeper in decisions]
    assert np.mean(agree) > 0.99  # the rule's one-tick sensitivity, -Jᵀ D F2 Δz, against the law's own
    held = np.mean([h for h, _ in decisions])
    assert (held < 0.05) if window[0] == 0.0 else (held > 0.9)


def test_anti_windup_recovers_within_its_stated_time_and_the_variant_without_does_not():
    """The elbow limited to 90 % of its steady torque (20.1 N m) for 0.8 s while the arm holds
    40 N on the wall: the force falls short, z_x (A_xx = 0) would integrate the shortfall.
    Measured: peak |F - F_d| after the lift 8.6 N with anti-windup, 290 N without; back within
    1 N 0.11 s after the lift with it, 0.20 s without."""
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
