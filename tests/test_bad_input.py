# ruff: noqa: E501 - the probe is a table, one case a line
"""Bad input across the public API: each case gets the library's own error (a
RobustImpedanceError naming the value, the key or the file), never a raw traceback from a
dependency, and never silent acceptance."""

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.cli import main
from robust_impedance.studies.scenarios import build

two = ri.paper_arm()
q0 = np.array([-0.5054, 2.0214])
x0 = two.terms(q0, np.zeros(2)).x


def imp(**kw):
    d = dict(Mm=np.eye(2), Bm=40 * np.eye(2), Km=400 * np.eye(2), Kf=np.zeros((2, 2)), motion=ri.Constant(x0))
    d.update(kw)
    return ri.DesiredImpedance(**d)


good = imp()
g = ri.compensator_gains(good, -10 * np.eye(2))
unc = ri.paper_uncertainty(two)


def vs(robot=two, impedance=good, gains=g, uncertainty=None, q0=None, **kw):
    d = dict(D=np.diag([100.0, 100.0]), eps=1.0, boundary_layer=[0.03, 0.05])
    d.update(kw)
    return ri.VSMRCController(robot, impedance, ri.VSMRCConfig(gains, **d), uncertainty, q0)


ctl = vs()
CASES = {
    "load_robot(3)": lambda: ri.load_robot(3),
    "load_robot('')": lambda: ri.load_robot(""),
    "load_robot(dir)": lambda: ri.load_robot("/tmp"),
    "TaskSpace(['x','x'])": lambda: ri.TaskSpace(["x", "x"]),
    "TaskSpace('sphere')": lambda: ri.TaskSpace("sphere"),
    "TaskSpace([1,2])": lambda: ri.TaskSpace([1, 2]),
    "terms q shape": lambda: two.terms([1, 2, 3], [0, 0]),
    "terms q nan": lambda: two.terms([np.nan, 0], [0, 0]),
    "terms q str": lambda: two.terms("ab", [0, 0]),
    "forward q shape": lambda: two.forward([1]),
    "with_task bad frame": lambda: two.with_task(frame="nope"),
    "Uncertainty robot None": lambda: ri.Uncertainty(None),
    "Uncertainty param": lambda: ri.Uncertainty(two, parameterization="exact"),
    "Uncertainty mass str": lambda: ri.Uncertainty(two, bodies={"link2": {"mass": "heavy"}}),
    "Uncertainty mass neg": lambda: ri.Uncertainty(two, bodies={"link2": {"mass": (-1, 2)}}),
    "Uncertainty spec list": lambda: ri.Uncertainty(two, bodies={"link2": ["mass"]}),
    "Uncertainty key": lambda: ri.Uncertainty(two, bodies={"link2": {"masss": (0, 1)}}),
    "Uncertainty nominal out": lambda: ri.Uncertainty(
        two, bodies={"link2": {"mass": (0, 10)}}, nominal={"link2.mass": 20}
    ),
    "Uncertainty nominal name": lambda: ri.Uncertainty(two, bodies={"link2": {"mass": (0, 10)}}, nominal={"x": 2}),
    "Uncertainty disturbance shape": lambda: ri.Uncertainty(two, disturbance=[1, 2, 3]),
    "Uncertainty disturbance neg": lambda: ri.Uncertainty(two, disturbance=[-1, 2]),
    "Uncertainty disturbance str": lambda: ri.Uncertainty(two, disturbance="big"),
    "Uncertainty inertia entry": lambda: ri.Uncertainty(two, bodies={"link2": {"inertia": {"qq": (0, 1)}}}),
    "Uncertainty inertia nonphys": lambda: ri.Uncertainty(two, bodies={"link2": {"inertia": {"zz": (0, 100)}}}),
    "Payload frame": lambda: ri.Uncertainty(two, payloads=[ri.PayloadUncertainty("nope", mass=(0, 1))]),
    "Payload base frame": lambda: ri.Uncertainty(two, payloads=[ri.PayloadUncertainty("universe", mass=(0, 1))]),
    "perturbed set bad": lambda: ri.perturbed(two, set={"link2": 3}),
    "perturbed scale neg": lambda: ri.perturbed(two, scale={"link2": -1}),
    "perturbed scale str": lambda: ri.perturbed(two, scale={"link2": "x"}),
    "perturbed payload mass neg": lambda: ri.perturbed(two, payload=[ri.Payload("tip", mass=-1)]),
    "perturbed payload mass str": lambda: ri.perturbed(two, payload=[ri.Payload("tip", mass="x")]),
    "perturbed body name": lambda: ri.perturbed(two, scale={"nope": 2}),
    "imp Mm shape": lambda: imp(Mm=np.eye(3)),
    "imp Mm not spd": lambda: imp(Mm=-np.eye(2)),
    "imp Bm neg": lambda: imp(Bm=-np.eye(2)),
    "imp Km neg": lambda: imp(Km=-np.eye(2)),
    "imp Bm nan": lambda: imp(Bm=np.full((2, 2), np.nan)),
    "imp motion not traj": lambda: imp(motion=[1, 2]),
    "imp force dim": lambda: imp(force=ri.Constant([1, 2, 3])),
    "imp Mm str": lambda: imp(Mm="big"),
    "gains A pos": lambda: ri.compensator_gains(good, np.eye(2)),
    "gains F2 sing": lambda: ri.compensator_gains(good, -np.eye(2), F2=np.zeros((2, 2))),
    "gains A shape": lambda: ri.compensator_gains(good, -np.eye(3)),
    "vs D neg": lambda: vs(D=-np.eye(2)),
    "vs D str": lambda: vs(D="x"),
    "vs eps neg": lambda: vs(eps=-1),
    "vs eps str": lambda: vs(eps="big"),
    "vs eps nan": lambda: vs(eps=float("nan")),
    "vs layer 3": lambda: vs(boundary_layer=[0.1, 0.1, 0.1]),
    "vs layer neg": lambda: vs(boundary_layer=-1),
    "vs layer str": lambda: vs(boundary_layer="wide"),
    "vs bound": lambda: vs(bound="tight", uncertainty=unc),
    "vs period 0": lambda: vs(period=0),
    "vs period nan": lambda: vs(period=float("nan")),
    "vs period str": lambda: vs(period="1ms"),
    "vs z0": lambda: vs(z0="middle"),
    "vs z0 shape": lambda: vs(z0=[1, 2, 3]),
    "vs posture shape": lambda: vs(posture=[1]),
    "vs null_damping nan": lambda: vs(null_damping=float("nan")),
    "vs gains wrong": lambda: vs(gains=(1, 2)),
    "vs uncertainty wrong": lambda: vs(uncertainty="box"),
    "vs robot wrong": lambda: vs(robot="two"),
    "vs impedance wrong": lambda: vs(impedance=None),
    "vs min_sv neg": lambda: vs(min_singular_value=-1),
    "nominal period 0": lambda: ri.NominalImpedanceController(two, good, period=0),
    "nominal damping nan": lambda: ri.NominalImpedanceController(two, good, posture_damping=float("nan")),
    "nominal posture shape": lambda: ri.NominalImpedanceController(two, good, posture=[1, 2, 3]),
    "compute t nan": lambda: ctl.compute(float("nan"), q0, [0, 0]),
    "compute t str": lambda: ctl.compute("now", q0, [0, 0]),
    "compute q shape": lambda: ctl.compute(0.0, [1, 2, 3], [0, 0]),
    "compute v nan": lambda: ctl.compute(0.0, q0, [np.nan, 0]),
    "compute F shape": lambda: ctl.compute(0.0, q0, [0, 0], F=[1, 2, 3]),
    "compute F str": lambda: ctl.compute(0.0, q0, [0, 0], F="x"),
    "reset q shape": lambda: ctl.reset(0.0, [1], [0, 0]),
    "elastic point 2": lambda: ri.ElasticWall(point=[1, 0], normal=[1, 0, 0], stiffness=1000),
    "elastic normal 0": lambda: ri.ElasticWall(point=[1, 0, 0], normal=[0, 0, 0], stiffness=1000),
    "elastic stiffness 0": lambda: ri.ElasticWall(point=[1, 0, 0], normal=[1, 0, 0], stiffness=0),
    "elastic stiffness str": lambda: ri.ElasticWall(point=[1, 0, 0], normal=[1, 0, 0], stiffness="hard"),
    "elastic friction neg": lambda: ri.ElasticWall(point=[1, 0, 0], normal=[1, 0, 0], stiffness=1, friction=-1),
    "elastic point str": lambda: ri.ElasticWall(point="here", normal=[1, 0, 0], stiffness=1),
    "rigid bilateral str": lambda: ri.RigidWall(point=[1, 0, 0], normal=[1, 0, 0], bilateral="yes"),
    "rigid baumgarte neg": lambda: ri.RigidWall(point=[1, 0, 0], normal=[1, 0, 0], baumgarte=-1),
    "sim duration 0": lambda: ri.simulate(two, ctl, ri.RunOptions(duration=0)),
    "sim duration nan": lambda: ri.simulate(two, ctl, ri.RunOptions(duration=float("nan"))),
    "sim duration str": lambda: ri.simulate(two, ctl, ri.RunOptions(duration="1s")),
    "sim substeps 0": lambda: ri.simulate(
        two, ctl, ri.RunOptions(duration=0.01), integration=ri.Integration(substeps=0)
    ),
    "sim substeps 1.7": lambda: ri.simulate(
        two, ctl, ri.RunOptions(duration=0.01), integration=ri.Integration(substeps=1.7)
    ),
    "sim controller wrong": lambda: ri.simulate(two, "vsmrc", ri.RunOptions(duration=0.01)),
    "sim plant wrong": lambda: ri.simulate("two", ctl, ri.RunOptions(duration=0.01)),
    "sim q0 shape": lambda: ri.simulate(two, ctl, ri.RunOptions(duration=0.01, q0=[1, 2, 3])),
    "sim v0 nan": lambda: ri.simulate(two, ctl, ri.RunOptions(duration=0.01, q0=q0, v0=[np.nan, 0])),
    "sim noise neg": lambda: ri.simulate(
        two, ctl, ri.RunOptions(duration=0.01, q0=q0, faults=ri.Faults(force_noise=-1))
    ),
    "sim bias shape": lambda: ri.simulate(
        two, ctl, ri.RunOptions(duration=0.01, q0=q0, faults=ri.Faults(force_bias=[1, 2, 3]))
    ),
    "sim env wrong": lambda: ri.simulate(two, ctl, ri.RunOptions(duration=0.01, q0=q0), environment="wall"),
    "sim dims": lambda: ri.simulate(ri.load_robot("ur5"), ctl, ri.RunOptions(duration=0.01)),
    "sim max_speed 0": lambda: ri.simulate(
        two, ctl, ri.RunOptions(duration=0.01, q0=q0), integration=ri.Integration(max_speed=0)
    ),
    "sim metadata wrong": lambda: ri.simulate(two, ctl, ri.RunOptions(duration=0.01, q0=q0, metadata=[1, 2])),
    "sim seed str": lambda: ri.simulate(two, ctl, ri.RunOptions(duration=0.01, q0=q0, faults=ri.Faults(seed="x"))),
    "minjerk duration 0": lambda: ri.MinimumJerk([0], [1], 0),
    "minjerk shapes": lambda: ri.MinimumJerk([0, 1], [1], 1.0),
    "minjerk nan": lambda: ri.MinimumJerk([np.nan], [1], 1.0),
    "constant nan": lambda: ri.Constant([np.nan]),
    "constant str": lambda: ri.Constant("x"),
    "run load dir": lambda: ri.Run.load("/tmp"),
    "run load missing": lambda: ri.Run.load("/tmp/none.npz"),
    "scenario unknown": lambda: ri.load_scenario("nosuch"),
    "scenario file missing": lambda: ri.load_scenario("/tmp/nosuch.toml"),
    "scenario dict bad": lambda: ri.load_scenario({"duration": 1}),
    "build controller kind": lambda: build("paper_elastic", controller="best"),
    "build plant kind": lambda: build("paper_elastic", plant="ideal"),
    "run_scenario duration": lambda: ri.run_scenario("paper_elastic", duration=-1),
    "hybrid axes": lambda: ri.hybrid_impedance(
        2, [5], 1000, 1.0, ri.Constant([0]), ri.Constant([0]), (1, 1, 1), (1, 1, 1)
    ),
    "hybrid stiffness": lambda: ri.hybrid_impedance(
        2, [0], -1, 1.0, ri.Constant([0]), ri.Constant([0]), (1, 1, 1), (1, 1, 1)
    ),
    "inertials bad": lambda: ri.inertials("two"),
    # RunOptions: every field checked where it is given (they were accepted, then failed late)
    "options scenario int": lambda: ri.RunOptions(scenario=5),
    "options settle nan": lambda: ri.RunOptions(settle_time=float("nan")),
    "options settle negative": lambda: ri.RunOptions(settle_time=-1.0),
    "options settle past the end": lambda: ri.RunOptions(duration=1.0, settle_time=1.5),
    "options progress str": lambda: ri.RunOptions(progress="yes"),
    "options loop_check str": lambda: ri.RunOptions(loop_check="no"),
    "options journal int": lambda: ri.RunOptions(journal=3),
    # runs whose record cannot be: a year at 1 kHz (it was numpy's raw MemoryError), one tick
    "sim a duration past memory": lambda: ri.simulate(two, vs(), ri.RunOptions(duration=1e9, q0=q0)),
    "sim a duration under the period": lambda: ri.simulate(two, vs(), ri.RunOptions(duration=1e-6, q0=q0)),
    # the stated box's sub-box: reversed, NaN, unknown
    "sub_box reversed": lambda: _sub_box(_unc(), {"link2.mass": [5.0, 1.0]}),
    "sub_box nan": lambda: _sub_box(_unc(), {"link2.mass": [float("nan"), 1.0]}),
    "sub_box arrays reversed": lambda: _sub_box(_unc(), (np.array([5.0, 0.0]), np.array([1.0, 2.0]))),
    "sub_box arrays shape": lambda: _sub_box(_unc(), (np.zeros(3), np.ones(3))),
    "sub_box str": lambda: _sub_box(_unc(), "all"),
    # a contact task's force that pushes away, beside a force profile, and its guards
    "task pushes away": lambda: ri.build(_touch(task={"force": 10.0})),
    "task with a force profile": lambda: ri.build(
        _touch(impedance={"force": {"profile": "constant", "value": [-5.0]}})
    ),
    "task rotational axis": lambda: ri.build(_touch(task={"axis": "rz"})),
    "task approach distance negative": lambda: ri.build(_touch(task={"approach_distance": -0.01})),
    "task settle limit zero": lambda: ri.build(_touch(task={"settle_limit": 0.0})),
    "task side force limit str": lambda: ri.build(_touch(task={"side_force_limit": "x"})),
    "unset without extends": lambda: ri.build({**ri.load_scenario("paper_elastic").data, "unset": ["plant"]}),
    "unset not a list": lambda: ri.build({"extends": "paper_elastic", "unset": "plant"}),
    "unset a missing key": lambda: ri.build({"extends": "paper_elastic", "unset": ["task.axis"]}),
    # values that numpy or the parsers took or dropped: each the library's error naming it
    "complex q0": lambda: ri.simulate(two, vs(), ri.RunOptions(duration=0.01, q0=np.array([1 + 1j, 0.5]))),
    "complex q compute": lambda: vs().compute(0.0, np.array([1 + 1j, 0.5]), np.zeros(2), np.zeros(2)),
    "q a string": lambda: vs().compute(0.0, "ab", np.zeros(2), np.zeros(2)),
    "plant scale a string": lambda: ri.build(
        {**ri.load_scenario("panda_wall").data, "plant": {"scale": {"panda_link7": {"mass": "x"}}}}
    ),
    "plant scale a bool": lambda: ri.build(
        {**ri.load_scenario("panda_wall").data, "plant": {"scale": {"panda_link7": {"mass": True}}}}
    ),
    "metadata not JSON": lambda: ri.RunOptions(metadata={"a": object()}),
    "urdf revolute without limit": lambda: ri.load_robot(_bad_urdf("limit"), frame="tip"),
    "urdf nan origin": lambda: ri.load_robot(_bad_urdf("nan"), frame="tip"),
    "urdf short origin": lambda: ri.load_robot(_bad_urdf("short"), frame="tip"),
}


def _bad_urdf(kind):
    """The paper arm's URDF with one defect, in a temporary file."""
    import tempfile
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "urdf/planar_two_link.urdf").read_text()
    if kind == "limit":
        text = text.replace('<limit lower="-3.14159" upper="3.14159" effort="1000" velocity="10"/>', "", 1)
    elif kind == "nan":
        text = text.replace('<origin xyz="1.0 0 0" rpy="0 0 0"/>', '<origin xyz="nan 0 0" rpy="0 0 0"/>', 1)
    else:
        text = text.replace('<origin xyz="1.0 0 0" rpy="0 0 0"/>', '<origin xyz="1.0 0" rpy="0 0 0"/>', 1)
    path = Path(tempfile.mkdtemp()) / f"arm_{kind}.urdf"
    path.write_text(text)
    return str(path)


def _unc():
    return ri.build("paper_elastic").uncertainty


def _sub_box(unc, spec):
    from robust_impedance.arm.bounds import sub_box

    return sub_box(unc, spec)


def _touch(**sections):
    data = ri.load_scenario("panda_touch").data
    return {**data, **{name: {**data[name], **values} for name, values in sections.items()}}


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_is_the_library_error(name):
    with pytest.raises(ri.RobustImpedanceError) as info:
        CASES[name]()
    assert str(info.value)  # says what is wrong


def _pe(**sections):
    """paper_elastic with some sections' keys replaced (a non-dict value replaces the key)."""
    data = ri.load_scenario("paper_elastic").data
    out = dict(data)
    for k, v in sections.items():
        out[k] = {**data.get(k, {}), **v} if isinstance(v, dict) else v
    return out


def _load_bytes(content: bytes):
    import tempfile
    from pathlib import Path

    path = Path(tempfile.mkdtemp()) / "run.npz"
    path.write_bytes(content)
    return ri.Run.load(path)


#: Probes over the scenario file's sections and Run.load (each must get the library's error).
SURFACES = {
    "toml duration str": lambda: ri.build(_pe(duration="long")),
    "toml duration negative": lambda: ri.build(_pe(duration=-1.0)),
    "toml settle_time str": lambda: ri.build(_pe(settle_time="x")),
    "toml robot frame unknown": lambda: ri.build(_pe(robot={"frame": "nosuch"})),
    "toml robot task unknown": lambda: ri.build(_pe(robot={"task": "yaw"})),
    "toml initial q short": lambda: ri.build(_pe(initial={"q": [0.1]})),
    "toml initial q nan": lambda: ri.build(_pe(initial={"q": [float("nan"), 0.1]})),
    "toml environment stiffness negative": lambda: ri.build(_pe(environment={"stiffness": -5.0})),
    "toml environment normal zero": lambda: ri.build(_pe(environment={"normal": [0.0, 0.0, 0.0]})),
    "toml environment type": lambda: ri.build(_pe(environment={"type": "glass"})),
    "toml environment friction negative": lambda: ri.build(_pe(environment={"friction": -0.1})),
    "toml controller period 0": lambda: ri.build(_pe(controller={"period": 0.0})),
    "toml controller type": lambda: ri.build(_pe(controller={"type": "pid"})),
    "toml controller A too long": lambda: ri.build(_pe(controller={"A": [1.0, 2.0, 3.0]})),
    "toml controller bound": lambda: ri.build(_pe(controller={"bound": "tight"})),
    "toml controller certify str": lambda: ri.build(_pe(controller={"certify": "all"})),
    "toml impedance Mm negative": lambda: ri.build(_pe(impedance={"Mm": [-1.0, 1.0]})),
    "toml impedance form": lambda: ri.build(_pe(impedance={"form": "soft"})),
    "toml uncertainty mass str": lambda: ri.build(_pe(uncertainty={"bodies": {"link2": {"mass": "lots"}}})),
    "toml uncertainty body unknown": lambda: ri.build(_pe(uncertainty={"bodies": {"link9": {"mass": "±20%"}}})),
    "toml uncertainty reversed": lambda: ri.build(_pe(uncertainty={"bodies": {"link2": {"mass": [10.0, 0.0]}}})),
    "toml faults drop_rate 2": lambda: ri.build(_pe(faults={"drop_rate": 2.0})),
    "toml faults delay negative": lambda: ri.build(_pe(faults={"sensing_delay": -1})),
    "toml faults unknown key": lambda: ri.build(_pe(faults={"noise": 1.0})),
    "toml simulation substeps 0": lambda: ri.build(_pe(simulation={"substeps": 0})),
    "toml envelope negative": lambda: ri.build(_pe(envelope={"task_error": -1.0})),
    "toml plant at unknown": lambda: ri.build(_pe(plant={"at": "corner"})),
    "toml plant payload without frame": lambda: ri.build(_pe(plant={"payload": [{"mass": 1.0}]})),
    "toml extends unknown": lambda: ri.build({"extends": "nosuch"}),
    "toml extends a number": lambda: ri.build({"extends": 5}),
    "toml unknown section": lambda: ri.build({**ri.load_scenario("paper_elastic").data, "gizmo": {}}),
    "load an empty file": lambda: _load_bytes(b""),
    "load text": lambda: _load_bytes(b"hello"),
    "load a journal's magic alone": lambda: _load_bytes(b"RI-JOURNAL-1\n"),
    "load a journal with a bad header": lambda: _load_bytes(b"RI-JOURNAL-1\n" + (5).to_bytes(8, "little") + b"{{{{{"),
    "load a folder": lambda: ri.Run.load("."),
    "load a number": lambda: ri.Run.load(5),
}


@pytest.mark.parametrize("name", list(SURFACES))
def test_each_surface_refuses_with_the_library_s_error(name):
    with pytest.raises(ri.RobustImpedanceError) as info:
        SURFACES[name]()
    assert str(info.value)


def test_a_one_tick_run_has_metrics(tmp_path):
    run = ri.simulate(two, vs(), ri.RunOptions(duration=1e-3, q0=q0, progress=False))
    assert len(run) == 2 and run.metrics()["status"] == "completed"
    assert ri.Run(run.series, info=run.info).truncated(1).metrics() == {"ticks": 1, "status": "completed"}


@pytest.mark.parametrize(
    ("argv", "message"),
    [
        (["run", "nosuch_scenario"], "unknown scenario"),
        (["run", "{tmp}/missing.toml"], "not found"),
        (["run", "{tmp}/bad.toml"], "not valid TOML"),
        (["view", "{tmp}/empty.npz", "--no-browser"], "damaged or not a robust_impedance run file"),
        (["view", "{tmp}/missing.npz", "--no-browser"], "run file not found"),
        (["run", "paper_elastic", "--duration", "-1", "--out", "{tmp}/o", "--quiet"], "duration"),
    ],
)
def test_cli_bad_input_exits_2_with_one_line(tmp_path, capsys, argv, message):
    (tmp_path / "bad.toml").write_text("duration = = 3")
    (tmp_path / "empty.npz").write_bytes(b"")
    code = main([a.replace("{tmp}", str(tmp_path)) for a in argv])
    err = capsys.readouterr().err
    assert code == 2 and message in err and "Traceback" not in err


def test_plant_set_takes_inertia_components_and_names_a_bad_one():
    data = ri.scenarios.load_scenario("paper_elastic").data
    b = ri.scenarios.build({**data, "plant": {"set": {"link2": {"mass": 2.0, "inertia": {"zz": 0.3}}}}})
    body = b.plant.model.inertias[b.plant.model.getJointId("joint2")]
    assert body.mass == 2.0 and abs(body.inertia[2, 2] - 0.3) < 1e-12
    with pytest.raises(ri.ConfigurationError, match="unknown component 'zzz'; valid: xx, yy, zz"):
        ri.scenarios.build({**data, "plant": {"set": {"link2": {"inertia": {"zzz": 0.3}}}}})
    with pytest.raises(ri.ConfigurationError, match=r"inertia \[kg m\^2\] a 3x3 matrix or components"):
        ri.scenarios.build({**data, "plant": {"set": {"link2": {"inertia": "heavy"}}}})


def test_issue_24_inputs_that_leaked_raw_errors(two_link):
    """A bias that is not numbers, a disturbance of the wrong size (in Python and in a
    scenario), and reading ages a check cannot take: the library's own error, naming the value."""
    with pytest.raises(ri.ConfigurationError, match="force_bias"):
        ri.Faults(force_bias="x")
    b = ri.build("paper_elastic")
    with pytest.raises(ri.ConfigurationError, match="2 finite joint torques"):
        ri.simulate(
            b.plant,
            b.controller,
            ri.RunOptions(duration=0.01, q0=b.q0),
            environment=b.environment,
            integration=ri.Integration(disturbance=lambda t: np.zeros(3)),
        )
    with pytest.raises(ri.ConfigurationError, match="function of t"):
        ri.simulate(
            b.plant,
            b.controller,
            ri.RunOptions(duration=0.01, q0=b.q0),
            environment=b.environment,
            integration=ri.Integration(disturbance=3.0),
        )
    data = ri.load_scenario("paper_elastic").data
    with pytest.raises(ri.ConfigurationError, match=r"\[simulation\] disturbance.*one per joint"):
        ri.build({**data, "simulation": {"disturbance": {"amplitude": [1.0, 2.0, 3.0]}}})
    for delay, match in (("1", "delay must be"), (0, "delay must be"), (2.5, "delay must be"), (100000, "to 1000")):
        with pytest.raises(ri.ConfigurationError, match=match):
            ri.check_scenario(b, delay=delay)
    with pytest.raises(ri.ConfigurationError, match="state_delay must be"):
        ri.check_scenario(b, state_delay=-1)


# ---------------------------------------------------------------------- run files (#24)
@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    """A short paper_elastic run on disk, and a writer of altered copies of it."""
    folder = tmp_path_factory.mktemp("runs")
    path = ri.run_scenario("paper_elastic", duration=0.05, progress=False).save(folder / "good.npz")

    def altered(name, change=None, info=None, drop=()):
        with np.load(path, allow_pickle=False) as npz:
            data = {k: npz[k] for k in npz.files if k not in drop}
        if change:
            data.update(change(data))
        if info is not None:
            import json

            data["__info__"] = np.array(json.dumps(info(json.loads(str(data["__info__"])))))
        out = folder / f"{name}.npz"
        np.savez(out, **data)
        return out

    return path, altered


def test_run_files_whose_series_do_not_fit_are_refused_at_load(saved):
    """q 3 wide beside a 2-wide v, e 1 wide on a 2-axis task, t decreasing, F_d missing, an
    info of the wrong type: each a RunFileError naming what is wrong (they loaded and gave
    metrics, or raised AttributeError / KeyError)."""
    _, altered = saved
    cases = {
        "q3": (dict(change=lambda d: {"q": np.hstack([d["q"], d["q"][:, :1]])}), r"v must be \(ticks, 3 joints"),
        "e1": (dict(change=lambda d: {"e": d["e"][:, :1]}), r"e must be \(ticks, 2 task axes"),
        "t_back": (dict(change=lambda d: {"t": d["t"][::-1].copy()}), "not finite and increasing"),
        "t_nan": (dict(change=lambda d: {"t": np.where(d["t"] > 0.02, np.nan, d["t"])}), "not finite"),
        "no_F_d": (dict(drop=("F_d",)), r"missing series \['F_d'\]"),
        "short": (dict(change=lambda d: {"tau": d["tau"][:-3]}), "unequal lengths"),
        "info_type": (dict(info=lambda i: {**i, "controller": "vsmrc"}), "its info is not a run's"),
        "info_axes": (dict(info=lambda i: {**i, "task_axes": 5}), "its info is not a run's"),
    }
    for name, (how, match) in cases.items():
        with pytest.raises(ri.RunFileError, match=match):
            ri.Run.load(altered(name, **how))


def test_view_of_runs_that_cannot_be_drawn_says_why(saved, tmp_path, capsys):
    """view of a 0-tick run (IndexError), of a run wider than its arm (inside Pinocchio), to
    an --html under a file, onto a folder or into an unwritable place: exit 2, one line."""
    path, altered = saved
    zero = ri.Run.load(path).truncated(0).save(tmp_path / "zero.npz")
    wide = altered("wide", change=lambda d: {k: np.hstack([d[k], d[k][:, :1]]) for k in d if k in _JOINT_SERIES})
    (tmp_path / "file").write_text("x")
    (tmp_path / "folder.html").mkdir()
    locked = tmp_path / "locked"
    locked.mkdir()
    locked.chmod(0o500)
    cases = [
        ([str(zero)], "no tick"),
        ([str(wide)], "does not fit its arm 'planar_two_link': q has shape"),
        ([str(path), "--html", str(tmp_path / "file" / "r.html")], "cannot write the replay"),
        ([str(path), "--html", str(tmp_path / "folder.html")], "it is a folder"),
    ]
    import os

    if os.geteuid() != 0:  # root writes anywhere
        cases.append(([str(path), "--html", str(locked / "r.html")], "cannot write"))
    for args, match in cases:
        assert main(["view", *args, "--no-browser"]) == 2, args
        err = capsys.readouterr().err
        assert match in err and "Traceback" not in err and err.count("\n") == 1, err


_JOINT_SERIES = ("q", "v", "tau", "robust", "tau_cmd", "limited", "q_meas", "v_meas")


def test_view_compares_runs_of_two_arms_each_on_its_own_model(saved, tmp_path, capsys):
    path, _ = saved
    panda = ri.run_scenario("panda_wall", duration=0.02, progress=False).save(tmp_path / "panda.npz")
    html = tmp_path / "both.html"
    assert main(["view", str(path), "--compare", str(panda), "--html", str(html), "--no-browser"]) == 0
    assert html.read_text().rstrip().endswith("</html>")
    from robust_impedance.viz.meshcat import _replay_models

    runs = [ri.Run.load(path), ri.Run.load(panda)]
    assert [model.nq for model, _ in _replay_models(runs)] == [2, 7]  # each on its own arm


# ---------------------------------------------------------------------- the probe of #24
def _probe_cases(folder):
    """Bad inputs over the newest surfaces (the certificate, the loop's stages, the controller
    state, the run files and records): each must raise the library's own error."""
    import math

    from robust_impedance.loop import certificate as C
    from robust_impedance.loop import stages as S
    from robust_impedance.loop.plants import PinocchioPlant
    from robust_impedance.loop.record import Recorder, Run, RunInfo

    text = folder / "notes.txt"
    text.write_text("not a run")
    b = ri.build("paper_elastic")
    ctl, plant, env, robot = b.controller, b.plant, b.environment, b.nominal
    q0 = b.q0
    unc = b.uncertainty
    pp = PinocchioPlant(robot, env, max_step=5e-4)
    loop = C.TickMap(pp, ctl.fork())
    loop.start(q0, None)
    pt = loop.point(0.0)
    good_run = ri.run_scenario("paper_elastic", duration=0.02, progress=False)
    st = ctl.snapshot()

    P = {}
    # --- certificate
    P["TickMap(plant=None)"] = lambda: C.TickMap(None, ctl.fork())
    P["TickMap(plant=Robot)"] = lambda: C.TickMap(robot, ctl.fork())
    P["TickMap(other arm plant)"] = lambda: C.TickMap(PinocchioPlant(ri.load_robot("ur5")), ctl.fork())
    P["TickMap(controller=None)"] = lambda: C.TickMap(pp, None)
    P["TickMap delays=(-1,0)"] = lambda: C.TickMap(pp, ctl.fork(), (-1, 0))
    P["TickMap delays='ab'"] = lambda: C.TickMap(pp, ctl.fork(), "ab")
    P["TickMap delays=(1.5,0)"] = lambda: C.TickMap(pp, ctl.fork(), (1.5, 0))
    P["TickMap delays=(10**9,0)"] = lambda: C.TickMap(pp, ctl.fork(), (10**9, 0))
    P["TickMap.start q0 wrong size"] = lambda: C.TickMap(pp, ctl.fork()).start(np.zeros(3), None)
    P["TickMap.start q0 nan"] = lambda: C.TickMap(pp, ctl.fork()).start(np.array([np.nan, 0.0]), None)
    P["TickMap.start v0 wrong size"] = lambda: C.TickMap(pp, ctl.fork()).start(q0, np.zeros(5))
    P["TickMap.start q0 str"] = lambda: C.TickMap(pp, ctl.fork()).start("ab", None)
    P["TickMap.tick t nan"] = lambda: loop.tick(math.nan)
    P["TickMap.with_vector wrong size"] = lambda: loop.with_vector(pt, np.zeros(3))
    P["TickMap.with_vector nan"] = lambda: loop.with_vector(pt, np.full(loop.vector(pt).size, np.nan))
    P["TickMap.restore None"] = lambda: loop.restore(None)
    P["TickMap.restore str"] = lambda: loop.restore("point")
    P["TickMap.jacobian rel_step 0"] = lambda: loop.jacobian(pt, rel_step=0.0)
    P["TickMap.jacobian rel_step -1"] = lambda: loop.jacobian(pt, rel_step=-1.0)
    P["TickMap.jacobian rel_step nan"] = lambda: loop.jacobian(pt, rel_step=math.nan)
    P["TickMap.jacobian rel_step 'x'"] = lambda: loop.jacobian(pt, rel_step="x")
    P["split_modes([])"] = lambda: C.split_modes(np.array([]))
    P["split_modes nan"] = lambda: C.split_modes(np.array([np.nan]))
    P["split_modes str"] = lambda: C.split_modes("ab")
    P["box_plants(unc, box wrong shape)"] = lambda: C.box_plants(unc, (np.zeros(1), np.ones(1)))
    P["box_plants(unc, box lo>hi)"] = lambda: C.box_plants(unc, (np.ones(2) * 5, np.zeros(2)))
    P["box_plants(unc, box str)"] = lambda: C.box_plants(unc, "box")
    P["box_plants(unc, limit 0)"] = lambda: C.box_plants(unc, None, limit=0)
    P["box_plants(unc, limit -3)"] = lambda: C.box_plants(unc, None, limit=-3)
    P["box_plants('unc')"] = lambda: C.box_plants("unc", None)
    K = C.CertificateCase
    P["certify(controller=None)"] = lambda: C.certify(None, K(robot, q0, [], env))
    P["certify(model=None)"] = lambda: C.certify(ctl, K(None, q0, [], env))
    P["certify(q0 wrong size)"] = lambda: C.certify(ctl, K(robot, np.zeros(3), [], env))
    P["certify(q0 nan)"] = lambda: C.certify(ctl, K(robot, np.array([np.nan, 0]), [], env))
    P["certify(duration -1)"] = lambda: C.certify(ctl, K(robot, q0, [], env, duration=-1.0))
    P["certify(duration nan)"] = lambda: C.certify(ctl, K(robot, q0, [], env, duration=math.nan))
    P["certify(duration 'x')"] = lambda: C.certify(ctl, K(robot, q0, [], env, duration="x"))
    P["certify(substeps 0)"] = lambda: C.certify(ctl, K(robot, q0, [], env, duration=0.01, substeps=0))
    P["certify(substeps -2)"] = lambda: C.certify(ctl, K(robot, q0, [], env, duration=0.01, substeps=-2))
    P["certify(substeps 1.5)"] = lambda: C.certify(ctl, K(robot, q0, [], env, duration=0.01, substeps=1.5))
    P["certify(points -1)"] = lambda: C.certify(ctl, K(robot, q0, [], env, duration=0.01), points=-1)
    P["certify(points 'x')"] = lambda: C.certify(ctl, K(robot, q0, [], env, duration=0.01), points="x")
    P["certify(points [1,2])"] = lambda: C.certify(ctl, K(robot, q0, [], env, duration=0.01), points=[1, 2])
    P["certify(plants [1])"] = lambda: C.certify(ctl, K(robot, q0, [1], env, duration=0.01))
    P["certify(plants other arm)"] = lambda: C.certify(
        ctl, K(robot, q0, [("ur5", ri.load_robot("ur5"), True)], env, duration=0.01)
    )
    P["certify(environment 'wall')"] = lambda: C.certify(ctl, K(robot, q0, [], "wall", duration=0.01))
    P["certify(delays (-1,0))"] = lambda: C.certify(ctl, K(robot, q0, [], env, duration=0.01, delays=(-1, 0)))
    P["certify(case 'x')"] = lambda: C.certify(ctl, "x")
    P["certify(case, extra positional)"] = lambda: C.certify(ctl, K(robot, q0), 3)
    P["certified_scale(margin 0)"] = lambda: C.certified_scale(ctl, K(robot, q0, [], env, duration=0.01), margin=0.0)
    P["certified_scale(margin -1)"] = lambda: C.certified_scale(ctl, K(robot, q0, [], env, duration=0.01), margin=-1.0)
    P["certified_scale(margin nan)"] = lambda: C.certified_scale(
        ctl, K(robot, q0, [], env, duration=0.01), margin=math.nan
    )
    P["certified_scale(nominal ctl)"] = lambda: C.certified_scale(
        ri.build("paper_elastic", "nominal").controller, K(robot, q0, [], env, duration=0.01)
    )
    P["certify_scenario(points -1)"] = lambda: ri.certify_scenario("paper_elastic", points=-1)
    P["certify_scenario(points 'two')"] = lambda: ri.certify_scenario("paper_elastic", points="two")
    P["certify_scenario(delay 0)"] = lambda: ri.certify_scenario("paper_elastic", delay=0)
    P["certify_scenario(delay 'x')"] = lambda: ri.certify_scenario("paper_elastic", delay="x")
    P["certify_scenario(state_delay -1)"] = lambda: ri.certify_scenario("paper_elastic", state_delay=-1)
    P["certify_scenario(controller 'pid')"] = lambda: ri.certify_scenario("paper_elastic", controller="pid")
    P["certify_scenario(progress 3)"] = lambda: ri.certify_scenario("paper_elastic", progress=3)
    P["certify_scenario(42)"] = lambda: ri.certify_scenario(42)
    P["check_scenario(certificate 'yes')"] = lambda: ri.check_scenario("paper_elastic", certificate="yes")
    P["check_scenario(accuracy 'no')"] = lambda: ri.check_scenario("paper_elastic", certificate=False, accuracy="no")
    P["check_scenario(progress 'x')"] = lambda: ri.check_scenario("paper_elastic", progress="x")
    P["check_scenario(nominal)"] = lambda: ri.check_scenario(ri.build("paper_elastic", "nominal"))
    P["ctl.scaled(0)"] = lambda: ctl.scaled(0)
    P["ctl.scaled(-1)"] = lambda: ctl.scaled(-1.0)
    P["ctl.scaled(nan)"] = lambda: ctl.scaled(math.nan)
    P["ctl.scaled('2')"] = lambda: ctl.scaled("2")
    P["ctl.scaled(True)"] = lambda: ctl.scaled(True)
    P["ctl.scaled(inf)"] = lambda: ctl.scaled(math.inf)
    # --- controller state
    P["restore(None)"] = lambda: ctl.restore(None)
    P["restore('state')"] = lambda: ctl.restore("state")
    P["restore(nominal state)"] = lambda: ctl.restore(ri.build("paper_elastic", "nominal").controller.snapshot())
    P["state.with_vector wrong size"] = lambda: st.with_vector(np.zeros(1))
    P["state.with_vector nan"] = lambda: st.with_vector(np.full(st.vector().size, np.nan))
    P["state.with_vector str"] = lambda: st.with_vector("abc")
    P["restore(state of another arm)"] = lambda: ctl.restore(ri.build("panda_wall").controller.snapshot())
    # --- environments
    P["env.frozen(position wrong size)"] = lambda: env.frozen(np.zeros(2), None).__enter__()
    P["env.frozen(position nan)"] = lambda: env.frozen(np.full(3, np.nan), None).__enter__()
    P["ElasticWall(stiffness -1)"] = lambda: ri.ElasticWall(point=[1, 0, 0], normal=[-1, 0, 0], stiffness=-1.0)
    P["ElasticWall(normal 0)"] = lambda: ri.ElasticWall(point=[1, 0, 0], normal=[0, 0, 0], stiffness=1e4)
    P["RigidWall(point str)"] = lambda: ri.RigidWall(point="here", normal=[1, 0, 0])
    # --- stages
    P["Clock(period 0)"] = lambda: S.Clock(0.0, 0.0, 10)
    P["Clock(period -1)"] = lambda: S.Clock(0.0, -1.0, 10)
    P["Clock(period nan)"] = lambda: S.Clock(0.0, math.nan, 10)
    P["Clock(t0 nan)"] = lambda: S.Clock(math.nan, 1e-3, 10)
    P["Clock(ticks -1)"] = lambda: S.Clock(0.0, 1e-3, -1)
    P["Clock(ticks 'x')"] = lambda: S.Clock(0.0, 1e-3, "x")
    P["Clock(timing faults, no events)"] = lambda: S.Clock(0.0, 1e-3, 10, ri.Faults(miss_rate=0.1))
    P["Clock(faults 'x')"] = lambda: S.Clock(0.0, 1e-3, 10, "x")
    P["IdealActuation(period 0)"] = lambda: S.IdealActuation(pp, 0.0)
    P["IdealActuation(plant None)"] = lambda: S.IdealActuation(None, 1e-3)
    P["IdealActuation.send wrong size"] = lambda: S.IdealActuation(pp, 1e-3).send(0.0, np.zeros(5))
    P["stages(faults None)"] = lambda: S.stages(None, pp, 1e-3)
    P["stages(faults dict)"] = lambda: S.stages({"drop_rate": 0.1}, pp, 1e-3)
    P["stages(period 0)"] = lambda: S.stages(ri.Faults(force_noise=1.0), pp, 0.0)
    P["Faults(drop_rate 2)"] = lambda: ri.Faults(drop_rate=2.0)
    P["Faults(sensing_delay -1)"] = lambda: ri.Faults(sensing_delay=-1)
    P["Faults(sensing_delay 1.5)"] = lambda: ri.Faults(sensing_delay=1.5)
    P["Faults(force_noise [1,2,3]) on 2 axes"] = lambda: ri.simulate(
        plant,
        ctl,
        ri.RunOptions(duration=0.01, q0=q0, faults=ri.Faults(force_noise=(1.0, 2.0, 3.0)), progress=False),
        environment=env,
    )
    P["Faults(velocity 'guess')"] = lambda: ri.Faults(velocity="guess")
    P["Faults(late_rate .5, late_by 0)"] = lambda: ri.Faults(late_rate=0.5)
    P["Faults(seed 'x')"] = lambda: ri.Faults(seed="x")
    P["RunOptions(duration 0)"] = lambda: ri.RunOptions(duration=0.0)
    P["RunOptions(duration nan)"] = lambda: ri.RunOptions(duration=math.nan)
    P["RunOptions(duration '1')"] = lambda: ri.RunOptions(duration="1")
    P["RunOptions(t0 inf)"] = lambda: ri.RunOptions(t0=math.inf)
    P["RunOptions(callback 3)"] = lambda: ri.RunOptions(callback=3)
    P["RunOptions(faults 'x')"] = lambda: ri.RunOptions(faults="x")
    P["RunOptions(envelope 'tight')"] = lambda: ri.RunOptions(envelope="tight")
    P["simulate(envelope='tight')"] = lambda: ri.simulate(
        plant, ctl, ri.RunOptions(duration=0.01, q0=q0, envelope="tight", progress=False), environment=env
    )
    P["simulate(options + duration)"] = lambda: ri.simulate(
        plant, ctl, env, q0=q0, options=ri.RunOptions(), duration=2.0
    )
    P["simulate(options dict)"] = lambda: ri.simulate(plant, ctl, env, q0=q0, options={"duration": 1.0})
    P["simulate(substeps 0)"] = lambda: ri.simulate(
        plant,
        ctl,
        ri.RunOptions(duration=0.01, q0=q0, progress=False),
        environment=env,
        integration=ri.Integration(substeps=0),
    )
    P["simulate(max_speed -1)"] = lambda: ri.simulate(
        plant,
        ctl,
        ri.RunOptions(duration=0.01, q0=q0, progress=False),
        environment=env,
        integration=ri.Integration(max_speed=-1.0),
    )
    P["Envelope(task_error 0)"] = lambda: ri.Envelope(task_error=0.0)
    P["Envelope(force_error 'x')"] = lambda: ri.Envelope(force_error="x")
    P["Envelope(force_factor -2)"] = lambda: ri.Envelope(force_factor=-2.0)
    P["Envelope(joint_limits 1)"] = lambda: ri.Envelope(joint_limits=1)
    # --- run files and records
    P["Run.load(directory)"] = lambda: Run.load("/tmp")
    P["Run.load(text file)"] = lambda: Run.load(text)
    P["Run.load(3)"] = lambda: Run.load(3)
    P["Run.save(under a file)"] = lambda: good_run.save(str(text) + "/x.npz")
    P["Run.truncated(-1)"] = lambda: good_run.truncated(-1)
    P["Run.truncated('x')"] = lambda: good_run.truncated("x")
    P["Run.metrics(settle_time 'x')"] = lambda: good_run.metrics(settle_time="x")
    P["Run.metrics(settle_time nan)"] = lambda: good_run.metrics(settle_time=math.nan)
    P["Run(series missing t).metrics()"] = lambda: Run({"q": np.zeros((3, 2))}, info=good_run.info).metrics()
    P["Run(series 'x')"] = lambda: Run("x", info=good_run.info)
    P["Run(info 'x')"] = lambda: Run(good_run.series, info="x")
    P["Run.info.with_status('done')"] = lambda: good_run.info.with_status("done")
    P["RunInfo.from_dict([])"] = lambda: RunInfo.from_dict([])
    P["RunInfo.from_dict({'task_axes': 3})"] = lambda: RunInfo.from_dict({"task_axes": 3})
    P["Recorder(robot None)"] = lambda: Recorder(None)
    P["Recorder(capacity -5)"] = lambda: Recorder(robot, capacity=-5)
    P["Recorder.record q wrong size"] = lambda: Recorder(robot).record(
        0.0, np.zeros(3), np.zeros(2), np.zeros(2), np.zeros(2)
    )
    P["Recorder.record tau wrong size"] = lambda: Recorder(robot).record(0.0, q0, np.zeros(2), np.zeros(3), np.zeros(2))
    z2 = np.zeros(2)
    P["Recorder.record t back"] = lambda: (lambda r: (r.record(1.0, q0, z2, z2, z2), r.record(0.5, q0, z2, z2, z2)))(
        Recorder(robot)
    )
    P["Recorder.record t nan"] = lambda: Recorder(robot).record(math.nan, q0, z2, z2, z2)
    P["Recorder.record F_meas wrong size"] = lambda: Recorder(robot).record(0.0, q0, z2, z2, np.zeros(4))
    P["Recorder.record q str"] = lambda: Recorder(robot).record(0.0, "ab", z2, z2, z2)
    P["Recorder.run(status 'great')"] = lambda: Recorder(robot).run("great")

    return P


@pytest.fixture(scope="module")
def probe(tmp_path_factory):
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return _probe_cases(tmp_path_factory.mktemp("probe"))


#: What the probe found accepted, on purpose: a contact mode is what the plant's snapshot holds
#: (any value is read as "in contact" or not); IdealActuation.send leaves tau's finiteness to the
#: loop's check before it (the hot path); Faults(unknown=1) is Python's own TypeError naming the
#: argument; a settle time before t0 is the whole run; Run.save("dir") writes dir.npz (its
#: documented suffix); Recorder(capacity=0) starts at one tick and grows.
PROBE_COUNT = 143


def test_the_probe_of_the_newest_surfaces_gets_the_library_s_errors(probe):
    import warnings

    assert len(probe) == PROBE_COUNT >= 100
    leaked = {}
    for name, case in probe.items():
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                case()
        except ri.RobustImpedanceError as exc:
            assert str(exc), name
        except Exception as exc:  # noqa: BLE001 - what the probe is for
            leaked[name] = f"{type(exc).__name__}: {exc}"
        else:
            leaked[name] = "accepted"
    assert not leaked, leaked


# ---------------------------------------------------------------------- probes that name the value
def _urdf_with(old: str, new: str) -> str:
    """The paper arm's URDF with ``old`` replaced by ``new`` once, in a temporary file."""
    import tempfile
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "urdf/planar_two_link.urdf").read_text()
    assert old in text, old
    path = Path(tempfile.mkdtemp()) / "arm.urdf"
    path.write_text(text.replace(old, new, 1))
    return str(path)


def _npz(**arrays):
    import tempfile
    from pathlib import Path

    path = Path(tempfile.mkdtemp()) / "run.npz"
    np.savez(path, **arrays)
    return path


def _sweep_options(**kw):
    from robust_impedance.studies.sweeps import SweepOptions

    return SweepOptions(**kw).check()


def _compare(*args, **kw):
    from robust_impedance.studies.scenarios.build import compare

    return compare(*args, **kw)


def _cli(*argv):
    """The CLI's exit code and its standard error, as a probe sees them."""
    import contextlib
    import io
    import tempfile

    err = io.StringIO()
    out = tempfile.mkdtemp()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        try:
            code = main([a.replace("{out}", out) for a in argv])
        except SystemExit as exc:  # argparse's own refusal of a flag's value: its usage line, exit 2
            code = exc.code
    return code, err.getvalue()


_LIMIT = '<limit lower="-3.14159" upper="3.14159" effort="1000" velocity="10"/>'
_MASS = '<mass value="10.0"/>'

#: (probe, a fragment its message must hold: the value, key or file it names), per surface.
NAMED = {
    # the CLI's flags: exit 2, one line naming the value
    "cli run --duration nan": (lambda: _cli("run", "paper_elastic", "--duration", "nan", "--out", "{out}"), "nan"),
    "cli run --duration inf": (lambda: _cli("run", "paper_elastic", "--duration", "inf", "--out", "{out}"), "inf"),
    "cli run --duration abc": (lambda: _cli("run", "paper_elastic", "--duration", "abc", "--out", "{out}"), "abc"),
    "cli run --plant other": (lambda: _cli("run", "paper_elastic", "--plant", "other", "--out", "{out}"), "other"),
    "cli compare --duration -2": (lambda: _cli("compare", "paper_elastic", "--duration", "-2", "--out", "{out}"), "-2"),
    "cli check --state-delay -1": (lambda: _cli("check", "paper_elastic", "--state-delay", "-1"), "-1"),
    "cli check unknown": (lambda: _cli("check", "no_such_scenario"), "no_such_scenario"),
    "cli sweep --samples -3": (lambda: _cli("sweep", "paper_elastic", "--samples", "-3", "--out", "{out}"), "-3"),
    "cli sweep --vertices many": (
        lambda: _cli("sweep", "paper_elastic", "--vertices", "many", "--out", "{out}"),
        "many",
    ),
    "cli sweep --vary nonsense": (
        lambda: _cli("sweep", "paper_elastic", "--vary", "nonsense", "--out", "{out}"),
        "nonsense",
    ),
    "cli sweep --vary reversed": (
        lambda: _cli("sweep", "paper_elastic", "--vary", "environment.stiffness=5e4:1e3", "--out", "{out}"),
        "[50000, 1000]",
    ),
    "cli sweep --controllers pid": (
        lambda: _cli("sweep", "paper_elastic", "--controllers", "pid", "--out", "{out}"),
        "pid",
    ),
    "cli sweep --time-limit -1": (lambda: _cli("sweep", "paper_elastic", "--time-limit", "-1", "--out", "{out}"), "-1"),
    "cli sweep --map one": (lambda: _cli("sweep", "paper_elastic", "--map", "one", "--out", "{out}"), "one"),
    "cli bench --repeat 0": (lambda: _cli("bench", "--repeat", "0", "--out", "{out}/b.json"), "0"),
    "cli view missing": (lambda: _cli("view", "{out}/missing.npz", "--no-browser"), "missing.npz"),
    # the scenario file's [task] (the surface it expects, its frame) and neighbours
    "toml task normal zero": (lambda: ri.build(_touch(task={"normal": [0.0, 0.0, 0.0]})), "normal"),
    "toml task normal short": (lambda: ri.build(_touch(task={"normal": [0.0, -1.0]})), "normal"),
    "toml task point text": (lambda: ri.build(_touch(task={"point": "there"})), "there"),
    "toml task frame tilted": (lambda: ri.build(_touch(task={"frame": "tilted"})), "tilted"),
    "toml task axis rx": (lambda: ri.build(_touch(task={"axis": "rx"})), "rx"),
    "toml task axis w": (lambda: ri.build(_touch(task={"axis": "w"})), "'w'"),
    "toml task force 0": (lambda: ri.build(_touch(task={"force": 0.0})), "force"),
    "toml task approach_speed -1": (lambda: ri.build(_touch(task={"approach_speed": -1.0})), "-1"),
    "toml task slide short": (lambda: ri.build(_touch(task={"slide": [0.0, 0.05]})), "slide"),
    "toml task slide on the normal": (
        lambda: ri.build(_touch(task={"slide": [0.0, 0.0, 0.05, 0.0, 0.0, 0.0]})),
        "slide",
    ),
    "toml task side_force_limit 0": (lambda: ri.build(_touch(task={"side_force_limit": 0.0})), "side_force_limit"),
    "toml task approach_distance nan": (lambda: ri.build(_touch(task={"approach_distance": float("nan")})), "nan"),
    "toml task normal away": (lambda: ri.build(_touch(task={"normal": [0.0, 0.0, 1.0]})), "pushes away"),
    "toml environment point text": (lambda: ri.build(_touch(environment={"point": "centre"})), "centre"),
    "toml controller posture_gain -1": (lambda: ri.build(_touch(controller={"posture_gain": -1.0})), "-1"),
    "toml controller design manual": (lambda: ri.build(_touch(controller={"design": "manual"})), "manual"),
    "toml uncertainty payload reversed": (
        lambda: ri.build(_touch(uncertainty={"payloads": [{"frame": "panda_hand_tcp", "mass": [2.0, 1.0]}]})),
        "2",
    ),
    "toml task point short": (lambda: ri.build(_touch(task={"point": [0.3, 0.0]})), "point"),
    "cli sweep --seed -1": (lambda: _cli("sweep", "paper_elastic", "--seed", "-1", "--out", "{out}"), "-1"),
    # RunOptions
    "RunOptions progress 3": (lambda: ri.RunOptions(progress=3), "3"),
    "RunOptions duration text": (lambda: ri.RunOptions(duration="long"), "long"),
    "RunOptions duration inf": (lambda: ri.RunOptions(duration=float("inf")), "inf"),
    "RunOptions journal 5": (lambda: ri.RunOptions(journal=5), "5"),
    "RunOptions callback 3": (lambda: ri.RunOptions(callback=3), "3"),
    "RunOptions settle_time text": (lambda: ri.RunOptions(settle_time="soon"), "soon"),
    # Run.load
    "Run.load npz without series": (lambda: ri.Run.load(_npz(x=np.zeros(3))), "run.npz"),
    "Run.load path with NUL": (lambda: ri.Run.load("run\0.npz"), "run"),
    "Run.load a list": (lambda: ri.Run.load(["a.npz"]), "a.npz"),
    "Run.load q as text": (lambda: ri.Run.load(_npz(t=np.zeros(2), q=np.array([["a", "b"], ["c", "d"]]))), "run.npz"),
    # URDF files
    "urdf limit lower > upper": (
        lambda: ri.load_robot(_urdf_with(_LIMIT, _LIMIT.replace('lower="-3.14159"', 'lower="4"')), frame="tip"),
        "4",
    ),
    "urdf negative mass": (lambda: ri.load_robot(_urdf_with(_MASS, '<mass value="-1.0"/>'), frame="tip"), "-1"),
    "urdf nan mass": (lambda: ri.load_robot(_urdf_with(_MASS, '<mass value="nan"/>'), frame="tip"), "nan"),
    "urdf text mass": (lambda: ri.load_robot(_urdf_with(_MASS, '<mass value="heavy"/>'), frame="tip"), "heavy"),
    "urdf zero axis": (
        lambda: ri.load_robot(_urdf_with('<axis xyz="0 0 1"/>', '<axis xyz="0 0 0"/>'), frame="tip"),
        "axis",
    ),
    "urdf negative effort": (
        lambda: ri.load_robot(_urdf_with(_LIMIT, _LIMIT.replace('effort="1000"', 'effort="-5"')), frame="tip"),
        "-5",
    ),
    "urdf text limit": (
        lambda: ri.load_robot(_urdf_with(_LIMIT, _LIMIT.replace('upper="3.14159"', 'upper="wide"')), frame="tip"),
        "wide",
    ),
    # sub_box
    "sub_box unknown parameter": (lambda: _sub_box(_unc(), {"link7.mass": [0.5, 1.0]}), "link7.mass"),
    "sub_box one end": (lambda: _sub_box(_unc(), {"link2.mass": [1.0]}), "link2.mass"),
    "sub_box text ends": (lambda: _sub_box(_unc(), {"link2.mass": ["a", "b"]}), "link2.mass"),
    "sub_box past the box": (lambda: _sub_box(_unc(), {"link2.mass": [0.5, 1e6]}), "link2.mass"),
    # sweep options
    "SweepOptions samples -1": (lambda: _sweep_options(samples=-1), "-1"),
    "SweepOptions vertices text": (lambda: _sweep_options(vertices="many"), "many"),
    "SweepOptions time_limit 0": (lambda: _sweep_options(time_limit=0.0), "time_limit"),
    "SweepOptions seed text": (lambda: _sweep_options(seed="a"), "'a'"),
    "SweepOptions controllers pid": (lambda: _sweep_options(controllers="pid"), "pid"),
    "SweepOptions duration -1": (lambda: _sweep_options(duration=-1.0), "-1"),
    # compare
    "compare unknown scenario": (lambda: _compare("no_such_scenario"), "no_such_scenario"),
    "compare duration -1": (lambda: _compare("paper_elastic", duration=-1.0), "-1"),
    "compare duration text": (lambda: _compare("paper_elastic", duration="x"), "'x'"),
    "compare progress text": (lambda: _compare("paper_elastic", duration=0.01, progress="yes"), "yes"),
}


@pytest.mark.parametrize("name", list(NAMED))
def test_each_probe_gets_the_library_s_error_naming_the_value(name):
    case, fragment = NAMED[name]
    if name.startswith("cli "):
        code, err = case()
        assert code == 2 and "Traceback" not in err and fragment in err, (code, err)
        return
    with pytest.raises(ri.RobustImpedanceError) as info:
        case()
    assert fragment in str(info.value), str(info.value)


def test_the_probes_reach_a_hundred_over_eight_surfaces():
    """#36's count: the probes of this file over the CLI's flags, the scenario file's sections,
    RunOptions, Run.load, URDFs, sub_box, the sweep's options and compare."""
    surfaces = {name.split(" ")[0].split(".")[0] for name in NAMED}
    assert len(NAMED) + len(SURFACES) >= 100 and len(surfaces) >= 8, (len(NAMED), sorted(surfaces))
