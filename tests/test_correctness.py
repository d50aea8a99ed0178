"""Correctness on every arm: the controller's bound is sound per tick whatever model it is given,
the shipped plants lie in their boxes, and a model that no bound can cover is refused."""

import numpy as np
import pinocchio as pin
import pytest

import robust_impedance as ri
from robust_impedance.controllers import task_inverse
from robust_impedance.scenarios import build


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
        b.gains,
        D=c.D,
        eps=c.eps,
        boundary_layer=c.boundary_layer,
        uncertainty=b.uncertainty,
        bound=bound,
        null_damping=c.null_damping,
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


def test_bound_about_the_loaded_arm_is_not_the_box_centre_bound():
    """Built about the robot it is given: the loaded Panda (no payload) gets a bound that covers
    the 2 kg corner, where the centre's bound built about the wrong point did not."""
    b = build("panda_wall")
    about_ref = b.uncertainty.model_for(b.reference)
    about_centre = b.uncertainty.regressor_model(b.reference.dynamic_parameters())  # the old, unsound pairing
    assert not about_ref.centred and about_centre.centred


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
