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


def vs(**kw):
    d = dict(robot=two, impedance=good, gains=g, D=np.diag([100.0, 100.0]), eps=1.0, boundary_layer=[0.03, 0.05])
    d.update(kw)
    return ri.VSMRCController(**d)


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
    "sim duration 0": lambda: ri.simulate(two, ctl, duration=0),
    "sim duration nan": lambda: ri.simulate(two, ctl, duration=float("nan")),
    "sim duration str": lambda: ri.simulate(two, ctl, duration="1s"),
    "sim substeps 0": lambda: ri.simulate(two, ctl, duration=0.01, substeps=0),
    "sim substeps 1.7": lambda: ri.simulate(two, ctl, duration=0.01, substeps=1.7),
    "sim controller wrong": lambda: ri.simulate(two, "vsmrc", duration=0.01),
    "sim plant wrong": lambda: ri.simulate("two", ctl, duration=0.01),
    "sim q0 shape": lambda: ri.simulate(two, ctl, duration=0.01, q0=[1, 2, 3]),
    "sim v0 nan": lambda: ri.simulate(two, ctl, duration=0.01, q0=q0, v0=[np.nan, 0]),
    "sim noise neg": lambda: ri.simulate(two, ctl, duration=0.01, q0=q0, sensor_noise=-1),
    "sim bias shape": lambda: ri.simulate(two, ctl, duration=0.01, q0=q0, sensor_bias=[1, 2, 3]),
    "sim env wrong": lambda: ri.simulate(two, ctl, environment="wall", duration=0.01, q0=q0),
    "sim dims": lambda: ri.simulate(ri.load_robot("ur5"), ctl, duration=0.01),
    "sim max_speed 0": lambda: ri.simulate(two, ctl, duration=0.01, q0=q0, max_speed=0),
    "sim metadata wrong": lambda: ri.simulate(two, ctl, duration=0.01, q0=q0, metadata=[1, 2]),
    "sim seed str": lambda: ri.simulate(two, ctl, duration=0.01, q0=q0, seed="x"),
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
    "hybrid axes": lambda: ri.hybrid_impedance(2, [5], 1000, 1.0, ri.Constant([0]), ri.Constant([0]), 1, 1, 1, 1, 1, 1),
    "hybrid stiffness": lambda: ri.hybrid_impedance(
        2, [0], -1, 1.0, ri.Constant([0]), ri.Constant([0]), 1, 1, 1, 1, 1, 1
    ),
    "inertials bad": lambda: ri.inertials("two"),
}


@pytest.mark.parametrize("name", list(CASES))
def test_bad_input_is_the_library_error(name):
    with pytest.raises(ri.RobustImpedanceError) as info:
        CASES[name]()
    assert str(info.value)  # says what is wrong


def test_a_one_tick_run_has_metrics(tmp_path):
    run = ri.simulate(two, vs(), duration=1e-3, q0=q0, progress=False)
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
        ri.simulate(b.plant, b.controller, b.environment, duration=0.01, q0=b.q0, disturbance=lambda t: np.zeros(3))
    with pytest.raises(ri.ConfigurationError, match="function of t"):
        ri.simulate(b.plant, b.controller, b.environment, duration=0.01, q0=b.q0, disturbance=3.0)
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
    page = html.read_text()
    assert "scene/run1" in page or len(page) > 10000
