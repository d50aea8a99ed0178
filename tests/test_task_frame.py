"""The surface's frame (docs/derivations.md D24): a task space turned by a constant rotation,
checked against the world's quantities turned by hand and by finite differences, and a
contact task on a tilted table run through."""

import functools
import importlib
import math
import warnings

import numpy as np
import pinocchio as pin
import pytest

import oracles
import robust_impedance as ri
from robust_impedance.arm.robot import TaskSpace
from robust_impedance.controllers.contact_task import RELEASE, SLIDE, surface_frame
from robust_impedance.errors import ConfigurationError, RobustImpedanceWarning, TaskSpaceError
from robust_impedance.studies.scenarios.schema import ScenarioError

TILT = math.radians(25.0)
#: The push onto a table tilted 25° about x (down, and toward +y).
PUSH = np.array([0.0, math.sin(TILT), -math.cos(TILT)])


def _frame() -> np.ndarray:
    return surface_frame([0.0, 0.0, -1.0], PUSH)


def test_the_surface_frame_is_the_smallest_rotation_onto_the_normal():
    R = _frame()
    assert np.allclose(R @ R.T, np.eye(3), atol=1e-14) and np.linalg.det(R) == pytest.approx(1.0)
    assert np.allclose(R @ [0.0, 0.0, -1.0], PUSH, atol=1e-14)  # the task axis's push onto the normal
    assert np.allclose(R[:, 0], [1.0, 0.0, 0.0], atol=1e-14)  # the level direction stays
    assert np.allclose(R[:, 1], [0.0, math.cos(TILT), math.sin(TILT)], atol=1e-14)  # y runs up the slope
    assert np.array_equal(surface_frame([0, 0, -1], [0, 0, -2]), np.eye(3))
    rng = np.random.default_rng(3)
    for _ in range(20):  # any pair within 90°: onto, and about their common perpendicular
        a, b = rng.normal(size=3), rng.normal(size=3)
        if a.dot(b) <= 0:
            b = -b
        R = surface_frame(a, b)
        assert np.allclose(R @ (a / np.linalg.norm(a)), b / np.linalg.norm(b), atol=1e-12)
        k = np.cross(a, b)
        assert np.allclose(R @ k, k, atol=1e-12)
    with pytest.raises(ConfigurationError, match="away from the surface"):
        surface_frame([0, 0, -1], [0, 0, 1])
    with pytest.raises(ConfigurationError, match="non-zero"):
        surface_frame([0, 0, 0], [0, 0, 1])


@pytest.mark.parametrize("axes", ["position", "pose", ["x", "y", "z", "rz"]])
def test_the_turned_task_is_the_world_s_turned(axes):
    """x = R_sᵀ p, J = R_sᵀ J_world (the rates by finite differences), F = R_sᵀ F_world, and
    the orientation error R_sᵀ log3(R R_dᵀ)."""
    world = ri.load_robot("panda", frame="panda_hand_tcp", task=axes)
    R_s = _frame()
    turned = world.with_task(task=TaskSpace(world.task.axes, frame=R_s))
    rng = np.random.default_rng(0)
    q = world.neutral() + 0.3 * rng.normal(size=world.n)
    v = rng.normal(size=world.n)
    tw, tt = world.terms(q, v), turned.terms(q, v)
    trans = world.task.translational
    assert np.allclose(tt.x[trans], (R_s.T @ tw.position)[world.task.rows[trans]], atol=1e-14)
    J6 = pin.getFrameJacobian(world.model, world.data, world.frame_id, pin.LOCAL_WORLD_ALIGNED)
    assert np.allclose(tt.J[trans], (R_s.T @ J6[:3])[world.task.rows[trans]], atol=1e-12)
    h = 1e-6
    for i, row in enumerate(turned.task.rows):  # ẋ = J q̇ and ẍ = J q̈ + J̇ q̇ by central differences
        if row >= 3 and not turned.task.partial_rotation:
            continue  # a full orientation's rates are the angular velocity (below)
        xp = turned.terms(q + h * v, v).x
        xm = turned.terms(q - h * v, v).x
        assert (xp[i] - xm[i]) / (2 * h) == pytest.approx(tt.J[i] @ v, abs=1e-6)
    if not turned.task.partial_rotation and turned.task.has_rotation:
        w_world = tw.J[3:] @ v
        assert np.allclose(tt.J[3:] @ v, R_s.T @ w_world, atol=1e-12)
    Jd_fd = (turned.terms(q + h * v, v).J - turned.terms(q - h * v, v).J) / (2 * h)
    assert np.allclose(tt.Jdot, Jd_fd, atol=1e-5)
    F = rng.normal(size=3)
    assert np.allclose(turned.task.force_components(F)[trans], (R_s.T @ F)[turned.task.rows[trans]])
    # the error against a desired pose: zero there, and the world's error turned
    qd = q + 0.05 * rng.normal(size=world.n)
    placement_d = world.forward(qd)
    e_t = turned.task.error_at(tw.position, tw.rotation, turned.task.coordinates(placement_d))
    e_w = world.task.error_at(tw.position, tw.rotation, world.task.coordinates(placement_d))
    assert np.allclose(e_t[trans], (R_s.T @ (tw.position - placement_d.translation))[turned.task.rows[trans]])
    if world.task.has_rotation and not world.task.partial_rotation:
        assert np.allclose(e_t[3:], R_s.T @ e_w[3:], atol=1e-12)
    pd = turned.forward(qd)
    assert np.allclose(turned.task.error_at(pd.translation, pd.rotation, turned.task.coordinates(pd)), 0.0, atol=1e-12)


def test_the_compiled_tick_agrees_with_the_reference_tick_in_a_turned_frame():
    robot = ri.load_robot("panda", frame="panda_hand_tcp", task="pose")
    robot = robot.with_task(task=TaskSpace("pose", frame=_frame()))
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    x0 = robot.task.coordinates(robot.forward(q0))
    imp = ri.DesiredImpedance(np.eye(6) * 2.0, np.eye(6) * 60.0, np.eye(6) * 450.0, np.eye(6),
                              motion=ri.MinimumJerk(x0, x0 + [0.0, 0.03, 0.0, 0.0, 0.0, 0.0], 0.5))  # fmt: skip
    a = ri.VSMRCController(
        robot,
        imp,
        ri.VSMRCConfig(
            ri.compensator_gains(imp, -10.0 * np.eye(6)),
            D=20.0 * np.eye(6),
            eps=0.5,
            boundary_layer=0.05,
            period=1e-3,
            check_loop_rate=False,
        ),
    )
    b = a.fork()
    b.tick = functools.partial(oracles.tick, b)  # compute() calls the plain numpy tick
    rng = np.random.default_rng(1)
    for k in range(20):
        q = q0 + 0.01 * rng.normal(size=7)
        v = 0.1 * rng.normal(size=7)
        F = rng.normal(size=6)
        ta = np.asarray(a.compute(k * 1e-3, q, v, F)[0])
        tb = np.asarray(b.compute(k * 1e-3, q, v, F)[0])
        assert np.allclose(ta, tb, rtol=1e-10, atol=1e-9)
        assert np.allclose(a.state.z, b.state.z, rtol=1e-12, atol=1e-12)


def test_a_frame_must_turn_about_the_axes_a_task_leaves_out():
    about_z = pin.exp3(np.array([0.0, 0.0, 0.4]))
    TaskSpace("planar", frame=about_z)  # a planar task turned in its plane
    with pytest.raises(TaskSpaceError, match="leaves out"):
        TaskSpace("planar", frame=_frame())
    TaskSpace(["x", "y", "z", "rz"], frame=_frame())  # rotation coordinates about the frame's axes
    with pytest.raises(TaskSpaceError, match="rotation matrix"):
        TaskSpace("position", frame=np.ones((3, 3)))
    assert TaskSpace("pose", frame=np.eye(3)).frame is None  # the identity is the world's (no cost)


def _tilted(slide, **task) -> dict:
    data = ri.load_scenario("panda_touch").data
    p = np.array([0.307, 0.0, 0.48687])  # the tool at the start
    env = {**data["environment"], "point": (p + 0.02 * PUSH).tolist(), "normal": PUSH.tolist()}
    return {**data, "environment": env, "task": {**data["task"], "slide": slide, **task}}


def test_a_contact_task_on_a_tilted_table_presses_along_its_normal_and_slides_up_its_slope():
    """panda_touch on a table tilted 25°: done, no contact lost, |F - F_d| <= 1 N from 0.5 s
    after the first contact to the release, the force along the table's normal (the friction
    and the tilt do not leak into it), and the slide 5 cm up the slope in world axes."""
    with warnings.catch_warnings():
        warnings.simplefilter("error", RobustImpedanceWarning)  # no tilt warning: the frame is the surface's
        run = ri.run_scenario(_tilted([0.0, 0.05, 0.0, 0.0, 0.0, 0.0]), progress=False)
    m = run.metrics()
    assert run.status == "completed" and m["outcome"] == "done" and m["bounces"] == 0
    R_s = np.array(run.info.controller.parameters["task_frame"])
    assert np.allclose(R_s, _frame())
    phase, F, F_d = run.series["phase"], run.F, run.F_d
    release = int(np.flatnonzero(phase >= RELEASE)[0])
    held = (run.t >= m["first_contact"] + 0.5) & (np.arange(len(run)) < release)
    assert np.abs(F[held, 2] - F_d[held, 2]).max() <= 1.0
    # the true contact force in world axes is along the table's normal while pressing (friction apart)
    sliding = np.flatnonzero(phase == SLIDE)
    pos = run.series["position"]
    moved = pos[sliding[-1]] - pos[sliding[0]]
    assert np.allclose(moved, 0.05 * R_s[:, 1], atol=1.5e-3)  # up the slope: 2.1 cm higher
    assert moved[2] == pytest.approx(0.05 * math.sin(TILT), abs=1.5e-3)
    depth = (pos[sliding] - pos[sliding[0]]) @ PUSH  # the tool stays on the plane while sliding
    assert np.abs(depth).max() <= 5e-4
    # the replay turns the task's forces and targets back into world axes
    from robust_impedance.viz.meshcat import _desired_position, _world_force

    pressing = np.flatnonzero(phase == 1)[-1]  # the press's last tick, before the slide (no friction)
    Fw = _world_force(run)[pressing]
    assert np.allclose(Fw / np.linalg.norm(Fw), PUSH, atol=2e-3) and np.linalg.norm(Fw) == pytest.approx(10.0, abs=0.1)
    assert np.allclose((_desired_position(run) - pos) @ R_s, -run.e[:, :3], atol=1e-12)


def test_the_world_frame_keeps_the_world_s_axes_and_says_the_tilt():
    with pytest.warns(RobustImpedanceWarning, match="deg from the surface normal"):
        b = ri.build(_tilted([0.05, 0.0, 0.0, 0.0, 0.0, 0.0], frame="world"))
    assert b.reference.task.frame is None


def test_the_task_plans_on_the_surface_it_expects():
    """The expected surface is the task's: a table 10 cm below where [task] point says it is
    ends "no contact" within the default approach distance (twice the expected 2 cm gap, and
    1 cm); the table where it is expected is done."""
    data = ri.load_scenario("panda_touch").data
    expected = {"point": data["environment"]["point"], "normal": data["environment"]["normal"]}
    moved = [0.307, 0.0, 0.36687]
    far = {**data, "environment": {**data["environment"], "point": moved}, "task": {**data["task"], **expected},
           "duration": 5.5}  # fmt: skip
    run = ri.run_scenario(far, progress=False)
    assert run.status == "unfinished" and run.metrics()["outcome"] == "no contact"
    assert run.info.controller.parameters["task"]["approach_distance"] == pytest.approx(0.05, abs=1e-4)
    with pytest.raises(ScenarioError, match="pushes away"):
        ri.build({**far, "task": {**far["task"], "normal": [0.0, 0.0, 1.0]}})
    with pytest.raises(ScenarioError, match="a wall or a table"):
        ri.build({**data, "environment": {"type": "free"}})


def test_a_surface_far_below_is_approached_not_refused():
    """The normal's task error is the gap to the surface, not a tracking error: a table 40 cm
    below the tool (past the envelope's 0.25 m) is approached and the design made on that
    approach (it was refused: the sizing run left the envelope at its first tick, so the
    null-space layer was sized on nothing)."""
    data = ri.load_scenario("panda_touch").data
    far = {**data, "environment": {**data["environment"], "point": [0.307, 0.0, 0.08687]}, "duration": 0.5}
    run = ri.run_scenario(far, progress=False)
    assert run.status == "unfinished" and run.metrics()["outcome"].startswith("unfinished: approach")
    assert run.t[-1] == pytest.approx(0.5)
    assert abs(run.e[-1, 2]) > 0.25  # the gap, still past the envelope's task error


def test_a_refused_design_names_a_landing_too_fast(monkeypatch):
    """A contact task whose design is refused says when its landing is the cause: the impact
    predicted at its approach speed (the scenario's B and M_m, the box's heaviest plant) past
    the allowed one; a landing within it adds nothing."""
    design_cache = importlib.import_module("robust_impedance.studies.scenarios.design_cache")

    def refuse(*args, **kwargs):
        raise ri.ConfigurationError("no scale of the designed gains down to 1/256 holds the loop")

    monkeypatch.setattr(design_cache, "design_and_controller", refuse)
    data = ri.load_scenario("panda_touch").data
    with pytest.raises(ScenarioError) as fast:
        ri.build({**data, "task": {**data["task"], "approach_speed": 0.2}})
    text = str(fast.value)
    assert "approach_speed = 0.2 m/s" in text and "allowed 30 N" in text and "approach slower" in text
    peak = float(text.split("a predicted impact of ")[1].split(" N")[0])
    assert 150.0 < peak < 300.0  # B v + v sqrt(k Λ_n): 60 N + 169 N, Λ_n about 7 kg on the heaviest plant
    with pytest.raises(ScenarioError) as slow:
        ri.build(data)
    assert "1/256" in str(slow.value) and "approach_speed" not in str(slow.value)


def test_the_landing_torque_is_the_weight_and_the_force_through_the_jacobian():
    """landing_torque(q, n, f) = G(q) + Jᵀ n f: the torque that holds the arm still against a
    force f pushing back along -n at the tool, which is Pinocchio's inverse dynamics at rest
    with that external force (a wrench on the frame's joint, about the frame's point)."""
    from robust_impedance.controllers.contact_task import landing_torque

    robot = ri.load_robot("panda", frame="panda_hand_tcp")
    q = np.array([0.1, -0.6, 0.2, -2.2, 0.1, 1.7, 0.6])
    n = np.array([0.2, -0.3, -0.9])
    n /= np.linalg.norm(n)
    model, data = robot.model, robot.model.createData()
    frame = model.frames[robot.frame_id]
    pin.framesForwardKinematics(model, data, q)
    oMf, oMi = data.oMf[robot.frame_id], data.oMi[frame.parentJoint]
    wrench = pin.Force(-8.0 * n, np.cross(oMf.translation, -8.0 * n))  # the surface's push, in world axes
    fext = [pin.Force.Zero() for _ in range(model.njoints)]
    fext[frame.parentJoint] = oMi.actInv(wrench)
    zero = np.zeros(model.nv)
    expected = pin.rnea(model, data, q, zero, zero, fext)
    assert np.allclose(landing_torque(robot, q, n, 8.0), expected, atol=1e-9)


def test_a_landing_past_a_joint_s_effort_is_said_with_the_speed_that_fits():
    """The landing's peak through the Jacobian, the heaviest plant's weight included, past a
    joint's URDF effort: said, naming the joint, with the approach speed whose peak fits (the
    peak scales with the speed); at that speed, nothing to say."""
    build_module = importlib.import_module("robust_impedance.studies.scenarios.build")
    from robust_impedance.controllers.contact_task import ContactTask

    robot = ri.load_robot("panda", frame="panda_hand_tcp")
    q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
    down = np.array([0.0, 0.0, -1.0])
    task = ContactTask(axis=2, force=-10.0, approach_speed=0.1)
    text = build_module._landing_past_effort(robot, q0, down, task, 400.0)
    assert "joint panda_joint" in text and "URDF effort limit" in text
    speed = float(text.split("approach at most about ")[1].split(" m/s")[0])
    assert 0.0 < speed < 0.1
    fits = 400.0 * speed / 0.1 * 0.95  # the peak at 95 % of that speed
    assert build_module._landing_past_effort(robot, q0, down, task, fits) == ""
    assert build_module._landing_past_effort(robot, q0, down, task, 10.0) == ""


def _tiago_on_a_stiff_table(speed: float, corner: str) -> dict:
    """panda_touch's task on the TIAGo arm (../cases: joints not the arm's locked, the torso at
    0.15 m; a 0-1.5 kg tool box and ±20 % on arm_5-7's masses) 2 cm above a flat one-sided
    1e6 N/m table, at ``speed`` [m/s], on the box's ``corner`` ("lower" or "upper")."""
    from robust_impedance.arm.robot import example_robot_data_dir

    urdf = str(example_robot_data_dir() / "tiago_description" / "robots" / "tiago.urdf")
    names = list(pin.buildModelFromUrdf(urdf).names)[1:]
    locked = {n: (0.15 if n == "torso_lift_joint" else 0.0) for n in names if not n.startswith("arm_")}
    q0 = [0.2, -0.3, -1.2, 1.8, 1.57, 0.6, 0.0]
    p = ri.load_robot(urdf, frame="arm_tool_link", locked_joints=locked).forward(np.array(q0)).translation
    bodies = ("arm_5_link", "arm_6_link", "arm_7_link")
    base = ri.load_scenario("panda_touch").data
    return {
        **base,
        "name": "tiago_stiff_table",
        "robot": {"source": urdf, "frame": "arm_tool_link", "task": "pose", "locked_joints": locked},
        "initial": {"q": q0},
        "environment": {
            "type": "elastic", "stiffness": 1e6, "friction": 0.1, "point": (p - [0, 0, 0.02]).tolist(),
            "normal": [0.0, 0.0, -1.0],
        },
        "uncertainty": {
            "parameterization": "physical",
            "bodies": {b: {"mass": "±20%"} for b in bodies},
            "payloads": [{"frame": "arm_tool_link", "mass": [0.0, 1.5]}],
        },
        "plant": {
            "at": "vertex",
            "corner": {n: corner for n in [f"{b}.mass" for b in bodies] + ["payload@arm_tool_link.mass"]},
        },
        "task": {**base["task"], "approach_speed": speed},
        "duration": 3.5,
    }  # fmt: skip


def test_a_landing_that_clips_a_joint_is_designed_for_and_done():
    """The TIAGo arm landing at 30 mm/s on 1e6 N/m (the design's B v_a = 72 N; arm_3 clipped at
    its 17.9 N m effort for a few ticks): the certificate follows the clipped ticks' modes through
    the run (D19) and the design keeps most of its gains (it was refused, or scaled to 0.0087 of
    them where its own run missed the event); on the tool-less light corner, where the clip used
    to be held for good by the anti-windup (D16: "not settled", 73 N of error), the task is done
    and the force within 1 N from 0.5 s after the first contact to the release."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        built = ri.build(_tiago_on_a_stiff_table(0.03, "lower"))
        run = ri.run_scenario(built, progress=False)
    design = next(
        reversed(importlib.import_module("robust_impedance.studies.scenarios.design_cache")._DESIGNS.values())
    )
    assert design.scale > 0.3 and built.controller.D[2, 2] > 300.0  # 0.0087 and 10.3 N s/m before
    assert design.certificate is not None and design.certificate.ok
    m = run.metrics()
    assert m["outcome"] == "done" and run.status == "completed" and m["bounces"] == 0
    assert run.limited.any()  # the landing clips a joint
    released = np.flatnonzero(run.series["phase"] >= RELEASE)[0]
    held = (run.t >= m["first_contact"] + 0.5) & (np.arange(len(run)) < released)
    worst = np.abs(run.F[held, 2] - run.F_d[held, 2]).max()
    assert worst <= 1.0 and m["force_error_held"] == worst  # 5e-4 N measured; the metric is this window's


def test_an_approach_past_the_allowed_impact_is_warned_or_refused_when_asked():
    """An approach_speed whose predicted impact (the box's heaviest plant, the designed B) is
    past the allowed one, 3 |F_d| by default, is warned naming the speed, the impact and the
    speed that fits (at which the impact is not said); ``refuse_impact = true`` refuses it."""
    from dataclasses import replace

    scenario_task = importlib.import_module("robust_impedance.studies.scenarios.scenario_task")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        b = ri.build("panda_touch")
    ctl, scn = b.controller, b.scenario
    args = (b.reference, b.q0, b.environment, b.uncertainty)
    ctl.task = replace(ctl.task, approach_speed=0.2)
    with warnings.catch_warnings(record=True) as said:
        warnings.simplefilter("always")
        scenario_task._predicted(scn, ctl, *args)
    text = next(str(w.message) for w in said if "predicted impact" in str(w.message))
    assert "approach_speed = 0.2 m/s is" in text and "past the allowed 30 N (3 |F_d|, the default)" in text
    fits = float(text.split("approach at most ")[1].split(" m/s")[0])
    assert 0.01 < fits < 0.2
    assert ctl.task.predicted.peak > 30.0
    ctl.task = replace(ctl.task, approach_speed=0.99 * fits)
    with warnings.catch_warnings(record=True) as within:
        warnings.simplefilter("always")
        scenario_task._predicted(scn, ctl, *args)
    assert not any("predicted impact" in str(w.message) for w in within)  # within it: not said
    assert ctl.task.predicted.peak <= 30.0
    strict = ri.load_scenario({**scn.data, "task": {**scn.data["task"], "refuse_impact": True}})
    ctl.task = replace(ctl.task, approach_speed=0.2)
    with warnings.catch_warnings(), pytest.raises(ScenarioError, match="refused: refuse_impact = true"):
        warnings.simplefilter("ignore")  # (the approach force past the press is said before it)
        scenario_task._predicted(strict, ctl, *args)


def test_check_reports_the_task_s_frame(tmp_path, capsys):
    """`check --json` (the fast pre-screen) carries the task's axes and its frame (columns in
    world axes); the text says it; a flat table has none."""
    import json

    from robust_impedance.cli import main
    from robust_impedance.studies.scenarios.schema import dump_toml

    path = tmp_path / "tilted.toml"
    path.write_text(dump_toml({k: v for k, v in _tilted([0.0, 0.05, 0.0, 0.0, 0.0, 0.0]).items() if k != "extends"}))
    assert main(["check", str(path), "--fast", "--json"]) in (0, 1)
    data = json.loads(capsys.readouterr().out)
    assert data["task_axes"] == ["x", "y", "z", "rx", "ry", "rz"]
    assert np.allclose(np.array(data["task_frame"]), _frame())
    main(["check", str(path), "--fast"])
    assert "task frame (the surface's" in capsys.readouterr().out
    assert main(["check", "panda_touch", "--fast", "--json"]) in (0, 1)
    assert json.loads(capsys.readouterr().out)["task_frame"] is None


def test_allowed_impact_takes_the_designed_damping_and_inertia():
    """On a 1e6 N/m table the design raises B and M_m along the normal (300 -> 2400 N s/m, 2 ->
    16 kg): the approach speed from allowed_impact is then taken again with them (and the
    design made again for it), so the predicted landing is the allowed one, not 2x past it."""
    data = ri.load_scenario("panda_touch").data
    task = {k: v for k, v in data["task"].items() if k != "approach_speed"}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        b = ri.build({**data, "environment": {**data["environment"], "stiffness": 1e6},
                      "task": {**task, "allowed_impact": 30.0}})  # fmt: skip
    ctl = b.controller
    i = ctl.task.axis
    B, Mm = ctl.impedance.Bm[i, i], ctl.impedance.Mm[i, i]
    assert B > 300.0 and Mm > 2.0  # raised by the design
    pred = ctl.task.predicted
    assert pred.peak == pytest.approx(30.0, rel=1e-6)
    v = ctl.task.approach_speed
    assert pred.peak == pytest.approx(B * v + v * math.sqrt(1e6 * max(pred.apparent_inertia, Mm)), rel=1e-9)
