"""Correctness on every arm: the controller's bound is sound per tick whatever model it is given,
the shipped plants lie in their boxes, and a model that no bound can cover is refused."""

import numpy as np
import pinocchio as pin
import pytest

import robust_impedance as ri
from robust_impedance.controllers import task_inverse
from robust_impedance.errors import RobustImpedanceWarning
from robust_impedance.studies.scenarios import build


def _model_torque(robot, q, v, a, b):
    """M a + C(q, v) b + G of ``robot`` (Christoffel C), armature included."""
    model, data = robot.model, robot.model.createData()
    return (
        pin.crba(model, data, q) @ a
        + pin.computeCoriolisMatrix(model, data, q, v) @ b
        + pin.computeGeneralizedGravity(model, data, q)
    )


def _controller(b, robot, bound):
    c = b.controller
    return ri.VSMRCController(
        robot,
        b.impedance,
        ri.VSMRCConfig(
            b.gains,
            D=c.D,
            eps=c.eps,
            boundary_layer=c.boundary_layer,
            bound=bound,
            null_damping=c.null_damping,
            check_loop_rate=False,  # the bound is tested, not the loop rate
        ),  # fmt: skip
        b.uncertainty,
    )


@pytest.mark.parametrize("scenario", ["paper_elastic", "panda_wall"])
@pytest.mark.parametrize("bound", ["composed", "lumped"])
@pytest.mark.parametrize("model", ["nominal", "reference"])
def test_delta_T_bounds_the_true_task_error_per_tick(scenario, bound, model, rng):
    """|J⁺ᵀ (τ_true - τ̂)| <= δT at every tick, for plants sampled from the box (vertices and
    inside), with the box's nominal model or the arm as loaded (off the box's centre)."""
    b = build(scenario)
    unc = b.uncertainty
    robot = b.nominal if model == "nominal" else b.reference
    ctl = _controller(b, robot, bound)
    vertices = unc.vertices()
    thetas = np.vstack([vertices[rng.choice(len(vertices), min(len(vertices), 6), replace=False)], unc.sample(rng, 6)])
    plants = [unc.robot_at(th) for th in thetas]
    worst = 0.0
    for _ in range(12):
        q = b.q0 + rng.uniform(-0.2, 0.2, robot.n)
        v = rng.uniform(-0.8, 0.8, robot.n)
        F = rng.uniform(-5, 5, robot.m)
        ctl.reset(0.0, q, v, F)
        t = float(rng.uniform(0.0, 1.0))
        _, d = ctl.compute(t, q, v, F, diagnostics=True)
        J, _, _ = robot.frame_jacobians(q, v)
        Jp = task_inverse(J, 1e-6).Jp
        tau_hat = _model_torque(robot, q, v, d.qdd_r, d.qd_r)
        for plant in plants:
            err = np.abs(Jp.T @ (_model_torque(plant, q, v, d.qdd_r, d.qd_r) - tau_hat))
            assert np.all(err <= d.delta_T * (1 + 1e-9) + 1e-9), (err, d.delta_T)
            worst = max(worst, float(np.max(err / np.maximum(d.delta_T, 1e-12))))
    assert worst > 0.05  # the check sees real modelling errors (it can fail)


def test_bound_about_the_loaded_arm_covers_the_corner_the_centre_pairing_missed(rng):
    """The loaded Panda (no payload) as the model: the bound built about it covers the 2 kg
    corner; the box-centre bound paired with the loaded arm's terms (the old construction)
    does not, at the same state."""
    b = build("panda_wall")
    unc, robot = b.uncertainty, b.reference
    corner = unc.robot_at(unc.hi)
    q, v = b.q0 + 0.1, rng.uniform(-0.5, 0.5, 7)
    a = rng.uniform(-1, 1, 7)
    err = np.abs(_model_torque(corner, q, v, a, v) - _model_torque(robot, q, v, a, v))
    about_ref = unc.model_for(robot)
    about_centre = unc.regressor_model(robot.dynamic_parameters(), robot.model.armature)
    assert np.all(err <= about_ref.bound(about_ref.lumped(q, v, a, v)[1]) * (1 + 1e-9) + 1e-9)
    assert np.any(err > about_centre.bound(about_centre.lumped(q, v, a, v)[1]) * 1.2)


def test_a_model_no_bound_covers_is_refused(panda):
    b = build("panda_wall")
    other = ri.perturbed(b.reference, scale={"panda_link3": 1.5})  # a body the box does not list
    with pytest.raises(ri.InertialParameterError, match="outside the stated box.*panda_link3"):
        _controller(b, other, "lumped")
    arm = b.reference.copy()
    arm.model.armature = np.full(arm.n, 0.1)
    with pytest.raises(ri.InertialParameterError, match="armature"):
        _controller(b, arm, "lumped")


@pytest.mark.parametrize("scenario", ri.scenarios.list_scenarios())
def test_shipped_plants_lie_in_their_boxes(scenario):
    b = build(scenario)
    if b.uncertainty is not None:
        assert b.uncertainty.contains(b.plant), b.uncertainty.coordinates_of(b.plant)


AXES = ["x", "y", "z", "rx", "ry", "rz"]
SUBSETS = [list(c) for k in range(1, 7) for c in __import__("itertools").combinations(AXES, k)]


@pytest.fixture(scope="module")
def ur5_arm():
    return ri.load_robot("ur5")


@pytest.mark.parametrize("axes", SUBSETS, ids=lambda a: "-".join(a))
def test_every_task_subset_has_zero_error_at_its_reference_and_its_reported_rate(ur5_arm, axes):
    """All 63 subsets of a 6-DOF arm's pose: e = 0 at x = x_d; ė (finite differences along a
    motion, with a moving reference) = the reported J q̇ - ẋ_d there; J̇ = dJ/dt."""
    robot = ur5_arm.with_task(task=axes)
    task = robot.task
    rng = np.random.default_rng(len(axes) * 100 + sum(AXES.index(a) for a in axes))
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 0.8, 0.4])
    h = 1e-6
    for _ in range(3):
        q = q0 + rng.uniform(-0.3, 0.3, 6)
        v = rng.normal(size=6)
        T = robot.terms(q, v)
        assert np.abs(task.error(T.x, T.rotation, T.x)).max() < 1e-11
        xd_rate = rng.normal(size=len(axes))
        if not task.partial_rotation:  # a full orientation's reference rate is an angular velocity (D13)
            xd_rate[~task.translational] = 0.0

        def error_at(t):
            Tt = robot.terms(pin.integrate(robot.model, q, v * t), v)
            return task.error(Tt.x, Tt.rotation, T.x + xd_rate * t)

        rate = (error_at(h) - error_at(-h)) / (2 * h)
        np.testing.assert_allclose(rate, T.J @ v - xd_rate, atol=2e-8)
        Jp = robot.terms(pin.integrate(robot.model, q, v * h), v).J
        Jm = robot.terms(pin.integrate(robot.model, q, -v * h), v).J
        np.testing.assert_allclose((Jp - Jm) / (2 * h), T.Jdot, atol=2e-8)


def test_issue_example_partial_orientation_error_is_zero(ur5_arm):
    robot = ur5_arm.with_task(task=["x", "y", "z", "rz"])
    T = robot.terms(np.array([0.3, -1.0, 1.2, -0.5, 0.8, 0.4]), np.zeros(6))
    assert np.abs(robot.task.error(T.x, T.rotation, T.x)).max() < 1e-12  # was 0.4965 on rz


def _partial_task_run(robot, q0, goal_offset, duration):
    x0 = robot.terms(q0, np.zeros(6)).x
    imp = ri.DesiredImpedance(
        np.diag([2, 2, 2, 1.0]),
        np.diag([60, 60, 60, 30.0]),
        np.diag([450, 450, 450, 225.0]),
        np.zeros((4, 4)),
        ri.MinimumJerk(x0, x0 + goal_offset, 1.0),
    )
    ctl = ri.VSMRCController(
        robot,
        imp,
        ri.VSMRCConfig(
            ri.compensator_gains(imp, -10 * np.eye(4)), D=np.diag([200, 200, 200, 2.0]), eps=0.0, boundary_layer=0.02
        ),
    )
    return ri.simulate(robot, ctl, ri.RunOptions(duration=duration, q0=q0, progress=False)), x0


def test_partial_orientation_tracks_its_listed_axes_and_leaves_the_free_ones(ur5_arm):
    robot = ur5_arm.with_task(task=["x", "y", "z", "rz"])
    q0 = np.array([0.3, -1.0, 1.2, -0.5, 0.8, 0.4])
    run, x0 = _partial_task_run(robot, q0, np.array([0.05, 0.0, 0.0, 0.3]), 1.5)
    assert run.status == "completed" and np.abs(run.e).max() < 1e-4
    np.testing.assert_allclose(run.x[-1], x0 + [0.05, 0.0, 0.0, 0.3], atol=1e-5)
    # holding the start: nothing pulls the free rotation axes (the old error drove them to zero)
    hold, _ = _partial_task_run(robot, q0, np.zeros(4), 0.3)
    assert np.abs(hold.q - q0).max() < 1e-6 and np.abs(hold.tau - hold.tau[0]).max() < 1e-6


def test_partial_orientation_near_the_chart_cut_is_refused(ur5_arm):
    robot = ur5_arm.with_task(task=["x", "y", "z", "rz"], frame=ur5_arm.frame)
    task = ri.TaskSpace(["x", "rz"], origin=np.eye(3))
    R = pin.exp3(np.array([0.0, 0.0, np.pi - 0.001]))
    with pytest.raises(ri.TaskSpaceError, match="half-turn"):
        task.error(np.zeros(2), R, np.zeros(2))
    with pytest.raises(ri.TaskSpaceError, match="rotation matrix"):
        ri.TaskSpace(["rz"], origin=np.ones((3, 3)))
    assert robot.task.origin_given


def _with(data, **sections):
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in data.items()}
    for k, v in sections.items():
        out[k] = {**out.get(k, {}), **v}
    return out


def test_vertex_plants_are_physical_corners_inside_the_box():
    data = ri.load_scenario("panda_wall").data
    data = _with(
        data,
        uncertainty={
            "bodies": {"panda_link7": {"mass": "±20%", "com": {"x": [-0.01, 0.01]}}},
            "payloads": [{"frame": "panda_hand_tcp", "mass": [0.0, 2.0]}],
        },
        plant={"at": "vertex"},
    )
    data["plant"].pop("scale", None), data["plant"].pop("payload", None)
    # panda_wall certifies its own box, not this one
    outside = pytest.warns(
        RobustImpedanceWarning, match="outside the certified box"
    )  # panda_wall's certify is its own box's
    with outside:
        b = build(data)
    unc = b.uncertainty
    assert unc.physical_names == ["panda_link7.mass", "panda_link7.com.x", "payload@panda_hand_tcp.mass"]
    assert unc.contains(b.plant)
    j7 = b.plant.model.getJointId("panda_joint7")
    ref7 = b.reference.model.inertias[j7]
    tcp = b.plant.model.frames[b.plant.model.getFrameId("panda_hand_tcp")]
    c = ref7.lever.copy()
    c[0] = 0.01  # every parameter at its upper end: 1.2 m, COM x = +1 cm, a 2 kg payload at the tool
    expected = pin.Inertia(1.2 * ref7.mass, c, ref7.inertia) + tcp.placement.act(
        pin.Inertia(2.0, np.zeros(3), np.zeros((3, 3)))
    )
    assert b.plant.model.inertias[j7].isApprox(expected, 1e-10)  # the inertia at the COM is not touched
    data["plant"]["corner"] = {"panda_link7.com.x": "lower", "payload@panda_hand_tcp.mass": "lower"}
    with pytest.warns(RobustImpedanceWarning, match="outside the certified box"):
        b = build(data)
    link7 = b.plant.model.inertias[b.plant.model.getJointId("panda_joint7")]
    assert link7.lever[0] == pytest.approx(-0.01) and unc.contains(b.plant)
    data["plant"]["corner"] = {"panda_link7.colour": "lower"}
    with pytest.raises(ri.ConfigurationError, match="unknown uncertain physical parameter"):
        build(data)


def test_a_corner_that_is_not_a_physical_plant_is_refused_saying_why():
    data = _with(ri.load_scenario("paper_elastic").data, plant={"at": "vertex", "corner": {"link2.mass": "lower"}})
    with pytest.raises(ri.ConfigurationError, match="not a physical plant.*massless body with rotational inertia"):
        build(data)
    upper = build(_with(ri.load_scenario("paper_elastic").data, plant={"at": "vertex"}))
    assert upper.uncertainty.contains(upper.plant) and upper.plant.model.inertias[2].mass == 10.0


@pytest.mark.parametrize(
    ("spec", "ref", "kind", "expected"),
    [
        ("±20%", 10.0, "mass", (8.0, 12.0)),
        ("20%", 10.0, "mass", (8.0, 12.0)),
        ("±1cm", 0.05, "length", (0.04, 0.06)),
        ("± 5 mm", 0.0, "length", (-0.005, 0.005)),
        ("±0.5kg", 2.0, "mass", (1.5, 2.5)),
        ((1.0, 2.0), 0.0, "mass", (1.0, 2.0)),
    ],
)
def test_intervals_as_people_write_them(spec, ref, kind, expected):
    from robust_impedance.arm.bounds import _interval

    assert _interval(spec, ref, "x", kind) == pytest.approx(expected)


@pytest.mark.parametrize(
    ("spec", "ref", "kind", "match"),
    [
        ("1-2%", 1.0, "mass", r"cannot read the interval '1-2%'; write \[lo, hi\]"),
        ("±20%", 0.0, "mass", "zero reference value would be the point"),
        ("±1 furlong", 0.0, "length", "unknown unit 'furlong'.*m, cm, mm"),
        ("±1cm", 1.0, "mass", "unknown unit 'cm'.*kg, g"),
        ("big", 1.0, "mass", "cannot read the interval 'big'"),
        ((2.0, 1.0), 0.0, "mass", "lo > hi"),
    ],
)
def test_ambiguous_or_bad_intervals_say_how_to_write_them(spec, ref, kind, match):
    from robust_impedance.arm.bounds import _interval

    with pytest.raises(ri.InertialParameterError, match=match):
        _interval(spec, ref, "x", kind)


def test_whole_tensor_inertia_scale_and_com_lengths():
    ur10 = ri.load_robot("ur10")
    unc = ri.Uncertainty(ur10, bodies={"wrist_3_link": {"inertia": "±30%", "com": "±1cm", "mass": "±20%"}})
    assert unc.physical_names == [f"wrist_3_link.{p}" for p in ("mass", "com.x", "com.y", "com.z", "Iscale")]
    i = unc.physical_names.index("wrist_3_link.Iscale")
    assert (unc.physical_lo[i], unc.physical_hi[i]) == pytest.approx((0.7, 1.3))
    j = ur10.model.getJointId("wrist_3_joint")
    ref = ur10.model.inertias[j]
    corner = unc.robot_at_physical(unc.corner({"wrist_3_link.Iscale": "lower"})).model.inertias[j]
    np.testing.assert_allclose(corner.inertia, 0.7 * ref.inertia, atol=1e-12)  # the tensor at the COM, scaled
    np.testing.assert_allclose(corner.lever, ref.lever + 0.01, atol=1e-12)
    # sound over the box: vertices of the physical box stay within the (dynamic-hull) bounds
    rng = np.random.default_rng(1)
    q, v = ur10.random_configuration(rng), rng.normal(size=6)
    jb = unc.joint_bounds(q, v)
    nominal = unc.nominal_robot()
    M0 = nominal.terms(q, v).M
    for vertex in unc.physical_vertices():
        M = unc.robot_at_physical(vertex).terms(q, v).M
        assert np.all(np.abs(M - M0) <= jb.dM + 1e-9)


def test_uncertainty_bad_arguments_are_the_library_error(two_link):
    with pytest.raises(ri.InertialParameterError, match="bodies must map"):
        ri.Uncertainty(two_link, bodies=["link2"])
    with pytest.raises(ri.InertialParameterError, match="payloads must be a list"):
        ri.Uncertainty(two_link, payloads=ri.PayloadUncertainty("tip", mass=(0, 1)))
    with pytest.raises(ri.UnknownNameError, match="valid bodies"):
        ri.Uncertainty(two_link, bodies={"link9": {"mass": "±1%"}})
    with pytest.raises(ri.InertialParameterError, match="zero reference"):
        ri.Uncertainty(two_link, payloads=[ri.PayloadUncertainty("tip", mass="±20%")])
