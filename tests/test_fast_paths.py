"""The controller's hot-path pieces against their plain definitions: model terms and bounds
from regressors or stepped models against crba / Coriolis / gravity and vertex enumeration,
reference tables against trajectory evaluation, the LAPACK task inverse against the
pseudo-inverse, the cached orientation error, the fast input check, and the convergence of
the simulation step."""

from dataclasses import replace

import numpy as np
import pinocchio as pin
import pytest

import robust_impedance as ri
from robust_impedance.arm.bounds import PayloadUncertainty, Rel, Uncertainty, paper_uncertainty
from robust_impedance.controllers import task_inverse
from robust_impedance.controllers.references import Constant, MinimumJerk, ReferenceTable, Stack
from robust_impedance.loop.simulation import simulate
from robust_impedance.studies.scenarios import build


def _masses_box(robot, nominal=None):
    """A few uncertain masses and a payload: few coordinates, so both evaluation methods apply."""
    bodies = {b: {"mass": Rel(0.25)} for b in robot.body_names[-3:]}
    return Uncertainty(
        robot, bodies=bodies, payloads=[PayloadUncertainty(robot.frame, mass=(0.0, 2.0))], nominal=nominal
    )


def _both_methods(unc, robot):
    fast = unc.regressor_model(robot.dynamic_parameters())
    plain = unc.regressor_model(robot.dynamic_parameters())
    plain._models = None  # force the 3n + 1 regressor evaluation
    return fast, plain


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda"])
@pytest.mark.parametrize("centred", [True, False])
def test_model_terms_and_bounds_both_methods(name, centred, request, rng):
    robot = request.getfixturevalue(name)
    if name == "two_link":
        unc = (
            paper_uncertainty(robot, "physical")
            if centred
            else Uncertainty(
                robot,
                bodies={"link2": {"mass": (0.0, 10.0), "inertia": {"zz": (0.0, 2.0)}}},
                nominal={"link2.mass": 7.5, "link2.Izz": 0.4},
            )
        )
    else:
        body = robot.body_names[-1]
        nominal = None if centred else {f"{body}.mass": 1.1 * ri.inertials(robot)[body].mass}
        unc = _masses_box(robot, nominal)
    nominal_robot = unc.nominal_robot()
    fast, plain = _both_methods(unc, nominal_robot)
    assert fast.method == "models" and plain.method == "regressors"
    assert fast.centred == centred
    model, data = nominal_robot.model, nominal_robot.model.createData()
    vertices = unc.vertices()
    for _ in range(5):
        q, v = robot.random_configuration(rng), rng.normal(size=robot.n)
        M, C, G = (
            pin.crba(model, data, q).copy(),
            pin.computeCoriolisMatrix(model, data, q, v).copy(),
            pin.computeGeneralizedGravity(model, data, q).copy(),
        )
        a, b = fast.composed(q, v), plain.composed(q, v)
        # the stepped models share one pin.Data: each model's terms as its own Data gives them
        k, n = fast.model_count, robot.n
        stacks = np.zeros((k, n, n)), np.zeros((k, n, n)), np.zeros((k, n))
        Ms, Cs, Gs = fast.stepped_terms(q, v, *stacks)  # the older in-place form fills the stacks too
        for stack, arrays in zip(stacks, (Ms, Cs, Gs), strict=True):
            np.testing.assert_array_equal(stack, np.array(arrays))
        for (mk, _), Mk, Ck, Gk in zip(fast._models, Ms, Cs, Gs, strict=True):
            own = mk.createData()
            np.testing.assert_array_equal(Mk, pin.crba(mk, own, q))
            np.testing.assert_array_equal(Ck, pin.computeCoriolisMatrix(mk, own, q, v))
            np.testing.assert_array_equal(Gk, pin.computeGeneralizedGravity(mk, own, q))
        for got in (a, b):
            np.testing.assert_allclose(got.M, M, atol=1e-10)
            np.testing.assert_allclose(got.C, C, atol=1e-10)
            np.testing.assert_allclose(got.G, G, atol=1e-9)
        for x, y in zip(a[3:], b[3:]):
            np.testing.assert_allclose(x, y, rtol=1e-9, atol=1e-10)
        # the bounds are the maxima over the box's vertices (exact for these linear boxes)
        dM = np.max([np.abs(unc.robot_at(th).terms(q, v).M - M) for th in vertices], axis=0)
        np.testing.assert_allclose(a.dM, dM, rtol=1e-8, atol=1e-10)


@pytest.mark.parametrize("name", ["two_link", "panda"])
def test_lumped_gives_model_torque_and_error_map(name, request, rng):
    robot = request.getfixturevalue(name)
    unc = paper_uncertainty(robot, "physical") if name == "two_link" else _masses_box(robot)
    nominal = unc.nominal_robot()
    rm = unc.regressor_model(nominal.dynamic_parameters())
    for _ in range(5):
        q, v = robot.random_configuration(rng), rng.normal(size=robot.n)
        a, b = rng.normal(size=robot.n), rng.normal(size=robot.n)
        t = nominal.terms(q, v)
        tau, W = rm.lumped(q, v, a, b)
        np.testing.assert_allclose(tau, t.M @ a + t.C @ b + t.G, atol=1e-9)
        np.testing.assert_allclose(tau, nominal.model_torque(q, v, a, b), atol=1e-9)
        theta = unc.sample(rng, 1)[0]
        tt = unc.robot_at(theta).terms(q, v)
        np.testing.assert_allclose(
            W @ (theta - unc.center), (tt.M - t.M) @ a + (tt.C - t.C) @ b + tt.G - t.G, atol=1e-9
        )


def test_reference_table_matches_evaluate():
    force = MinimumJerk([0.0], [40.0], 0.5)
    motion = Stack([(MinimumJerk([0.0], [0.4], 1.5, t0=0.2), [1]), (Constant([1.0]), [0])], 2)
    imp = ri.DesiredImpedance(
        np.eye(2), np.eye(2), np.eye(2), np.eye(2), motion, Stack([(force, [0]), (Constant([0.0]), [1])], 2)
    )
    table = imp.references
    assert table.affine
    for t in np.linspace(-0.5, 2.5, 61):
        x, xd, xdd = motion.evaluate(t)
        got = imp.reference(t)
        for g, want in zip(got, (x, xd, xdd, imp.force.evaluate(t)[0])):
            np.testing.assert_allclose(g, want, atol=1e-14)

    # a trajectory without an affine form is evaluated directly
    class Sine:
        dim = 2

        def evaluate(self, t):
            return np.array([np.sin(t), 0.0]), np.array([np.cos(t), 0.0]), np.array([-np.sin(t), 0.0])

    plain = ReferenceTable(Sine(), Constant([1.0, 2.0]))
    assert not plain.affine
    np.testing.assert_allclose(plain(0.3)[2], [-np.sin(0.3), 0.0])
    np.testing.assert_allclose(plain(0.3)[3], [1.0, 2.0])
    # constants come back as fresh arrays
    const = ReferenceTable(Constant([1.0, 2.0]), Constant([0.0, 0.0]))
    const(0.0)[0][0] = 99.0
    assert const(1.0)[0][0] == 1.0
    # the peak of some rows over a grid (the envelope's force scale) is the blocks' largest |entry|
    grid = np.linspace(-0.5, 2.5, 201)
    for tab in (table, plain, const):
        for rows in ([6, 7], [7], [0, 3, 5], []):
            want = max((np.abs(tab.block(float(t))[rows]).max() for t in grid), default=0.0) if rows else 0.0
            assert tab.peak(grid, rows) == want, rows
    assert table.peak([], [6]) == 0.0 and table.peak(grid, [6]) == 40.0  # F_d's ramp to 40 N


@pytest.mark.parametrize("shape", [(2, 2), (6, 6), (6, 7), (3, 7)])
def test_task_inverse_matches_pseudo_inverse(shape, rng):
    for _ in range(10):
        J = rng.normal(size=shape)
        inv = task_inverse(J, 1e-6)
        np.testing.assert_allclose(inv.Jp, np.linalg.pinv(J), atol=1e-9)
        smin = np.linalg.svd(J, compute_uv=False)[-1]
        assert inv.sigma_bound <= smin * (1 + 1e-12) and smin <= np.sqrt(shape[0]) * inv.sigma_bound * (1 + 1e-12)
        if shape[0] < shape[1]:
            np.testing.assert_allclose(inv.N, np.eye(shape[1]) - np.linalg.pinv(J) @ J, atol=1e-9)
            np.testing.assert_allclose(J @ inv.N, 0.0, atol=1e-9)


def test_task_inverse_singularity_test_is_exact():
    # σ = (1, 0.01): the cheap bound 1/‖J⁻¹‖_F is just under 0.01, the exact test still passes
    J = np.diag([1.0, 0.01])
    inv = task_inverse(J, 0.01)
    assert inv.sigma_bound < 0.01
    with pytest.raises(ri.SingularJacobianError, match="smallest singular value 0.01"):
        task_inverse(J, 0.0101)
    with pytest.raises(ri.SingularJacobianError):
        task_inverse(np.array([[1.0, 2.0], [2.0, 4.0]]), 1e-6)
    with pytest.raises(ri.SingularJacobianError):
        task_inverse(np.array([[1.0, 0, 0], [2.0, 0, 0]]), 1e-6)


def test_cached_orientation_error(panda, rng):
    task = panda.task
    for _ in range(10):
        q = panda.random_configuration(rng)
        t = panda.terms(q, np.zeros(panda.n))
        x_d = rng.normal(scale=0.5, size=6)
        want = t.x - x_d
        want[3:] = pin.log3(t.rotation @ pin.exp3(x_d[3:]).T)
        np.testing.assert_allclose(task.error_at(t.position, t.rotation, x_d), want, atol=1e-12)
        np.testing.assert_allclose(task.error_at(t.position, t.rotation, x_d), want, atol=1e-12)  # cached R_d


def test_input_check_fast_path(two_link):
    q = np.array([0.1, 0.2])
    assert ri.arm.robot.as_vector(q, 2, "q") is q
    np.testing.assert_array_equal(two_link.check_state([1e200, 0.0])[0], [1e200, 0.0])  # finite, its square is not
    for bad in ([np.nan, 0.0], [0.0, np.inf], np.array([1.0, np.nan])):
        with pytest.raises(ri.NonFiniteError):
            two_link.check_state(bad)


def test_simulation_step_is_converged():
    """Halving the integration step of the paper elastic scenario changes its metrics by
    under 1% (here: under 1e-5 of each metric's scale)."""
    runs = []
    for substeps in (1, 2):
        b = build("paper_elastic")
        options = b.run_options(duration=1.5, progress=False)
        integration = replace(b.integration, substeps=substeps)
        runs.append(
            simulate(b.plant, b.controller, options, environment=b.environment, integration=integration).metrics()
        )
    for key in ("e_peak", "e_rms", "force_error_settled", "tau_peak", "s_peak"):
        a, b = np.asarray(runs[0][key]), np.asarray(runs[1][key])
        assert np.abs(a - b).max() <= 1e-5 * max(np.abs(a).max(), np.abs(b).max()), key


def test_per_tick_reaching_report(two_link):
    """The per-tick t_max and envelope are eqs 19-20 of the controller's ReachingBound, and the
    Run records the envelope."""
    b = build("paper_elastic")
    b.controller.z0 = "zero"
    options = b.run_options(duration=0.05, v0=[0.2, -0.1], progress=False)
    run = simulate(b.plant, b.controller, options, environment=b.environment, integration=b.integration)
    rb = b.controller.reaching
    assert rb.t_max > 0
    np.testing.assert_allclose(run.envelope, rb.envelope(run.t - run.t[0]), rtol=1e-12, atol=1e-15)
    assert run.envelope[0] > run.envelope[-1] >= 0.0


def test_armature_is_part_of_the_model_terms(two_link, rng):
    """Rotor inertia (model.armature) enters M̂ the way Pinocchio's crba has it, in both bound
    methods and in the lumped model torque."""
    unc = paper_uncertainty(two_link, "physical")
    nominal = unc.nominal_robot()
    nominal.model.armature = np.array([0.3, 0.2])
    nominal.data = nominal.model.createData()
    fast = unc.regressor_model(nominal.dynamic_parameters(), nominal.model.armature)
    plain = unc.regressor_model(nominal.dynamic_parameters(), nominal.model.armature)
    plain._models = None
    without = unc.regressor_model(nominal.dynamic_parameters(), np.zeros(2))
    for _ in range(3):
        q, v, a, b = (rng.normal(size=2) for _ in range(4))
        t = nominal.terms(q, v)
        for rm in (fast, plain):
            np.testing.assert_allclose(rm.composed(q, v).M, t.M, atol=1e-12)
            np.testing.assert_allclose(rm.lumped(q, v, a, b)[0], t.M @ a + t.C @ b + t.G, atol=1e-10)
        np.testing.assert_allclose(t.M - without.composed(q, v).M, np.diag([0.3, 0.2]), atol=1e-12)
