"""The studies layer: the design reused across builds, compare one run at a time, frozen gains."""

import warnings
from pathlib import Path

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.studies.scenarios.build import _DESIGNS, clear_design_cache, design_key, frozen_scenario

GAINS = ("D", "eps", "boundary_layer", "null_damping", "null_boundary_layer")


def _designed(name: str) -> dict:
    data = ri.load_scenario(name).data
    ctl = {k: v for k, v in data["controller"].items() if k not in GAINS}
    return {**data, "controller": {**ctl, "design": "auto"}}


def test_a_design_is_made_once_and_gives_the_same_controller():
    scn = _designed("paper_elastic")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        clear_design_cache()
        fresh = ri.build(scn).controller
        assert len(_DESIGNS) == 1
        other_plant = {**scn, "plant": {"set": {"link2": {"mass": 3.0}}}, "envelope": {"task_error": 0.5}}
        again = ri.build(other_plant, plant="exact").controller
        assert len(_DESIGNS) == 1  # the plant and the envelope do not enter the design
        clear_design_cache()
        redone = ri.build(other_plant).controller
    for a, b in ((fresh, again), (fresh, redone)):
        sa, sb = a.loop_spec(), b.loop_spec()
        for name in GAINS:
            np.testing.assert_array_equal(getattr(sa, name), getattr(sb, name))
        np.testing.assert_array_equal(a.impedance.Mm, b.impedance.Mm)
    stiffer = {**scn, "environment": {**scn["environment"], "stiffness": 8000.0}}
    assert design_key(ri.load_scenario(stiffer), "vsmrc") != design_key(ri.load_scenario(scn), "vsmrc")
    assert design_key(ri.load_scenario(scn), "vsmrc") != design_key(ri.load_scenario(scn), "vsmrc_no_robust")


def test_compare_runs_yields_each_run_and_compare_is_their_table():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        seen = [(label, run.status, len(run)) for label, run in ri.scenarios.compare_runs("paper_elastic", 0.05)]
    assert [s[0] for s in seen] == [
        f"{c}/{p}" for c in ("vsmrc", "vsmrc_no_robust", "nominal") for p in ("true", "exact")
    ]
    assert all(status == "completed" and n == 51 for _, status, n in seen)


def test_run_scenario_of_a_built_scenario_is_the_same_run():
    b = ri.build("paper_rigid")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        a = ri.run_scenario(b, duration=0.1)
        c = ri.run_scenario("paper_rigid", duration=0.1)
    np.testing.assert_array_equal(a.tau, c.tau)
    with pytest.raises(ri.ConfigurationError, match="built scenario"):
        ri.run_scenario(b, controller="nominal")


def test_frozen_scenario_writes_every_designed_key():
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        b = ri.build(_designed("paper_elastic"))
        data = frozen_scenario(b)
        assert set(GAINS) <= set(data["controller"]) and "design" not in data["controller"]
        again = ri.build(data)
    sa, sb = b.controller.loop_spec(), again.controller.loop_spec()
    for name in GAINS:
        np.testing.assert_allclose(getattr(sa, name), getattr(sb, name), rtol=0, atol=0)
    with pytest.raises(ri.ConfigurationError, match="only VSMRC"):
        frozen_scenario(ri.build("paper_elastic", controller="nominal"))


def test_extends_can_unset_a_base_key_and_a_vertex_plant_replaces_the_base_s(tmp_path):
    """A scenario that extends panda_touch can remove its approach_speed to give allowed_impact
    instead (unset), and [plant] at = "vertex" is the box's vertex whatever the base's plant
    (panda_touch states a 1.5 kg tool: the heavy vertex carries 2 kg, not 3.5)."""
    path = tmp_path / "mine.toml"
    path.write_text(
        'extends = "panda_touch"\nunset = ["task.approach_speed"]\n[task]\nallowed_impact = 8.0\n'
        '[plant]\nat = "vertex"\n'
    )
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        b = ri.build(str(path), controller="nominal")
    assert "approach_speed" not in b.scenario.data["task"] and b.controller.task.approach_speed < 0.01
    theta = b.uncertainty.coordinates_of(b.plant)
    assert theta[-1] == pytest.approx(2.0)  # the payload's upper end, not 1.5 + 2
    bad = tmp_path / "bad.toml"
    bad.write_text('extends = "panda_touch"\nunset = ["task.nothing"]\n')
    with pytest.raises(ri.ConfigurationError, match="'task.nothing' is not a key of the base scenario"):
        ri.build(str(bad))
    alone = tmp_path / "alone.toml"
    alone.write_text(
        'unset = ["x"]\n' + (Path(ri.__file__).parent / "studies/scenarios/data/paper_elastic.toml").read_text()
    )
    with pytest.raises(ri.ConfigurationError, match="goes with extends"):
        ri.build(str(alone))
