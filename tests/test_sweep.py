"""Robustness sweeps: the same table serially, on a 2-worker local Dask cluster and through a
real ``dask scheduler`` and worker; resume after a kill; a raising sample recorded; the worst
sample's scenario file reproduces its metrics; the report renders; bad input refused early."""

import math
import os
import signal
import socket
import subprocess
import sys
import time

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.studies.sweep_report import write_report
from robust_impedance.studies.sweeps import Axis, SweepError, SweepOptions, plan, read_results, sweep

pytest.importorskip("distributed")

OPTS = SweepOptions(samples=4, controllers=("vsmrc", "nominal"), duration=0.2)


def _table(rows):
    """Rows without their timing column, NaN made comparable."""
    out = []
    for r in sorted(rows, key=lambda r: r["id"]):
        out.append(
            {k: ("nan" if isinstance(v, float) and math.isnan(v) else v) for k, v in r.items() if k != "wall_time"}
        )
    return out


@pytest.fixture(scope="module")
def serial(tmp_path_factory):
    out = tmp_path_factory.mktemp("serial")
    return sweep("paper_elastic", out, OPTS, workers=0, progress=False)


def test_the_design_has_the_vertices_and_a_sobol_interior(serial):
    samples = plan(ri.scenarios.load_scenario("paper_elastic"), OPTS)
    assert len(samples) == (4 + 4) * 2
    vertices = [s for s in samples if s.kind == "vertex"]
    assert {(s.plant["link2.mass"], s.plant["link2.Izz"]) for s in vertices} == {(0, 0), (10, 0), (0, 2), (10, 2)}
    # the massless corners with inertia are not physical plants: skipped with the reason
    skipped = [r for r in serial.rows if r["status"] == "skipped"]
    assert {r["p:link2.mass"] for r in skipped} == {0.0} and all("not a physical plant" in r["reason"] for r in skipped)
    inside = [s.plant for s in samples if s.kind == "interior"]
    assert all(0 < p["link2.mass"] < 10 and 0 < p["link2.Izz"] < 2 for p in inside)
    assert plan(ri.scenarios.load_scenario("paper_elastic"), OPTS) == samples  # seeded
    assert len(serial.rows) == 16 and serial.ran == 16


def test_a_local_cluster_gives_the_serial_table(serial, tmp_path):
    local = sweep("paper_elastic", tmp_path / "local", OPTS, workers=2, progress=False)
    assert _table(local.rows) == _table(serial.rows)
    assert local.startup > 0
    # timed from the first sample submitted to the last result: start-up and shutdown apart
    assert local.extra["shutdown"] > 0
    assert local.elapsed < sum(r["wall_time"] for r in local.rows if r["status"] != "skipped")


def test_the_local_cluster_s_workers_wake_rarely():
    """The workers' event loops (ticks, monitors) wake at most once a second, so that they do not
    take the GIL from the sample's thread every 20 ms (Dask's defaults)."""
    from robust_impedance.studies.sweeps import _client

    client, close = _client(1, None)
    try:

        def periods(dask_worker):
            return {k: pc.callback_time for k, pc in dask_worker.periodic_callbacks.items()}

        (worker,) = client.run(periods).values()
        stealing = client.run_on_scheduler(lambda dask_scheduler: "stealing" in dask_scheduler.extensions)
    finally:
        close()
    # Dask's scheduler sets a worker's heartbeat to 0.5 s (up to 10 workers) in its reply to the
    # first one, about a second after start (distributed.scheduler.heartbeat_interval, not a
    # config key): twice a second is not the 50 wake-ups a second this guards against, and which
    # of the two a run sees depended on the machine's load
    heartbeat = worker.pop("heartbeat")
    assert worker and min(worker.values()) >= 1000, worker  # [ms]
    assert heartbeat >= 500
    assert not stealing


def _free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_a_running_scheduler_gives_the_serial_table(serial, tmp_path):
    port = _free_port()
    address = f"tcp://127.0.0.1:{port}"
    env = {**os.environ, "PYTHONWARNINGS": "ignore"}
    procs = [
        subprocess.Popen(
            [sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1", "--port", str(port),
             "--no-dashboard"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
        ),
    ]  # fmt: skip
    try:
        deadline = time.time() + 60
        while time.time() < deadline:  # until the scheduler listens
            with socket.socket() as probe:
                if probe.connect_ex(("127.0.0.1", port)) == 0:
                    break
            time.sleep(0.05)
        procs.append(
            subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", address, "--nthreads", "1", "--nworkers", "1",
                 "--no-dashboard"],
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env,
            )
        )  # fmt: skip
        from dask.distributed import Client

        with Client(address, timeout="30s") as c:
            c.wait_for_workers(1, timeout=60)
        remote = sweep("paper_elastic", tmp_path / "remote", OPTS, scheduler=address, progress=False)
        assert _table(remote.rows) == _table(serial.rows)
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            p.wait(timeout=30)


def test_resume_after_a_killed_sweep(serial, tmp_path):
    out = tmp_path / "killed"
    cmd = [sys.executable, "-m", "robust_impedance.cli", "sweep", "paper_elastic", "--out", str(out), "--samples",
           "4", "--controllers", "vsmrc,nominal", "--duration", "0.2", "--workers", "0", "--quiet"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    results = out / "results.csv"
    deadline = time.time() + 120
    while time.time() < deadline:
        if results.is_file() and len(results.read_text().splitlines()) >= 9:  # the header and 8 rows
            break
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    done = len(read_results(out))
    assert 8 <= done < 16
    rerun: list[int] = []
    resumed = sweep("paper_elastic", out, OPTS, workers=0, progress=False, on_row=lambda r: rerun.append(r["id"]))
    assert len(rerun) == 16 - done  # the finished samples were not run again
    assert _table(resumed.rows) == _table(serial.rows)
    with pytest.raises(SweepError, match="holds another sweep"):
        sweep("paper_elastic", out, SweepOptions(samples=2, duration=0.2), workers=0, progress=False)


def test_a_sample_that_raises_is_recorded_not_fatal(tmp_path, monkeypatch):
    (tmp_path / "broken_ctl.py").write_text(
        "def factory(model, impedance, **kw):\n    raise RuntimeError('this controller cannot be built')\n"
    )
    monkeypatch.syspath_prepend(str(tmp_path))
    opts = SweepOptions(samples=2, vertices=0, controllers=("vsmrc", "broken_ctl:factory"), duration=0.1)
    result = sweep("paper_elastic", tmp_path / "out", opts, workers=0, progress=False)
    broken = [r for r in result.rows if r["controller"] == "broken_ctl:factory"]
    assert len(broken) == 2 and all(r["status"] == "failed" for r in broken)
    assert all("this controller cannot be built" in r["reason"] for r in broken)
    assert all(r["status"] == "completed" for r in result.rows if r["controller"] == "vsmrc")


_KILLER = """
import os, signal
from pathlib import Path

from robust_impedance.studies.scenarios.build import controller_factory


def _in_a_worker():
    try:
        from distributed import get_worker

        get_worker()
        return True
    except ValueError:
        return False


def doomed(model, impedance, **kw):  # kills its worker every time (the sweep's own check runs it here)
    if _in_a_worker():
        os.kill(os.getpid(), signal.SIGKILL)
    raise RuntimeError("not in a worker")


def flaky(model, impedance, **kw):  # kills its worker the first time only
    marker = Path(os.environ["KILLER_MARKER"])
    if _in_a_worker() and not marker.exists():
        marker.write_text("killed once")
        os.kill(os.getpid(), signal.SIGKILL)
    from robust_impedance import NominalImpedanceController

    return NominalImpedanceController(model, impedance, period=kw["period"])
"""


def test_a_lost_worker_s_sample_is_retried_once_then_failed(tmp_path, monkeypatch):
    (tmp_path / "killer_ctl.py").write_text(_KILLER)
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setenv("KILLER_MARKER", str(tmp_path / "marker"))
    opts = SweepOptions(
        samples=2, vertices=0, controllers=("killer_ctl:flaky", "vsmrc", "killer_ctl:doomed"), duration=0.1
    )
    result = sweep("paper_elastic", tmp_path / "out", opts, workers=1, progress=False)
    flaky = [r for r in result.rows if r["controller"] == "killer_ctl:flaky"]
    assert sorted((r["status"], r["attempts"]) for r in flaky) == [("completed", 1), ("completed", 2)]
    doomed = [r for r in result.rows if r["controller"] == "killer_ctl:doomed"]
    assert all(r["status"] == "failed" and r["attempts"] == 2 for r in doomed), doomed
    assert all("worker was lost 2 times" in r["reason"] for r in doomed)
    assert all(r["status"] == "completed" for r in result.rows if r["controller"] == "vsmrc")
    assert (tmp_path / "marker").exists()
    # a worker holds only the sample it runs: the other samples were not lost with it
    assert all(r["attempts"] == 1 for r in result.rows if "killer" not in r["controller"])


def test_the_worst_sample_reproduces_and_the_report_renders(serial, tmp_path):
    s = write_report(serial.folder, "paper_elastic", OPTS.duration)
    entry = s["controllers"]["vsmrc"]
    worst = entry["metrics"]["e_peak"]
    assert "not a bound" in s["statement"] and entry["counts"]["completed"] == 6
    row = next(r for r in serial.rows if r["id"] == worst["worst_sample"]["id"])
    assert (
        worst["worst"]
        == row["e_peak"]
        == max(r["e_peak"] for r in serial.rows if r["controller"] == "vsmrc" and r["status"] == "completed")
    )
    run = ri.run_scenario(serial.folder / "worst_vsmrc.toml")
    m = run.metrics()
    assert max(m["e_peak"][1:]) == pytest.approx(row["e_peak"], rel=1e-12)
    assert m["force_error_settled"][0] == pytest.approx(row["force_error"], rel=1e-12)
    assert entry["check"]["available"] and "link2.mass" in entry["check"]["certified"]
    html = (serial.folder / "report.html").read_text()
    assert html.count("<img") >= 5 and "not a bound" in html
    _renders(serial.folder / "report.html", tmp_path)


def _renders(page, tmp_path):
    import shutil
    import tempfile

    browser = next(
        (shutil.which(b) for b in ("chromium", "chromium-browser", "google-chrome") if shutil.which(b)), None
    )
    if browser is None:
        pytest.skip("no Chromium on this machine (.ci/run installs Debian's chromium)")
    from PIL import Image

    shot = tmp_path / "report.png"
    subprocess.run(
        [browser, "--headless", "--no-sandbox", "--disable-gpu", "--proxy-server=127.0.0.1:9",
         f"--user-data-dir={tempfile.mkdtemp()}", "--window-size=1000,1400", f"--screenshot={shot}",
         page.resolve().as_uri()],
        timeout=180, check=True, capture_output=True,
    )  # fmt: skip
    img = np.asarray(Image.open(shot).convert("RGB"), dtype=float)
    assert img.std() > 10.0  # the table and figures are drawn
    colours = {tuple(c) for c in (img[::4, ::4] // 16).reshape(-1, 3).astype(int)}
    assert len(colours) > 10  # the scatter's colours, not only text


def test_bad_input_is_refused_before_any_run(tmp_path):
    with pytest.raises(SweepError, match="cannot vary 'environment.stifness': not a scenario key"):
        sweep("paper_elastic", tmp_path / "a", SweepOptions(vary=(Axis("environment.stifness", 1e3, 1e6),)))
    with pytest.raises(SweepError, match="the range \\[5, 1\\] is empty"):
        sweep("paper_elastic", tmp_path / "b", SweepOptions(vary=(Axis("environment.stiffness", 5, 1),)))
    with pytest.raises(SweepError, match="cannot vary 'environment.type': it is not a number"):
        sweep("paper_elastic", tmp_path / "c", SweepOptions(vary=(Axis("environment.type", 0, 1),)))
    port = _free_port()
    with pytest.raises(SweepError, match=f"the Dask scheduler at tcp://127.0.0.1:{port} does not answer"):
        sweep("paper_elastic", tmp_path / "d", OPTS, scheduler=f"tcp://127.0.0.1:{port}")
    bad = {**ri.scenarios.load_scenario("paper_elastic").data}
    bad["controller"] = {**bad["controller"], "design": "auto"}  # and the hand gains: no sample could run
    with pytest.raises(SweepError, match="cannot run with controller 'vsmrc'.*design.*do not give"):
        sweep(bad, tmp_path / "d", OPTS, workers=0)
    for bad_options, message in (
        (SweepOptions(samples=-3), "samples must be an integer >= 0"),
        (SweepOptions(vertices=-2), "vertices .* must be an integer >= 0"),
        (SweepOptions(seed=-5), "seed must be an integer >= 0"),
        (SweepOptions(duration=0.0), "duration must be a positive number of seconds"),
        (SweepOptions(time_limit=-1.0), "time_limit must be a positive number of seconds"),
        (SweepOptions(time_limit=math.nan), "time_limit must be a positive number of seconds"),
    ):
        with pytest.raises(SweepError, match=message):
            sweep("paper_elastic", tmp_path / "d", bad_options, workers=0)
    with pytest.raises(SweepError, match="'notaurl' is not a scheduler address"):
        sweep("paper_elastic", tmp_path / "d", OPTS, scheduler="notaurl")
    from robust_impedance.studies.scenarios.schema import ScenarioError

    with pytest.raises(ScenarioError, match=r"\[sweep\] samples: must be an integer"):  # the scenario's section
        sweep({**ri.scenarios.load_scenario("paper_elastic").data, "sweep": {"samples": "many"}}, tmp_path / "d")
    assert not any((tmp_path / x).exists() for x in "abcd")  # nothing was started
    from robust_impedance.cli import main

    assert main(["sweep", "paper_elastic", "--vary", "environment.stiffness=1e3", "--out", str(tmp_path / "e")]) == 2


def test_a_varied_axis_is_a_grid_or_a_sobol_dimension():
    scn = ri.scenarios.load_scenario("paper_elastic")
    grid = plan(
        scn,
        SweepOptions(samples=2, vertices=0, controllers=("vsmrc",), vary=(Axis("environment.stiffness", 1e3, 1e6, 4),)),
    )
    assert [s.values["environment.stiffness"] for s in grid[:4]] == [1e3, 1e4, 1e5, 1e6]  # log-spaced
    sob = plan(
        scn, SweepOptions(samples=4, vertices=0, controllers=("vsmrc",), vary=(Axis("faults.sensing_delay", 0, 3),))
    )
    delays = [s.values["faults.sensing_delay"] for s in sob]
    assert all(d == int(d) and 0 <= d <= 3 for d in delays) and len(set(delays)) > 1


def test_a_sample_keeps_the_scenarios_engine():
    from robust_impedance.studies.sweeps import sample_scenario

    data = ri.scenarios.load_scenario("paper_elastic").data
    how = {"engine": "mujoco", "contact": "mujoco", "mujoco_contact": {"condim": 1}}
    scn = ri.scenarios.load_scenario({**data, "plant": {**how, "scale": {"link2": 1.2}}})
    s = plan(scn, SweepOptions(samples=1, vertices=0, controllers=("vsmrc",)))[0]
    out = sample_scenario(scn, s, 0.1)
    # how the plant is simulated stays; which plant it is, is the sample's
    assert out.data["plant"] == {**how, "physical": dict(s.plant)}
    assert set(s.plant) == {"link2.mass", "link2.Izz"}


def _sweep_stopped(out, samples: int, duration: float, workers: int, rows: int, into: float = 0.0):
    """A ``sweep paper_elastic`` CLI process sent SIGINT (to its whole process group, as a
    terminal's Ctrl-C) once ``rows`` rows are on disk and ``into`` s more have passed; the
    process, its stderr and its command."""
    cmd = [sys.executable, "-m", "robust_impedance.cli", "sweep", "paper_elastic", "--out", str(out), "--samples",
           str(samples), "--controllers", "vsmrc", "--duration", str(duration), "--workers", str(workers),
           "--quiet"]  # fmt: skip
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    results = out / "results.csv"
    deadline = time.time() + 120
    while time.time() < deadline and proc.poll() is None:
        if results.is_file() and len(results.read_text().splitlines()) >= rows + 1:  # the header and the rows
            break
        time.sleep(0.02)
    time.sleep(into)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    return proc, err, cmd


def test_ctrl_c_keeps_the_samples_done_and_the_same_command_resumes(tmp_path):
    """Ctrl-C in a terminal: SIGINT to the whole process group (the Dask workers too)."""
    out = tmp_path / "stopped"
    proc, err, cmd = _sweep_stopped(out, samples=8, duration=0.5, workers=1, rows=5)
    assert proc.returncode == 130, err
    assert "interrupted: the samples done are kept" in err and "Traceback" not in err, err
    kept = read_results(out)
    assert 5 <= len(kept) < 12 and len({r["id"] for r in kept}) == len(kept)
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rows = read_results(out)
    assert sorted(r["id"] for r in rows) == list(range(12))  # 4 vertices and 8 Sobol points, each once
    again = {r["id"]: r for r in rows}
    assert all(again[r["id"]]["e_peak"] == r["e_peak"] for r in kept if r["status"] == "completed")


def test_time_limits_kept_runs_vertex_subsets_and_the_progress_bar(tmp_path, capsys):
    scn = ri.scenarios.load_scenario("paper_elastic")
    # a stated random subset of the vertices: seeded, distinct corners of the box
    sub = [s for s in plan(scn, SweepOptions(samples=0, vertices=2, controllers=("vsmrc",))) if s.kind == "vertex"]
    corners = {(s.plant["link2.mass"], s.plant["link2.Izz"]) for s in sub}
    assert len(sub) == 2 and len(corners) == 2 and corners <= {(0, 0), (10, 0), (0, 2), (10, 2)}
    assert plan(scn, SweepOptions(samples=0, vertices=2, controllers=("vsmrc",))) == sub
    # a sample past its time limit is a row with the reason, and the sweep goes on
    limited = SweepOptions(samples=1, vertices=0, controllers=("vsmrc",), duration=2.0, time_limit=0.05)
    slow = sweep(scn, tmp_path / "slow", limited, workers=0, progress=False)
    (row,) = slow.rows
    assert row["status"] == "timeout" and "past the time limit of 0.05 s" in row["reason"]
    # --keep-runs: each sample's run file, whose metrics are the row's; the progress bar
    kept = sweep(
        scn, tmp_path / "kept", SweepOptions(samples=2, vertices=0, controllers=("vsmrc",), duration=0.2),
        workers=0, progress=True, keep_runs=True,
    )  # fmt: skip
    bar = capsys.readouterr().err
    assert "2/2" in bar and "not completed: 0" in bar and "left:" in bar
    for r in kept.rows:
        run = ri.Run.load(kept.folder / "runs" / f"sample_{r['id']}.npz")
        assert len(run) == r["ticks"] and max(run.metrics()["e_peak"][1:]) == pytest.approx(r["e_peak"], rel=1e-12)


def test_the_summary_sets_the_check_s_prediction_against_each_sample(tmp_path):
    data = ri.scenarios.load_scenario("paper_elastic").data
    ctl = {k: v for k, v in data["controller"].items() if k not in ("D", "eps", "boundary_layer", "null_damping")}
    scn = {**data, "controller": {**ctl, "design": "auto", "certify": {"link2.Izz": [0.05, 2.0]}}}
    opts = SweepOptions(samples=4, controllers=("vsmrc",), duration=0.2)
    result = sweep(scn, tmp_path / "designed", opts, workers=0, progress=False)
    s = write_report(result.folder, ri.scenarios.load_scenario(scn), opts.duration)
    check = s["controllers"]["vsmrc"]["check"]
    assert check["available"] and check["ok"]
    box = check["certified"]
    assert box["link2.Izz"] == pytest.approx([0.05, 2.0])
    ran = [r for r in result.rows if r["status"] != "skipped"]
    inside = [r for r in ran if all(lo - 1e-12 <= r[f"p:{k}"] <= hi + 1e-12 for k, (lo, hi) in box.items())]
    assert 0 < len(inside) < len(ran)  # the box's Izz = 0 corners are outside the certified sub-box
    assert check["predicted_to_hold"] == len(inside)
    assert check["disagree_held_but_did_not_complete"] == [r["id"] for r in inside if r["status"] != "completed"] == []
    outside = [r for r in ran if r not in inside and r["status"] == "completed"]
    assert check["not_certified_but_completed"] == len(outside)


def test_the_report_keeps_its_check_and_a_resume_or_a_new_report_reuses_it(tmp_path, monkeypatch):
    """The check behind the summary's prediction is made once per sweep folder (check.json,
    keyed by the scenario and the version): writing the report again, as a resume does, reads
    it; another scenario in the same folder makes its own."""
    from robust_impedance.studies import sweep_report

    made = []
    real = sweep_report.check_scenario

    def counted(scn, **kw):
        made.append(kw)
        return real(scn, **kw)

    monkeypatch.setattr(sweep_report, "check_scenario", counted)
    scn = ri.scenarios.load_scenario("paper_elastic")
    opts = SweepOptions(samples=1, vertices=1, controllers=("vsmrc",), duration=0.05)
    result = sweep(scn, tmp_path / "s", opts, workers=0, progress=False)
    first = sweep_report.summary(result.folder, scn)["controllers"]["vsmrc"]["check"]
    assert made == [{"accuracy": False}] and (result.folder / sweep_report.CHECK_FILE).is_file()
    again = sweep_report.summary(result.folder, scn)["controllers"]["vsmrc"]["check"]  # as a resume's report
    assert len(made) == 1 and again == first and first["available"]
    other = {**scn.data, "controller": {**scn.data["controller"], "D": [30.0, 30.0]}}
    sweep_report.summary(result.folder, ri.scenarios.load_scenario(other))
    assert len(made) == 2


def test_the_readme_s_python_sweep_runs(tmp_path, monkeypatch, capsys):
    """docs/sweeps.md's Python sweep block, run as written but small (1 Sobol point, 0.05 s, serial)."""
    import dataclasses
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "sweeps.md").read_text()
    (block,) = [b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "ri.sweep(" in b]
    real = ri.sweep

    def small(scenario, out, options, **kw):
        kw["workers"], kw["scheduler"] = 0, None
        return real(scenario, tmp_path / out, dataclasses.replace(options, samples=1, duration=0.05), **kw)

    monkeypatch.setattr(ri, "sweep", small)
    exec(compile(block, "docs/sweeps.md", "exec"), {"__name__": "__main__"})
    sid, force_error, elapsed = capsys.readouterr().out.split()
    assert float(force_error) >= 0 and float(elapsed) > 0
    assert (tmp_path / "sweep_out" / "results.csv").is_file()


def test_the_pass_fail_map_takes_two_chosen_parameters(tmp_path):
    from robust_impedance.studies.sweeps import map_columns

    scn = ri.scenarios.load_scenario("paper_elastic")
    opts = SweepOptions(
        samples=2, controllers=("vsmrc",), duration=0.05, vary=(Axis("environment.stiffness", 1e3, 1e4),)
    )
    assert map_columns(scn, opts, None) is None  # the first two by default
    pair = map_columns(scn, opts, ["environment.stiffness", "link2.Izz"])
    assert pair == ("v:environment.stiffness", "p:link2.Izz")
    stated = ri.scenarios.load_scenario({**scn.data, "sweep": {"map": ["environment.stiffness", "link2.Izz"]}})
    assert map_columns(stated, opts, None) == pair  # a scenario's [sweep] map
    from robust_impedance.studies.sweeps import fingerprint

    assert fingerprint(stated, opts) == fingerprint(scn, opts)  # the map is the report's: the same sweep
    with pytest.raises(SweepError, match=r"cannot map \['link2.izz'\].*link2.mass, link2.Izz, environment.stiffness"):
        map_columns(scn, opts, ["link2.izz", "link2.mass"])
    with pytest.raises(SweepError, match="takes two parameters"):
        map_columns(scn, opts, ["link2.mass"])
    result = sweep(scn, tmp_path / "mapped", opts, workers=0, progress=False)
    s = write_report(result.folder, scn, opts.duration, pair)
    assert s["pass_fail_map"] == ["environment.stiffness", "link2.Izz"]
    assert (result.folder / "figures" / "pass_fail_map.png").is_file()
    from robust_impedance.cli import main

    # the CLI refuses an unknown name before any run
    assert main(["sweep", "paper_elastic", "--map", "link2.mass,nope", "--out", str(tmp_path / "m"), "--quiet"]) == 2
    assert not (tmp_path / "m").exists()


def test_a_row_that_cannot_be_written_stops_the_sweep_with_what_is_kept(tmp_path, monkeypatch):
    """A row that cannot be written (here its folder is gone; a full disk is the same OSError)
    stops the sweep with the library's error; the rows written are kept and the same command
    resumes."""
    from robust_impedance.studies import sweeps

    real = sweeps.Results.append
    calls = []

    def failing(self, row):
        calls.append(row["id"])
        path = self.path
        if len(calls) == 3:
            self.path = tmp_path / "gone" / "results.csv"
        try:
            real(self, row)
        finally:
            self.path = path

    opts = SweepOptions(samples=4, vertices=0, controllers=("vsmrc",), duration=0.05)
    monkeypatch.setattr(sweeps.Results, "append", failing)
    with pytest.raises(SweepError, match=r"cannot write sample \d+'s row .* the 2 rows written are kept"):
        sweep("paper_elastic", tmp_path / "out", opts, workers=0, progress=False)
    monkeypatch.undo()
    assert len(read_results(tmp_path / "out")) == 2
    resumed = sweep("paper_elastic", tmp_path / "out", opts, workers=0, progress=False)
    assert resumed.ran == 2 and len(resumed.rows) == 4


def test_axes_out_of_the_schema_s_range_or_given_twice_are_refused(tmp_path, capsys):
    """--vary of one key twice dropped the first axis; a range leaving the key's allowed values
    made every sample outside it a "skipped" row. Both are refused before any run, from the
    schema (the key's kind), in Python and on the command line (exit 2, one line)."""
    from robust_impedance.cli import main

    for vary, message in (
        ((Axis("environment.stiffness", 1e3, 1e4, 2), Axis("environment.stiffness", 1e5, 1e6, 2)), "varied once"),
        ((Axis("environment.stiffness", -1e3, 1e3, 2),), "must be a finite number > 0 \\[N/m\\]"),
        ((Axis("faults.drop_rate", 0.0, 3.0, 2),), "must be a probability, 0 to 1"),
        ((Axis("faults.sensing_delay", -2, 3),), "must be an integer >= 0"),
    ):
        with pytest.raises(SweepError, match=message):
            sweep("paper_elastic", tmp_path / "a", SweepOptions(vary=vary), workers=0)
    assert not (tmp_path / "a").exists()
    args = ["sweep", "paper_elastic", "--out", str(tmp_path / "b"), "--workers", "0"]
    twice = ["--vary", "environment.stiffness=1e3:1e4:2", "--vary", "environment.stiffness=1e5:1e6:2"]
    assert main([*args, *twice]) == 2
    assert main([*args, "--vary", "faults.drop_rate=0:3:2"]) == 2
    err = capsys.readouterr().err
    assert "varied once" in err and "probability" in err and "Traceback" not in err
    assert not (tmp_path / "b").exists()
    # the probabilities are the schema's: a scenario file with drop_rate = 3 is refused at load
    from robust_impedance.studies.scenarios.schema import ScenarioError

    with pytest.raises(ScenarioError, match="drop_rate: must be a probability"):
        ri.load_scenario({**ri.load_scenario("paper_elastic").data, "faults": {"drop_rate": 3.0}})


def test_controllers_given_as_a_string_and_workers_past_the_cores(tmp_path):
    assert SweepOptions(controllers="vsmrc").check().controllers == ("vsmrc",)  # not 'v', 's', 'm', 'r', 'c'
    assert SweepOptions(controllers="vsmrc,nominal").controllers == ("vsmrc", "nominal")
    with pytest.raises(SweepError, match="unknown controllers \\['vsmr'\\]"):
        SweepOptions(controllers="vsmr").check()
    with pytest.raises(SweepError, match="workers must be an integer >= 0"):
        sweep("paper_elastic", tmp_path / "w", OPTS, workers=2.5)
    cores = os.cpu_count() or 1
    from robust_impedance.errors import RobustImpedanceWarning

    small = SweepOptions(samples=0, vertices=1, controllers=("nominal",), duration=0.05)
    with pytest.warns(RobustImpedanceWarning, match=f"more than this machine's {cores} cores"):
        result = sweep("paper_elastic", tmp_path / "w", small, workers=1000, progress=False)
    assert [r["status"] for r in result.rows] == ["completed"]


def test_a_serial_sweep_stopped_with_ctrl_c_stops_and_the_resume_runs_the_stopped_sample(tmp_path):
    """Serial (--workers 0): Ctrl-C stored the running sample as an "interrupted" row, ran on,
    exited 0, and a resume never ran it again. Now the sweep stops (130) with the rows done,
    none of them interrupted, and the resume runs the rest."""
    out = tmp_path / "serial"
    proc, err, cmd = _sweep_stopped(out, samples=4, duration=0.5, workers=0, rows=2, into=0.1)
    assert proc.returncode == 130, err
    kept = read_results(out)
    assert 2 <= len(kept) < 8 and all(r["status"] != "interrupted" for r in kept), [r["status"] for r in kept]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    rows = read_results(out)
    assert sorted(r["id"] for r in rows) == list(range(8))  # 4 vertices and 4 Sobol points, each once
    assert all(r["status"] != "interrupted" for r in rows)


def test_a_cut_row_is_never_a_result_and_runs_again(tmp_path):
    """A row cut by a full disk (ending `...,0.00`) or just after its id: its check fails, so
    a resume drops it (the sample runs again) and read_results never reports it."""
    from robust_impedance.studies.sweeps import CHECK_COLUMN, Results, read_results

    cols = ["id", "status", "e_peak", "force_error"]
    res = Results(tmp_path, "fp", cols, {})
    for i in range(3):
        res.append({"id": i, "status": "completed", "e_peak": 0.0123 + i, "force_error": 1.5})
    path = tmp_path / "results.csv"
    text = path.read_text()
    lines = text.splitlines()
    assert lines[0].endswith(CHECK_COLUMN)
    cut_value = "\n".join([*lines[:3], lines[3].split(",")[0] + ",completed,0.00"]) + "\n"  # a full disk
    path.write_text(cut_value)
    again = Results(tmp_path, "fp", cols, {})
    assert sorted(again.done) == [0, 1]
    assert [r["id"] for r in read_results(tmp_path)] == [0, 1]
    assert all(r["e_peak"] > 0.01 for r in read_results(tmp_path))
    path.write_text("\n".join([*lines[:3], "2,"]) + "\n")  # cut just after the id
    assert sorted(Results(tmp_path, "fp", cols, {}).done) == [0, 1]
    tampered = path.read_text().replace("1.0123", "9.0123")
    path.write_text(tampered)
    assert sorted(Results(tmp_path, "fp", cols, {}).done) == [0]


def test_the_report_shows_numbers_to_four_digits():
    from robust_impedance.studies.sweep_report import _short

    assert _short({"link2.mass": [0.8240000000000001, 1.236]}) == "{link2.mass: [0.824, 1.236]}"
    assert _short((1e-9, "x", 3)) == "[1e-09, x, 3]"


def test_a_sweep_says_what_it_runs_before_its_first_sample(tmp_path, capsys):
    opts = SweepOptions(samples=1, vertices=0, controllers=("vsmrc", "nominal"), duration=0.02)
    sweep("paper_elastic", tmp_path / "out", opts, workers=0, progress=True)
    first = capsys.readouterr().err.splitlines()[0]
    assert first == "sweep of paper_elastic: 1 plant/value samples x 2 controller(s) = 2 runs, serially"
