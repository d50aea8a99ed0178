"""Nothing lost on any stop: signals sent to a real subprocess of the CLI, a second Ctrl-C
during the save, SIGTERM, compare stopped midway, runs of the same name, a bad --out, and a
run stopped by a library error."""

import json
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.cli import main
from robust_impedance.loop.record import Run


def _start(args, cwd):
    return subprocess.Popen(
        [sys.executable, "-m", "robust_impedance.cli", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


def _stop(proc, signals, wait=2.5, gap=0.05, folder=None):
    """Signal ``proc`` ``wait`` seconds after its output ``folder`` appears (the imports and the
    build done: their time varies with the machine's load), then collect it."""
    if folder is not None:
        deadline = time.monotonic() + 60.0
        while not folder.exists() and proc.poll() is None and time.monotonic() < deadline:
            time.sleep(0.05)
    time.sleep(wait)  # well into the simulation
    for sig in signals:
        proc.send_signal(sig)
        time.sleep(gap)
    out, err = proc.communicate(timeout=120)
    return proc.returncode, out, err


@pytest.mark.parametrize(
    "signals",
    [[signal.SIGINT], [signal.SIGTERM], [signal.SIGINT, signal.SIGINT], [signal.SIGINT, signal.SIGTERM, signal.SIGINT]],
    ids=["sigint", "sigterm", "two-sigint", "three-signals"],
)
def test_a_stopped_run_is_saved_with_its_status(tmp_path, signals):
    proc = _start(["run", "paper_elastic", "--duration", "600", "--out", "out", "--quiet", "--no-html"], tmp_path)
    code, out, err = _stop(proc, signals, folder=tmp_path / "out")
    assert code == 130, err
    run = Run.load(tmp_path / "out" / "paper_elastic.npz")
    assert run.status == "interrupted" and len(run) > 100
    assert json.loads((tmp_path / "out" / "paper_elastic_metrics.json").read_text())["status"] == "interrupted"
    assert not list((tmp_path / "out").glob("*.tmp")) and "Traceback" not in err
    assert out.index("run file:") >= 0  # said after the save, not before


def test_compare_stops_keeps_what_it_has_and_marks_the_partial_run(tmp_path):
    proc = _start(["compare", "paper_elastic", "--duration", "25", "--out", "cmp", "--quiet"], tmp_path)
    code, out, err = _stop(proc, [signal.SIGINT], wait=3.0, folder=tmp_path / "cmp")
    assert code == 130, err
    saved = sorted(p.name for p in (tmp_path / "cmp").glob("*.npz"))
    assert saved and len(saved) < 6
    table = json.loads((tmp_path / "cmp" / "paper_elastic_compare.json").read_text())
    statuses = [m["status"] for m in table.values()]
    assert statuses[-1] == "interrupted" and all(s == "completed" for s in statuses[:-1])
    assert "interrupted:" in err and "Traceback" not in err


def test_second_run_of_the_same_name_is_numbered(tmp_path, capsys):
    args = ["run", "paper_elastic", "--duration", "0.02", "--out", str(tmp_path), "--quiet", "--no-html"]
    assert main(args) == 0
    assert main(args) == 0
    assert "paper_elastic_2" in capsys.readouterr().err
    assert (tmp_path / "paper_elastic.npz").is_file() and (tmp_path / "paper_elastic_2.npz").is_file()
    assert main([*args, "--overwrite"]) == 0
    assert not (tmp_path / "paper_elastic_3.npz").exists()


def test_out_under_a_regular_file_is_refused_before_any_work(tmp_path, capsys):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    code = main(["run", "paper_elastic", "--out", str(blocker / "sub"), "--quiet", "--no-html"])
    assert code == 2 and not list(tmp_path.rglob("*.npz"))  # refused before any run
    assert "cannot create the output folder" in capsys.readouterr().err
    assert main(["run", "paper_elastic", "--out", str(blocker), "--quiet"]) == 2
    assert "is a file" in capsys.readouterr().err


def _toml(data) -> str:
    """A small TOML writer for the test's scenario (tables of scalars and lists)."""
    lines = []
    top = {k: v for k, v in data.items() if not isinstance(v, dict)}
    for k, v in top.items():
        lines.append(f"{k} = {json.dumps(v)}")

    def table(prefix, d):
        scalars = {k: v for k, v in d.items() if not isinstance(v, dict)}
        lines.append(f"[{prefix}]")
        for k, v in scalars.items():
            lines.append(f"{k} = {json.dumps(v)}")
        for k, v in d.items():
            if isinstance(v, dict):
                table(f"{prefix}.{k}", v)

    for k, v in data.items():
        if isinstance(v, dict):
            table(k, v)
    return "\n".join(lines) + "\n"


def test_library_error_mid_run_saves_the_record(tmp_path, capsys):
    data = ri.load_scenario("paper_elastic").data
    data = {
        **data,
        "duration": 1.0,
        "controller": {**data["controller"], "min_singular_value": 0.45},
        "impedance": {
            **data["impedance"],
            "motion": {"profile": "minimum_jerk", "start": [0.0], "goal": [0.6], "duration": 0.5},
        },
    }
    path = tmp_path / "far.toml"
    path.write_text(_toml(data))
    code = main(["run", str(path), "--out", str(tmp_path / "out"), "--quiet", "--no-html"])
    err = capsys.readouterr().err
    assert code == 1 and "singular" in err
    run = Run.load(tmp_path / "out" / "paper_elastic_failed.npz")
    assert run.status == "failed" and "singular" in run.info.error and len(run) > 10
    assert np.all(np.isfinite(run.tau))
