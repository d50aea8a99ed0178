"""Set-membership narrowing (arm/set_membership.py, docs/derivations.md D25): the windowed momentum
equation holds at the true parameters, the narrowed box keeps them whenever the stated error bound
holds, narrows around them, and says so when the bound was wrong."""

from __future__ import annotations

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.arm.set_membership import SetMembership, bounding_box

T = 1e-3


def _plant_in_box(unc, rng) -> tuple[ri.Robot, np.ndarray]:
    """A random plant of the paper's box (m2 in [0.5, 10] kg, I2 in [0.05, 2] kg m²: a massless
    link has no dynamics to excite), and its coordinates θ."""
    physical = rng.uniform([0.5, 0.05], unc.physical_hi)
    truth = unc.robot_at_physical(physical)
    return truth, unc.coordinates_of(truth)


def _excite(truth: ri.Robot, model: ri.Robot, sm: SetMembership, seconds: float, rng=None, bounds=(0.0, 0.0, 0.0)):
    """Drive the true arm along two sines (the model's gravity and a joint PD); feed the estimator
    its readings (uniform within ± bounds on q [rad], q̇ [rad/s] and τ [N m])."""
    plant = ri.PinocchioPlant(truth, max_step=5e-4)
    plant.reset(np.array([0.3, 0.8]))
    bq, bv, bt = bounds
    for k in range(int(round(seconds / T))):
        t, st = k * T, plant.state()
        q_d = np.array([0.3 + 0.4 * np.sin(3 * t), 0.8 + 0.5 * np.sin(5 * t)])  # exciting, and bounded
        tau = model.terms(st.q, st.v).G + 300.0 * (q_d - st.q) - 30.0 * st.v
        q, v, felt = st.q, st.v, tau
        if rng is not None:
            q = q + rng.uniform(-bq, bq, 2)
            v = v + rng.uniform(-bv, bv, 2)
            felt = tau + rng.uniform(-bt, bt, 2)
        sm.add(t, q, v, felt)
        plant.step(tau, T)


def test_the_window_equation_holds_at_the_true_parameters_and_the_box_narrows_around_them():
    arm = ri.paper_arm()
    unc = ri.paper_uncertainty(arm)
    rng = np.random.default_rng(3)
    for _ in range(5):
        truth, theta = _plant_in_box(unc, rng)
        sm = SetMembership(unc, epsilon=1e-3, window=20)
        _excite(truth, unc.nominal_robot(), sm, 1.0)
        assert sm.residuals(theta).max() < 1e-5  # the exact equation: quadrature and the difference only
        box = sm.update()
        assert box is not None and np.all(box.lo <= theta) and np.all(theta <= box.hi)
        m = unc.names.index("link2.m")
        assert box.hi[m] - box.lo[m] < 0.02 * (unc.hi[m] - unc.lo[m])  # the mass: to 2 % of its prior width


@pytest.mark.parametrize("seed", range(4))
def test_with_bounded_noise_the_truth_never_leaves_the_narrowed_box(seed):
    arm = ri.paper_arm()
    unc = ri.paper_uncertainty(arm)
    rng = np.random.default_rng(seed)
    truth, theta = _plant_in_box(unc, rng)
    sm = SetMembership(unc, epsilon=0.2, window=20)  # a bound that covers these reading errors
    _excite(truth, unc.nominal_robot(), sm, 1.0, rng, bounds=(1e-4, 1e-3, 0.05))
    assert sm.residuals(theta).max() <= 0.2
    box = sm.update()
    assert box is not None and np.all(box.lo <= theta) and np.all(theta <= box.hi)
    m = unc.names.index("link2.m")
    assert box.hi[m] - box.lo[m] < 0.5 * (unc.hi[m] - unc.lo[m])


def test_a_bound_too_small_for_the_noise_is_an_empty_set_not_a_crash():
    arm = ri.paper_arm()
    unc = ri.paper_uncertainty(arm)
    rng = np.random.default_rng(0)
    sm = SetMembership(unc, epsilon=1e-9, window=20)
    _excite(unc.nominal_robot(), unc.nominal_robot(), sm, 0.5, rng, bounds=(1e-4, 1e-3, 0.05))
    assert sm.update() is None
    assert np.array_equal(sm.lo, unc.lo) and np.array_equal(sm.hi, unc.hi)  # the prior box kept


def test_the_bounding_box_of_slabs_is_the_lp_s():
    A = np.array([[1.0, 1.0], [1.0, -1.0]])
    box = bounding_box(A, np.array([1.0, 0.0]), np.array([0.1, 0.1]), np.array([-5.0, -5.0]), np.array([5.0, 5.0]))
    np.testing.assert_allclose(box.lo, [0.4, 0.4], atol=1e-5)  # |x + y - 1| <= 0.1, |x - y| <= 0.1
    np.testing.assert_allclose(box.hi, [0.6, 0.6], atol=1e-5)
    assert (
        bounding_box(A, np.array([1.0, 0.0]), np.array([0.1, 0.1]), np.array([2.0, 2.0]), np.array([3.0, 3.0])) is None
    )


def test_bad_input_is_refused():
    unc = ri.paper_uncertainty(ri.paper_arm())
    with pytest.raises(ri.ConfigurationError):
        SetMembership(unc, epsilon=-1.0)
    with pytest.raises(ri.ConfigurationError):
        SetMembership(unc, epsilon=0.1, window=1)
    with pytest.raises(ri.ConfigurationError):
        SetMembership("box", epsilon=0.1)


# -- along a run (studies/narrowing.py) ------------------------------------------------------------


def _panda_move(payload: dict, box: dict, seed: int = 1) -> ri.Run:
    """fr3_move's 10 cm move and designed gains on the Panda, an unknown payload at its tool,
    bounded reading noise (no delay: the estimator takes the readings as of their tick)."""
    from robust_impedance.studies.scenarios.loading import Scenario

    base = ri.load_scenario("fr3_move")
    data = {key: value for key, value in base.data.items() if key != "extends"}
    data |= {
        "name": "panda_narrowing",
        "robot": {"source": "panda", "frame": "panda_hand_tcp", "task": "pose"},
        "initial": {"q": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]},
        "uncertainty": {"parameterization": "physical", "payloads": [{"frame": "panda_hand_tcp", **box}]},
        "plant": {"payload": [{"frame": "panda_hand_tcp", **payload}]},
        "faults": {"noise": "bounded", "position_noise": 1e-5, "velocity_noise": 1e-4, "seed": seed},
        "duration": 2.0,
    }
    built = ri.build(Scenario(data, base.origin))
    return built, ri.run_scenario(built, progress=False)


def test_a_panda_carrying_1_3_kg_narrows_its_payload_interval_to_a_tenth_of_a_kilogram_within_2_s():
    from robust_impedance.studies.narrowing import narrowing_of_run

    built, run = _panda_move({"mass": 1.3}, {"mass": [0.0, 2.0]})
    assert run.status == "completed"
    unc = built.uncertainty
    history = narrowing_of_run(run, unc, epsilon=2e-3, window=20, every=0.25)  # residuals at the truth: 5e-4
    lo, hi = history.interval("payload@panda_hand_tcp.mass")
    assert not history.empty and np.all(lo <= 1.3) and np.all(1.3 <= hi)
    at = np.flatnonzero(history.t <= 2.0)[-1]
    assert 1.2 <= lo[at] and hi[at] <= 1.4, (lo, hi)


def test_random_payloads_of_a_panda_box_never_leave_the_narrowed_box():
    from robust_impedance.studies.narrowing import narrowing_of_run

    rng = np.random.default_rng(11)
    for _ in range(3):
        mass, com = rng.uniform(0.0, 2.0), rng.uniform(-0.05, 0.05, 3)
        # the controller is designed for the mass alone (a box of free COMs holds non-physical
        # corners no gain set holds); the estimator narrows the payload's mass and COM ±5 cm
        built, run = _panda_move(
            {"mass": float(mass), "com": com.tolist()}, {"mass": [0.0, 2.0]}, int(rng.integers(100))
        )
        payload = ri.PayloadUncertainty("panda_hand_tcp", mass=(0.0, 2.0), com=[(-0.05, 0.05)] * 3)
        unc = ri.Uncertainty(built.reference, payloads=[payload], parameterization="physical")
        theta = unc.coordinates_of(built.plant)
        history = narrowing_of_run(run, unc, epsilon=2e-3, window=20, every=0.5)
        assert not history.empty
        assert np.all(history.lo <= theta + 1e-12) and np.all(theta <= history.hi + 1e-12)


def test_the_error_model_s_epsilon_covers_each_window_s_error_at_the_truth_and_narrows():
    """ReadingErrors (D25's error model): readings within ±1e-4 rad, ±1e-3 rad/s and a torque
    within ±0.05 N m; each window's ε from them covers its error at the truth, and the box narrows."""
    arm = ri.paper_arm()
    unc = ri.paper_uncertainty(arm)
    rng = np.random.default_rng(4)
    for _ in range(3):
        truth, theta = _plant_in_box(unc, rng)
        sm = SetMembership(unc, None, 20, errors=ri.ReadingErrors(1e-4, 1e-3, 0.0, 0.05))
        _excite(truth, unc.nominal_robot(), sm, 1.0, rng, bounds=(1e-4, 1e-3, 0.05))
        eps = sm.window_epsilon
        assert np.all(sm.residuals(theta).reshape(eps.shape) <= eps)
        box = sm.update()
        assert box is not None and np.all(box.lo <= theta) and np.all(theta <= box.hi)
        m = unc.names.index("link2.m")
        assert box.hi[m] - box.lo[m] < 0.5 * (unc.hi[m] - unc.lo[m])
    with pytest.raises(ri.ConfigurationError, match="give epsilon"):
        SetMembership(unc, None)
    with pytest.raises(ri.ConfigurationError, match="velocity"):
        SetMembership(unc, None, errors=ri.ReadingErrors(velocity=-1.0))


def test_thin_slabs_about_a_plant_on_the_box_s_boundary_are_feasible_and_a_contradiction_is_empty():
    """The scaled programmes (D25): exact slabs through the box's corner θ = hi hold the corner;
    the same slabs moved off it by far more than their width are an empty set. (The unscaled
    programmes pass this too: a property of bounding_box, not a reproduction of a failure.)"""
    rng = np.random.default_rng(0)
    lo, hi = np.array([0.0, 0.0]), np.array([10.0, 2.0])
    A = rng.normal(size=(300, 2)) * np.array([1e-3, 3e-2])
    b, eps = A @ hi, np.full(300, 1e-5)
    box = bounding_box(A, b, eps, lo, hi)
    assert box is not None and np.all(box.lo <= hi) and np.allclose(box.hi, hi)
    assert bounding_box(A, b + 1e-2 * np.sign(rng.normal(size=300)), eps, lo, hi) is None
