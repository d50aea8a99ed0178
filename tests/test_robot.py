"""Robot layer: Pinocchio terms against the paper's closed forms and finite differences."""

import numpy as np
import pinocchio as pin
import pytest

import robust_impedance as ri
from paper_closed_forms import C as C_paper
from paper_closed_forms import G as G_paper
from paper_closed_forms import J as J_paper
from paper_closed_forms import M as M_paper
from paper_closed_forms import x as x_paper


def random_states(robot, rng, count):
    for _ in range(count):
        yield robot.random_configuration(rng), rng.normal(scale=1.5, size=robot.n)


def test_two_link_matches_paper_closed_forms(two_link, rng):
    assert ri.surface_position(two_link) == pytest.approx(1.0)
    for q, v in random_states(two_link, rng, 200):
        t = two_link.terms(q, v)
        np.testing.assert_allclose(t.M, M_paper(q), rtol=0, atol=1e-9)
        np.testing.assert_allclose(t.C, C_paper(q, v), rtol=0, atol=1e-9)
        np.testing.assert_allclose(t.G, G_paper(q), rtol=0, atol=1e-9)
        np.testing.assert_allclose(t.J, J_paper(q), rtol=0, atol=1e-9)
        np.testing.assert_allclose(t.x, x_paper(q), rtol=0, atol=1e-12)
        np.testing.assert_allclose(t.xdot, J_paper(q) @ v, rtol=0, atol=1e-9)


def _fd(f, q, v, h=1e-6):
    return (f(q + h * v) - f(q - h * v)) / (2 * h)


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda"])
def test_skew_symmetry_and_jdot(name, request, rng):
    robot = request.getfixturevalue(name)
    for q, v in random_states(robot, rng, 20):
        t = robot.terms(q, v)
        Mdot = _fd(lambda qq: robot.terms(qq, v).M, q, v)
        N = Mdot - 2 * t.C
        scale = 1 + np.abs(Mdot).max()
        assert np.abs(N + N.T).max() < 1e-7 * scale, "Mdot - 2C is not skew-symmetric"
        # the Coriolis matrix accounts for the whole velocity term: C v = nle - G
        import pinocchio as pin

        np.testing.assert_allclose(
            t.C @ v, pin.nonLinearEffects(robot.model, robot.data, q, v) - t.G, atol=1e-9 * scale
        )
        Jdot_fd = _fd(lambda qq: robot.terms(qq, v).J, q, v)
        np.testing.assert_allclose(t.Jdot, Jdot_fd, rtol=0, atol=1e-6 * (1 + np.abs(Jdot_fd).max()))
        M_sym = t.M
        np.testing.assert_array_equal(M_sym, M_sym.T)
        assert np.linalg.eigvalsh(M_sym).min() > 0


@pytest.mark.parametrize("name", ["ur5", "panda"])
def test_rotational_coordinates(name, request, rng):
    """Rotational task coordinates are log3(R); their rates the world angular velocity."""
    robot = request.getfixturevalue(name)
    import pinocchio as pin

    q, v = next(random_states(robot, rng, 1))
    t = robot.terms(q, v)
    np.testing.assert_allclose(pin.exp3(t.x[3:]), t.rotation, atol=1e-12)
    h = 1e-6
    R_plus = robot.terms(q + h * v, v).rotation
    R_minus = robot.terms(q - h * v, v).rotation
    omega = pin.log3(R_plus @ R_minus.T) / (2 * h)
    np.testing.assert_allclose(t.xdot[3:], omega, atol=1e-6)
    np.testing.assert_allclose(t.xdot[:3], _fd(lambda qq: robot.terms(qq, v).position, q, v), atol=1e-6)
    # a small rotation error is log3(R R_d^T)
    x_d = t.x.copy()
    x_d[3:] = pin.log3(pin.exp3(np.array([0.0, 0.0, 0.1])).T @ t.rotation)
    e = robot.task.error(t.x, t.rotation, x_d)
    np.testing.assert_allclose(e[3:], [0, 0, 0.1], atol=1e-12)


def test_task_subsets_and_presets(panda, rng):
    sub = panda.with_task(task=["z", "x", "ry", "rz"])
    q, v = next(random_states(panda, rng, 1))
    full, part = panda.terms(q, v), sub.terms(q, v)
    np.testing.assert_array_equal(part.J[:2], full.J[[2, 0]])  # positions: the same rows
    np.testing.assert_array_equal(part.Jdot[:2], full.Jdot[[2, 0]])
    np.testing.assert_allclose(part.x[:2], full.x[[2, 0]])
    # a partial orientation: rotation-vector coordinates from the neutral orientation R_c (D13)
    R = panda.forward(q).rotation
    np.testing.assert_allclose(part.x[2:], pin.log3(R @ sub.task.origin.T)[[1, 2]], atol=1e-12)
    np.testing.assert_allclose(sub.task.origin, panda.forward(panda.neutral()).rotation, atol=1e-12)
    assert ri.TaskSpace("position").axes == ("x", "y", "z")


def test_locked_fingers(panda):
    assert panda.n == 7
    assert "panda_finger_joint1" not in panda.joint_names
    with pytest.raises(ri.RobotLoadError, match="'panda_finger_joint2' mimics 'panda_finger_joint1'"):
        ri.load_robot("panda", locked_joints={})  # the mimic finger would load as an independent joint
    one_finger = ri.load_robot("panda", locked_joints=["panda_finger_joint2"])
    assert one_finger.n == 8


def test_perturbation_round_trip(two_link, panda, tmp_path, rng):
    for robot in (two_link, panda):
        body = robot.body_names[-1]
        plant = ri.perturbed(
            robot,
            set={robot.body_names[0]: {"mass": 3.0}},
            scale={body: 1.3},
            payload=ri.Payload(robot.frame, 2.0, com=[0.0, 0.01, 0.02]),
        )
        assert plant.perturbations and not robot.perturbations
        path = ri.write_urdf(plant, tmp_path / f"{robot.name}_perturbed.urdf")
        src = robot.source
        back = ri.load_robot(
            str(path),
            frame=robot.frame,
            task=robot.task,
            locked_joints=src.locked_joints,
            package_dirs=src.package_dirs,
            gravity=src.gravity,
        )
        for q, v in random_states(robot, rng, 10):
            M_plant = plant.terms(q, v).M
            np.testing.assert_allclose(back.terms(q, v).M, M_plant, rtol=0, atol=1e-10 * np.abs(M_plant).max())
            np.testing.assert_allclose(back.terms(q, v).G, plant.terms(q, v).G, atol=1e-9)
            assert np.abs(M_plant - robot.terms(q, v).M).max() > 1e-3  # the perturbation shows
        assert ri.inertials(plant)[robot.body_names[0]].mass == pytest.approx(3.0)


def test_perturbation_matches_paper_mass(two_link, rng):
    nominal = ri.perturbed(two_link, set={"link2": {"mass": 5.0, "inertia": np.diag([1.0, 1.0, 1.0])}})
    q = two_link.random_configuration(rng)
    np.testing.assert_allclose(nominal.terms(q, np.zeros(2)).M, M_paper(q, m2=5.0, I2=1.0), atol=1e-12)
