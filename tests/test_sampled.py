"""The loop-rate conditions: the inertia range is sound over the box, the s-loop condition is
necessary (1.25x its limit diverges, 0.8x does not), the check says honestly that the paper's
gains do not hold its light plants at 1 ms, and designed gains pass it."""

import copy
import json
import math
import re
import warnings
from contextlib import nullcontext

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.analysis.loop_rate import SampledDataWarning, check, inertia_range
from robust_impedance.cli import main
from robust_impedance.errors import RobustImpedanceWarning
from robust_impedance.studies.scenario_check import check_scenario
from robust_impedance.studies.scenarios import build
from scenario_data import paper_gains_unexpected


def test_inertia_range_is_sound_over_the_box(rng):
    b = build("panda_wall")
    unc = b.uncertainty
    qs = [b.q0, b.q0 + 0.1]
    r = inertia_range(b.nominal, unc, qs)
    assert r.method == "vertices" and r.vacuous is None and 0 < r.k_lo < r.k_hi
    for theta in unc.sample(rng, 30):
        plant = unc.robot_at(theta)
        for q in qs:
            J = plant.frame_jacobians(q, np.zeros(plant.n))[0]
            Lam = np.linalg.inv(J @ np.linalg.solve(plant.terms(q, np.zeros(plant.n)).M, J.T))
            eig = np.linalg.eigvalsh(Lam)
            assert eig[0] >= r.k_lo * (1 - 1e-9) and eig[-1] <= r.k_hi * (1 + 1e-9)
            assert np.all(1.0 / np.diag(np.linalg.inv(Lam)) >= r.axis_lo * (1 - 1e-9))
    weyl = inertia_range(b.nominal, unc, qs, vertex_limit=1)  # the fallback: sound, looser (or vacuous)
    assert weyl.method == "weyl" and weyl.k_lo <= r.k_lo + 1e-12 and weyl.k_hi >= r.k_hi - 1e-12


def test_a_massless_corner_makes_the_range_vacuous_and_is_said():
    b = build("paper_elastic")
    r = inertia_range(b.nominal, b.uncertainty, [b.q0])
    assert r.k_lo == 0.0 and "singular" in r.vacuous
    report = check_scenario("paper_elastic", certificate=False, accuracy=False)  # the per-loop range is the point
    assert report.certified["link2.mass"] == (0.5, 10.0)  # the massless corner left out, and said
    assert "certified for: link2.mass in [0.5, 10]" in report.text()


def _light_paper_arm():
    b = build("paper_elastic")
    light = ri.perturbed(b.reference, set={"link2": {"mass": 1.0, "inertia": np.diag([2, 2, 0.1])}})
    return b, light


def test_s_loop_condition_is_necessary_on_the_paper_arm():
    b, light = _light_paper_arm()

    def controller(D):
        return ri.VSMRCController(
            light,
            b.impedance,
            ri.VSMRCConfig(
                b.gains, D=np.diag(D), eps=0.0, boundary_layer=[0.03, 0.05], torque_limit=None, check_loop_rate=False
            ),
        )  # the law itself (effort limits would bound the chatter; the test runs the check)

    base = controller([100.0, 100.0])
    run = ri.simulate(
        light,
        base,
        ri.RunOptions(q0=b.q0, progress=False, duration=1.0),
        environment=b.environment,
        integration=ri.Integration(substeps=1),
    )
    report = check(base, [b.q0, *run.q[::50]], np.zeros(2), stiffness=4000.0)
    s_loop = next(c for c in report.conditions if c.name == "s loop")
    c_hi = float(re.search(r"to ([0-9.e+]+)\)", s_loop.what).group(1))
    assert 5 < c_hi < 50
    calm = ri.simulate(
        light,
        controller([100.0 * 0.8 * c_hi] * 2),
        ri.RunOptions(q0=b.q0, progress=False, duration=1.0),
        environment=b.environment,
        integration=ri.Integration(substeps=1),
    )
    assert calm.status == "completed" and max(calm.metrics()["tau_total_variation"]) < 100
    with pytest.raises(ri.SimulationDiverged):
        ri.simulate(
            light,
            controller([100.0 * 1.25 * c_hi] * 2),
            ri.RunOptions(
                q0=b.q0,
                progress=False,
                duration=1.0,
                envelope=ri.loop.simulation.Envelope(np.inf, np.inf, np.inf, joint_limits=False),
            ),
            environment=b.environment,
            integration=ri.Integration(substeps=1),
        )


def test_check_is_honest_about_the_paper_gains_and_designed_ones_pass(tmp_path, capsys):
    assert main(["check", "paper_elastic"]) == 1  # the paper's gains do not hold its light plants at 1 ms
    out, err = capsys.readouterr()
    assert "FAIL s loop" in out and "fix:" in out
    assert "warning" not in err  # the controller's own first-tick check is not said twice
    assert main(["check", "panda_wall", "--json"]) == 0
    assert json.loads(capsys.readouterr().out)["ok"] is True


def _ur10_wall(**controller):
    d = copy.deepcopy(ri.load_scenario("panda_wall").data)
    d.update(
        name="ur10_wall",
        robot={"source": "ur10", "frame": "tool0", "task": "pose"},
        initial={"q": [0.0, -1.2, 1.5, -1.87, -1.57, 0.0]},
        uncertainty={"payloads": [{"frame": "tool0", "mass": [0.0, 1.5]}]},
        plant={"payload": [{"frame": "tool0", "mass": 1.5}]},
    )
    d["controller"] = {"type": "vsmrc", "A": [-10.0] * 6, "bound": "lumped", "period": 0.001, **controller}
    return d


def test_readme_panda_gains_fail_on_a_ur10_and_designed_gains_pass(tmp_path, capsys):
    readme = _ur10_wall(D=[200.0] * 3 + [2.0] * 3, eps=0.2, boundary_layer=[0.02] * 3 + [0.2] * 3, torque_limit="none")
    path = tmp_path / "ur10.toml"
    path.write_text(ri.scenarios.schema.dump_toml(readme))
    assert main(["check", str(path)]) == 1
    with pytest.warns(SampledDataWarning, match="fail the loop-rate conditions"):  # the start check says it
        assert ri.run_scenario(readme, duration=0.2).status == "left_envelope"  # stopped at its first breach
    auto = _ur10_wall(design="auto")
    path.write_text(ri.scenarios.schema.dump_toml(auto))
    frozen = tmp_path / "frozen.toml"
    assert main(["check", str(path), "--write", str(frozen)]) == 0
    assert "design" not in ri.load_scenario(frozen).data["controller"]
    assert main(["check", str(frozen)]) == 0  # the frozen gains are the designed ones
    run = ri.run_scenario(auto)
    m = run.metrics()
    assert run.status == "completed" and max(m["e_peak"][:3]) < 1e-3 and max(m["force_error_settled"]) < 1.0
    assert max(m["tau_total_variation"]) < 500


def test_design_auto_refuses_hand_gains_beside_it():
    bad = _ur10_wall(design="auto", D=[100.0] * 6)
    with pytest.raises(ri.ConfigurationError, match="'auto' picks D"):
        build(bad)


def test_force_path_condition_on_a_rigid_table():
    """panda_wall's M_m = 2 kg on the force axis is below the arm's Λ̂ there (about 6 kg): on a
    rigid table the force path fails (the force alternates 0 / 30-50 N in such a run); raising
    M_m as the fix says passes."""
    b = build("panda_wall")
    force = next(
        c
        for c in check(b.controller, [b.q0], np.zeros(6), stiffness=math.inf).conditions
        if c.name.startswith("force path")
    )
    assert not force.holds and "raise M_m" in force.fix
    factor = float(re.search(r"by ([0-9.]+)x", force.fix).group(1))
    S = np.eye(6)
    S[2, 2] = factor
    heavy = ri.DesiredImpedance(
        S @ b.impedance.Mm,
        S @ b.impedance.Bm,
        S @ b.impedance.Km,
        b.impedance.Kf,
        b.impedance.motion,
        b.impedance.force,
        b.impedance.force_axes,
    )
    ctl = ri.VSMRCController(
        b.nominal,
        heavy,
        ri.VSMRCConfig(
            ri.compensator_gains(heavy, b.gains.A),
            D=b.controller.D,
            eps=0.2,
            boundary_layer=b.controller.boundary_layer,
            bound="lumped",
        ),
        b.uncertainty,
    )
    fixed = next(
        c for c in check(ctl, [b.q0], np.zeros(6), stiffness=math.inf).conditions if c.name.startswith("force path")
    )
    assert fixed.holds


ARM_Q0 = {
    "ur3": [0.0, -1.2, 1.5, -1.87, -1.57, 0.0],
    "ur5": [0.0, -1.2, 1.5, -1.87, -1.57, 0.0],
    "ur10": [0.0, -1.2, 1.5, -1.87, -1.57, 0.0],
    "panda": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
    "xarm7": [0.0, 0.3, 0.0, 1.2, 0.0, 0.9, 0.0],
}
ARM_FRAME = {"ur3": "tool0", "ur5": "tool0", "ur10": "tool0", "panda": "panda_hand_tcp", "xarm7": "link_eef"}


def _arm_wall(arm, controller="vsmrc", hold=False):
    d = copy.deepcopy(ri.load_scenario("panda_wall").data)
    d.update(
        name=f"{arm}_wall",
        robot={"source": arm, "frame": ARM_FRAME[arm], "task": "pose"},
        initial={"q": ARM_Q0[arm]},
        uncertainty={"payloads": [{"frame": ARM_FRAME[arm], "mass": [0.0, 1.5]}]},
        plant={"payload": [{"frame": ARM_FRAME[arm], "mass": 1.5}]},
    )
    if hold:
        d.update(
            environment={"type": "free"},
            duration=2.0,
            settle_time=1.0,
            impedance={
                "form": "general",
                "Mm": [2.0] * 3 + [1.0] * 3,
                "Bm": [60.0] * 3 + [30.0] * 3,
                "Km": [450.0] * 3 + [225.0] * 3,
            },
        )
    d["controller"] = {"type": controller, "A": [-10.0] * 6, "bound": "lumped", "period": 0.001, "design": "auto"}
    return d


@pytest.mark.parametrize("arm", list(ARM_Q0))
def test_designed_gains_hold_every_arm_on_a_wall_with_an_unknown_tool(arm):
    run = ri.run_scenario(_arm_wall(arm))
    m = run.metrics()
    assert run.status == "completed" and run.info.extra["loop_rate"]["ok"]
    assert max(m["e_peak"][:3]) < 1e-3  # [m]
    assert max(m["force_error_settled"][i] for i in run.info.force_axes) < 1.0  # [N]
    assert max(m["tau_total_variation"]) < 500.0  # [N m/s]
    hold = ri.run_scenario(_arm_wall(arm, hold=True))
    assert hold.status == "completed" and max(hold.metrics()["e_peak"][:3]) < 1e-3


def test_xarm7_null_space_does_not_drift():
    """Light distal links and designed null-space gains: the posture holds (measured 0.001 rad;
    the stated tolerance is 0.01 rad)."""
    run = ri.run_scenario(_arm_wall("xarm7", hold=True))
    assert run.status == "completed" and np.abs(run.q - run.q[0]).max() < 0.01


def test_designed_gains_on_a_rigid_table():
    """panda_wall's own gains chatter on a rigid table (34 N off, torque variation ~4e4 N m/s);
    designed ones raise M_m on the force axis and hold it to < 1 N within 3x the torque variation
    of the designed run on the scenario's own 5000 N/m table."""
    own = ri.load_scenario("panda_wall").data
    own = {**own, "controller": {"type": "vsmrc", "A": own["controller"]["A"], "bound": "lumped", "design": "auto"}}
    soft = ri.run_scenario(own).metrics()
    rigid = {
        **own,
        "environment": {**own["environment"], "type": "rigid"},
        "impedance": {**own["impedance"], "stiffness": [5000.0]},
    }
    run = ri.run_scenario(rigid)
    m = run.metrics()
    assert run.status == "completed" and max(m["force_error_settled"][2:3]) < 1.0
    assert sum(m["tau_total_variation"]) < 3 * sum(soft["tau_total_variation"])


def test_designed_gains_on_a_stiff_elastic_table():
    """At 1e6 N/m the contact's own impedance is too fast for 1 ms with M_m = 2 kg (the check
    says so); the design raises M_m on the force axis and holds the force to < 1 N."""
    own = ri.load_scenario("panda_wall").data
    stiff = {**own, "environment": {**own["environment"], "stiffness": 1e6}, "simulation": {"substeps": 4}}
    hand = build(stiff)
    report = check(hand.controller, [hand.q0], np.zeros(6), stiffness=1e6)
    contact = next(c for c in report.conditions if c.name.startswith("contact sampling"))
    assert not contact.holds and "raise M_m" in contact.fix
    auto = {**stiff, "controller": {"type": "vsmrc", "A": own["controller"]["A"], "bound": "lumped", "design": "auto"}}
    run = ri.run_scenario(auto)
    m = run.metrics()
    assert run.status == "completed" and m["force_error_settled"][2] < 1.0 and sum(m["tau_total_variation"]) < 100


def _designed_paper(name, certify):
    data = ri.scenarios.load_scenario(name).data
    gains = ("D", "eps", "boundary_layer", "null_damping", "null_boundary_layer")
    controller = {k: v for k, v in data["controller"].items() if k not in gains}
    return {**data, "controller": {**controller, "design": "auto", "certify": certify}}


@pytest.mark.parametrize("plant", [(1.0, 0.1), (0.5, 0.05), (2.0, 0.0), (10.0, 2.0)])
def test_designed_gains_hold_the_paper_plants_on_the_certified_sub_box(plant):
    """The design for m2 in [0.5, 10] kg, I2 in [0.05, 2] kg m² (the box without its lightest
    corner): paper_elastic within 1.1 mm and 0.6 N on every plant (measured)."""
    base = _designed_paper("paper_elastic", {"link2.mass": [0.5, 10.0], "link2.Izz": [0.05, 2.0]})
    m2, I2 = plant
    outside = I2 < 0.05  # (2, 0) is a plant of the stated box the certified one leaves out: said
    said = pytest.warns(RobustImpedanceWarning, match="outside the certified box") if outside else nullcontext()
    with warnings.catch_warnings(), said:
        warnings.simplefilter("error", SampledDataWarning)  # the designed gains pass their own check
        run = ri.run_scenario({**base, "plant": {"set": {"link2": {"mass": m2, "inertia": {"zz": I2}}}}})
    m = run.metrics()
    assert run.status == "completed"
    assert np.abs(run.e[:, 1]).max() <= 5e-3 and m["force_error_settled"][0] <= 1.0


def test_certify_names_its_sub_box_and_refuses_a_bad_one():
    report = check_scenario(
        _designed_paper("paper_elastic", {"link2.mass": [0.5, 10.0], "link2.Izz": [0.05, 2.0]}), accuracy=False
    )
    assert report.ok and report.certified == {"link2.mass": (0.5, 10.0), "link2.Izz": (0.05, 2.0)}
    assert "link2.Izz in [0.05, 2]" in report.text()
    with pytest.raises(ri.ConfigurationError, match="'link2.Ixx' is not a parameter of the box"):
        ri.scenarios.build(_designed_paper("paper_elastic", {"link2.Ixx": [0.0, 1.0]}))
    with pytest.raises(ri.ConfigurationError, match=r"must lie inside the box's \[0, 2\]"):
        ri.scenarios.build(_designed_paper("paper_elastic", {"link2.Izz": [0.05, 3.0]}))


def test_the_check_runs_at_construction_given_a_start_configuration():
    b = build("paper_elastic")
    config = ri.VSMRCConfig(b.gains, D=np.diag([1000.0, 1000.0]), eps=1.0, boundary_layer=[0.03, 0.05])
    args = (b.nominal, b.impedance)
    with pytest.warns(SampledDataWarning, match="s loop"):
        ri.VSMRCController(*args, config, b.uncertainty, q0=b.q0)  # the paper's gains, built: the warning now
    with pytest.raises(ri.ConfigurationError, match="fail the loop-rate conditions"):
        ri.VSMRCController(*args, config.replace(strict=True), b.uncertainty, q0=b.q0)
    with warnings.catch_warnings():
        warnings.simplefilter("error", SampledDataWarning)
        ri.VSMRCController(*args, config, b.uncertainty)  # without q0: at the first start, as before
        ri.VSMRCController(*args, config.replace(check_loop_rate=False), b.uncertainty, q0=b.q0)
    expected = config.replace(expected_loop_rate_failure="the paper's continuous-time gains")
    with warnings.catch_warnings():  # an expected failure is a note in the run's description
        warnings.simplefilter("error", SampledDataWarning)
        noted = ri.VSMRCController(*args, expected, b.uncertainty, q0=b.q0)
    note = noted.describe().parameters["loop_rate_note"]
    assert note.startswith("the paper's continuous-time gains: the gains fail the 1 ms loop (s loop at ")
    with pytest.raises(ri.ConfigurationError, match="fail the loop-rate conditions"):  # strict still raises
        ri.VSMRCController(*args, expected.replace(strict=True), b.uncertainty, q0=b.q0)


def _rigid_with_Dx(Dx):
    data = ri.scenarios.load_scenario("paper_rigid").data
    c = {**data["controller"], "D": [Dx, 1000.0], "boundary_layer": [26.6 / Dx, 0.05], "eps": 1.0}
    return {**data, "controller": c, "plant": {"set": {"link2": {"mass": 10.0, "inertia": {"zz": 2.0}}}}}


def test_the_force_integrator_condition_is_necessary_on_the_bilateral_wall():
    """On paper_rigid's wall the normal's gain is limited by the compensator's integral of the
    force error fed back through K (K γ K_fz against g), not by the arm's inertia: the condition
    puts the limit between D_x = 2500 and 3000, and so do the runs on (m2, I2) = (10, 2)
    (0.27 N against 15 N; 674 N at 3500)."""
    values = {}
    for Dx in (2500.0, 3000.0):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            report = check_scenario(_rigid_with_Dx(Dx), certificate=False, accuracy=False)  # the D15 condition
        values[Dx] = next(c.value for c in report.conditions if c.name == "force integrator axis 0")
    assert values[2500.0] < 1.0 < values[3000.0]
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        held, lost = (ri.run_scenario(_rigid_with_Dx(Dx)).metrics() for Dx in (2500.0, 3000.0))
    assert held["force_error_settled"][0] < 0.5 and lost["force_error_settled"][0] > 5.0


@pytest.mark.parametrize("plant", [(1.0, 0.1), (0.5, 0.05), (2.0, 0.0), (10.0, 2.0)])
def test_designed_gains_hold_the_paper_plants_on_the_rigid_wall(plant):
    """paper_rigid designed for the whole sub-box (I2 from 0): the bilateral wall's normal sized by
    the force loops (D15). Measured 0.76-1.26 mm and 0.13-0.17 N after settling."""
    base = _designed_paper("paper_rigid", None)
    base["controller"].pop("certify")
    m2, I2 = plant
    with warnings.catch_warnings():
        warnings.simplefilter("error", SampledDataWarning)
        run = ri.run_scenario({**base, "plant": {"set": {"link2": {"mass": m2, "inertia": {"zz": I2}}}}})
    m = run.metrics()
    assert run.status == "completed"
    assert np.abs(run.e[:, 1]).max() <= 5e-3 and m["force_error_settled"][0] <= 1.0


def test_designed_paper_elastic_on_a_stiff_wall():
    """paper_elastic on a 1e5 N/m wall with designed gains (certified I2 in [0.05, 2]): 0.24 N,
    torque variation 50 N m/s against 38 on its own 4000 N/m wall (within 3x)."""
    base = _designed_paper("paper_elastic", {"link2.mass": [0.5, 10.0], "link2.Izz": [0.05, 2.0]})
    runs = {}
    for k in (4000.0, 1e5):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            runs[k] = ri.run_scenario({**base, "environment": {**base["environment"], "stiffness": k}}).metrics()
    assert runs[1e5]["force_error_settled"][0] <= 1.0
    assert max(runs[1e5]["tau_total_variation"]) <= 3 * max(runs[4000.0]["tau_total_variation"])


@pytest.mark.parametrize("d", [0, 1, 2, 3])
def test_the_state_limit_is_where_the_delayed_s_loop_turns_unstable(d):
    """s_(k+1) = s_k - a s_(k-d): its roots reach the unit circle at a = 2 sin(π / (2 (2d + 1)))
    (2, 1, 0.618, 0.445), and the recurrence itself decays just below and grows just above."""
    from robust_impedance.analysis.loop_rate import _delayed_radius, state_limit

    a = state_limit(d)
    assert a == pytest.approx([2.0, 1.0, 0.6180339887, 0.4450418679][d], rel=1e-9)
    assert _delayed_radius(np.array([a]), d) == pytest.approx(1.0, abs=1e-7)
    for gain, grows in ((0.97 * a, False), (1.03 * a, True)):
        s = [1.0] * (d + 1)
        for _ in range(3000):
            s.append(s[-1] - gain * s[-1 - d])
        assert (abs(s[-1]) > 1.0) is grows
        assert (_delayed_radius(np.array([gain]), d) > 1.0) is grows


def test_designed_gains_allow_for_joint_readings_a_tick_late():
    """panda_wall with every reading 1 ms old ([faults] sensing_delay = 1): designed for fresh
    joint readings (T Λ⁻¹ K up to 1.6) the s loop is past its delayed limit of 1 and the torque
    chatters (9064 N m/s measured); designed for the delay (the default follows the faults) it
    holds the force within 0.21 N at 4.6 N m/s."""
    data = ri.load_scenario("panda_wall").data
    gains = ("D", "eps", "boundary_layer", "null_damping", "null_boundary_layer")
    ctl = {**{k: v for k, v in data["controller"].items() if k not in gains}, "design": "auto", "design_delay": 2}
    late = {**data, "faults": {"sensing_delay": 1}}
    run = ri.run_scenario({**late, "controller": ctl})
    after = run.t >= run.info.settle_time
    assert run.status == "completed" and max(run.metrics()["tau_total_variation"]) < 20.0
    assert np.abs(run.F[after, 2] - run.F_d[after, 2]).max() < 1.0
    with pytest.warns(SampledDataWarning, match="joint readings 1 tick"):  # the start check sees the late readings
        fresh = ri.run_scenario({**late, "controller": {**ctl, "design_state_delay": 0}})
    assert max(fresh.metrics()["tau_total_variation"]) > 1000.0
    report = ri.check_scenario({**late, "controller": {**ctl, "design_state_delay": 0}}, accuracy=False)
    assert "joint readings 1 tick(s) old" in report.text() and not report.ok


def test_on_the_light_corner_a_late_reading_needs_the_delayed_design():
    """paper_elastic (certify I2 in [0.05, 2]) with every reading a tick late, on the light
    certified plant (0.5 kg, 0.05 kg m²): designed for fresh joint readings it leaves its
    envelope; designed for the delay it completes (2.3 N of force error: the price of half the
    gain)."""
    data = ri.load_scenario("paper_elastic").data
    gains = ("D", "eps", "boundary_layer", "null_damping", "null_boundary_layer")
    ctl = {k: v for k, v in data["controller"].items() if k not in gains}
    ctl.update(design="auto", design_delay=2, certify={"link2.mass": [0.5, 10.0], "link2.Izz": [0.05, 2.0]})
    late = {**data, "plant": {"physical": {"link2.mass": 0.5, "link2.Izz": 0.05}}, "faults": {"sensing_delay": 1}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        fresh = ri.run_scenario({**late, "controller": {**ctl, "design_state_delay": 0}})
        delayed = ri.run_scenario({**late, "controller": ctl})
    assert fresh.status == "left_envelope"
    assert delayed.status == "completed" and delayed.metrics()["force_error_settled"][0] < 3.0  # 2.3 N


def test_the_start_check_assumes_the_readings_ages_it_is_given():
    """Hand gains that hold with fresh joint readings fail with readings a tick late: the check a
    controller runs at its first start now says so when the scenario's [faults] make them late
    (it assumed fresh ones whatever the faults)."""
    import warnings

    from robust_impedance.analysis.loop_rate import SampledDataWarning

    base = paper_gains_unexpected()
    ctl = {**base["controller"], "D": [48.0, 48.0], "boundary_layer": [0.62, 1.03]}  # inside the fresh limit
    said = {}
    for delay in (0, 1):
        b = ri.build({**base, "faults": {"sensing_delay": delay}, "controller": ctl})
        assert b.controller.reading_ages == (1 + delay, delay)
        with warnings.catch_warnings(record=True) as w:
            warnings.simplefilter("always")
            b.controller.reset(0.0, b.q0, np.zeros(b.reference.n), np.zeros(b.reference.m))
        said[delay] = [str(x.message) for x in w if issubclass(x.category, SampledDataWarning)]
    assert said[0] == []
    assert len(said[1]) == 1 and "joint readings 1 tick(s) old" in said[1][0] and "FAIL s loop" in said[1][0]
    # the run's own record checks the same ages along its path
    for delay, ok in ((0, True), (1, False)):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            run = ri.run_scenario({**base, "faults": {"sensing_delay": delay}, "controller": ctl}, duration=0.05)
        assert run.info.extra["loop_rate"]["ok"] is ok
    with pytest.raises(ri.errors.ConfigurationError, match="reading_ages must be"):
        ri.VSMRCController(b.nominal, b.impedance, ri.VSMRCConfig(b.gains, D=np.eye(2), eps=1.0, reading_ages=(0, 0)))
    # a designed controller checks the ages it was designed for
    designed = ri.build({"extends": "panda_wall", "controller": {"design": "auto"}, "faults": {"sensing_delay": 1}})
    assert designed.controller.reading_ages == (2, 1)
