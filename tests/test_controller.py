"""The VSMRC controller: eq 16 gains, eq 15 sliding mode, eq 26-27 law, eqs 19-20 reaching,
the redundant extension (DESIGN.md note 7), and input checks."""

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.arm.bounds import Uncertainty, paper_uncertainty, task_bounds
from robust_impedance.controllers import NominalImpedanceController, VSMRCController
from robust_impedance.controllers.impedance import (
    DesiredImpedance,
    ReachingBound,
    compensator_gains,
    constrained_impedance,
    hybrid_impedance,
    sliding_mode_coefficients,
)
from robust_impedance.controllers.references import Constant, MinimumJerk
from robust_impedance.loop.environments import FreeSpace
from robust_impedance.loop.simulation import simulate


def paper_q0():
    c2 = -0.25
    q2 = np.arccos(c2)
    return np.array([-np.arctan2(0.5 * np.sin(q2), 1 + 0.5 * c2), q2])


def sim1_impedance():
    return hybrid_impedance(
        2,
        [0],
        4000.0,
        1.0,
        MinimumJerk([0.0], [40.0], 0.5),
        MinimumJerk([0.0], [0.4], 1.5),
        (10.0, 400.0, 0.0),
        (1.0, 30.0, 225.0),
    )


def sim2_impedance():
    return constrained_impedance(
        2, [0], 1.0, MinimumJerk([0.0], [40.0], 0.5), MinimumJerk([0.0], [0.4], 1.5), 100.0, 1.0, 30.0, 225.0
    )


def test_paper_compensator_gains():
    g1 = compensator_gains(sim1_impedance(), np.diag([-10.0, -10.0]))
    np.testing.assert_array_equal(g1.Kvz, np.diag([30.0, 20.0]))
    np.testing.assert_array_equal(g1.Kpz, np.diag([0.0, 225.0]))
    np.testing.assert_array_equal(g1.Kfz, np.diag([0.1, 0.0]))
    g2 = compensator_gains(sim2_impedance(), np.diag([0.0, -10.0]))
    np.testing.assert_array_equal(g2.Kvz, np.diag([0.0, 20.0]))
    np.testing.assert_array_equal(g2.Kpz, np.diag([0.0, 225.0]))
    np.testing.assert_array_equal(g2.Kfz, np.diag([0.01, 0.0]))


def test_sliding_mode_is_desired_impedance(rng):
    """Eq 15 with eq 16's gains is eq 11, for random A (<= 0), F1 and non-singular F2."""
    for _ in range(20):
        m = 3
        R = rng.normal(size=(m, m))
        Mm = R @ R.T + m * np.eye(m)

        def psd_plus_skew():  # a positive semi-definite symmetric part and any skew part
            S, W = rng.normal(size=(m, m)), rng.normal(size=(m, m))
            return S @ S.T + (W - W.T)

        imp = DesiredImpedance(Mm, psd_plus_skew(), psd_plus_skew(), rng.normal(size=(m, m)), Constant(np.zeros(m)))
        L = rng.normal(size=(m, m))
        A = -(L @ L.T) + (L - L.T)  # symmetric part <= 0
        F2 = rng.normal(size=(m, m)) + 3 * np.eye(m)
        g = compensator_gains(imp, A, F1=rng.normal(size=(m, m)), F2=F2)
        B, K, Kf = sliding_mode_coefficients(g)
        Mminv = np.linalg.inv(Mm)
        np.testing.assert_allclose(B, Mminv @ imp.Bm, atol=1e-9)
        np.testing.assert_allclose(K, Mminv @ imp.Km, atol=1e-9)
        np.testing.assert_allclose(Kf, Mminv @ imp.Kf, atol=1e-9)


def _free_impedance(x0, offset):
    """A free-space impedance (Kf = I, no force) with x_d a constant offset from x0."""
    m = len(x0)
    return DesiredImpedance(np.eye(m), 30.0 * np.eye(m), 225.0 * np.eye(m), np.eye(m), Constant(x0 + offset))


def test_exact_model_obeys_desired_impedance(two_link):
    """Exact model, free space, no disturbance: e(t) is the impedance's own solution,
    e = (e0 + 15 e0 t) exp(-15 t), to integration accuracy, and the error halves with the
    control period (first-order zero-order hold)."""
    q0 = paper_q0()
    x0 = two_link.terms(q0, np.zeros(2)).x
    offset = np.array([0.02, -0.03])
    errors = []
    for period in (2e-3, 1e-3, 5e-4):
        imp = _free_impedance(x0, offset)
        ctl = VSMRCController(
            two_link,
            imp,
            ri.VSMRCConfig(
                compensator_gains(imp, -10.0 * np.eye(2)), D=1000.0, eps=1.0, boundary_layer=0.05, period=period
            ),
        )
        run = simulate(two_link, ctl, ri.RunOptions(duration=0.6, q0=q0, progress=False), environment=FreeSpace())
        e0 = -offset
        expected = (e0[None, :] + 15 * e0[None, :] * run.t[:, None]) * np.exp(-15 * run.t)[:, None]
        errors.append(np.abs(run.e - expected).max())
    assert errors[1] < 0.01 * np.abs(offset).max()
    assert errors[2] < 0.6 * errors[1] and errors[1] < 0.6 * errors[0]


def _true_task_inertia(robot, q):
    t = robot.terms(q, np.zeros(robot.n))
    Jinv = np.linalg.inv(t.J)
    return Jinv.T @ t.M @ Jinv


def test_reaching_time_and_envelope(two_link):
    """Perturbed model inside the bounds, sgn (no boundary layer), z0 = 0: s reaches zero no
    later than t_max of eq 19 and ‖s‖ stays under the envelope of eq 20 (with k'_x)."""
    unc = paper_uncertainty(two_link, "physical")
    nominal = unc.nominal_robot()
    q0 = paper_q0()
    x0 = two_link.terms(q0, np.zeros(2)).x
    imp = _free_impedance(x0, np.array([0.01, 0.01]))
    g = compensator_gains(imp, -10.0 * np.eye(2))
    v0 = np.array([0.4, -0.6])
    period = 1e-4
    ctl = VSMRCController(
        nominal,
        imp,
        ri.VSMRCConfig(g, D=50.0, eps=20.0, boundary_layer=0.0, period=period, z0="zero", check_loop_rate=False),
        unc,
    )
    run = simulate(
        two_link,
        ctl,
        ri.RunOptions(duration=0.4, q0=q0, v0=v0, progress=False),
        environment=FreeSpace(),
        integration=ri.Integration(substeps=1),
    )
    # k'_x, k''_x of the true plant over the run; V0 with the true M(x0)
    lam = np.array([np.linalg.eigvalsh(_true_task_inertia(two_link, q)) for q in run.q[::20]])
    s0 = run.s[0]
    V0 = 0.5 * s0 @ _true_task_inertia(two_link, q0) @ s0
    rb = ReachingBound(V0, lam[:, 0].min(), lam[:, 1].max(), 50.0, 20.0)
    assert 0.01 < rb.t_max < 0.3
    norm_s = np.linalg.norm(run.s, axis=1)
    chatter = 2 * (np.abs(run.delta_T).max() + 20.0 + 50 * 0.05) * period / lam[:, 0].min()  # one tick of sgn
    reached = np.flatnonzero(norm_s <= chatter)
    assert reached.size and run.t[reached[0]] <= rb.t_max
    assert np.all(norm_s <= rb.envelope(run.t - run.t[0]) + chatter)
    assert np.all(norm_s[run.t >= rb.t_max] <= chatter)
    # the controller's own estimate of t_max is sound (not smaller than the true one)
    assert ctl.reaching.t_max >= rb.t_max


def _theorem1_torque(nominal, unc, imp, g, D, eps, delta, t, q, v, F, z):
    """Eqs 17-18 in task space with eqs 7-8, mapped to joint torque τ = Jᵀ T: written
    independently of the controller to check eqs 26-27."""
    tm = nominal.terms(q, v)
    Jinv = np.linalg.inv(tm.J)
    Mx = Jinv.T @ tm.M @ Jinv
    Cx = Jinv.T @ tm.C @ Jinv - Mx @ tm.Jdot @ Jinv
    Gx = Jinv.T @ tm.G
    x_d, xd_d, xdd_d, F_d = imp.reference(t)
    e = nominal.task.error(tm.x, tm.rotation, x_d)
    edot = tm.xdot - xd_d
    ef = F - F_d
    zdot = g.A @ z + g.Kpz @ e + g.Kvz @ edot + g.Kfz @ ef
    s = edot + g.F1 @ e + g.F2 @ z
    xd_eq = xd_d - g.F1 @ e - g.F2 @ z
    xdd_eq = xdd_d - g.F1 @ edot - g.F2 @ zdot
    tb = task_bounds(unc.joint_bounds(q, v), Jinv, tm.Jdot)
    dT = tb.dM @ np.abs(xdd_eq) + tb.dC @ np.abs(xd_eq) + tb.dG
    sat = np.clip(s / delta, -1, 1)
    T = Mx @ xdd_eq + Cx @ xd_eq + Gx - dT * sat - D @ s - eps * sat + F
    return tm.J.T @ T


@pytest.mark.parametrize("name", ["two_link", "ur5"])
def test_law_equals_theorem_1_on_square_arms(name, request, rng):
    robot = request.getfixturevalue(name)
    body = robot.body_names[-1]
    unc = Uncertainty(robot, bodies={body: {"mass": ri.arm.bounds.Rel(0.5)}})
    nominal = unc.nominal_robot()
    m = robot.m
    q = robot.random_configuration(rng)
    x0 = robot.terms(q, np.zeros(robot.n)).x
    imp = DesiredImpedance(
        np.diag(rng.uniform(1, 3, m)),
        20 * np.eye(m),
        100 * np.eye(m),
        np.eye(m),
        MinimumJerk(x0, x0 + 0.05, 1.0),
        MinimumJerk(np.zeros(m), np.ones(m), 1.0),
    )
    g = compensator_gains(imp, -5 * np.eye(m), F1=2 * np.eye(m), F2=np.eye(m) + 0.1)
    D = 300 * np.eye(m)
    delta = np.full(m, 0.02)
    config = ri.VSMRCConfig(g, D=D, eps=2.0, boundary_layer=delta, torque_limit=None, check_loop_rate=False)
    ctl = VSMRCController(nominal, imp, config, unc)  # the law is tested, not its loop rate
    for _ in range(10):
        q = robot.random_configuration(rng)
        v = rng.normal(size=robot.n)
        F = rng.normal(size=m)
        t = rng.uniform(0, 1.2)
        ctl.reset(0.0, q, v, F)
        z = rng.normal(scale=0.05, size=m)
        ctl.z = z.copy()
        tau = ctl.compute(t, q, v, F)
        expected = _theorem1_torque(nominal, unc, imp, g, D, 2.0, delta, t, q, v, F, z)
        np.testing.assert_allclose(tau, expected, rtol=1e-9, atol=1e-8 * (1 + np.abs(expected).max()))


def test_redundant_reference_acceleration_is_derivative(panda, rng):
    """q̈_r is the exact time derivative of q̇_r along a trajectory (Panda, 3-D task)."""
    from scipy.integrate import solve_ivp

    robot = panda.with_task(task="position")
    q_c = np.array([0.0, -0.4, 0.0, -2.0, 0.0, 1.8, 0.8])
    x0 = robot.terms(q_c, np.zeros(7)).x
    imp = DesiredImpedance(
        2 * np.eye(3), 20 * np.eye(3), 100 * np.eye(3), np.eye(3), MinimumJerk(x0, x0 + [0.05, -0.03, 0.02], 1.0)
    )
    g = compensator_gains(imp, -5 * np.eye(3), F1=np.eye(3))
    ctl = VSMRCController(
        robot, imp, ri.VSMRCConfig(g, D=100.0, eps=1.0, boundary_layer=0.05, posture_gain=2.0, posture=q_c + 0.1)
    )
    ctl.reset(0.0, q_c, np.zeros(7))
    w = rng.normal(size=7)

    def path(t):
        return q_c + 0.2 * np.sin(w * t), 0.2 * w * np.cos(w * t)

    def zdot(t, z):
        q, v = path(t)
        tm = robot.terms(q, v)
        x_d, xd_d, _, F_d = imp.reference(t)
        e, edot = tm.x - x_d, tm.xdot - xd_d
        return g.A @ z + g.Kpz @ e + g.Kvz @ edot + g.Kfz @ (0 - F_d)

    sol = solve_ivp(zdot, (0, 0.8), np.zeros(3), rtol=1e-12, atol=1e-14, dense_output=True)

    def reference(t):  # the controller as a function of (t, q, v, z): a fresh start at t each time
        q, v = path(t)
        ctl.reset(t, q, v)
        ctl.z = sol.sol(t)
        _, d = ctl.compute(t, q, v, np.zeros(3), diagnostics=True)
        return d.qd_r, d.qdd_r

    h = 1e-5
    for t in (0.2, 0.45, 0.7):
        fd = (reference(t + h)[0] - reference(t - h)[0]) / (2 * h)
        qdd = reference(t)[1]
        np.testing.assert_allclose(qdd, fd, atol=1e-5 * (1 + np.abs(fd).max()))
        assert np.abs(qdd).max() > 1e-2
    # J σ = s
    q, v = path(0.3)
    ctl.reset(0.3, q, v)
    ctl.z = sol.sol(0.3)
    _, d = ctl.compute(0.3, q, v, np.zeros(3), diagnostics=True)
    np.testing.assert_allclose(robot.terms(q, v).J @ d.sigma, d.s, atol=1e-10)


def test_redundant_arm_tracks(panda):
    """A redundant arm (Panda, position task) under VSMRC with perturbed payload: tracks."""
    robot = panda.with_task(task="position")
    q0 = np.array([0.0, -0.4, 0.0, -2.0, 0.0, 1.8, 0.8])
    unc = Uncertainty(robot, payloads=[ri.arm.bounds.PayloadUncertainty("panda_hand_tcp", mass=(0.0, 2.0))])
    nominal = unc.nominal_robot()
    plant = ri.perturbed(robot, payload=ri.Payload("panda_hand_tcp", 2.0))
    x0 = robot.terms(q0, np.zeros(7)).x
    imp = DesiredImpedance(
        np.eye(3), 30 * np.eye(3), 225 * np.eye(3), np.eye(3), MinimumJerk(x0, x0 + [0.0, 0.1, -0.05], 1.0)
    )
    results = {}
    for bound in ("lumped", "composed"):
        ctl = VSMRCController(
            nominal,
            imp,
            ri.VSMRCConfig(compensator_gains(imp, -10 * np.eye(3)), D=200.0, eps=1.0, boundary_layer=0.02, bound=bound),
            unc,
        )
        run = simulate(plant, ctl, ri.RunOptions(duration=1.5, q0=q0, progress=False), environment=FreeSpace())
        results[bound] = np.abs(run.e).max()
    base = simulate(
        plant,
        NominalImpedanceController(nominal, imp),
        ri.RunOptions(duration=1.5, q0=q0, progress=False),
        environment=FreeSpace(),
    )
    assert results["lumped"] < 2e-3 and results["composed"] < 2e-3
    assert np.abs(base.e).max() > 3 * results["lumped"]


def test_bad_configuration(two_link):
    x0 = two_link.terms(paper_q0(), np.zeros(2)).x
    imp = _free_impedance(x0, np.zeros(2))
    g = compensator_gains(imp, -10 * np.eye(2))
    err = ri.ConfigurationError
    with pytest.raises(err, match="Mm"):
        DesiredImpedance(-np.eye(2), np.eye(2), np.eye(2), np.eye(2), Constant(x0))
    with pytest.raises(err, match="semi-negative"):
        compensator_gains(imp, np.eye(2))
    with pytest.raises(err, match="F2"):
        compensator_gains(imp, -np.eye(2), F2=np.zeros((2, 2)))
    with pytest.raises(err, match="D must"):
        VSMRCController(two_link, imp, ri.VSMRCConfig(g, D=-1.0, eps=1.0))
    with pytest.raises(err, match="eps"):
        VSMRCController(two_link, imp, ri.VSMRCConfig(g, D=1.0, eps=-1.0))
    with pytest.raises(err, match="boundary_layer"):
        VSMRCController(two_link, imp, ri.VSMRCConfig(g, D=1.0, eps=1.0, boundary_layer=[-0.1, 0.1]))
    with pytest.raises(err, match="bound"):
        VSMRCController(two_link, imp, ri.VSMRCConfig(g, D=1.0, eps=1.0, bound="tight"))
    with pytest.raises(ri.ShapeError):
        VSMRCController(two_link, imp, ri.VSMRCConfig(g, D=np.eye(3), eps=1.0))
    three = DesiredImpedance(np.eye(3), np.eye(3), np.eye(3), np.eye(3), Constant(np.zeros(3)))
    with pytest.raises(err, match="dimension"):
        VSMRCController(two_link, three, ri.VSMRCConfig(compensator_gains(three, -np.eye(3)), D=1.0, eps=1.0))


def test_bad_measurements_and_singularity(two_link):
    x0 = two_link.terms(paper_q0(), np.zeros(2)).x
    imp = _free_impedance(x0, np.zeros(2))
    ctl = VSMRCController(two_link, imp, ri.VSMRCConfig(compensator_gains(imp, -10 * np.eye(2)), D=10.0, eps=1.0))
    with pytest.raises(ri.NonFiniteError):
        ctl.compute(0.0, paper_q0(), [np.nan, 0.0], [0.0, 0.0])
    with pytest.raises(ri.NonFiniteError):
        ctl.compute(0.0, paper_q0(), [0.0, 0.0], [np.inf, 0.0])
    with pytest.raises(ri.ShapeError):
        ctl.compute(0.0, paper_q0(), [0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(ri.NonFiniteError):
        ctl.compute(float("nan"), paper_q0(), [0.0, 0.0], [0.0, 0.0])
    with pytest.raises(ri.SingularJacobianError, match="singular"):
        ctl.compute(0.0, [0.3, 0.0], [0.0, 0.0], [0.0, 0.0])  # arm stretched out
