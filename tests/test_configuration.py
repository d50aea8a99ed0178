"""One typed configuration per component (#37): the typed forms, and the 0.1 keyword forms they
replace still working through one deprecation path, to the same numbers."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance._config import settings
from robust_impedance.analysis.design import DesignConfig, DesignPath, design
from robust_impedance.errors import ConfigurationError, RobustImpedanceDeprecationWarning
from scenario_data import paper_gains_unexpected


@pytest.fixture(scope="module")
def paper():
    return ri.build("paper_elastic")


def _torques(ctl, b, ticks=30):
    ctl.reset(0.0, b.q0, b.v0)
    out = []
    for k in range(ticks):
        out.append(ctl.compute(k * ctl.period, b.q0 + 1e-3 * k, b.v0 + 0.01, np.full(ctl.m, 2.0)))
    return np.array(out)


def test_the_controller_s_keyword_form_warns_and_is_the_typed_controller(paper):
    b = paper
    c = b.controller.config
    typed = ri.VSMRCController(b.nominal, b.impedance, c, b.uncertainty)
    with pytest.warns(RobustImpedanceDeprecationWarning, match=r"VSMRCConfig\(gains, D, eps"):
        old = ri.VSMRCController(
            b.nominal, b.impedance, c.gains, c.D, c.eps, c.boundary_layer, b.uncertainty, c.bound, c.period,
            torque_limit=c.torque_limit, reading_ages=c.reading_ages, check_loop_rate=False,
        )  # fmt: skip
    np.testing.assert_array_equal(_torques(typed, b), _torques(old, b))
    assert old.config.bound == c.bound and old.uncertainty is b.uncertainty
    with pytest.raises(ConfigurationError, match="'epsilon'"):
        ri.VSMRCController(b.nominal, b.impedance, c.gains, D=1.0, epsilon=1.0)
    with pytest.raises(ConfigurationError, match="needs eps"):
        ri.VSMRCController(b.nominal, b.impedance, c.gains, D=1.0)
    with pytest.raises(ConfigurationError, match="bound must be"):
        c.replace(bound="tight")
    with pytest.raises(ConfigurationError, match="config must be a VSMRCConfig"):
        ri.VSMRCController(b.nominal, b.impedance, "gains")  # type: ignore[arg-type]


def test_a_fork_and_a_scaled_controller_share_or_carry_their_configuration(paper):
    ctl = paper.controller
    assert ctl.fork().config is ctl.config  # the configuration is never copied
    half = ctl.scaled(0.5)
    np.testing.assert_array_equal(np.asarray(half.config.D), ctl.D * 0.5)
    np.testing.assert_array_equal(np.asarray(half.config.boundary_layer), ctl.boundary_layer / 0.5)
    # the scaled configuration builds the scaled controller: the same torques
    rebuilt = ri.VSMRCController(ctl.robot, ctl.impedance, half.config.replace(check_loop_rate=False), ctl.uncertainty)
    np.testing.assert_array_equal(_torques(half, paper), _torques(rebuilt, paper))


def test_simulate_s_keyword_form_warns_and_is_the_typed_run(paper):
    b = paper
    typed = ri.simulate(
        b.plant, b.controller, ri.RunOptions(duration=0.1, q0=b.q0, v0=b.v0, progress=False),
        environment=b.environment, integration=ri.Integration(substeps=3),
    )  # fmt: skip
    with pytest.warns(RobustImpedanceDeprecationWarning, match="simulate"):
        old = ri.simulate(b.plant, b.controller, b.environment, 0.1, b.q0, b.v0, substeps=3, progress=False)
    for key in ("q", "tau", "F", "z"):
        np.testing.assert_array_equal(typed.series[key], old.series[key])
    assert typed.info.plant.integrator == old.info.plant.integrator
    with pytest.raises(ConfigurationError, match="'durration'"):
        ri.simulate(b.plant, b.controller, durration=1.0)


def test_design_s_positional_form_is_the_typed_design(paper):
    b = paper
    m = b.nominal.m
    A, F1, F2 = -10.0 * np.eye(m), np.zeros((m, m)), np.eye(m)
    dT = np.full(m, 3.0)
    config = DesignConfig(A, F1, F2, period=1e-3, stiffness=4000.0)
    typed = design(b.nominal, b.impedance, config, DesignPath([b.q0], dT), b.uncertainty)
    with pytest.warns(RobustImpedanceDeprecationWarning, match="design"):
        old = design(b.nominal, b.impedance, A, F1, F2, b.uncertainty, 1e-3, [b.q0], dT, 0.0, 1, 4000.0)
    for name in ("D", "boundary_layer"):
        np.testing.assert_array_equal(getattr(typed.gains, name), getattr(old.gains, name))
    assert typed.gains.eps == old.gains.eps
    with pytest.raises(ConfigurationError, match="margin must lie"):
        DesignConfig(A, margin=1.5)


def test_designed_controller_s_keyword_form_is_the_typed_design():
    b = ri.build("paper_elastic")
    A = -10.0 * np.eye(2)
    config = DesignConfig(A, q0=b.q0, duration=0.3, gain_margin=None, controller={"bound": "lumped"})
    typed = ri.designed_controller(b.nominal, b.impedance, config, b.uncertainty, b.environment)
    with pytest.warns(RobustImpedanceDeprecationWarning, match="designed_controller"):
        old = ri.designed_controller(
            b.nominal, b.impedance, A=A, q0=b.q0, duration=0.3, gain_margin=None, uncertainty=b.uncertainty,
            environment=b.environment, bound="lumped",
        )  # fmt: skip
    assert typed.bound == old.bound == "lumped"
    np.testing.assert_array_equal(typed.D, old.D)
    np.testing.assert_array_equal(typed.boundary_layer, old.boundary_layer)
    with pytest.raises(ConfigurationError, match="not controller settings"):
        ri.designed_controller(b.nominal, b.impedance, config.replace(controller={"D": 1.0}), b.uncertainty)


@pytest.mark.parametrize(
    "config",
    [
        ri.VSMRCConfig, DesignConfig, ri.RunOptions, ri.Integration, ri.Faults, ri.Envelope, ri.ContactTask,
        ri.loop.certificate.CertificateCase,
    ],
)  # fmt: skip
def test_every_configuration_is_frozen_typed_and_says_what_each_field_is(config):
    assert dataclasses.is_dataclass(config)
    assert config.__dataclass_params__.frozen  # type: ignore[attr-defined]
    public = [s for s in settings(config) if not s.name.startswith("_")]
    for f in dataclasses.fields(config):
        assert f.type, f.name
    missing = [s.name for s in public if not s.doc or s.doc == s.name]
    assert not missing, f"{config.__name__}: no doc for {missing}"
    # a field a scenario key feeds names that key, and the key's default is the field's
    from robust_impedance.studies.scenarios.keys import SCHEMA

    for s in public:
        if s.key:
            section, key = s.key.split(".")
            assert SCHEMA[section][key].default == s.default, s.key


def test_the_kernels_numpy_twins_moved_to_the_tests_and_their_old_methods_still_answer(paper):
    """tick_reference, force_reference and constrained_reference are deprecated names of the
    compiled laws (their numpy forms are tests/oracles.py): same answers, with the warning."""
    b = paper
    ctl, other = b.controller.fork(), b.controller.fork()
    for c in (ctl, other):
        c.reset(0.0, b.q0, b.v0)
    tau = other.compute(1e-3, b.q0, b.v0, np.zeros(ctl.m))
    with pytest.warns(RobustImpedanceDeprecationWarning, match="tick_reference"):
        old, _ = ctl.tick_reference(1e-3, b.q0, b.v0, np.zeros(ctl.m), False)
    np.testing.assert_array_equal(old, tau)
    wall = ri.ElasticWall(point=[1.0, 0.0, 0.0], normal=[1.0, 0.0, 0.0], stiffness=4000.0, friction=0.2)
    p, vel = np.array([1.01, 0.0, 0.0]), np.array([0.0, 0.1, 0.0])
    with pytest.warns(RobustImpedanceDeprecationWarning, match="force_reference"):
        np.testing.assert_array_equal(wall.force_reference(p, vel), wall.force(p, vel))


def test_the_conditions_positional_form_is_the_loop_setting_form(paper):
    from robust_impedance.analysis.conditions import LoopSetting, _certified_range, conditions, controller_gains

    spec = paper.controller.loop_spec()
    irange, _ = _certified_range(spec.robot, spec.uncertainty, [paper.q0], spec.certify_box)
    dT = np.full(spec.m, 2.0)
    loop = LoopSetting(spec.period, dT, 0.0, 1, 4000.0, (), 0)
    typed = conditions(irange, spec.impedance, spec.gains, controller_gains(spec), loop)
    with pytest.warns(RobustImpedanceDeprecationWarning, match="conditions"):
        old = conditions(irange, spec.impedance, spec.gains, controller_gains(spec), spec.period, dT, 0.0, 1, 4000.0)
    assert [(c.name, c.value, c.holds) for c in typed] == [(c.name, c.value, c.holds) for c in old]
    assert {c.name for c in typed} >= {"s loop", "force path axis 0", "contact sampling axis 0"}


def test_run_time_data_is_made_from_the_configuration_and_a_fork_copies_only_it(paper):
    """create_data() makes a fresh state and fresh scratch; a fork runs on its own data and the
    same configuration; attaching another controller's snapshot-free data changes nothing of the
    configuration."""
    ctl = paper.controller
    data = ctl.create_data()
    assert data.state is not ctl.state and data.buffers["scratch"] is not ctl.data.buffers["scratch"]
    assert set(data.buffers) >= {"scratch", "w", "y", "Jp", "stacks", "zero_m"}
    twin = ctl.fork()
    assert twin.config is ctl.config and twin.gains is ctl.gains
    assert twin.data.buffers["scratch"] is not ctl.data.buffers["scratch"]
    # two controllers on one configuration, run side by side: the same torques as one alone
    a, b, alone = ctl.fork(), ctl.fork(), ctl.fork()
    for c in (a, b, alone):
        c.reset(0.0, paper.q0, paper.v0)
    for k in range(1, 20):
        t, q = 1e-3 * k, paper.q0 + 1e-4 * k
        ta = a.compute(t, q, paper.v0, np.zeros(ctl.m))
        b.compute(t, q + 0.01, paper.v0, np.ones(ctl.m))  # b's data moves on elsewhere
        np.testing.assert_array_equal(ta, alone.compute(t, q, paper.v0, np.zeros(ctl.m)))
    nominal = ri.NominalImpedanceController(paper.nominal, paper.impedance)
    assert set(nominal.create_data().buffers) == {"zero_m"}


def test_a_plant_s_data_is_made_from_its_configuration_and_a_fork_runs_apart(paper):
    """PinocchioPlant.create_data() gives a fresh state and buffers; a fork of a plant steps
    on its own data, the same as a plant built anew, and leaves the first where it was."""
    plant = ri.PinocchioPlant(paper.plant, ri.ElasticWall([1.0, 0.0, 0.0], [1.0, 0.0, 0.0], 4000.0), max_step=5e-4)
    plant.reset(paper.q0)
    twin = plant.fork()
    assert twin.data.ps.data is not plant.data.ps.data and twin.robot is plant.robot
    twin.reset(paper.q0)
    tau = np.array([5.0, -2.0])
    for _ in range(50):
        twin.step(tau, 1e-3)
    fresh = ri.PinocchioPlant(paper.plant, plant.environment, max_step=5e-4)
    fresh.reset(paper.q0)
    for _ in range(50):
        fresh.step(tau, 1e-3)
    np.testing.assert_array_equal(twin.state().q, fresh.state().q)
    np.testing.assert_array_equal(plant.state().q, paper.q0)  # the original did not move


def test_the_library_s_warnings_point_at_the_user_s_line():
    """A warning raised deep in the library (the loop-rate check at a controller's first start,
    inside reset) is attributed to the caller's line outside the package, not to base.py."""
    import warnings

    b = ri.build(paper_gains_unexpected())  # the paper's own gains: they fail the 1 ms loop at the start
    ctl = b.controller.fork()
    ctl._loop_checked = False
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ctl.reset(0.0, b.q0, b.v0)  # the line the warning must name
    mine = [w for w in caught if "loop-rate" in str(w.message)]
    assert mine, [str(w.message)[:80] for w in caught]
    assert all(w.filename == __file__ for w in mine), [(w.filename, w.lineno) for w in mine]


def test_from_python_to_pictures(tmp_path):
    """ri.viz.figures writes a run's figures and ri.viz.replay its self-contained replay."""
    run = ri.run_scenario("paper_elastic", duration=0.05, progress=False)
    paths = ri.viz.figures(run, tmp_path / "figs")
    assert paths and all(p.is_file() and p.suffix == ".png" and p.parent == tmp_path / "figs" for p in paths)
    page = ri.viz.replay(run, tmp_path / "run.html")
    assert page.is_file() and "<html" in page.read_text()[:2000].lower()


def test_a_deprecation_points_at_the_user_s_line_through_any_depth(paper):
    """The old keyword form's warning names this file's line, not the decorator's or the
    library's (the same mechanism as every other warning of the package)."""
    import warnings

    c = paper.controller.config
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        ri.VSMRCController(paper.nominal, paper.impedance, c.gains, c.D, c.eps, check_loop_rate=False)
        ri.simulate(paper.plant, paper.controller.fork(), paper.environment, 0.01, paper.q0, progress=False)
    mine = [w for w in caught if issubclass(w.category, RobustImpedanceDeprecationWarning)]
    assert len(mine) >= 2 and all(w.filename == __file__ for w in mine), [(w.filename, w.lineno) for w in mine]
