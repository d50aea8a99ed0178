"""Uncertainty bounds: the paper's printed bounds, soundness on sampled parameters,
tightness at vertices, lumped <= composed."""

import itertools

import numpy as np
import pinocchio as pin
import pytest

import paper_closed_forms as pc
import robust_impedance as ri
from robust_impedance.arm.bounds import PayloadUncertainty, Rel, Uncertainty, paper_uncertainty, task_bounds, worst_case


def _states(robot, rng, count, vscale=1.5):
    return [(robot.random_configuration(rng), rng.normal(scale=vscale, size=robot.n)) for _ in range(count)]


def test_paper_bounds(two_link, rng):
    """Section 4's printed δM, δC, δG (absolute value on δC(1,2)), for δm2 = 5, δI2 = 1.

    The paper bounds each monomial of M separately, |a + b cos q2| <= |a| + |b||cos q2|:
    that is the interval hull in dynamic parameters ("dynamic"), and it is exact only where
    cos q2 >= 0. Its δG and δC are exact. So: "physical" (exact) equals the paper's δC, δG
    everywhere and its δM where cos q2 >= 0, and is strictly tighter elsewhere; "dynamic"
    equals the paper's δM and δC everywhere and bounds δG from above.
    """
    exact = paper_uncertainty(two_link, "physical")
    hull = paper_uncertainty(two_link, "dynamic")
    assert exact.names == ["link2.mass", "link2.Izz"]
    np.testing.assert_allclose(exact.center, [5.0, 1.0])
    seen_negative = seen_positive = 0
    for q, v in _states(two_link, rng, 300):
        dM, dC, dG = pc.dM(q, 5.0, 1.0), pc.dC(q, v, 5.0), pc.dG(q, 5.0)
        e, h = exact.joint_bounds(q, v), hull.joint_bounds(q, v)
        np.testing.assert_allclose(e.dC, dC, atol=1e-9)
        np.testing.assert_allclose(e.dG, dG, atol=1e-9)
        np.testing.assert_allclose(h.dM, dM, atol=1e-9)
        np.testing.assert_allclose(h.dC, dC, atol=1e-9)
        assert np.all(h.dG >= dG - 1e-9)
        if np.cos(q[1]) >= 0:
            np.testing.assert_allclose(e.dM, dM, atol=1e-9)
            seen_positive += 1
        else:
            assert np.all(e.dM <= dM + 1e-12) and e.dM[0, 1] < dM[0, 1] - 1e-6
            seen_negative += 1
    assert seen_positive > 50 and seen_negative > 50


def _draw_physical(spec_ref, rng, vertex=None):
    """Draw (m, c, I) for one body from its physical box; vertex: bits choosing lo/hi."""
    out = []
    for i, (lo, hi) in enumerate(spec_ref):
        if vertex is None:
            out.append(rng.uniform(lo, hi))
        else:
            out.append(hi if vertex[i] else lo)
    return np.array(out)


class Box:
    """An independent description of a physical box, to build true models without the
    library's parameter map: per body (joint index, placement, m, c, principal-or-entries)."""

    def __init__(self, robot, rng):
        self.robot = robot
        ins = ri.inertials(robot)
        b0, b1, b2 = robot.body_names[1], robot.body_names[3], robot.body_names[-1]
        self.p0 = np.linalg.eigvalsh(ins[b0].inertia)
        self.p2, self.R2 = np.linalg.eigh(ins[b2].inertia)
        self.bodies = {
            b0: {"mass": Rel(0.3), "inertia": {"principal": [(self.p0[0], 1.05 * self.p0[0]), "0%", "0%"]}},
            b1: {
                "mass": (0.5 * ins[b1].mass, 1.5 * ins[b1].mass),
                "com": {"x": (ins[b1].com[0] - 0.02, ins[b1].com[0] + 0.03)},
            },
            b2: {
                "mass": "±50%",
                "inertia": {"principal": [(self.p2[0], 1.1 * self.p2[0]), "0%", (0.9 * self.p2[2], self.p2[2])]},
            },
        }
        self.payload = PayloadUncertainty(
            robot.frame,
            mass=(0.0, 2.0),
            com={"x": (-0.02, 0.02), "z": (0.0, 0.1)},
            inertia={"xx": (0.004, 0.006), "yy": (0.004, 0.006), "zz": (0.004, 0.006)},
        )
        self.ins = ins
        self.b = (b0, b1, b2)

    def uncertainty(self, parameterization="physical"):
        return Uncertainty(self.robot, bodies=self.bodies, payloads=[self.payload], parameterization=parameterization)

    def sample_model(self, rng, extreme=False):
        """A true model drawn from the physical box (extreme: each coordinate at an end)."""
        model = self.robot.model.copy()
        pick = (lambda lo, hi: lo if rng.random() < 0.5 else hi) if extreme else rng.uniform
        b0, b1, b2 = self.b
        ins = self.ins
        j0, j1, j2 = (ri.arm.inertia.body_index(self.robot, b) for b in self.b)
        # b0: mass ±30%, principal moments ±20% about the reference principal axes
        p, R = np.linalg.eigh(ins[b0].inertia)
        I0 = R @ np.diag([pick(p[0], 1.05 * p[0]), p[1], p[2]]) @ R.T
        model.inertias[j0] = pin.Inertia(pick(0.7 * ins[b0].mass, 1.3 * ins[b0].mass), ins[b0].com, I0)
        # b1: mass and COM x uncertain
        c1 = ins[b1].com.copy()
        c1[0] = pick(c1[0] - 0.02, c1[0] + 0.03)
        model.inertias[j1] = pin.Inertia(pick(0.5 * ins[b1].mass, 1.5 * ins[b1].mass), c1, ins[b1].inertia)
        # b2: mass ±50%, smallest principal moment up to +10%, largest down to -10%
        p2 = self.p2
        I2 = self.R2 @ np.diag([pick(p2[0], 1.1 * p2[0]), p2[1], pick(0.9 * p2[2], p2[2])]) @ self.R2.T
        model.inertias[j2] = pin.Inertia(pick(0.5 * ins[b2].mass, 1.5 * ins[b2].mass), ins[b2].com, I2)
        # payload at the tool frame
        frame = model.frames[model.getFrameId(self.robot.frame)]
        pay = pin.Inertia(
            pick(0.0, 2.0),
            np.array([pick(-0.02, 0.02), 0.0, pick(0.0, 0.1)]),
            np.diag([pick(0.004, 0.006), pick(0.004, 0.006), pick(0.004, 0.006)]),
        )
        model.inertias[frame.parentJoint] = model.inertias[frame.parentJoint] + frame.placement.act(pay)
        return model


@pytest.mark.parametrize("name", ["ur5", "panda"])
@pytest.mark.parametrize("parameterization", ["physical", "dynamic"])
def test_soundness_on_sampled_parameters(name, parameterization, request, rng):
    robot = request.getfixturevalue(name)
    box = Box(robot, rng)
    unc = box.uncertainty(parameterization)
    nominal = unc.nominal_robot()
    truth = robot.model.copy()
    tdata = truth.createData()
    worst = 0.0
    for q, v in _states(robot, rng, 3):
        jb = unc.joint_bounds(q, v)
        nt = nominal.terms(q, v)
        a, b = rng.normal(size=robot.n), rng.normal(size=robot.n)
        lumped = unc.lumped(q, v, a, b)
        for s in range(1500):
            truth = box.sample_model(rng, extreme=s % 2 == 0)
            M = pin.crba(truth, tdata, q)
            C = pin.computeCoriolisMatrix(truth, tdata, q, v)
            G = pin.computeGeneralizedGravity(truth, tdata, q)
            excess = max(
                (np.abs(M - nt.M) - jb.dM).max(),
                (np.abs(C - nt.C) - jb.dC).max(),
                (np.abs(G - nt.G) - jb.dG).max(),
                (np.abs((M - nt.M) @ a + (C - nt.C) @ b + G - nt.G) - lumped).max(),
            )
            worst = max(worst, excess)
    assert worst <= 1e-9, f"a sampled parameter vector exceeds the bounds by {worst}"


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda"])
def test_tightness_at_vertices(name, request, rng):
    """For fixed-COM physical boxes every bound entry (and the lumped bound) is attained by a
    vertex; vertices are built here from masses and inertias, not through the library's map."""
    robot = request.getfixturevalue(name)
    ins = ri.inertials(robot)
    b1, b2 = robot.body_names[-2], robot.body_names[-1]
    p1, R1 = np.linalg.eigh(ins[b1].inertia)
    p2, R2 = np.linalg.eigh(ins[b2].inertia)
    # factor ranges: (mass b1, I b1 smallest principal, mass b2, I b2 smallest, I b2 largest)
    ranges = [(0.6, 1.4), (1.0, 1.05), (0.5, 1.5), (1.0, 1.1), (0.9, 1.0)]
    spec = {
        b1: {"mass": Rel(0.4), "inertia": {"principal": [(p1[0], 1.05 * p1[0]), "0%", "0%"]}},
        b2: {"mass": Rel(0.5), "inertia": {"principal": [(p2[0], 1.1 * p2[0]), "0%", (0.9 * p2[2], p2[2])]}},
    }
    unc = Uncertainty(robot, bodies=spec)
    assert np.sum(unc.hi > unc.lo) == 5
    nominal = unc.nominal_robot()
    j1, j2 = ri.arm.inertia.body_index(robot, b1), ri.arm.inertia.body_index(robot, b2)
    truth = robot.model.copy()
    tdata = truth.createData()
    for q, v in _states(robot, rng, 3):
        jb = unc.joint_bounds(q, v)
        nt = nominal.terms(q, v)
        a, b = rng.normal(size=robot.n), rng.normal(size=robot.n)
        lumped = unc.lumped(q, v, a, b)
        best = [np.zeros_like(jb.dM), np.zeros_like(jb.dC), np.zeros_like(jb.dG), np.zeros(robot.n)]
        for f in itertools.product(*ranges):
            truth.inertias[j1] = pin.Inertia(
                ins[b1].mass * f[0], ins[b1].com, R1 @ np.diag([p1[0] * f[1], p1[1], p1[2]]) @ R1.T
            )
            truth.inertias[j2] = pin.Inertia(
                ins[b2].mass * f[2], ins[b2].com, R2 @ np.diag([p2[0] * f[3], p2[1], p2[2] * f[4]]) @ R2.T
            )
            dM = pin.crba(truth, tdata, q) - nt.M
            dC = pin.computeCoriolisMatrix(truth, tdata, q, v) - nt.C
            dG = pin.computeGeneralizedGravity(truth, tdata, q) - nt.G
            for k, val in enumerate((dM, dC, dG, dM @ a + dC @ b + dG)):
                best[k] = np.maximum(best[k], np.abs(val))
        np.testing.assert_allclose(best[0], jb.dM, rtol=0, atol=1e-9)
        np.testing.assert_allclose(best[1], jb.dC, rtol=0, atol=1e-9)
        np.testing.assert_allclose(best[2], jb.dG, rtol=0, atol=1e-9)
        np.testing.assert_allclose(best[3], lumped, rtol=0, atol=1e-9)
        assert jb.dM.max() > 1e-3  # the box is not degenerate


def test_tightness_inertia_entries(two_link, rng):
    """Entry-wise inertia intervals (the two-link's Izz and Ixx): exact at vertices too."""
    unc = Uncertainty(
        two_link,
        bodies={
            "link1": {"inertia": {"zz": (1.5, 2.5)}},
            "link2": {"mass": (8, 12), "inertia": {"zz": (1.0, 3.0), "xx": (1.5, 2.5)}},
        },
    )
    nominal = unc.nominal_robot()
    truth = two_link.model.copy()
    tdata = truth.createData()
    q, v = _states(two_link, rng, 1)[0]
    jb, nt = unc.joint_bounds(q, v), nominal.terms(q, v)
    best = np.zeros((2, 2))
    for I1, m2, I2 in itertools.product((1.5, 2.5), (8, 12), (1.0, 3.0)):
        truth.inertias[1] = pin.Inertia(10.0, np.array([0.5, 0, 0]), np.diag([2.0, 2.0, I1]))
        truth.inertias[2] = pin.Inertia(m2, np.array([0.25, 0, 0]), np.diag([2.0, 2.0, I2]))
        best = np.maximum(best, np.abs(pin.crba(truth, tdata, q) - nt.M))
    np.testing.assert_allclose(best, jb.dM, atol=1e-9)


@pytest.mark.parametrize("name", ["two_link", "ur5", "panda"])
def test_lumped_never_exceeds_composed(name, request, rng):
    robot = request.getfixturevalue(name)
    unc = Box(robot, rng).uncertainty() if robot.n > 3 else paper_uncertainty(robot, "physical")
    strictly = 0
    for q, v in _states(robot, rng, 30):
        a, b = rng.normal(scale=3, size=robot.n), rng.normal(size=robot.n)
        jb = unc.joint_bounds(q, v)
        composed = jb.dM @ np.abs(a) + jb.dC @ np.abs(b) + jb.dG
        lumped = unc.lumped(q, v, a, b)
        assert np.all(lumped <= composed + 1e-10)
        strictly += np.any(lumped < composed - 1e-6)
    assert strictly > 0  # and it is tighter somewhere


def test_task_space_bounds_sound(two_link, rng):
    """eq 8 bounds the task-space modelling errors of eq 6-7 for sampled parameters."""
    unc = paper_uncertainty(two_link, "physical")
    nominal = unc.nominal_robot()
    truth = two_link.model.copy()
    tdata = truth.createData()
    for q, v in _states(two_link, rng, 20):
        nt = nominal.terms(q, v)
        Jinv = np.linalg.inv(nt.J)
        tb = task_bounds(unc.joint_bounds(q, v), Jinv, nt.Jdot)

        def task_terms(M, C, G):
            Mx = Jinv.T @ M @ Jinv
            return Mx, Jinv.T @ C @ Jinv - Mx @ nt.Jdot @ Jinv, Jinv.T @ G

        Mx0, Cx0, Gx0 = task_terms(nt.M, nt.C, nt.G)
        for m2, I2 in itertools.product(np.linspace(0, 10, 5), np.linspace(0, 2, 5)):
            truth.inertias[2] = pin.Inertia(m2, np.array([0.25, 0, 0]), np.diag([2.0, 2.0, I2]))
            Mx, Cx, Gx = task_terms(
                pin.crba(truth, tdata, q),
                pin.computeCoriolisMatrix(truth, tdata, q, v),
                pin.computeGeneralizedGravity(truth, tdata, q),
            )
            assert np.all(np.abs(Mx - Mx0) <= tb.dM + 1e-9)
            assert np.all(np.abs(Cx - Cx0) <= tb.dC + 1e-9)
            assert np.all(np.abs(Gx - Gx0) <= tb.dG + 1e-9)


def test_worst_case_closed_form():
    W = np.array([[1.0, -2.0], [0.5, 0.0]])
    dl, dh = np.array([-1.0, -0.5]), np.array([2.0, 0.5])
    brute = np.max([np.abs(W @ np.array(v)) for v in itertools.product(*zip(dl, dh))], axis=0)
    np.testing.assert_allclose(worst_case(W, dl, dh), brute)


def test_nominal_and_disturbance(two_link):
    unc = Uncertainty(
        two_link,
        bodies={"link2": {"mass": (0, 10)}},
        nominal={"link2.mass": 7.0},
        disturbance=lambda t: np.array([1.0, 0.5]) * (1 + t),
    )
    assert ri.inertials(unc.nominal_robot())["link2"].mass == pytest.approx(7.0)
    np.testing.assert_allclose(unc.disturbance(1.0), [2.0, 1.0])
    const = Uncertainty(two_link, disturbance=[1.0, 2.0])
    np.testing.assert_allclose(const.disturbance(5.0), [1.0, 2.0])


def test_bad_intervals(two_link):
    err = ri.InertialParameterError
    with pytest.raises(err, match="lo > hi"):
        Uncertainty(two_link, bodies={"link2": {"mass": (10, 5)}})
    with pytest.raises(err, match="negative mass"):
        Uncertainty(two_link, bodies={"link2": {"mass": (-1, 5)}})
    with pytest.raises(err, match="negative mass"):
        Uncertainty(two_link, bodies={"link2": {"mass": "±150%"}})
    with pytest.raises(err, match="triangle|negative principal"):
        Uncertainty(two_link, bodies={"link2": {"inertia": {"zz": (0, 5)}}})
    with pytest.raises(ri.UnknownNameError, match="link2"):
        Uncertainty(two_link, bodies={"link9": {"mass": (0, 1)}})
    with pytest.raises(err, match="unknown entry"):
        Uncertainty(two_link, bodies={"link2": {"inertia": {"zw": (0, 1)}}})
    with pytest.raises(err, match="keys among"):
        Uncertainty(two_link, bodies={"link2": {"masse": (0, 1)}})
    with pytest.raises(ri.ShapeError):
        Uncertainty(two_link, disturbance=[1.0, 2.0, 3.0])
    with pytest.raises(err, match=">= 0"):
        Uncertainty(two_link, disturbance=[-1.0, 2.0])
    with pytest.raises(err, match="outside"):
        Uncertainty(two_link, bodies={"link2": {"mass": (0, 10)}}, nominal={"link2.mass": 11.0})
    with pytest.raises(err, match="cannot read"):
        Uncertainty(two_link, bodies={"link2": {"mass": "lots"}})
    with pytest.raises(ri.UnknownNameError):
        Uncertainty(two_link, payloads=[PayloadUncertainty("hand", mass=(0, 1))])
