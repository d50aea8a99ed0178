"""The robust-impedance command, end to end on the shipped scenarios (short durations)."""

import json
import re
from pathlib import Path

import pytest

from robust_impedance.cli import main
from robust_impedance.loop.simulation import Run
from robust_impedance.studies.scenarios import list_scenarios

README = Path(__file__).resolve().parents[1] / "README.md"


def test_demo_writes_figures_metrics_run_and_replay(tmp_path, capsys):
    assert main(["demo", "--out", str(tmp_path), "--duration", "0.3", "--quiet"]) == 0
    out, err = capsys.readouterr()
    assert "paper_elastic" in out
    # the paper's gains fail the loop-rate check: said in one line (which loop, by how much, what to
    # do), not as a warning block; the designed gains' run beside them
    assert "warning" not in err and "FAIL" not in out + err
    note = [line for line in out.splitlines() if line.strip().startswith("note: the paper's continuous-time gains")]
    assert len(note) == 1 and "s loop at" in note[0] and "x its limit" in note[0] and "check paper_elastic" in note[0]
    assert "designed gains (design = 'auto'" in out and "status completed" in out.split("designed gains")[1]
    names = {p.name for p in tmp_path.iterdir()}
    for fig in (
        "fig02_position_y.png",
        "fig03_error_y.png",
        "fig04_interaction_force.png",
        "fig05_sliding_surface.png",
        "fig06_joint_torque.png",
    ):
        assert fig in names
    assert {"paper_elastic.npz", "paper_elastic_metrics.json", "paper_elastic_replay.html"} <= names
    metrics = json.loads((tmp_path / "paper_elastic_metrics.json").read_text())
    assert metrics["status"] == "completed" and metrics["duration"] == pytest.approx(0.3)


def test_paper_rigid_and_run_and_compare(tmp_path, capsys):
    assert main(["paper", "rigid", "--out", str(tmp_path), "--duration", "0.2", "--quiet", "--no-html"]) == 0
    assert (tmp_path / "fig08_interaction_force.png").is_file()
    assert main(["run", "panda_wall", "--out", str(tmp_path), "--duration", "0.1", "--quiet", "--no-html"]) == 0
    assert Run.load(tmp_path / "panda_wall.npz").metadata["scenario_name"] == "panda_wall"
    assert main(["compare", "paper_elastic", "--out", str(tmp_path), "--duration", "0.2", "--quiet"]) == 0
    out = capsys.readouterr().out
    assert re.search(r"vsmrc/true\s+\d", out) and "nominal/exact" in out
    table = json.loads((tmp_path / "paper_elastic_compare.json").read_text())
    assert set(table) == {f"{c}/{p}" for c in ("vsmrc", "vsmrc_no_robust", "nominal") for p in ("true", "exact")}


def test_view_writes_replay_without_resimulating(tmp_path, capsys):
    main(["paper", "elastic", "--out", str(tmp_path), "--duration", "0.1", "--quiet", "--no-html"])
    run_file = tmp_path / "paper_elastic.npz"
    html = tmp_path / "view.html"
    assert main(["view", str(run_file), "--html", str(html), "--no-browser"]) == 0
    assert html.stat().st_size > 100_000


def test_bad_input_is_reported_not_raised(tmp_path, capsys):
    assert main(["run", str(tmp_path / "nope.toml"), "--out", str(tmp_path)]) == 2
    assert "not found" in capsys.readouterr().err
    assert main(["view", str(tmp_path / "nope.npz"), "--no-browser"]) == 2


def test_list(capsys):
    assert main(["list"]) == 0
    out = capsys.readouterr().out
    for name in ("paper_elastic", "paper_rigid", "paper_rigid_onesided", "panda_wall"):
        assert name in out
    assert set(list_scenarios()) >= {"paper_elastic", "paper_rigid", "panda_wall"}


def test_readme_commands_match_the_cli():
    """The README's quick start stays true: its commands exist and name real subcommands."""
    text = README.read_text()
    assert 'pip install -e ".[viz]" && robust-impedance demo' in text
    assert 'pip install -e ".[test]" && python -m pytest' in text
    from robust_impedance.cli import build_parser

    sub = build_parser()._subparsers._group_actions[0].choices
    for cmd in re.findall(r"robust-impedance (\w+)", text):
        assert cmd in sub, f"README mentions 'robust-impedance {cmd}', which does not exist"


def test_bench_writes_json_with_machine(tmp_path, capsys):
    out = tmp_path / "bench.json"
    assert main(["bench", "--quick", "--out", str(out)]) == 0
    said, noise = capsys.readouterr()
    assert said.splitlines()[0].startswith("tick ") and "median / bare terms" in said  # a table on stdout
    assert "warning" not in noise  # its fixtures' expected notes kept to itself: stderr has the progress only
    data = json.loads(out.read_text())
    assert {"cpu", "cores", "versions"} <= set(data["machine"])
    assert {(r["arm"], r["bound"]) for r in data["tick"]} == {
        (a, b) for a in ("two_link", "ur5", "panda") for b in ("lumped", "composed")
    }
    assert all(r["ratio_terms"] > 0 and r["ratio_own"] > 0 for r in data["tick"])
    assert {r["scenario"] for r in data["simulation"]} == {"paper_elastic", "panda_wall"}
    assert len(data["lumped_vs_composed"]["bound_ratio_median"]) == 2


def test_check_fails_on_accuracy_past_the_tolerance_unless_asked_for_stability_only(tmp_path, capsys):
    """paper_touch holds its loop; its certified box's worst held force error (0.81 N, from 0.5 s
    after the first contact to the release) is past a 0.5 N design_tolerance: check exits 1 and
    says why, --stability-only exits 0. With the whole stated box certified as it is
    (``certify = "box"``), its design's 3.4 N at the massless corner is past the shipped 1 N, the
    prediction run on every vertex."""
    from pathlib import Path

    import robust_impedance as ri

    text = (Path(ri.__file__).parent / "studies/scenarios/data/paper_touch.toml").read_text()
    tight = tmp_path / "tight.toml"
    tight.write_text(text.replace("design_tolerance = [1.0, 0.005]", "design_tolerance = [0.5, 0.005]"))
    assert main(["check", str(tight)]) == 1
    err = capsys.readouterr().err
    assert "predicted accuracy is past design_tolerance" in err
    assert main(["check", str(tight), "--stability-only"]) == 0
    from robust_impedance.studies.scenarios.builder import predict_accuracy

    data = ri.load_scenario("paper_touch").data
    whole = ri.build({**data, "controller": {**data["controller"], "certify": "box"}}, plant="exact")
    acc = predict_accuracy(whole)
    assert len(acc.rows) == 5 and all(r.held for r in acc.rows)  # every vertex (the massless one by two stand-ins)
    assert acc.force_error > 1.0 and not acc.meets  # 3.39 N at {link2.mass=0, link2.Izz=2}


def test_a_second_compare_gets_new_names_and_strict_exits_with_the_worst_run(tmp_path, capsys):
    """A second compare into the same folder writes NAME_2_* (the first one's six runs kept);
    each run's status is printed; --strict exits with the worst run's code (paper_elastic's
    hand gains fail the loop-rate check but complete: 0)."""
    args = ["compare", "paper_elastic", "--out", str(tmp_path), "--duration", "0.2", "--quiet"]
    assert main(args) == 0
    first = sorted(p.name for p in tmp_path.glob("paper_elastic_*.npz"))
    assert main([*args, "--strict"]) == 0
    out = capsys.readouterr()
    assert "vsmrc/true: completed" in out.out and "writing paper_elastic_2_*" in out.err
    assert (tmp_path / "paper_elastic_2_compare.json").is_file()
    assert sorted(p.name for p in tmp_path.glob("paper_elastic_*.npz") if "_2_" not in p.name) == first
    assert len(list(tmp_path.glob("paper_elastic_2_*.npz"))) == len(first) == 6


def test_version_and_an_aligned_list(capsys):
    """``--version`` names the package's version; ``list`` starts every description in one
    column, however long the scenario names."""
    import robust_impedance as ri

    with pytest.raises(SystemExit) as done:
        main(["--version"])
    assert done.value.code == 0 and ri.__version__ in capsys.readouterr().out
    assert main(["list"]) == 0
    lines = [line for line in capsys.readouterr().out.splitlines() if line.strip()]
    names = ri.scenarios.list_scenarios()
    starts = {len(line) - len(line[len(name) :].lstrip()) for line, name in zip(lines, names, strict=True)}
    assert len(starts) == 1 and min(starts) > max(len(n) for n in names)


def test_every_option_has_its_help_text():
    import argparse

    from robust_impedance.cli import build_parser

    missing = []

    def walk(parser, name):
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction):
                for sub, sp in action.choices.items():
                    walk(sp, sub)
            elif action.help is None and not isinstance(action, argparse._HelpAction):
                missing.append((name, action.option_strings or action.dest))

    walk(build_parser(), "robust-impedance")
    assert missing == []


def test_view_on_a_machine_without_a_browser_says_where_the_replay_is(tmp_path, capsys, monkeypatch):
    import webbrowser

    import robust_impedance as ri

    run = ri.run_scenario("paper_elastic", duration=0.02, progress=False)
    path = run.save(tmp_path / "r.npz")
    monkeypatch.setattr(webbrowser, "open", lambda *a, **k: False)  # what a headless machine's webbrowser says
    assert main(["view", str(path)]) == 0
    err = capsys.readouterr().err
    assert "no browser could be opened" in err and str((tmp_path / "r.html").resolve()) in err
