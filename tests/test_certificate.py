"""The one-tick certificate (loop/certificate.py, docs/derivations.md D19): equal to the D15
conditions where those are exact, right where they are not (a redundant arm), and through the
contract for any controller."""

import warnings

import numpy as np
import pinocchio as pin
import pytest

import robust_impedance as ri
from robust_impedance.analysis.loop_rate import _delayed_radius
from robust_impedance.controllers.base import Controller, Diagnostics
from robust_impedance.errors import RobustImpedanceDeprecationWarning
from robust_impedance.loop.certificate import (
    FAST_LIMIT,
    CertificateCase,
    TickMap,
    box_plants,
    certified_scale,
    certify,
    operating_points,
    split_modes,
)
from robust_impedance.studies.scenario_check import certify_scenario

GANTRY = """<robot name="gantry">
  <link name="base"/>
  <link name="carriage">
    <inertial><mass value="{m1}"/><origin xyz="0 0 0"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="slider">
    <inertial><mass value="{m2}"/><origin xyz="0 0 0"/>
      <inertia ixx="0.01" iyy="0.01" izz="0.01" ixy="0" ixz="0" iyz="0"/></inertial>
  </link>
  <link name="tip"/>
  <joint name="x" type="prismatic"><parent link="base"/><child link="carriage"/><axis xyz="1 0 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="10"/></joint>
  <joint name="y" type="prismatic"><parent link="carriage"/><child link="slider"/><axis xyz="0 1 0"/>
    <limit lower="-1" upper="1" effort="1000" velocity="10"/></joint>
  <joint name="tip_joint" type="fixed"><parent link="slider"/><child link="tip"/><origin xyz="0 0 0.1"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def gantry(tmp_path_factory):
    path = tmp_path_factory.mktemp("gantry") / "gantry.urdf"
    path.write_text(GANTRY.format(m1=3.0, m2=1.0))
    return ri.load_robot(path, frame="tip", task=["x", "y"], gravity=(0.0, 0.0, 0.0))


def _gantry_vsmrc(robot, K, period=1e-3, state_delay=0):
    """VSMRC with no impedance dynamics (B_m = K_m = 0, A = 0): s = ė + z, z constant in free
    space, and the s loop alone is s⁺ = s - T M⁻¹ K s(k - d): D15's loop, exactly."""
    x0 = robot.terms(np.zeros(2), np.zeros(2)).x
    imp = ri.DesiredImpedance(np.eye(2), np.zeros((2, 2)), np.zeros((2, 2)), np.eye(2), ri.Constant(x0))
    gains = ri.compensator_gains(imp, np.zeros((2, 2)))
    D = np.diag(0.5 * np.asarray(K))
    layer = 0.05
    eps = 0.5 * np.asarray(K) * layer  # ε/Δ = the other half of K
    assert np.allclose(eps, eps[0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return ri.VSMRCController(
            robot,
            imp,
            ri.VSMRCConfig(
                gains,
                D=D,
                eps=float(eps[0]),
                boundary_layer=layer,
                period=period,
                torque_limit=None,
                check_loop_rate=False,
                reading_ages=(1, state_delay),
            ),
        )


@pytest.mark.parametrize("d", [0, 1, 2])
def test_the_one_tick_radius_equals_the_d15_s_loop_where_that_is_exact(gantry, d):
    """A gravity-free prismatic gantry (M constant, J = I): the sampled s loop of D15 is the
    loop, so ρ(∂Φ/∂x) is the largest root of z^(d+1) - z^d + T K_i / m_i over the axes."""
    T = 1e-3
    masses = np.array([4.0, 1.0])  # M = diag(m1 + m2, m2)
    for ratio in (0.35, 0.5) if d else (0.4, 1.5, 1.9):  # T K / m on the heavier axis
        K = np.full(2, ratio * masses[0] / T)
        ctl = _gantry_vsmrc(gantry, K, T, d)
        cert = certify(ctl, CertificateCase(gantry, np.zeros(2), duration=0.02, delays=(0, d)), points=1)
        mu = T * K / masses
        expected = _delayed_radius(mu.astype(complex), d)
        assert cert.fast == pytest.approx(expected, abs=1e-6)
        assert cert.ok == (expected < FAST_LIMIT)


class Spring(Controller):
    """A task-space PD, τ = Jᵀ(-k e - b ė), through the contract (no state of its own)."""

    def __init__(self, robot, impedance, period=1e-3, k=2000.0, b=60.0, torque_limit=None):
        super().__init__(robot, impedance, period, torque_limit=torque_limit)
        self.k, self.b = k, b

    def start(self, t, q, v, F):
        pass

    def tick(self, t, q, v, F, diagnostics):
        J, _, placement = self.robot.frame_jacobians(q, v)
        x_d, xd_d, _, _ = self.impedance.reference(t)
        e = self.robot.task.error_at(placement.translation, placement.rotation, x_d)
        tau = J.T @ (-self.k * e - self.b * (J @ v - xd_d)) + pin.computeGeneralizedGravity(
            self.robot.model, self.robot.data, q
        )
        return tau, (Diagnostics.blank(t, self.n, self.m) if diagnostics else None)


def test_a_users_controller_is_certified_through_the_contract(gantry):
    """The map of a PD on a constant mass under a zero-order hold is exact:
    [e, v]⁺ = [[1 - kT²/2m, T - bT²/2m], [-kT/m, 1 - bT/m]] [e, v] per axis."""
    T = 1e-3
    x0 = gantry.terms(np.zeros(2), np.zeros(2)).x
    imp = ri.DesiredImpedance(np.eye(2), np.zeros((2, 2)), np.zeros((2, 2)), np.eye(2), ri.Constant(x0))
    for k, b in ((2000.0, 60.0), (4.5e6, 100.0)):
        ctl = Spring(gantry, imp, T, k, b)
        cert = certify(ctl, CertificateCase(gantry, np.zeros(2), duration=0.01), points=1)
        expected = []
        for m in (4.0, 1.0):
            A = np.array([[1 - k * T * T / (2 * m), T - b * T * T / (2 * m)], [-k * T / m, 1 - b * T / m]])
            expected.extend(np.linalg.eigvals(A))
        mu = cert.entries[0].eigenvalues
        big = np.sort_complex(mu[np.abs(mu) > 1e-9])
        np.testing.assert_allclose(np.sort_complex(np.array(expected)), big, atol=1e-6)
        fast, _ = split_modes(np.array(expected))
        assert cert.ok == (fast < FAST_LIMIT)
    assert not cert.ok  # 4.5e6 N/m on a 1 kg axis at 1 ms: past the sampling limit (the test can fail)


def _pressed_gantry(gantry, x_d_depth, v0, limit):
    """The gantry's tip on a stiff one-sided wall along x (2e5 N/m on its 4 kg axis: 225 rad/s,
    a fast mode at 1 kHz), held by the Spring PD (k = 2000, b = 200 N s/m: 0.975 in contact)
    toward x_d ``x_d_depth`` [m] into the wall from ``v0`` [m/s] along x, its torque
    clipped at ``limit`` [N]: the certificate over 0.1 s."""
    x0 = gantry.terms(np.zeros(2), np.zeros(2)).x
    imp = ri.DesiredImpedance(
        np.eye(2), np.zeros((2, 2)), np.zeros((2, 2)), np.eye(2), ri.Constant(x0 + [x_d_depth, 0.0])
    )
    wall = ri.ElasticWall(point=[0.0, 0.0, 0.1], normal=[1.0, 0.0, 0.0], stiffness=2e5)
    ctl = Spring(gantry, imp, 1e-3, 2000.0, 200.0, torque_limit=[limit, limit])
    case = CertificateCase(gantry, np.zeros(2), environment=wall, v0=np.array([v0, 0.0]), duration=0.1)
    return certify(ctl, case)


def test_a_mode_past_the_limit_where_the_torque_is_limited_is_judged_by_the_run_after_it(gantry):
    """D19: a tick whose torque is clipped opens the loop on that joint (here the wall's
    resonance, undamped while the x torque is clipped: |μ| = 1 at 225 rad/s, past 0.99). The
    frozen map there is no test: the mode is followed through the run after it. A landing whose
    clip lasts a few ticks is absorbed, and holds; a press clipped for good is not, and fails."""
    landing = _pressed_gantry(gantry, 0.0, 0.5, 40.0)  # -b v = -100 N clipped at 40 N, then free of it
    limited = [e for e in landing.entries if e.limited]
    assert limited and all(e.absorbed and e.fast >= FAST_LIMIT and e.through <= 0.5 for e in limited)
    assert landing.ok and landing.fast < FAST_LIMIT  # the headline radius leaves the absorbed ones out
    assert "the torque is limited" in landing.text()
    free = _pressed_gantry(gantry, 0.0, 0.5, 1e4)  # the same landing unclipped: no such point
    assert free.ok and not any(e.limited for e in free.entries)
    pressed = _pressed_gantry(gantry, 0.05, 0.0, 40.0)  # -k e = -100 N clipped at 40 N throughout
    assert not pressed.ok
    held = [e for e in pressed.entries if e.limited]
    assert held and not any(e.absorbed for e in held)
    assert any("while the torque is limited, which the run after it does not absorb" in e.named for e in held)


def test_the_nominal_baseline_and_a_scenario_controller_are_certified():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        nominal = certify_scenario("paper_elastic", controller="nominal")
    assert nominal.ok and len(nominal.plants) == 5 and nominal.fast < 1.0  # the massless corner cut: 2 in its place
    assert {e.plant for e in nominal.entries} == set(nominal.plants)


def _panda_wall_loop(delays):
    """panda_wall built, its model's plant, a TickMap with ``delays`` and the point after 50 ms."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        b = ri.build("panda_wall")
    plant = ri.PinocchioPlant(b.nominal, b.environment, max_step=b.controller.period / 2)
    loop = TickMap(plant, b.controller.fork(), delays)
    return b, plant, loop, operating_points(loop, b.q0, None, 0.05, 1)[0][1]


@pytest.mark.parametrize("central", [False, True])
def test_the_jacobian_is_the_finite_differences_of_the_tick_map_bit_for_bit(central):
    """TickMap.jacobian's inner step (no snapshots) against the map's public form,
    image(with_vector(point, x ± h e_j)), on panda_wall with readings in flight."""
    b, plant, loop, point = _panda_wall_loop((2, 1))
    A = loop.jacobian(point, central=central)
    x0 = loop.vector(point)
    assert np.array_equal(loop.vector(loop.point(point.t)), x0)  # the loop is back at the point
    plain = np.empty_like(A)
    with loop.controller.in_layer():
        loop.restore(point)
        with b.environment.frozen(plant.state().position, point.plant.mode):
            base = loop.image(point)
            for j in range(x0.size):
                h = 1e-6 * max(1.0, abs(x0[j]))
                e = np.zeros(x0.size)
                e[j] = h
                up = loop.image(loop.with_vector(point, x0 + e))
                if central:
                    plain[:, j] = (up - loop.image(loop.with_vector(point, x0 - e))) / (2 * h)
                else:
                    plain[:, j] = (up - base) / h
    n, m = b.nominal.n, b.nominal.m
    assert x0.size == 2 * n + m + m + 2 * n + 2 * m  # q, v, F, z, a joint reading and two forces in flight
    assert np.array_equal(A, plain) and np.abs(A).max() > 1.0


def test_the_growth_through_a_transient_is_the_product_of_the_one_tick_jacobians_along_the_run():
    """TickMap.growth against its definition: the one-tick Jacobians at the run's successive
    real states (each frozen in its own step's mode) applied to the direction in turn, in the
    finite differences' scaled norm; and a perturbation of a stable hold is absorbed."""
    _, _, loop, point = _panda_wall_loop((1, 0))
    x0 = loop.vector(point)
    scale = np.maximum(1.0, np.abs(x0))
    d = np.random.default_rng(4).normal(size=x0.size)
    ticks = 4
    u, here = d / scale, point
    for _ in range(ticks):  # the product, with the scaled coordinates of the start
        A = loop.jacobian(here)
        u = (A @ (u * scale)) / scale
        loop.restore(here)
        loop.tick(here.t)
        here = loop.point(here.t + loop.period)
    expected = np.linalg.norm(u) / np.linalg.norm(d / scale)
    assert loop.growth(point, d, ticks) == pytest.approx(expected, rel=1e-4)
    assert np.array_equal(loop.vector(loop.point(point.t)), x0)  # the loop is back at the point
    absorbed = loop.growth(point, d, 2000, absorbed=0.5)
    assert absorbed < 0.5


def test_box_plants_are_the_stated_vertices_a_degenerate_one_replaced_and_named():
    """The plants are the stated box's vertices (a lower end of 0 is one); the massless corner
    (m2 = I2 = 0: M singular) is named and the box's corner cut at 5 % of the upper ends is
    certified in its place."""
    b = ri.build("paper_elastic")
    plants, notes = box_plants(b.uncertainty, None)
    coords = sorted(
        (round(float(r.model.inertias[2].mass), 6), round(float(r.model.inertias[2].inertia[2, 2]), 6))
        for _, r, _ in plants
    )
    assert [m for m, _ in coords] == [0.0, 0.0, 0.5, 10.0, 10.0]
    assert len(notes) == 1 and "{link2.mass=0, link2.Izz=0}" in notes[0] and "singular" in notes[0]
    assert "{link2.mass=0.5, link2.Izz=0} and {link2.mass=0, link2.Izz=0.1}" in notes[0]
    assert sum(light for _, _, light in plants) == 2
    assert sum("in place of {link2.mass=0, link2.Izz=0}" in label for label, _, _ in plants) == 2
    # the tool-less arm is a plant: the Panda's payload at 0 kg is a vertex, not raised
    p = ri.build("panda_wall")
    plants, notes = box_plants(p.uncertainty, None)
    assert len(plants) == 16 and not notes
    payload = [lab for lab, _, light in plants if light]
    assert payload and "payload@panda_hand_tcp.mass=0}" in payload[0]


def test_a_plant_in_a_cut_corner_or_past_the_box_says_so_at_build_and_in_its_record():
    data = ri.load_scenario("paper_elastic").data
    for setting, says in (
        ({"mass": 0.1, "inertia": {"zz": 0.01}}, "corner cut off at the degenerate vertex"),
        ({"mass": 12.0, "inertia": {"zz": 1.0}}, "link2.mass = 12 not in [0, 10]"),
    ):
        scn = {**data, "plant": {"set": {"link2": setting}}}
        with pytest.warns(ri.errors.RobustImpedanceWarning, match="outside the certified box"):
            b = ri.build(scn)
        with pytest.warns(ri.errors.RobustImpedanceWarning, match="outside the certified box"):
            run = ri.simulate(
                b.plant, b.controller, ri.RunOptions(duration=0.01, q0=b.q0, progress=False), environment=b.environment
            )
        assert says in run.info.extra["outside_certified_box"]
    inside = {**data, "plant": {"set": {"link2": {"mass": 0.6, "inertia": {"zz": 0.2}}}}}
    with warnings.catch_warnings():
        warnings.simplefilter("error", ri.errors.RobustImpedanceWarning)
        ri.build(inside)


def _hold(robot, ctl, b):
    run = ri.simulate(
        robot,
        ctl.fork(),
        ri.RunOptions(
            duration=b.options.duration,
            q0=b.q0,
            v0=b.v0,
            loop_check=False,
            envelope=ri.Envelope(torque_factor=1e9, joint_limits=False),
        ),
        environment=b.environment,
        integration=ri.Integration(substeps=int(b.sim["substeps"])),
    )
    late = run.t >= 0.2
    inside = bool(np.all(np.abs(run.s[late]) <= np.asarray(ctl.boundary_layer) * (1 + 1e-9)))
    return run.status, max(run.metrics()["tau_total_variation"]), inside


def test_tiago_pro_designed_gains_hold_and_the_check_is_not_far_off():
    """TIAGo Pro's left arm (7 joints), the issue's box and plant: the per-loop design said
    "holds" while the torque chattered (3194-5846 N m/s); designed by the certificate the check
    passes and the hold is smooth on the stated plant and on the box's light corner. And the
    check is not far off: the smallest gain scale that chatters is within 1.3x the largest that
    the certificate passes."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        b = ri.build("tiago_pro_hold")
        report = ri.check_scenario(b)
    assert report.ok and report.certificate is not None and report.certificate.fast < 1.0
    ctl = b.controller
    plants, _ = box_plants(b.uncertainty, ctl.loop_spec().certify_box)
    light = [p for p in plants if p[2]]
    arms = [("stated", b.plant, False), *light]
    for _, robot, _ in arms:
        status, tv, inside = _hold(robot, ctl, b)
        assert status == "completed" and tv <= 100.0 and inside  # 1.1 N m/s measured

    def passes(c):
        case = CertificateCase(b.nominal, b.q0, arms, b.environment, b.v0, b.options.duration, substeps=4)
        cert = certify(ctl.scaled(c), case)
        return cert.ok

    lo, hi = 1.0, 4.0
    assert passes(lo) and not passes(hi)
    for _ in range(7):
        mid = float(np.sqrt(lo * hi))
        lo, hi = (mid, hi) if passes(mid) else (lo, mid)
    for _, robot, _ in arms:  # where the check passes, the hold is smooth
        status, tv, _ = _hold(robot, ctl.scaled(lo), b)
        assert status == "completed" and tv <= 100.0
    chatter = [_hold(robot, ctl.scaled(1.3 * lo), b)[1] for _, robot, _ in arms]
    assert max(chatter) > 100.0  # and 1.3x past it, it chatters


def test_a_scenario_s_own_controller_factory_is_certified(tmp_path, monkeypatch):
    """The task-space PD that test_seams writes to a file, run from a scenario, certified
    through the contract (no VSMRC anywhere)."""
    import importlib
    import inspect
    import re
    import sys
    from pathlib import Path

    import test_seams

    module = tmp_path / "my_controllers.py"
    module.write_text(inspect.getsource(test_seams))
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    root = Path(__file__).resolve().parents[1]
    scn = (root / "src/robust_impedance/studies/scenarios/data/paper_elastic.toml").read_text()
    scn = re.sub(r"\[controller\].*?\n\n", "", scn, flags=re.S)
    scn += '\n[controller]\ntype = "my_controllers:make_task_pd"\n[controller.options]\nstiffness = 300.0\n'
    path = tmp_path / "pd.toml"
    path.write_text(scn)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        cert = certify_scenario(path)
        stiff = certify_scenario(_write(tmp_path, scn))
    assert type(ri.build(path).controller).__name__ == "TaskPD"
    assert cert.ok and len(cert.plants) == 5
    assert not stiff.ok  # 3e6 N/m of task stiffness at 1 ms on a 0.5 kg link: past the sampling limit
    sys.modules.pop("my_controllers", None)


def _write(tmp_path, scn):
    path = tmp_path / "pd_stiff.toml"
    path.write_text(scn.replace("stiffness = 300.0", "stiffness = 3e6"))
    return path


def test_the_check_says_what_the_accuracy_is_and_a_plant_outside_the_box_says_so(tmp_path):
    from robust_impedance.studies.scenarios.build import _left_out, _raised_box

    b = ri.build("paper_elastic")
    raised = _raised_box(b.uncertainty, 0.5)
    assert raised["link2.mass"][0] == pytest.approx(0.5 * 5.0) and raised["link2.Izz"][0] == pytest.approx(0.5)
    out = _left_out(b.uncertainty, {"link2.mass": [1.0, 10.0], "link2.Izz": [0.05, 2.0]})
    assert len(out) == 3 and all("link2.mass=10, link2.Izz=2" not in o for o in out)
    data = ri.load_scenario("paper_elastic").data
    scn = {**data, "controller": {**data["controller"], "certify": {"link2.Izz": [1.5, 2.0]}}}
    with pytest.warns(ri.errors.RobustImpedanceWarning, match="outside the certified box"):
        run = ri.run_scenario(
            {**scn, "plant": {"set": {"link2": {"mass": 10.0, "inertia": {"zz": 1.0}}}}}, duration=0.05
        )
    assert "link2.Izz" in run.info.extra["outside_certified_box"]


def test_mode_verdict_fails_an_oscillation_past_the_circle_and_exempts_the_design_s_integrators():
    from robust_impedance.loop.certificate import mode_verdict

    osc = 1.0057 * np.exp(1j * 0.162)  # the TIAGo push's force mode: 26 Hz at 1 kHz
    mu = np.array([0.5, 0.99, 1.00004, osc, np.conj(osc)])
    v = mode_verdict(mu, mu + 1e-9, integrators=1)
    assert v.exempt == 1 and len(v.outside) == 2 and abs(abs(v.outside[0]) - 1.0057) < 1e-12
    assert v.bound < 1e-8
    inside = mode_verdict(np.array([0.5, 0.99, 1.00004]), None, integrators=1)
    assert not inside.outside and inside.exempt == 1
    # without an integrator of the design the mode at 1 + 4e-5 is no integrator: a drift, said
    drift = mode_verdict(np.array([0.5, 1.00004]), None, integrators=0)
    assert drift.exempt == 0 and drift.drift == (1.00004,) and not drift.outside
    settled = mode_verdict(np.array([0.5, 1.00004]), None, integrators=0, settled=True)
    assert len(settled.outside) == 1  # where the loop has settled a drift past the circle fails too
    # a bound as large as the excess keeps a mode in: the finite differences cannot tell
    near = 1.0004 * np.exp(1j * 0.1)
    loose = mode_verdict(np.array([near, np.conj(near)]), np.array([near, np.conj(near)]) * (1 - 1e-3))
    assert not loose.outside and loose.bound > 4e-4
    tight = mode_verdict(np.array([near, np.conj(near)]), np.array([near, np.conj(near)]) * (1 + 1e-7))
    assert len(tight.outside) == 2


def test_windowed_variation_finds_a_burst_that_the_average_hides():
    from robust_impedance.loop.record import windowed_variation

    t = np.arange(0, 2.001, 1e-3)
    tau = np.zeros((t.size, 2))
    burst = (t >= 1.0) & (t < 1.2)
    tau[burst, 1] = np.where(np.arange(burst.sum()) % 2 == 0, 1.0, -1.0)  # 2 N m steps each tick for 0.2 s
    w = windowed_variation(t, tau)
    d = np.abs(np.diff(tau[:, 1]))
    brute = max(d[i : np.searchsorted(t, t[i] + 0.2 + 1e-12, side="right") - 1].sum() for i in range(t.size - 1))
    assert w[0] == 0.0 and w[1] == pytest.approx(brute / 0.2, rel=1e-9) and brute == 399.0
    assert d.sum() / 2.0 < 0.15 * w[1]  # the whole run's average is ten times lower
    assert windowed_variation(t, tau, after=1.3)[1] == 0.0
    run_metrics_key = "tau_variation_window"
    b = ri.build("paper_elastic", plant="exact")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        run = ri.simulate(
            b.plant, b.controller, ri.RunOptions(duration=0.3, q0=b.q0, progress=False), environment=b.environment
        )
    m = run.metrics()
    assert len(m[run_metrics_key]) == 2
    np.testing.assert_allclose(m[run_metrics_key], windowed_variation(run.t, run.tau))


def test_a_contact_task_is_linearised_at_its_events_in_both_modes():
    """panda_touch at 50 mm/s (the approach the clock's points missed): the points follow the
    run's events, and the certificate lists both modes, each with its radius."""
    data = ri.load_scenario("panda_touch").data
    scn = {**data, "task": {**data["task"], "approach_speed": 0.05}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        c = certify_scenario(ri.scenarios.build(scn, plant="exact"))
    d = c.to_dict()
    assert set(d["mode_radii"]) == {"contact", "free"}
    assert all(r["fast"] > 0.0 and r["points"] > 0 for r in d["mode_radii"].values())
    events = [ev for _, ev in d["events"]]
    assert events[0] == "start" and events[-1] == "end"
    assert any(ev.startswith("entering contact") for ev in events)
    states = [s for s, _ in d["sequence"]]
    assert states[0] == "free/approach" and any(s.startswith("contact/press") for s in states)


def test_the_0_1_form_of_certify_still_works_with_its_warning(gantry):
    """certify(controller, model, plants, environment, q0, ...) and certified_scale's 0.1 form
    give what the CertificateCase form gives, with the deprecation warning naming the new one;
    keywords the form does not have are refused, naming them."""
    ctl = _gantry_vsmrc(gantry, [100.0, 100.0])
    new = certify(ctl, CertificateCase(gantry, np.zeros(2), duration=0.01), points=1)
    with pytest.warns(RobustImpedanceDeprecationWarning, match="CertificateCase"):
        old = certify(ctl, gantry, [], None, np.zeros(2), duration=0.01, points=1)
    assert [e.fast for e in old.entries] == [e.fast for e in new.entries] and old.ok == new.ok
    c_new, _ = certified_scale(ctl, CertificateCase(gantry, np.zeros(2), duration=0.01), points=1)
    with pytest.warns(RobustImpedanceDeprecationWarning, match="certified_scale"):
        c_old, _ = certified_scale(ctl, gantry, [], None, np.zeros(2), duration=0.01, points=1)
    assert c_old == c_new
    with pytest.raises(ri.ConfigurationError, match="'speed'"):  # a call neither form takes: refused, unwarned
        certify(ctl, gantry, [], None, np.zeros(2), speed=1.0)
    with pytest.raises(ri.ConfigurationError, match="case must be a CertificateCase, got str"):
        certify(ctl, "gantry")
