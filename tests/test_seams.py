"""The seams: the Controller, Plant and run-record contracts, the scenario schema, the run file.

A controller written to the contract (defined here, outside the library) runs in ``simulate``
and through a scenario in the CLI; a hand-written loop over the public Plant and Recorder
gives the same Run as ``simulate``; the schema's defaults are the constructors'; damaged and
old run files are refused with the library's error.
"""

import dataclasses
import importlib
import inspect
import json
import re
import sys
import textwrap
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pinocchio as pin
import pytest

import robust_impedance as ri
from robust_impedance.cli import main
from robust_impedance.controllers import Controller, Diagnostics
from robust_impedance.errors import RunFileError
from robust_impedance.loop.plants import PinocchioPlant, TrueState
from robust_impedance.loop.record import FORMAT_VERSION, Recorder, Run, RunInfo
from robust_impedance.loop.simulation import simulate
from robust_impedance.studies.scenarios import build, load_scenario
from robust_impedance.studies.scenarios.schema import PROFILE, REQUIRED, SCHEMA

ROOT = Path(__file__).resolve().parents[1]


class TaskPD(Controller):
    """A third-party controller: task-space PD with gravity compensation, τ = Jᵀ(-K e - B ė) + G."""

    def __init__(self, robot, impedance, period=1e-3, uncertainty=None, stiffness=400.0, damping=40.0):
        super().__init__(robot, impedance, period)
        self.k, self.b = float(stiffness), float(damping)
        self.starts = 0

    def start(self, t, q, v, F):
        self.starts += 1

    def tick(self, t, q, v, F, diagnostics):
        J, _, placement = self.robot.frame_jacobians(q, v)
        x_d, xd_d, _, F_d = self.impedance.reference(t)
        e = self.robot.task.error_at(placement.translation, placement.rotation, x_d)
        edot = J @ v - xd_d
        tau = J.T @ (-self.k * e - self.b * edot) + pin.computeGeneralizedGravity(self.robot.model, self.robot.data, q)
        if not diagnostics:
            return tau, None
        return tau, Diagnostics.blank(t, self.n, self.m, e=e, edot=edot, ef=F - F_d, x_d=x_d, F_d=F_d)


def make_task_pd(robot, impedance, period, uncertainty, **options):
    return TaskPD(robot, impedance, period, uncertainty, **options)


def test_third_party_controller_runs_in_simulate(two_link):
    x0 = two_link.terms(np.array([0.3, 1.2]), np.zeros(2)).x
    imp = ri.DesiredImpedance(np.eye(2), 40 * np.eye(2), 400 * np.eye(2), np.zeros((2, 2)), ri.Constant(x0 + 0.01))
    ctl = TaskPD(two_link, imp, period=2e-3)
    run = simulate(two_link, ctl, ri.RunOptions(duration=0.4, q0=[0.3, 1.2], progress=False))
    assert run.status == "completed" and len(run) == 201 and ctl.starts == 1
    assert run.info.period == 2e-3 and run.info.controller.type == "TaskPD"
    assert abs(run.e[-1]).max() < abs(run.e[0]).max()  # it tracks
    assert np.all(np.isnan(run.s)) and np.all(np.isnan(run.delta_T))  # no such quantities: NaN
    m = run.metrics()
    assert np.isnan(m["reaching_time"]) and np.isnan(m["t_max"])


def test_first_compute_resets_itself(two_link):
    x0 = two_link.terms(np.array([0.3, 1.2]), np.zeros(2)).x
    imp = ri.DesiredImpedance(np.eye(2), 40 * np.eye(2), 400 * np.eye(2), np.zeros((2, 2)), ri.Constant(x0))
    ctl = TaskPD(two_link, imp)
    tau, rec = ctl.compute(0.0, [0.3, 1.2], [0.0, 0.0], diagnostics=True)
    assert ctl.starts == 1 and tau.shape == (2,) and isinstance(rec, Diagnostics)
    ctl.compute(1e-3, [0.3, 1.2], [0.0, 0.0])
    assert ctl.starts == 1


def test_third_party_controller_from_a_scenario_in_the_cli(tmp_path, monkeypatch, capsys):
    module = tmp_path / "my_controllers.py"
    module.write_text(inspect.getsource(sys.modules[__name__]))  # TaskPD and make_task_pd, outside the library
    monkeypatch.syspath_prepend(str(tmp_path))
    importlib.invalidate_caches()
    scn = (ROOT / "src/robust_impedance/studies/scenarios/data/paper_elastic.toml").read_text()
    scn = re.sub(r"\[controller\].*?\n\n", "", scn, flags=re.S)
    scn += '\n[controller]\ntype = "my_controllers:make_task_pd"\nperiod = 0.002\n'
    scn += "[controller.options]\nstiffness = 300.0\n"
    path = tmp_path / "pd.toml"
    path.write_text(scn)
    b = build(path)
    assert type(b.controller).__name__ == "TaskPD" and b.controller.k == 300.0 and b.controller.period == 0.002
    assert main(["run", str(path), "--out", str(tmp_path / "out"), "--duration", "0.1", "--quiet", "--no-html"]) == 0
    run = Run.load(tmp_path / "out" / "paper_elastic.npz")
    assert run.info.controller.type == "TaskPD" and len(run) == 51


def test_bad_controller_factory_is_the_library_error(tmp_path):
    data = load_scenario("paper_elastic").data
    for spec, match in (("nosuchmodule_xyz:f", "cannot import"), ("json:nosuch", "has no"), ("vsmrcc", "factory")):
        bad = {**data, "controller": {**data["controller"], "type": spec}}
        with pytest.raises(ri.ConfigurationError, match=match):
            build(bad)


def _hand_loop(plant: PinocchioPlant, ctl: Controller, q0, duration: float) -> Run:
    """A user's own loop over the public Plant and Recorder (what a real arm's driver does)."""
    period = ctl.period
    ticks = int(round(duration / period)) + 1
    plant.reset(q0)
    meas = plant.sense()
    ctl.reset(0.0, meas.q, meas.v, meas.F)
    info = RunInfo(tuple(plant.task.axes), ctl.describe(), plant.describe(), duration)
    rec = Recorder(plant.robot, info, capacity=8)  # grows as it goes
    for k in range(ticks):
        t = k * period
        meas = plant.sense()
        tau, diag = ctl.compute(t, meas.q, meas.v, meas.F, diagnostics=True)
        truth = plant.state()
        rec.record(truth._replace(t=t), tau, meas.F, diag, F=plant.force(tau))  # the record keeps the clock's t
        if k < ticks - 1:
            plant.step(tau, period)
    from robust_impedance.loop.run_check import with_loop_rate

    return with_loop_rate(rec.run("completed"), ctl, plant.environment)


@pytest.mark.parametrize("name", ["paper_elastic", "paper_rigid"])
def test_public_recorder_loop_equals_simulate(name):
    b = build(name)
    options = b.run_options(duration=0.25, progress=False)
    ref = simulate(b.plant, b.controller, options, environment=b.environment, integration=b.integration)
    b2 = build(name)
    plant = PinocchioPlant(
        b2.plant,
        b2.environment,
        max_step=b2.controller.period / b2.sim["substeps"],
        sensor_noise=b2.sim["sensor_noise"],
        seed=b2.sim["seed"],
    )
    mine = _hand_loop(plant, b2.controller, b2.q0, 0.25)
    assert set(mine.series) == set(ref.series)
    for key, series in ref.series.items():
        np.testing.assert_array_equal(mine.series[key], series, err_msg=key)  # bit-equal
    a, c = mine.info.to_dict(), ref.info.to_dict()
    for d in (a, c):
        d.pop("created"), d.pop("host")
        d["plant"]["integrator"].pop("substeps", None)
    assert a == c


def test_recorder_fills_kinematics_and_nan_records(two_link):
    rec = Recorder(two_link, capacity=1)
    q = np.array([0.3, 1.2])
    for k in range(3):
        rec.record(TrueState(k * 1e-3, q, np.zeros(2), None, None), np.ones(2), np.zeros(2))
    run = rec.run("completed")
    assert len(run) == 3 and run.status == "completed"
    np.testing.assert_allclose(run.x[0], two_link.terms(q, np.zeros(2)).x)
    assert np.all(np.isnan(run.s)) and np.all(run.F == run.F_meas)


def _param_default(path: str, arg: str):
    module, _, name = path.partition(":")
    obj = getattr(importlib.import_module(module), name)
    return inspect.signature(obj).parameters[arg].default


def test_schema_defaults_are_the_constructors_defaults():
    checked = 0
    for section, keys in [*SCHEMA.items(), ("profile", PROFILE)]:
        for key, spec in keys.items():
            if spec.param:
                default = _param_default(*spec.param)
                assert default == spec.default, f"[{section}] {key}: schema {spec.default!r}, {spec.param} {default!r}"
                checked += 1
    assert checked >= 15
    # the nominal controller's shared keys too
    nominal = inspect.signature(ri.NominalImpedanceController).parameters
    for key in ("period", "min_singular_value"):
        assert nominal[key].default == SCHEMA["controller"][key].default


def test_every_shipped_key_is_in_the_schema_and_typed():
    for section, keys in SCHEMA.items():
        for key, spec in keys.items():
            assert spec.doc or key == "name", f"[{section}] {key} has no description"
            if spec.default not in (None, REQUIRED) and spec.choices:
                assert spec.default in spec.choices


@pytest.mark.parametrize(
    ("patch", "match"),
    [
        ({"durration": 3.0}, "unknown key or section.*valid sections"),
        ({"controler": {}}, "unknown key or section"),
        ({"controller": {"eps": "big"}}, r"\[controller\] eps: must be a finite number >= 0"),
        ({"environment": {"type": "elastic", "stiffness": "hard"}}, r"\[environment\] stiffness: must be"),
        ({"simulation": {"substeps": "two"}}, r"\[simulation\] substeps: must be an integer >= 1"),
        ({"simulation": {"substeps": 1.7}}, r"\[simulation\] substeps"),
        ({"simulation": {"sensor_noise": -1}}, r"\[simulation\] sensor_noise: must be a finite number >= 0"),
        ({"environment": {"type": "sticky"}}, r"must be one of free, elastic, rigid"),
        ({"robot": "planar_two_link"}, r"\[robot\]: must be a table"),
    ],
)
def test_schema_refuses_bad_values_naming_file_and_key(patch, match):
    data = json.loads(json.dumps(load_scenario("paper_elastic").data))
    for k, v in patch.items():
        data[k] = {**data[k], **v} if isinstance(v, dict) and isinstance(data.get(k), dict) else v
    with pytest.raises(ri.ConfigurationError, match=match):
        load_scenario(data)


def test_latin1_scenario_is_the_library_error(tmp_path):
    path = tmp_path / "latin.toml"
    path.write_bytes("name = 'caf\xe9'\n".encode("latin-1"))
    with pytest.raises(ri.ConfigurationError, match="not UTF-8"):
        load_scenario(path)


def test_scenario_paths_are_relative_to_the_file(tmp_path, monkeypatch):
    (tmp_path / "arms").mkdir()
    (tmp_path / "arms" / "two.urdf").write_text((ROOT / "urdf/planar_two_link.urdf").read_text())
    text = (ROOT / "src/robust_impedance/studies/scenarios/data/paper_elastic.toml").read_text()
    text = text.replace('source = "planar_two_link"', 'source = "arms/two.urdf"').replace(
        'position = [1.0, 0.0]   # [m] at rest on the undeformed surface\nelbow = "down"          # q2 > 0',
        "q = [-0.5054, 2.0214]",
    )
    (tmp_path / "s.toml").write_text(text)
    monkeypatch.chdir(ROOT)  # not the scenario's folder
    b = build(tmp_path / "s.toml")
    assert b.reference.n == 2 and b.reference.source.urdf == str((tmp_path / "arms/two.urdf").resolve())


@pytest.fixture(scope="module")
def short_run():
    return ri.run_scenario("paper_elastic", duration=0.05)


def test_run_file_has_a_format_version(short_run, tmp_path):
    path = short_run.save(tmp_path / "r.npz")
    with np.load(path) as npz:
        assert int(npz["__format__"]) == FORMAT_VERSION
    back = Run.load(path)
    assert back.info == short_run.info and back.info.force_axes == (0,) and back.info.boundary_layer == (0.03, 0.05)


def test_damaged_run_files_are_the_library_error(short_run, tmp_path):
    path = short_run.save(tmp_path / "r.npz")
    raw = path.read_bytes()
    cases = {
        "truncated.npz": raw[: len(raw) // 2],
        "flipped.npz": raw[:200] + bytes(b ^ 0xFF for b in raw[200:260]) + raw[260:],
        "empty.npz": b"",
        "text.npz": b"not a zip at all",
    }
    for name, content in cases.items():
        (tmp_path / name).write_bytes(content)
        with pytest.raises(RunFileError):
            Run.load(tmp_path / name)


def test_other_version_run_files_are_refused_saying_why(short_run, tmp_path):
    # a 0.1 file: series and a __metadata__ JSON, no format version
    old = tmp_path / "old.npz"
    np.savez(old, __metadata__=np.array(json.dumps({"status": "completed"})), **short_run.series)
    with pytest.raises(RunFileError, match="older robust_impedance"):
        Run.load(old)
    future = tmp_path / "future.npz"
    np.savez(future, __format__=np.array(FORMAT_VERSION + 1), __info__=np.array("{}"), **short_run.series)
    with pytest.raises(RunFileError, match=f"format {FORMAT_VERSION + 1}"):
        Run.load(future)
    unequal = tmp_path / "unequal.npz"
    series = dict(short_run.series)
    series["q"] = series["q"][:-1]
    np.savez(
        unequal, __format__=np.array(FORMAT_VERSION), __info__=np.array(json.dumps(short_run.info.to_dict())), **series
    )
    with pytest.raises(RunFileError, match="unequal lengths"):
        Run.load(unequal)


def test_legacy_run_construction_and_metadata_mapping(short_run):
    with pytest.warns(ri.errors.RobustImpedanceDeprecationWarning, match="deprecated"):
        legacy = Run(short_run.series, dict(short_run.metadata))
    assert legacy.info.force_axes == (0,) and legacy.info.settle_time == short_run.info.settle_time
    assert legacy.metadata["scenario_name"] == "paper_elastic" and legacy.metadata["boundary_layer"] == [0.03, 0.05]
    assert legacy.metrics() == short_run.metrics()
    with pytest.raises(TypeError):
        short_run.metadata["status"] = "x"  # read-only: write to info instead


def test_run_from_simulate_knows_its_force_axes(two_link):
    b = build("paper_elastic")
    run = simulate(
        b.plant, b.controller, ri.RunOptions(duration=0.05, q0=b.q0, progress=False), environment=b.environment
    )
    assert run.info.force_axes == (0,) and run.info.boundary_layer == (0.03, 0.05)
    assert run.info.scenario is None and run.info.versions["pinocchio"] == pin.__version__


def test_library_error_mid_run_keeps_the_record(two_link):
    x0 = two_link.terms(np.array([0.3, 1.2]), np.zeros(2)).x
    imp = ri.DesiredImpedance(np.eye(2), 40 * np.eye(2), 400 * np.eye(2), np.zeros((2, 2)), ri.Constant(x0))

    class Failing(TaskPD):
        def tick(self, t, q, v, F, diagnostics):
            if t > 0.0105:
                raise ri.SingularJacobianError("guard tripped")
            return super().tick(t, q, v, F, diagnostics)

    with pytest.raises(ri.SingularJacobianError, match="guard tripped") as info:
        simulate(two_link, Failing(two_link, imp), ri.RunOptions(duration=0.1, q0=[0.3, 1.2], progress=False))
    run = info.value.run
    assert run.status == "failed" and len(run) == 11 and "guard tripped" in run.info.error
    assert any("the record up to then" in note for note in info.value.__notes__)


def test_a_plant_carries_its_own_options(two_link):
    x0 = two_link.terms(np.array([0.3, 1.2]), np.zeros(2)).x
    imp = ri.DesiredImpedance(np.eye(2), 40 * np.eye(2), 400 * np.eye(2), np.zeros((2, 2)), ri.Constant(x0))
    plant = PinocchioPlant(two_link)
    with pytest.raises(ri.ConfigurationError, match="substeps: a Plant carries its own"):
        simulate(
            plant,
            TaskPD(two_link, imp),
            ri.RunOptions(duration=0.01, faults=ri.Faults(force_noise=1.0)),
            integration=ri.Integration(substeps=4),
        )
    # the sensor options are the loop's faults, for any plant
    run = simulate(
        plant, TaskPD(two_link, imp), ri.RunOptions(duration=0.01, progress=False, faults=ri.Faults(force_noise=1.0))
    )
    assert np.all(np.asarray(run.info.faults["force_noise"]) == 1.0) and np.any(run.F_meas != run.F)


def test_readme_python_blocks_run(tmp_path, monkeypatch):
    text = (ROOT / "README.md").read_text()
    block = re.search(r"## From Python\n\n```python\n(.*?)```", text, re.S)
    assert block, "README has no 'From Python' block"
    loop = re.search(r"### Your own controller.*?```python\n(.*?)```", text, re.S)
    assert loop, "README has no hand-written loop block"
    monkeypatch.chdir(tmp_path)
    code = textwrap.dedent(block.group(1)).replace("duration=1.0", "duration=0.05")
    code += textwrap.dedent(loop.group(1)).replace("range(1001)", "range(51)")
    namespace: dict = {}
    with warnings.catch_warnings():  # the README shows the typed forms: no deprecated call in it
        warnings.simplefilter("error", ri.errors.RobustImpedanceDeprecationWarning)
        exec(compile(code, "README.md", "exec"), namespace)
    assert namespace["run"].status == "completed" and (tmp_path / "panda_run.npz").is_file()
    mine, ref = namespace["my_run"], namespace["run"]
    assert len(mine) == len(ref) == 51
    np.testing.assert_array_equal(mine.tau, ref.tau)  # the README's loop is simulate's


def test_wheel_install_finds_the_bundled_urdf(tmp_path):
    """A non-editable wheel ships urdf/planar_two_link.urdf and finds it through importlib.resources."""
    import subprocess

    wheel_dir = tmp_path / "wheel"
    res = subprocess.run(
        [
            sys.executable,
            "-m",
            "pip",
            "wheel",
            "--no-deps",
            "--no-build-isolation",
            "-q",
            "-w",
            str(wheel_dir),
            str(ROOT),
        ],
        capture_output=True,
        text=True,
    )
    if res.returncode != 0:
        pytest.skip(f"cannot build a wheel here: {res.stderr[-300:]}")
    wheel = next(wheel_dir.glob("robust_impedance-*.whl"))
    names = zipfile.ZipFile(wheel).namelist()
    assert "robust_impedance/_urdf/planar_two_link.urdf" in names
    target = tmp_path / "site"
    zipfile.ZipFile(wheel).extractall(target)
    probe = (
        "import sys; sys.path.insert(0, sys.argv[1]); import robust_impedance as ri; "
        "p = ri.arm.robot.bundled_urdf(); assert str(p).startswith(sys.argv[1]), p; print(ri.paper_arm().n)"
    )
    out = subprocess.run([sys.executable, "-c", probe, str(target)], capture_output=True, text=True, cwd=tmp_path)
    assert out.returncode == 0, out.stderr
    assert out.stdout.strip() == "2"
    assert (ROOT / "urdf/planar_two_link.urdf").read_bytes() == (
        target / "robust_impedance/_urdf/planar_two_link.urdf"
    ).read_bytes()


def test_cited_derivations_ship_with_the_code():
    docs = (ROOT / "docs/derivations.md").read_text()
    sections = set(re.findall(r"^## (D\d+)\.", docs, re.M))
    cited = set()
    for path in (ROOT / "src").rglob("*"):
        if path.suffix in (".py", ".toml"):
            text = path.read_text()
            assert "DESIGN.md" not in text, path
            for match in re.finditer(r"docs/derivations\.md\s+(D\d+)(?:-(D\d+))?", text):
                cited.update(g for g in match.groups() if g)
    assert cited and cited <= sections, cited - sections


def test_environment_from_dict_is_deprecated_and_round_trips():
    wall = ri.ElasticWall([1, 0, 0], [1, 0, 0], 4000.0, friction=0.2)
    with pytest.warns(ri.errors.RobustImpedanceDeprecationWarning):
        back = ri.loop.environments.environment_from_dict(wall.to_dict())
    assert back.to_dict() == wall.to_dict()


def test_a_trajectory_is_a_protocol_and_one_without_to_dict_says_it_is_not_saved():
    """Trajectories are duck-typed through declared Protocols (Trajectory, Affine, Savable),
    not hasattr: a user's trajectory without to_dict is described as unsaved, naming its
    class (it was saved as {}), and its wrappers keep their own description; one that is no
    trajectory is refused."""
    from robust_impedance.controllers.references import (
        Affine,
        Constant,
        MinimumJerk,
        Offset,
        Savable,
        Scaled,
        Stack,
        Trajectory,
        affine_form,
        describe,
    )  # fmt: skip

    class Sine:  # a user's trajectory: dim and evaluate, nothing else
        dim = 1

        def evaluate(self, t):
            return np.array([np.sin(t)]), np.array([np.cos(t)]), np.array([-np.sin(t)])

    sine = Sine()
    assert isinstance(sine, Trajectory) and not isinstance(sine, Savable) and not isinstance(sine, Affine)
    assert affine_form(sine) is None and affine_form(Constant([1.0])) is not None
    d = describe(Scaled(sine, [2.0]))
    assert d["type"] == "scaled" and d["of"]["type"] == "unsaved" and d["of"]["class"].endswith("Sine")
    stacked = Stack([(sine, [0]), (MinimumJerk([0.0], [1.0], 1.0), [1])], 2).to_dict()
    assert stacked["parts"][0]["type"] == "unsaved" and stacked["parts"][1]["type"] != "unsaved"
    assert describe(Offset(Constant([1.0]), [0.5]))["of"] == Constant([1.0]).to_dict()
    with pytest.raises(ri.ConfigurationError, match="reference trajectory"):
        ri.DesiredImpedance(np.eye(1), np.eye(1), np.eye(1), np.zeros((1, 1)), motion=[0.0])


def test_an_environment_says_what_it_is_through_its_contract():
    """Generic code asks an environment for its surface (plane, stiffness, friction,
    damping), whether it touches and whether its force is the contact point's state's: the
    walls and free space answer, and a user's environment that says nothing is no plane, may
    touch, and has no state-determined force (MuJoCo's analytic path refuses it, naming it)."""
    from robust_impedance.loop.environments import Environment

    elastic = ri.ElasticWall([1.0, 0.0, 0.0], [2.0, 0.0, 0.0], friction=0.2, stiffness=5e3, damping=7.0)
    s = elastic.surface
    assert np.allclose(s.normal, [1.0, 0.0, 0.0]) and s.stiffness == 5e3 and s.friction == 0.2 and s.damping == 7.0
    assert not s.rigid and elastic.touches and elastic.state_determined
    s.point[0] = 9.0  # a copy: the wall is not changed through it
    assert elastic.point[0] == 1.0
    rigid = ri.RigidWall([1.0, 0.0, 0.0], [1.0, 0.0, 0.0])
    assert rigid.surface.rigid and rigid.surface.damping == 0.0 and not rigid.state_determined
    with pytest.raises(ri.ConfigurationError, match="not set by the contact point's state"):
        rigid.force(np.zeros(3), np.zeros(3))
    free = ri.FreeSpace()
    assert free.surface is None and not free.touches and free.state_determined
    assert np.array_equal(free.force(np.zeros(3), np.ones(3)), np.zeros(3))

    class Bowl(Environment):  # a user's: no plane, nothing declared
        pass

    bowl = Bowl()
    assert bowl.surface is None and bowl.touches and not bowl.state_determined
    pytest.importorskip("mujoco")
    from robust_impedance.loop.mujoco_plant import MujocoPlant

    with pytest.raises(ri.ConfigurationError, match="Bowl"):
        MujocoPlant(ri.paper_arm(), bowl)


def test_the_key_reference_is_generated_from_the_schema_and_current():
    """docs/scenario-keys.md is key_reference()'s text, every schema key in it; a derived key's
    default and unit are its configuration field's."""
    from robust_impedance.studies.scenarios.key_reference import key_reference

    root = Path(__file__).resolve().parents[1]
    text = key_reference()
    assert (root / "docs" / "scenario-keys.md").read_text() == text, "regenerate docs/scenario-keys.md"
    for section, keys in SCHEMA.items():
        title = f"## [{section}]" if section else "## top level"
        part = text[text.index(title + "\n") :]
        for key in keys:
            assert f"| `{key}` |" in part, (section, key)
    # a derived key's default is its configuration field's, not a copy
    from robust_impedance.controllers.vsmrc_config import VSMRCConfig

    field = next(f for f in dataclasses.fields(VSMRCConfig) if f.name == "null_damping")
    assert SCHEMA["controller"]["null_damping"].default == field.default
    assert SCHEMA["controller"]["null_damping"].unit == field.metadata["unit"]
    assert "docs/scenario-keys.md" in (root / "README.md").read_text()  # the README's table points to it
