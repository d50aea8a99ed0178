"""The compiled tick (controllers/kernel.py) against the plain numpy tick it replaced
(``tests/oracles.tick``), tick by tick, on every controller option: square and
redundant arms, lumped and composed bounds (both composed methods), a nominal point off the
box's centre, a disturbance bound, no uncertainty, sign and mixed switching, the in-layer
probe, the null space's sign, full and partial orientation tasks, contact tasks (their
landing), late ticks (the zero-order hold over another interval), actuator limits (anti-windup)
and a singular Jacobian; and whole runs of the paper scenarios and panda_wall.

The two paths sum in different orders (loops against BLAS), so they agree to rounding: the
torque to 1e-12 of its scale per tick, the state and every diagnostic likewise.
"""

import functools

import numpy as np
import pinocchio as pin
import pytest

import oracles
import robust_impedance as ri
from robust_impedance.arm.bounds import PayloadUncertainty, Uncertainty
from robust_impedance.bench import _ur5_controller
from robust_impedance.controllers import kernel
from robust_impedance.controllers.impedance import DesiredImpedance, compensator_gains
from robust_impedance.controllers.references import Constant, MinimumJerk
from robust_impedance.controllers.vsmrc import VSMRCController
from robust_impedance.errors import SingularJacobianError, TaskSpaceError
from robust_impedance.loop.simulation import simulate
from robust_impedance.studies.scenarios import build

pytestmark = pytest.mark.filterwarnings("ignore::robust_impedance.analysis.loop_rate.SampledDataWarning")

RTOL = 1e-12


def _close(a, b, what):
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    scale = max(1.0, float(np.max(np.abs(b), initial=0.0)))
    np.testing.assert_allclose(a, b, rtol=RTOL, atol=RTOL * scale, err_msg=what)


def _variant(ctl: VSMRCController, **changes) -> VSMRCController:
    """The controller rebuilt with some of its configuration changed (no start check)."""
    uncertainty = changes.pop("uncertainty", ctl.uncertainty)
    robot = changes.pop("robot", ctl.robot)
    impedance = changes.pop("impedance", ctl.impedance)
    config = ctl.config.replace(check_loop_rate=False, **changes)
    return VSMRCController(robot, impedance, config, uncertainty)


def _pair(ctl: VSMRCController):
    fast, ref = ctl.fork(), ctl.fork()
    ref.tick = functools.partial(oracles.tick, ref)  # compute() calls the plain numpy tick
    return fast, ref


def _drive(ctl, q0, rng, ticks=80, spread=0.03, force=5.0):
    """Both paths from the same readings: random states about q0, a late tick every seventh,
    a repeated tick every eleventh; each tick's torque, diagnostics and state compared.
    """
    fast, ref = _pair(ctl)
    n, m = ctl.n, ctl.m
    t = 0.0
    for k in range(ticks):
        q = q0 + rng.uniform(-spread, spread, n)
        v = rng.normal(0.0, 0.2, n)
        F = rng.normal(0.0, force, m)
        t += ctl.period * (1.7 if k % 7 == 3 else 1.0)
        for _ in range(2 if k % 11 == 5 else 1):
            tau_a, da = fast.compute(t, q, v, F, diagnostics=True)
            tau_b, db = ref.compute(t, q, v, F, diagnostics=True)
            _close(tau_a, tau_b, f"torque at tick {k}")
            for name, x, y in zip(da._fields, da, db):
                _close(x, y, f"diagnostics.{name} at tick {k}")
        sa, sb = fast.state, ref.state
        for name in ("z", "z_prev", "u_prev"):
            _close(getattr(sa, name), getattr(sb, name), f"state.{name} at tick {k}")
        _close([sa.edot_axis, *sa.s_last], [sb.edot_axis, *sb.s_last], f"the landing record at tick {k}")
        assert (sa.task is None) == (sb.task is None)
        if sa.task is not None:
            assert sa.task.phase == sb.task.phase
    return fast, ref


SCENARIOS = ["paper_elastic", "paper_rigid", "paper_rigid_onesided", "paper_touch", "panda_wall", "panda_touch"]


@pytest.mark.parametrize("name", SCENARIOS + ["panda_wall_franka"])
def test_the_scenarios_controllers(name, rng):
    b = build(name)
    _drive(b.controller, b.q0, rng)


@pytest.mark.parametrize("name", ["paper_elastic", "panda_wall"])
@pytest.mark.parametrize("bound", ["lumped", "composed"])
def test_both_bounds_on_square_and_redundant_arms(name, bound, rng):
    b = build(name)
    _drive(_variant(b.controller, bound=bound), b.q0, rng)


@pytest.mark.parametrize("name", ["paper_elastic", "panda_wall"])
def test_the_composed_bound_by_regressors(name, rng):
    b = build(name)
    ctl = _variant(b.controller, bound="composed")
    ctl._model._models = None  # the 3n + 1 regressor evaluation instead of the stepped models
    ctl.attach(ctl.create_data())
    assert ctl._model.method == "regressors"
    _drive(ctl, b.q0, rng)


@pytest.mark.parametrize("bound", ["lumped", "composed"])
def test_off_centre_nominal_and_a_disturbance_bound(two_link, bound, rng):
    b = build("paper_elastic")
    for disturbance in ([3.0, 1.5], lambda t: np.array([1.0 + t, 0.5])):
        unc = Uncertainty(
            two_link,
            bodies={"link2": {"mass": (0.0, 10.0), "inertia": {"zz": (0.0, 2.0)}}},
            nominal={"link2.mass": 7.5, "link2.Izz": 0.4},
            disturbance=disturbance,
        )
        ctl = _variant(b.controller, robot=unc.nominal_robot(), uncertainty=unc, bound=bound)
        assert not ctl._model.centred and unc.has_disturbance
        _drive(ctl, b.q0, rng, ticks=40)


def test_no_uncertainty(rng):
    for name in ("paper_elastic", "panda_wall"):
        b = build(name)
        _drive(_variant(b.controller, uncertainty=None), b.q0, rng, ticks=40)


@pytest.mark.parametrize("layer", ["sign", "mixed"])
def test_sign_and_mixed_switching_and_the_null_space_sign(layer, rng):
    for name in ("paper_elastic", "panda_wall"):
        b = build(name)
        ctl = b.controller
        delta = np.zeros(ctl.m) if layer == "sign" else np.where(np.arange(ctl.m) % 2 == 0, 0.0, 0.05)
        # z0 = 0: off the surface at the start (on it, s = 0 up to rounding, where sgn jumps)
        variant = _variant(ctl, boundary_layer=delta, null_boundary_layer=0.0, posture_gain=0.0, z0="zero")
        _drive(variant, b.q0, rng, ticks=40)


def test_the_in_layer_probe(rng):
    for name in ("paper_elastic", "panda_wall"):
        b = build(name)
        for ctl in (b.controller, _variant(b.controller, boundary_layer=np.r_[0.0, np.full(b.controller.m - 1, 0.05)])):
            fast, ref = _pair(ctl)
            with fast.in_layer(), ref.in_layer():
                q, v, F = b.q0, rng.normal(0, 0.5, ctl.n), rng.normal(0, 5, ctl.m)
                for k in range(10):
                    t = 1e-3 * (k + 1)
                    _close(fast.compute(t, q, v, F), ref.compute(t, q, v, F), f"in-layer torque at tick {k}")


def test_full_and_partial_orientation_tasks(rng):
    ctl, q0 = _ur5_controller("lumped")  # a 6-D pose, square
    _drive(ctl, q0, rng, ticks=40)
    robot = ri.load_robot("ur5", task=["x", "y", "z", "rz"])  # a partial orientation, redundant
    unc = Uncertainty(robot, payloads=[PayloadUncertainty(robot.frame, mass=(0.0, 2.0))])
    x0 = robot.terms(q0, np.zeros(6)).x
    imp = DesiredImpedance(np.eye(4), 40.0 * np.eye(4), 300.0 * np.eye(4), np.eye(4), Constant(x0))
    for bound in ("lumped", "composed"):
        part = VSMRCController(
            unc.nominal_robot(),
            imp,
            ri.VSMRCConfig(
                compensator_gains(imp, -10.0 * np.eye(4)),
                D=100.0 * np.eye(4),
                eps=0.1,
                boundary_layer=0.05,
                bound=bound,
                check_loop_rate=False,
            ),
            unc,
        )
        _drive(part, q0, rng, ticks=40)


def test_a_moving_desired_orientation_recomputes_its_rotation(rng):
    """The compiled tick keeps R_dᵀ for the last r_d: a pose reference that turns (a new r_d
    each tick) must be followed as the plain tick follows it."""
    base, q0 = _ur5_controller("lumped")
    x0 = base.robot.terms(q0, np.zeros(6)).x
    turn = MinimumJerk(x0, x0 + np.r_[0, 0, 0, 0.3, -0.2, 0.4], duration=0.02)
    imp = DesiredImpedance(base.impedance.Mm, base.impedance.Bm, base.impedance.Km, base.impedance.Kf, turn)
    ctl = _variant(base, impedance=imp, gains=compensator_gains(imp, -10.0 * np.eye(6)))
    fast, ref = _pair(ctl)
    for k in range(30):
        t = 1e-3 * (k + 1)
        _close(fast.compute(t, q0, np.zeros(6)), ref.compute(t, q0, np.zeros(6)), f"torque at tick {k}")


def test_limits_and_anti_windup(rng):
    b = build("paper_rigid")  # an integrating compensator: anti-windup holds it when limited
    ctl = _variant(b.controller, torque_limit=np.array([20.0, 5.0]), torque_rate_limit=np.array([500.0, 500.0]))
    _drive(ctl, b.q0, rng, ticks=60, force=30.0)


def test_a_singular_jacobian_is_refused_by_both(two_link):
    b = build("paper_elastic")
    fast, ref = _pair(b.controller)
    q = np.array([0.3, 0.0])  # the elbow straight: J singular
    for ctl in (fast, ref):
        ctl.reset(0.0, b.q0, np.zeros(2))
        with pytest.raises(SingularJacobianError, match="singular"):
            ctl.compute(1e-3, q, np.zeros(2))


def test_a_partial_orientation_near_its_half_turn_is_refused():
    """The compiled error reads log3(R R_cᵀ) as the plain one does, and refuses the chart's
    cut the same way: the origin R_c set a half-turn (less 0.01 rad) about z from the frame."""
    q0 = np.array([0.3, -1.2, 1.6, -1.9, -1.57, 0.4])
    probe = ri.load_robot("ur5")
    R0 = probe.frame_jacobians(q0, np.zeros(6))[2].rotation
    origin = R0 @ pin.exp3(np.array([0.0, 0.0, np.pi - 0.01]))
    robot = ri.load_robot("ur5", task=ri.TaskSpace(["x", "y", "z", "rz"], origin=origin))
    x0 = np.r_[probe.frame_jacobians(q0, np.zeros(6))[2].translation, 0.0]
    imp = DesiredImpedance(np.eye(4), 40.0 * np.eye(4), 300.0 * np.eye(4), np.eye(4), Constant(x0))
    for reference in (False, True):
        ctl = VSMRCController(
            robot,
            imp,
            ri.VSMRCConfig(
                compensator_gains(imp, -10.0 * np.eye(4)), D=100.0 * np.eye(4), eps=0.1, check_loop_rate=False
            ),
        )
        if reference:
            ctl.tick = functools.partial(oracles.tick, ctl)
        ctl.state.started, ctl.state.task = True, None  # past the start (whose own error read refuses too)
        ctl.state.reaching = None
        with pytest.raises(TaskSpaceError, match="half-turn"):
            ctl.tick(1e-3, q0, np.zeros(6), np.zeros(4), False)


def test_log3_and_exp3_match_pinocchio(rng):
    """The compiled rotation maps against Pinocchio's on random rotations, small ones, and
    ones near a half-turn (where the axis comes from the symmetric part)."""
    out, R = np.zeros(3), np.zeros((3, 3))
    for angle in [1e-9, 1e-6, 1e-4, 3e-4, 0.1, 1.0, 2.5, 3.1, np.pi - 1e-2, np.pi - 1e-4, np.pi - 1e-7]:
        for _ in range(20):
            axis = rng.normal(size=3)
            r = angle * axis / np.linalg.norm(axis)
            kernel.exp3(r, R)
            np.testing.assert_allclose(R, pin.exp3(r), rtol=0, atol=1e-15)
            kernel.log3(pin.exp3(r), out)
            np.testing.assert_allclose(out, pin.log3(pin.exp3(r)), rtol=0, atol=1e-12 if angle < 3 else 1e-9)


@pytest.mark.parametrize("name", ["paper_elastic", "paper_rigid", "panda_wall"])
def test_whole_runs_agree(name):
    """A run of the scenario with the compiled tick against one with the plain numpy tick:
    the recorded torque, force and joint path to 1e-11 of their scales over 0.5 s (500 ticks of
    the closed loop, which carries the ticks' rounding forward; about 1e-13 measured)."""
    runs = []
    for reference in (False, True):
        b = build(name)
        if reference:
            b.controller.tick = functools.partial(oracles.tick, b.controller)
        options = b.run_options(duration=0.5, progress=False)
        runs.append(simulate(b.plant, b.controller, options, environment=b.environment, integration=b.integration))
    a, r = runs
    for series in ("tau", "F", "q"):
        x, y = getattr(a, series), getattr(r, series)
        scale = max(1.0, float(np.max(np.abs(y))))
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-11 * scale, err_msg=series)


def test_the_compiled_limits_are_limited_torque(rng):
    """kernel.limit_torque against limits.limited_torque (the reference): the same torque
    bit for bit, and 'changed' exactly when the reference returns a new array."""
    from robust_impedance.controllers.limits import limited_torque

    none = np.zeros(0)
    for _ in range(500):
        n = 7
        tau = rng.normal(0, 50, n)
        limit = np.abs(rng.normal(0, 40, n))
        limit[rng.random(n) < 0.2] = np.inf  # joints without an effort limit
        rate, previous = np.abs(rng.normal(0, 1000, n)), tau + rng.normal(0, 2, n)
        for L, R, P, dt in [(limit, None, None, 1e-3), (None, rate, previous, 1e-3), (limit, rate, previous, 2e-3),
                            (limit, rate, previous, np.nan), (limit, rate, None, 1e-3)]:  # fmt: skip
            want = limited_torque(tau, L, R, P, dt)
            out = np.empty(n)
            changed = kernel.limit_torque(
                tau, none if L is None else L, none if R is None else R, none if P is None else P, dt, out
            )
            assert changed == (want is not tau)
            np.testing.assert_array_equal(out if changed else tau, want)


def test_the_compiled_elastic_wall_is_its_python_law(rng):
    """ElasticWall.force (compiled) against its oracle (oracles.elastic_force, Python floats), free and frozen
    (held in contact: the spring may pull; held free: no force), with friction and damping;
    and the inner integration stage (kernel.elastic_stage) against τ - Jᵀ F."""
    from robust_impedance.loop import kernel as loop_kernel
    from robust_impedance.loop.environments import _NO_FORCE as NONE

    wall = ri.ElasticWall(point=[0.3, 0.1, 0.5], normal=[0.2, -0.1, -1.0], stiffness=1e5, friction=0.3, damping=20.0)
    for _ in range(300):
        p = wall.point + rng.normal(0, 2e-3, 3)
        vel = rng.normal(0, 0.05, 3)
        for frozen in (None, True, False):
            wall._frozen = frozen
            want, got = oracles.elastic_force(wall, p, vel), wall.force(p, vel)
            assert (got is want) if want is NONE else np.allclose(got, want, rtol=1e-14, atol=1e-12)
            J6, v, tau = rng.normal(size=(6, 7)), rng.normal(size=7), rng.normal(size=7)
            applied, F = np.empty(7), np.empty(3)
            code = -1 if frozen is None else int(frozen)
            args = (wall.normal, wall._offset, wall.k_e, wall.b_e, wall.mu, wall.v_s, code)
            pushed = loop_kernel.elastic_stage(J6, p, v, tau, *args, applied, F)
            F_ref = oracles.elastic_force(wall, p, J6[:3] @ v)
            assert pushed == (F_ref is not NONE)
            np.testing.assert_allclose(
                applied, tau - J6[:3].T @ (F_ref if pushed else np.zeros(3)), rtol=1e-13, atol=1e-9
            )
    wall._frozen = None


def test_the_compiled_rigid_wall_is_its_numpy_law(rng):
    """RigidWall._constrained (Pinocchio's calls, then kernel.rigid_constraint) against
    its oracle (oracles.rigid_constrained, numpy) on the paper's arm and the Panda: q̈, λ, the force direction
    and the friction sign, bilateral (the sign turned when λ changes sign) and one-sided, with
    and without friction, to 1e-12 of their scales (numpy's BLAS sums in another order)."""
    from robust_impedance.loop.environments import PlantState

    turned = 0
    for name in ("paper_rigid", "panda_wall"):
        b = build(name)
        robot = b.plant
        for mu, bilateral in ((0.3, True), (0.3, False), (0.0, True)):
            wall = ri.RigidWall(point=[0.3, 0.1, 0.5], normal=[0.2, -0.1, -1.0], friction=mu, bilateral=bilateral)
            ps = PlantState(robot.model, robot.model.createData(), robot.frame_id)
            for _ in range(150):
                q, v = b.q0 + rng.normal(0.0, 0.1, robot.n), rng.normal(0.0, 1.0, robot.n)
                tau = rng.normal(0.0, 20.0, robot.n)
                for sign in (1.0, -1.0):
                    a, lam, direction, s = wall._constrained(ps, q, v, tau, sign)
                    a_ref, lam_ref, direction_ref, s_ref = oracles.rigid_constrained(wall, ps, q, v, tau, sign)
                    assert s == s_ref
                    turned += s != sign
                    _close(a, a_ref, "q̈")
                    _close(lam, lam_ref, "λ")
                    _close(direction, direction_ref, "the force direction")
    assert turned > 10  # the bilateral sign's turn is exercised


@pytest.mark.parametrize("name", ["paper_rigid", "paper_rigid_onesided"])
def test_whole_rigid_runs_agree_with_the_numpy_wall(name):
    """A run against the compiled rigid wall and one against its numpy law
    (oracles.rigid_constrained): the recorded torque, force and joint path to 1e-11 of their scales
    over 0.5 s."""
    runs = []
    for reference in (False, True):
        b = build(name)
        if reference:
            b.environment._constrained = functools.partial(oracles.rigid_constrained, b.environment)  # type: ignore[method-assign]
        options = b.run_options(duration=0.5, progress=False)
        runs.append(simulate(b.plant, b.controller, options, environment=b.environment, integration=b.integration))
    a, r = runs
    assert np.any(a.F != 0.0)
    for series in ("tau", "F", "q"):
        x, y = getattr(a, series), getattr(r, series)
        scale = max(1.0, float(np.max(np.abs(y))))
        np.testing.assert_allclose(x, y, rtol=0, atol=1e-11 * scale, err_msg=series)


@pytest.mark.parametrize("where", ["elastic", "free"])
def test_the_plants_compiled_stages_are_its_environments_dynamics(where, rng):
    """The RK4 step's inner stages through the environment's stage law (PinocchioPlant's fast
    path: Pinocchio's calls and kernel.rk4_next) and through Environment.dynamics, as every
    environment without a law takes: bit-equal states and readings, in and out of contact,
    with a disturbance and with two substeps."""

    class Generic(ri.ElasticWall):
        def stage_law(self):
            return None

    class GenericFree(ri.FreeSpace):
        def stage_law(self):
            return None

    b = build("panda_wall")
    robot, q0 = b.plant, b.q0
    wall = b.environment
    args = dict(point=wall.point, normal=wall.normal, stiffness=wall.k_e, friction=0.3, damping=5.0)
    envs = (ri.ElasticWall(**args), Generic(**args)) if where == "elastic" else (ri.FreeSpace(), GenericFree())
    assert envs[0].stage_law() is not None and envs[1].stage_law() is None
    for disturbance, max_step in ((None, 1e-3), (lambda t: np.full(robot.n, np.sin(40.0 * t)), 5e-4)):
        plants = [ri.PinocchioPlant(robot, env, max_step=max_step, disturbance=disturbance) for env in envs]
        for p in plants:
            p.reset(q0, np.zeros(robot.n))
        contacts = 0
        for k in range(300):
            tau = rng.normal(0.0, 3.0, robot.n) + (8.0 if k > 100 else -2.0)
            for p in plants:
                p.force(tau) if k % 2 else None  # the loop's first stage from force(τ), or not
                p.step(tau, 1e-3)
            a, g = plants[0].sense(), plants[1].sense()
            np.testing.assert_array_equal(a.q, g.q)
            np.testing.assert_array_equal(a.v, g.v)
            np.testing.assert_array_equal(a.F, g.F)
            contacts += bool(np.any(a.F))
        assert (contacts > 20) == (where == "elastic")


@pytest.mark.parametrize("substeps", [1, 2])
def test_the_plants_rk4_step_is_the_textbook_step(substeps, rng):
    """PinocchioPlant.step (the compiled bookkeeping of kernel.rk4_first, rk4_next and
    rk4_last around the stages) against classical RK4 written out in numpy on
    Environment.dynamics, from the same states, in and out of the elastic wall's contact:
    q and q̇ to rounding (the weighted sum's order differs from numpy's BLAS dot)."""
    b = build("panda_wall")
    robot, wall = b.plant, b.environment
    env = ri.ElasticWall(point=wall.point, normal=wall.normal, stiffness=wall.k_e, friction=0.3, damping=5.0)
    plant = ri.PinocchioPlant(robot, env, max_step=1e-3 / substeps)
    ref = ri.PinocchioPlant(robot, env)  # only its Pinocchio data, for the reference's stages
    ps = ref._ps
    q, v = b.q0.copy(), np.zeros(robot.n)
    contacts = 0
    for k in range(200):
        tau = rng.normal(0.0, 3.0, robot.n) + (8.0 if k > 60 else -2.0)
        plant.reset(q, v)
        plant.step(tau, 1e-3)
        h = 1e-3 / substeps
        x = np.concatenate((q, v))
        n = robot.n
        for _ in range(substeps):

            def f(x):
                a, _ = env.dynamics(ps, x[:n], x[n:], tau)
                return np.concatenate((x[n:], a))

            k1 = f(x)
            k2 = f(x + 0.5 * h * k1)
            k3 = f(x + 0.5 * h * k2)
            k4 = f(x + h * k3)
            x = x + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
        got = plant.sense()
        np.testing.assert_allclose(got.q, x[:n], rtol=0, atol=1e-14 * max(1.0, np.max(np.abs(x[:n]))))
        np.testing.assert_allclose(got.v, x[n:], rtol=0, atol=1e-13 * max(1.0, np.max(np.abs(x[n:]))))
        contacts += bool(np.any(got.F))
        q, v = got.q.copy(), got.v.copy()
    assert 20 < contacts < 200


def test_the_plants_state_test_is_the_speed_and_finiteness(rng):
    """loop/kernel.speed_squared: |q̇|² to rounding for a finite state, NaN (which fails the
    plant's speed test) when q or q̇ holds a NaN or an infinity."""
    from robust_impedance.loop import kernel as loop_kernel

    for n in (1, 2, 7):
        q, v = rng.normal(size=n), 30.0 * rng.normal(size=n)
        assert loop_kernel.speed_squared(q, v) == pytest.approx(float(v @ v), rel=1e-15)
        for bad in (np.nan, np.inf, -np.inf):
            for which in ("q", "v"):
                x = (q if which == "q" else v).copy()
                x[n - 1] = bad
                got = loop_kernel.speed_squared(x, v) if which == "q" else loop_kernel.speed_squared(q, x)
                assert np.isnan(got) and not got <= 1e300, (n, bad, which)


def test_readings_of_any_strides_tick():
    """A loop's buffers may be views (a state vector's halves, every other entry): the input
    check and the compiled tick take them, with the torque of contiguous copies."""
    b = build("panda_wall")
    fast = b.controller.fork()
    state = np.zeros(2 * 7)
    state[::2] = b.q0  # q as a strided view
    F = np.zeros(12)
    a = fast.compute(1e-3, state[::2], state[1::2], F[::2])
    fast = b.controller.fork()
    np.testing.assert_array_equal(a, fast.compute(1e-3, b.q0.copy(), np.zeros(7), np.zeros(6)))


@pytest.mark.parametrize("force_error", [None, 30.0])
def test_the_compiled_envelope_test_is_its_numpy_conditions(force_error, rng):
    """``Envelope.checker``'s compiled test (loop/kernel.within_envelope, the bounds packed in
    one array) against the conditions written out in numpy, on random ticks about each bound:
    the task error, the commanded torque, the joint range and speed, and the force error (a
    fixed bound, or the factor of the largest |F_d| seen so far).
    """
    b = build("panda_wall")
    robot, ctl = b.plant, b.controller
    env = ri.Envelope(task_error=0.05, rotation_error=0.3, force_error=force_error, joint_limits=True)
    leaves = env.checker(robot, ctl, 0.0, 0.0)  # no reference grid: the scale starts at 1 N
    n, m = robot.n, robot.m
    trans = robot.task.translational
    e_max = np.where(trans, 0.05, 0.3)
    effort = np.asarray(robot.model.effortLimit, dtype=float)
    tau_max = env.torque_factor * effort
    lower, upper = robot.model.lowerPositionLimit, robot.model.upperPositionLimit
    v_max = env.velocity_factor * np.asarray(robot.model.velocityLimit, dtype=float)
    axes = list(ctl.impedance.force_axes)
    scale = 1.0
    outcomes = set()
    for _ in range(600):
        e = e_max * rng.uniform(-1.05, 1.05, m)
        tau = tau_max * rng.uniform(-1.02, 1.02, n)
        q = lower + (upper - lower) * rng.uniform(-0.01, 1.01, n)
        v = v_max * rng.uniform(-1.02, 1.02, n)
        F_d = np.zeros(m)
        F_d[axes] = rng.uniform(-20.0, 20.0, len(axes))
        scale = max(scale, float(np.abs(F_d[axes]).max()))
        bound = force_error if force_error is not None else env.force_factor * scale
        F = F_d + bound * rng.uniform(-1.1, 1.1, m) * (rng.random() < 0.5)
        inside = (
            np.all(np.abs(e) <= e_max)
            and np.all(np.abs(tau) <= tau_max)
            and np.all((lower <= q) & (q <= upper))
            and np.all(np.abs(v) <= v_max)
            and np.all(np.abs(F[axes] - F_d[axes]) <= bound)
        )
        reason = leaves(e, tau, q, v, F, F_d)
        assert (reason is None) == inside, reason
        outcomes.add(reason.split()[0] if reason else "inside")
    assert {"inside", "task", "commanded", "joint", "force"} <= outcomes, outcomes
