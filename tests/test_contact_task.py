"""Contact tasks from approach to lift-off (docs/derivations.md D20): the phase machine on
forces it is given, the landing physics, and the shipped tasks against the issue's figures."""

import math
import warnings
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.controllers.contact_task import (
    APPROACH,
    DONE,
    PRESS,
    RELEASE,
    RETRACT,
    SLIDE,
    ContactTask,
    apparent_inertia,
    approach_speed_for,
    impact_prediction,
)
from robust_impedance.studies.scenarios import build

T = 1e-3


def _drive(task, forces, t0=0.0, damping=300.0):
    """Step the phase machine through a force sequence [N] (one per tick); the states."""
    st, out = task.start(t0), []
    for k, f in enumerate(forces):
        st = task.update(st, t0 + k * T, np.array([0.0, 0.0, f]), damping)
        out.append(st)
    return out


TASK = ContactTask(2, -10.0, 0.01, slide=(0.0, 0.05, 0.0), slide_duration=0.1, settle_hold=0.01, ramp_time=0.05)


def test_the_phases_follow_the_force_events():
    # free air, then a landing (contact held 2 ms), then the force at F_d (settled after the ramp and 10 ms)
    forces = [0.0] * 50 + [-3.0] * 100 + [-10.0] * 400
    states = _drive(TASK, forces)
    phases = [s.phase for s in states]
    first_press = phases.index(PRESS)
    assert phases[:50] == [APPROACH] * 50
    assert first_press == 52  # the 2 ms contact hold: ticks 50, 51, then 52
    assert states[first_press].first_contact == pytest.approx(0.050)
    assert states[first_press].f_start == pytest.approx(-3.0)  # the force it landed with (<= B v_a)
    slide = phases.index(SLIDE)
    assert slide * T >= 0.052 + 0.05  # not before the ramp is over
    release = phases.index(RELEASE)
    assert (release - slide) * T == pytest.approx(0.1, abs=2 * T)  # the slide's duration
    retract = phases.index(RETRACT)
    assert (retract - release) * T == pytest.approx(TASK.release_time, abs=2 * T)
    assert DONE not in phases  # 1 s of retract (2 cm at 2 cm/s) is past the sequence
    # the references of each phase
    ref = TASK.force_reference
    assert ref(states[10], 0.01, 300.0) == pytest.approx(-3.0)  # approach: σ B v_a
    assert ref(states[slide], slide * T, 300.0) == -10.0
    assert ref(states[retract], retract * T, 300.0) == pytest.approx(+6.0)  # -σ B v_r: away from the surface


def test_a_contact_lost_while_pressing_or_sliding_is_a_re_approach_with_the_slide_paused():
    forces = [0.0] * 20 + [-10.0] * 100 + [0.0] * 10 + [-10.0] * 300
    states = _drive(TASK, forces)
    phases = [s.phase for s in states]
    slid_at = phases.index(SLIDE)
    lost = next(k for k in range(slid_at, len(phases)) if phases[k] == APPROACH)
    assert 120 < lost <= 123 and states[lost].losses == 1
    paused = states[lost].slid
    assert paused == pytest.approx((lost - slid_at) * T, abs=1e-9)
    phi_before = TASK.slide_offset(states[lost - 1], (lost - 1) * T)[0]
    phi_paused = TASK.slide_offset(states[lost], lost * T)
    # held where it was when the loss was confirmed (the 2 ms of the contact hold later)
    assert phi_before <= phi_paused[0] <= phi_before + 0.02 and phi_paused[1:] == (0.0, 0.0)
    regained = next(k for k in range(lost, len(phases)) if phases[k] == PRESS)
    assert states[regained].slid == paused  # the slide goes on from where it was
    assert ri.controllers.contact_task.PHASES[DONE] == "done"


@pytest.mark.parametrize(
    ("kwargs", "match"),
    [
        ({"force": 0.0}, "must not be 0"),
        ({"approach_speed": -0.01}, "approach_speed must be a finite number > 0"),
        ({"contact_threshold": 20.0}, "below \\|force\\|"),
        ({"slide": ("a",)}, "slide must be numbers"),
        ({"axis": -1}, "axis must be a task axis"),
    ],
)
def test_bad_tasks_are_refused(kwargs, match):
    with pytest.raises(ri.ConfigurationError, match=match):
        ContactTask(**{"axis": 2, "force": -10.0, "approach_speed": 0.01, **kwargs})


def test_a_task_needs_the_force_law_along_its_normal():
    data = ri.load_scenario("panda_touch").data
    for impedance, match in (
        ({"Km": [450.0, 450.0, 100.0, 225.0, 225.0, 225.0]}, "K_m = 0 and B_m > 0"),
        ({"Bm": [60.0, 60.0, 50.0, 30.0, 30.0, 30.0]}, "approach force B v_a = 50 x 0.01"),
    ):
        with pytest.raises(ri.ConfigurationError, match=match):
            ri.build({**data, "impedance": {**data["impedance"], **impedance}})
    with pytest.raises(ri.ConfigurationError, match="slide must have 6 values"):
        ri.build({**data, "task": {**data["task"], "slide": [0.0, 0.05]}})
    with pytest.raises(ri.ConfigurationError, match="approach_speed .* or allowed_impact"):
        ri.build({**data, "task": {**data["task"], "allowed_impact": 15.0}})


def test_the_apparent_inertia_is_the_task_inertia_along_the_normal(two_link):
    q = np.array([-0.5054, 2.0214])
    t = two_link.terms(q, np.zeros(2))
    Lam = np.linalg.inv(t.J @ np.linalg.solve(t.M, t.J.T))  # the planar task's inertia (x, y)
    for n in ([1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.6, 0.8, 0.0]):
        n2 = np.array(n[:2])
        expected = 1.0 / (n2 @ np.linalg.inv(Lam) @ n2)
        assert apparent_inertia(two_link, q, n) == pytest.approx(expected, rel=1e-12)
    lam = apparent_inertia(two_link, q, [1.0, 0.0, 0.0])
    p = impact_prediction(two_link, q, [1, 0, 0], 0.05, 140.0, 4000.0)
    assert p.peak == pytest.approx(140.0 * 0.05 + 0.05 * math.sqrt(4000.0 * lam))
    assert p.impulse == pytest.approx(lam * 0.05)
    assert math.isnan(impact_prediction(two_link, q, [1, 0, 0], 0.05, 140.0, None).peak)  # rigid: an impulse
    v = approach_speed_for(30.0, two_link, q, [1, 0, 0], 140.0, 4000.0)
    assert impact_prediction(two_link, q, [1, 0, 0], v, 140.0, 4000.0).peak == pytest.approx(30.0)
    with pytest.raises(ri.ConfigurationError, match="on a rigid one the impact is an impulse"):
        approach_speed_for(30.0, two_link, q, [1, 0, 0], 140.0, math.inf)


def _task_figures(run):
    """The issue's figures of a contact task run."""
    m = run.metrics()
    task = run.info.controller.parameters["task"]
    axis, sign = task["axis"], np.sign(task["force"])
    t, phase = run.t, run.series["phase"]
    F, F_d = sign * run.F[:, axis], sign * run.F_d[:, axis]
    release = np.flatnonzero(phase >= RELEASE)[0]
    settled = (t >= m["first_contact"] + 0.5) & (np.arange(len(t)) < release)
    return m, float(np.abs(F - F_d)[settled].max()), float(np.abs(F - F_d)[phase == SLIDE].max()), F


def test_panda_touch_lands_softly_presses_slides_and_lifts_off():
    """The issue's acceptance (1 ms, designed gains, 10 mm/s, F_d = -10 N on a one-sided
    1e5 N/m table): impact <= 15 N (predicted beside it), no contact loss from first contact
    to release, |F - F_d| <= 1 N from 0.5 s after the first contact and <= 2 N sliding, off
    the surface within 0.2 s of the retract, 2 cm retracted inside the envelope."""
    run = ri.run_scenario("panda_touch")
    m, err, err_slide, _ = _task_figures(run)
    assert run.status == "completed" and m["phases_reached"] == list(range(6))
    assert m["impact_peak"] <= 15.0  # 5.75 N measured
    # B v + v sqrt(k Λ_n), Λ_n of the box's heaviest plant (7.13 kg; the bare URDF's 3.96 gave 9.30 N)
    assert m["impact_predicted"] == pytest.approx(11.45, abs=0.01) and m["impact_peak"] <= m["impact_predicted"]
    assert m["off_surface_ticks"] == 0 and m["bounces"] == 0
    assert err <= 1.0 and err_slide <= 2.0  # 0.11 N, 0.11 N
    assert m["left_surface_after_retract"] <= 0.2
    z = run.series["position"][:, 2]
    assert z[-1] - z[np.flatnonzero(run.series["phase"] == RETRACT)[0]] == pytest.approx(0.02, abs=2e-3)


def test_panda_touch_with_the_franka_faults():
    """The issue's acceptance with panda_wall_franka's faults (force and velocity noise, every
    reading a tick old, effort and 1000 N m/s rate limits): no bounce, |F - F_d| <= 2 N after
    settling (the true force), the whole task done. The shipped panda_touch_franka: the events
    read a 20 ms low-passed force and the design fits its gains to the rate limit (D22)."""
    run = ri.run_scenario("panda_touch_franka")
    m = run.metrics()
    assert run.status == "completed" and m["phases_reached"] == list(range(6))
    assert m["bounces"] == 0 and m["off_surface_ticks"] == 0
    assert m["force_error_settled"][2] <= 2.0  # 1.85 N measured
    assert m["left_surface_after_retract"] <= 0.2


def test_the_design_fits_its_gains_to_the_rate_limit():
    """With design_rate_sigmas the designed gains are scaled so that the noise's torque step
    fits the rate limit; without it the gains (and panda_wall_franka's) are the clean design's."""
    from robust_impedance.analysis.loop_rate import rate_limit_scale

    data = ri.load_scenario("panda_touch_franka").data
    # the per-loop design alone on both (without the rate fit the certificate finds a 26 Hz force
    # mode past the unit circle on the tool-less light corner: no gain scale holds it)
    per_loop = {**data["controller"], "design_gain_margin": 0.0}
    fitted = build({**data, "controller": per_loop})
    plain = build({**data, "controller": {k: v for k, v in per_loop.items() if k != "design_rate_sigmas"}})
    c = fitted.controller.D[2, 2] / plain.controller.D[2, 2]
    assert 0.3 < c < 0.8  # 0.50
    sigma_F = fitted.options.faults.force_sigmas(fitted.nominal.task.translational)
    before = rate_limit_scale(plain.controller, fitted.q0, 1000.0, 0.002, sigma_F, 0.9)
    after = rate_limit_scale(fitted.controller, fitted.q0, 1000.0, 0.002, sigma_F, 0.9)
    assert before.scale == pytest.approx(c, rel=1e-6) and before.step == pytest.approx(before.allowed)
    assert after.scale == pytest.approx(1.0) and after.step <= after.allowed * (1 + 1e-9)


def test_a_filtered_contact_detection_is_late_by_the_filter_and_starts_at_the_approach_force():
    """force_filter: the events read the backward-Euler low-pass of the pressing force; a step
    of the reading to 3 N crosses a 1 N threshold when 1 - (tc / (tc + T))^k >= 1/3, and the
    press ramp then starts from the approach's F_d (B v_a), not from the lagging estimate."""
    task = ContactTask(axis=0, force=-10.0, approach_speed=0.01, contact_threshold=1.0, force_filter=0.02)
    st, B = task.start(0.0), 300.0
    for k in range(1, 11):  # free air: the filter starts from the first reading, 0 N
        st = task.update(st, k * T, np.zeros(1), B)
    ticks = 10
    while st.phase == APPROACH:
        ticks += 1
        st = task.update(st, ticks * T, np.array([-3.0]), B)
    a = 0.02 / 0.021
    crossing = next(k for k in range(1, 200) if 3.0 * (1 - a**k) >= 1.0)  # 9 ticks after the step
    hold = round(task.contact_hold / T)
    assert ticks == 10 + crossing + hold
    assert st.f_start == pytest.approx(-B * 0.01)  # -3 N, the approach's F_d
    with pytest.raises(ri.ConfigurationError, match="force_filter"):
        ContactTask(axis=0, force=-10.0, approach_speed=0.01, force_filter=-1.0)


def test_panda_touch_on_a_rigid_one_sided_table_lands_without_a_bounce():
    """On a rigid unilateral table the impact is an inelastic velocity jump (impulse Λ_n v,
    predicted); the force in the 0.3 s after it <= 1.5 |F_d|, no bounce. The bumpless landing
    (z takes the jump of ė) is what keeps the s loop from pushing the jump back."""
    data = ri.load_scenario("panda_touch").data
    env = {k: v for k, v in data["environment"].items() if k != "stiffness"}
    rigid = {
        **data,
        "environment": {**env, "type": "rigid", "bilateral": False},
        "impedance": {**data["impedance"], "form": "constrained", "Bm": [60.0, 60.0, 80.0, 30.0, 30.0, 30.0]},
        "task": {**data["task"], "contact_threshold": 0.5},
    }
    run = ri.run_scenario(rigid)
    m, err, err_slide, F = _task_figures(run)
    first = np.flatnonzero(run.t >= m["first_contact"])[0]
    assert run.status == "completed" and m["bounces"] == 0 and m["off_surface_ticks"] == 0
    assert F[first : first + 300].max() <= 15.0  # 10.4 N
    assert m["impact_impulse_predicted"] == pytest.approx(0.0713, abs=1e-3) and math.isnan(m["impact_predicted"])
    # the measured impulse (the normal force past its reference over the impact window) within the prediction
    assert 0.0 < m["impact_impulse"] <= m["impact_impulse_predicted"]
    assert err <= 1.0 and err_slide <= 2.0


def test_a_rigid_landing_is_bumpless_on_every_axis_and_never_bounces():
    """On a rigid table tilted 25° the M-weighted impact also jumps the tool's velocity along
    the slide and its tilt; s on every axis goes on from the tick before (z takes the jump,
    docs/derivations.md D20), so the s loop does not answer the jump through the contact
    and the force law never lifts the tool. The box's light corner: it bounced for 2-4 ticks
    when only the normal's s was kept."""
    data = ri.load_scenario("panda_touch").data
    tilt = math.radians(25.0)
    n = np.array([0.0, math.sin(tilt), -math.cos(tilt)])
    p = np.array([0.307, 0.0, 0.48687])  # the tool at the start
    names = [f"panda_link{i}.mass" for i in (5, 6, 7)] + ["payload@panda_hand_tcp.mass"]
    scn = {
        **data,
        "duration": 3.0,
        "environment": {"type": "rigid", "bilateral": False, "point": (p + 0.02 * n).tolist(), "normal": n.tolist(),
                        "friction": 0.1},
        "impedance": {**data["impedance"], "form": "constrained", "Bm": [60.0, 60.0, 80.0, 30.0, 30.0, 30.0]},
        "task": {**data["task"], "contact_threshold": 0.5, "slide": [0.05, 0.0, 0.0, 0.0, 0.0, 0.0]},
        "plant": {"at": "vertex", "corner": {name: "lower" for name in names}},
    }  # fmt: skip
    run = ri.run_scenario(scn, progress=False)
    m = run.metrics()
    assert m["first_contact"] == m["first_contact"] and m["bounces"] == 0 and m["off_surface_ticks"] == 0
    first = int(np.flatnonzero(run.t >= m["first_contact"])[0])
    s = run.series["s"]
    jump = np.abs(s[first] - s[first - 1])
    assert jump.max() <= 0.1 * 0.01, jump  # the impact tick; without: mm/s along the slide, 1e-2 rad/s of tilt
    assert 0.0 < m["impact_impulse"] <= m["impact_impulse_predicted"]


@pytest.mark.parametrize("arm", ["planar", "position"])
def test_a_rigid_landing_holds_on_other_task_spaces(arm):
    """The bumpless landing on task spaces the grid does not use: the paper's planar arm
    (m = 2) on its wall made rigid and one-sided, light plant; the Panda with a position-only
    task (m = 3) on a rigid table. Done, no contact lost, the impulse within Λ_n v_a."""
    if arm == "planar":
        d = ri.load_scenario("paper_touch").data
        env = {k: v for k, v in d["environment"].items() if k != "stiffness"}
        scn = {**d, "environment": {**env, "type": "rigid", "bilateral": False},
               "impedance": {**d["impedance"], "form": "constrained"},
               "task": {**d["task"], "contact_threshold": 0.5},
               "plant": {"physical": {"link2.mass": 0.5, "link2.Izz": 0.05}}}  # fmt: skip
    else:
        d = ri.load_scenario("panda_touch").data
        env = {k: v for k, v in d["environment"].items() if k != "stiffness"}
        imp = {**d["impedance"], "form": "constrained", "Mm": [2.0] * 3, "Bm": [60.0, 60.0, 80.0],
               "Km": [450.0, 450.0, 0.0]}  # fmt: skip
        rigid = {**env, "type": "rigid", "bilateral": False}
        scn = {**d, "robot": {**d["robot"], "task": "position"}, "environment": rigid, "impedance": imp,
               "controller": {**d["controller"], "A": [-10.0, -10.0, 0.0]},
               "task": {**d["task"], "contact_threshold": 0.5, "slide": [0.0, 0.05, 0.0]}}  # fmt: skip
    run = ri.run_scenario(scn, progress=False)
    m = run.metrics()
    assert run.status == "completed" and m["outcome"] == "done"
    assert m["bounces"] == 0 and m["off_surface_ticks"] == 0
    assert m["impact_impulse"] <= m["impact_impulse_predicted"]  # planar light: 0.105 against 0.502 N s


@pytest.mark.parametrize("plant", [(1.0, 0.1), (0.5, 0.05), (2.0, 0.0), (10.0, 2.0)])
def test_paper_touch_on_the_paper_plants(plant):
    data = ri.load_scenario("paper_touch").data
    scn = {**data, "plant": {"physical": {"link2.mass": plant[0], "link2.Izz": plant[1]}}}
    if plant[1] < 0.05:  # (2, 0): outside the certified box (I2 >= 0.05 kg m^2), said, and held all the same
        with pytest.warns(ri.errors.RobustImpedanceWarning, match="outside the certified box"):
            run = ri.run_scenario(scn)
    else:
        run = ri.run_scenario(scn)
    m, err, _, _ = _task_figures(run)
    assert run.status == "completed" and m["phases_reached"] == list(range(6))
    assert m["impact_peak"] <= 1.5 * 40.0
    assert m["off_surface_ticks"] == 0
    assert err <= 1.0, err  # 0.68, 0.72, 0.71 (outside the certified box), 0.72 N (docs/contact-task.md)


@pytest.mark.parametrize("plant", [(10.0, 2.0), (1.0, 0.1)])
def test_paper_rigid_onesided_with_designed_gains_stays_on_the_wall(plant):
    """With the damping along the constrained normal and the 5 N preload: no tick off the
    wall after 0.2 s, no force above 2 x the final F_d; on a one-sided 1e5 N/m wall too."""
    data = ri.load_scenario("paper_rigid_onesided").data
    gains = ("D", "eps", "boundary_layer")
    designed = {**{k: v for k, v in data["controller"].items() if k not in gains}, "design": "auto"}
    physical = {"physical": {"link2.mass": plant[0], "link2.Izz": plant[1]}}
    elastic = {
        "type": "elastic",
        "point": [1.0, 0.0, 0.0],
        "normal": [1.0, 0.0, 0.0],
        "stiffness": 1e5,
        "friction": 0.2,
    }
    for env in (data["environment"], elastic):
        run = ri.run_scenario({**data, "controller": designed, "plant": physical, "environment": env})
        late = run.t > 0.2
        assert run.status == "completed"
        assert np.all(run.F[late, 0] > 0.0)  # on the wall
        assert run.F[:, 0].max() <= 2 * 40.0  # 41.3 N


def test_the_certificate_covers_both_modes_and_says_which_limits():
    report = ri.check_scenario("panda_touch", accuracy=False)
    modes = {e.mode for e in report.certificate.entries}
    assert modes == {"contact", "free"}
    assert report.certificate.ok
    text = report.certificate.text()
    assert "modes: in-contact" in text and "mode limits" in text
    assert set(report.certificate.to_dict()["modes"]) == {"contact", "free"}


def test_the_task_s_state_is_the_controller_s(tmp_path):
    """A snapshot mid-task (pressing), run on, restore: bit-equal torques; a fork starts its
    own task from the approach."""
    b = ri.build("panda_touch")
    ctl, plant = b.controller.fork(), ri.PinocchioPlant(b.plant, b.environment, max_step=2.5e-4)
    plant.reset(b.q0)
    ctl.reset(0.0, b.q0, np.zeros(7))
    t, k = 0.0, 0
    while ctl.state.task.phase < PRESS or k < 2100:
        m = plant.sense()
        tau = ctl.compute(t, m.q, m.v, m.F)
        plant.step(tau, T)
        t, k = t + T, k + 1
    snap, psnap = ctl.snapshot(), plant.snapshot()
    assert snap.task.phase in (PRESS, SLIDE)

    def run_on(n):
        out = []
        tt = t
        for _ in range(n):
            m = plant.sense()
            tau = ctl.compute(tt, m.q, m.v, m.F)
            plant.step(tau, T)
            out.append(tau)
            tt += T
        return np.array(out)

    first = run_on(200)
    ctl.restore(snap)
    plant.restore(psnap)
    np.testing.assert_array_equal(run_on(200), first)
    assert b.controller.fork().new_state().task is None  # set at its start: approach
    other = b.controller.fork()
    other.reset(0.0, b.q0, np.zeros(7))
    assert other.state.task.phase == APPROACH


def test_the_nominal_baseline_runs_the_same_task():
    run = ri.run_scenario("panda_touch", controller="nominal")
    assert np.isfinite(run.series["phase"]).all() and run.metrics()["first_contact"] > 0
    # its force never settles within 0.5 N (3.79 N off): the press's time limit ends the task
    assert run.status == "unfinished" and run.metrics()["outcome"] == "not settled"


def test_every_phase_has_a_time_limit_and_the_task_says_how_it_ended():
    """An approach past approach_distance / v_a retracts ("no contact", or "contact lost" for a
    re-approach); a press not settled settle_limit after its ramp releases ("not settled");
    the whole task ends "done"."""
    task = ContactTask(axis=0, force=-10.0, approach_speed=0.01, approach_distance=0.02, settle_limit=0.5)
    st = task.start(0.0)
    for k in range(1, 1999):
        st = task.update(st, k * T, np.zeros(1), 300.0)
    assert st.phase == APPROACH and task.outcome(st).startswith("unfinished: approach")
    st = task.update(st, 2.0, np.zeros(1), 300.0)  # 2 cm at 10 mm/s: 2 s
    assert st.phase == RETRACT and task.outcome(st) == "no contact"
    # a press whose force never settles: released at ramp + settle_limit
    st = task.start(0.0)
    k = 1
    while st.phase == APPROACH:
        st = task.update(st, k * T, np.array([-3.0]), 300.0)
        k += 1
    t0 = st.since
    while st.phase == PRESS:
        st = task.update(st, k * T, np.array([-7.0]), 300.0)  # 3 N off F_d: never within 0.5 N
        k += 1
    assert st.phase == RELEASE and task.outcome(st) == "not settled"
    assert k * T - t0 == pytest.approx(task.ramp_time + task.settle_limit, abs=2 * T)
    # a lost contact whose re-approach finds nothing: "contact lost"
    st = replace(task.start(0.0), phase=APPROACH, since=5.0, first_contact=1.0, losses=1)
    assert task.outcome(st) == "contact lost: not regained by the end of the run"  # the run ended re-approaching
    st = task.update(st, 5.0 + 2.0, np.zeros(1), 300.0)
    assert task.outcome(st) == "contact lost"
    assert ContactTask(axis=0, force=-10.0, approach_speed=0.01).approach_distance is None  # no limit by default
    with pytest.raises(ri.ConfigurationError, match="approach_distance"):
        ContactTask(axis=0, force=-10.0, approach_speed=0.01, approach_distance=-1.0)


def test_a_table_farther_than_the_task_expects_ends_no_contact_with_the_task_s_exit_code(tmp_path):
    """A table 10 cm below where panda_touch expects it, within a 5 cm approach distance: the
    tool retracts, the outcome is "no contact", the run is not "completed" (exit 4); F_d
    pointing away from the surface is refused (exit 2)."""
    from robust_impedance.cli import main

    data = ri.load_scenario("panda_touch").data
    far = {**data, "environment": {**data["environment"], "point": [0.307, 0.0, 0.36687]}}
    far = {**far, "task": {**data["task"], "approach_distance": 0.05}, "duration": 5.5}
    run = ri.run_scenario(far, progress=False)
    m = run.metrics()
    assert run.status == "unfinished" and m["outcome"] == "no contact" and "no contact" in run.info.error
    assert math.isnan(m["first_contact"]) and 4 in m["phases_reached"]  # retracted
    path = tmp_path / "far.toml"
    text = (Path(ri.__file__).parent / "studies/scenarios/data/panda_touch.toml").read_text()
    text = text.replace("point = [0.307, 0.0, 0.46687]", "point = [0.307, 0.0, 0.36687]")
    text = text.replace("approach_speed = 0.01", "approach_speed = 0.01\napproach_distance = 0.05")
    text = text.replace("duration = 5.0", "duration = 5.5")
    path.write_text(text)
    assert main(["run", str(path), "--out", str(tmp_path), "--quiet", "--no-html", "--no-figures"]) == 4
    away = tmp_path / "away.toml"
    away.write_text(text.replace("force = -10.0", "force = 10.0"))
    assert main(["run", str(away), "--out", str(tmp_path), "--quiet", "--no-html", "--no-figures"]) == 2
    done = ri.run_scenario("panda_touch", progress=False)
    assert done.status == "completed" and done.metrics()["outcome"] == "done"


def test_a_contact_task_integrates_its_normal_force_error_and_settles_above_the_noise():
    """A = 0 on the task's normal by construction (a nonzero A there is set to 0, said), so the
    settled force error is nil; a settle tolerance below 3 σ of the force reading the events see
    is raised (with force_filter the filtered σ counts)."""
    data = ri.load_scenario("panda_touch").data
    ctl = {**data["controller"], "A": [-10.0] * 6}
    with pytest.warns(ri.errors.RobustImpedanceWarning, match="A on the contact task's normal axis is -10: set to 0"):
        b = build({**data, "controller": ctl})
    assert b.controller.gains.A[2, 2] == 0.0 and b.controller.gains.A[0, 0] == -10.0
    noisy = {**data, "faults": {"force_noise": 0.5}}
    with pytest.warns(ri.errors.RobustImpedanceWarning, match="settle_tolerance 0.5 N is below 3"):
        b = build(noisy, controller="nominal")
    assert b.controller.task.settle_tolerance == pytest.approx(1.5)  # 3 x 0.5 N, no filter
    filtered = {**noisy, "task": {**data["task"], "force_filter": 0.02}}
    with warnings.catch_warnings():
        warnings.simplefilter("error", ri.errors.RobustImpedanceWarning)
        b = build(filtered, controller="nominal")
    a = 1e-3 / (0.02 + 1e-3)
    assert 3 * 0.5 * math.sqrt(a / (2 - a)) < 0.5 and b.controller.task.settle_tolerance == 0.5


def test_a_side_force_past_its_limit_releases_and_retracts():
    """An obstacle beside the slide: |F| on another axis past side_force_limit ends the task,
    outcome "side force" (from a press or slide: release first; from an approach: retract)."""
    task = ContactTask(axis=2, force=-10.0, approach_speed=0.01, side_force_limit=30.0, side_axes=(0, 1))
    sliding = replace(task.start(0.0), phase=SLIDE, since=1.0, first_contact=0.5)
    F = np.array([0.0, 1.0, -10.0, 0.0, 0.0, 0.0])  # friction along the slide: under the limit
    assert task.update(sliding, 1.1, F, 300.0).phase == SLIDE
    F[1] = 31.0
    hit = task.update(sliding, 1.1, F, 300.0)
    assert hit.phase == RELEASE and task.outcome(hit) == "side force"
    approaching = task.update(task.start(0.0), 0.1, np.array([-40.0, 0.0, 0.0, 0.0, 0.0, 0.0]), 300.0)
    assert approaching.phase == RETRACT and task.outcome(approaching) == "side force"
    moments = task.update(sliding, 1.1, np.array([0.0, 0.0, -10.0, 50.0, 0.0, 0.0]), 300.0)
    assert moments.phase == SLIDE  # the side axes only
    with pytest.raises(ri.ConfigurationError, match="side_axes"):
        ContactTask(axis=2, force=-10.0, approach_speed=0.01, side_axes=(2,))
    b = build("panda_touch", controller="nominal")
    assert b.controller.task.side_force_limit == 30.0 and b.controller.task.side_axes == (0, 1)


class _TableAndWall(ri.ElasticWall):
    """A table and an obstacle beside it: the two springs' forces summed (the plant then calls
    :meth:`dynamics`, the compiled one-surface law left out)."""

    def __init__(self, table, wall):
        super().__init__(table.point, table.normal, table.k_e, table.mu)
        self.wall = wall

    def _force_at(self, p, vel):
        return super()._force_at(p, vel) + self.wall._force_at(p, vel)

    def stage_law(self):
        return None

    def dynamics(self, ps, q, v, tau, mode=None, contact=None):
        return super().dynamics(ps, q, v, tau, mode, self.contact(ps, q, v) if contact is None else contact)


def test_a_side_wall_hit_while_sliding_stops_the_slide_backs_off_and_retracts():
    """panda_touch with a 1e5 N/m wall 2.5 cm along its slide (which the issue's run pressed to
    99.5 N): the side force guard (30 N) ends the slide, the slide backs off to its start over the
    release (no step of the reference), the tool retracts; the side force is past the limit only
    during the impact (25 ms measured, its peak the arm's momentum: 81 N) and nil once retracting."""
    b = build("panda_touch")
    wall = ri.ElasticWall([0.307, 0.025, 0.4], [0.0, 1.0, 0.0], 1e5, 0.1)
    plant = ri.PinocchioPlant(b.plant, _TableAndWall(b.environment, wall), max_step=b.controller.period / 4)
    run = ri.run_scenario(replace(b, run_plant=plant), progress=False)
    m = run.metrics()
    assert run.status == "unfinished" and m["outcome"] == "side force" and DONE in m["phases_reached"]
    phase, side = run.series["phase"], np.abs(run.F[:, 1])
    trip = int(np.flatnonzero(phase == RELEASE)[0])
    assert side[trip] > 30.0 and side[:trip].max() <= 30.0  # the guard tripped on the tick past its limit
    late = np.flatnonzero(side[trip:] > 30.0)
    assert run.t[trip + late[-1]] - run.t[trip] < 0.05  # the impact's transient only
    assert side[phase == RETRACT].max() == 0.0 and side[phase == DONE].max() == 0.0
    ref_y = run.series["x_d"][:, 1]  # the slide's reference goes back to its start without a step
    assert np.abs(np.diff(ref_y[trip - 1 :])).max() < 1e-3 and abs(ref_y[-1] - ref_y[0]) < 1e-9
