"""Nothing lost on any stop: signals sent to a real subprocess of the CLI, a second Ctrl-C
during the save, SIGTERM, compare stopped midway, runs of the same name, a bad --out, and a
run stopped by a library error."""

import json
import signal
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np
import pytest

import robust_impedance as ri
from robust_impedance.cli import main
from robust_impedance.loop.record import Run


def _start(args, cwd, stderr=None):
    """The CLI in a subprocess (stderr to the file ``stderr``, for :func:`_stop` to watch)."""
    return subprocess.Popen(
        [sys.executable, "-m", "robust_impedance.cli", *args],
        cwd=cwd,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE if stderr is None else stderr.open("w"),
        text=True,
    )


def _stop(proc, signals, stderr, runs=1, settle=0.3, gap=0.05):
    """Signal ``proc`` once the progress bar of its ``runs``-th simulation is in the file
    ``stderr`` and ``settle`` s more have passed (well into that simulation, however fast or
    loaded the machine), then collect it: the exit code, stdout and stderr.
    """
    deadline = time.monotonic() + 120.0
    while proc.poll() is None and time.monotonic() < deadline:
        bars = [line for line in stderr.read_text().split("\n") if "simulating [" in line]
        if len(bars) >= runs:
            break
        time.sleep(0.02)
    time.sleep(settle)
    for sig in signals:
        proc.send_signal(sig)
        time.sleep(gap)
    out, _ = proc.communicate(timeout=120)
    return proc.returncode, out, stderr.read_text()


@pytest.mark.parametrize(
    "signals",
    [[signal.SIGINT], [signal.SIGTERM], [signal.SIGINT, signal.SIGINT], [signal.SIGINT, signal.SIGTERM, signal.SIGINT]],
    ids=["sigint", "sigterm", "two-sigint", "three-signals"],
)
def test_a_stopped_run_is_saved_with_its_status(tmp_path, signals):
    log = tmp_path / "stderr.txt"
    proc = _start(["run", "paper_elastic", "--duration", "600", "--out", "out", "--no-html"], tmp_path, log)
    code, out, err = _stop(proc, signals, log)
    assert code == 130, err
    run = Run.load(tmp_path / "out" / "paper_elastic.npz")
    assert run.status == "interrupted" and len(run) > 100
    assert json.loads((tmp_path / "out" / "paper_elastic_metrics.json").read_text())["status"] == "interrupted"
    assert not list((tmp_path / "out").glob("*.tmp")) and "Traceback" not in err
    assert out.index("run file:") >= 0  # said after the save, not before


def test_compare_stops_keeps_what_it_has_and_marks_the_partial_run(tmp_path):
    log = tmp_path / "stderr.txt"
    proc = _start(["compare", "paper_elastic", "--duration", "25", "--out", "cmp"], tmp_path, log)
    code, out, err = _stop(proc, [signal.SIGINT], log, runs=2)  # into the second of the six runs
    assert code == 130, err
    saved = sorted(p.name for p in (tmp_path / "cmp").glob("*.npz"))
    assert saved and len(saved) < 6
    table = json.loads((tmp_path / "cmp" / "paper_elastic_compare.json").read_text())
    statuses = [m["status"] for m in table.values()]
    assert statuses[-1] == "interrupted" and all(s == "completed" for s in statuses[:-1])
    assert "interrupted:" in err and "Traceback" not in err


def test_second_run_of_the_same_name_is_numbered(tmp_path, capsys):
    args = ["run", "paper_elastic", "--duration", "0.02", "--out", str(tmp_path), "--quiet", "--no-html"]
    assert main([*args, "--no-figures"]) == 0
    assert not list(tmp_path.glob("*.png"))  # --no-figures: the run file and metrics only
    assert main(args) == 0
    assert "paper_elastic_2" in capsys.readouterr().err
    assert (tmp_path / "paper_elastic.npz").is_file() and (tmp_path / "paper_elastic_2.npz").is_file()
    assert list(tmp_path.glob("paper_elastic_2_*.png"))  # figures by default
    assert main([*args, "--overwrite", "--no-figures"]) == 0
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


# ---------------------------------------------------------------------- races and dead writers (#24)
def test_two_runs_started_at_once_never_share_a_name(tmp_path):
    """The free name is reserved atomically: two runs of one scenario into one folder, started
    together, give paper_elastic and paper_elastic_2, both complete."""
    args = ["run", "paper_elastic", "--duration", "0.05", "--out", "out", "--quiet", "--no-html", "--no-figures"]
    procs = [_start(args, tmp_path) for _ in range(3)]
    results = [p.communicate(timeout=180) for p in procs]
    assert [p.returncode for p in procs] == [0, 0, 0], [r[1] for r in results]
    names = sorted(p.name for p in (tmp_path / "out").glob("*.npz"))
    assert names == ["paper_elastic.npz", "paper_elastic_2.npz", "paper_elastic_3.npz"]
    for name in names:
        assert Run.load(tmp_path / "out" / name).status == "completed"


def test_a_reservation_not_written_is_released(tmp_path, capsys):
    """A run that fails at build leaves no empty NAME.npz behind, and says its error once."""
    bad = tmp_path / "bad.toml"
    bad.write_text('extends = "paper_elastic"\n[robot]\nsource = "no_such_arm.urdf"\n')
    assert main(["run", str(bad), "--out", str(tmp_path / "out"), "--quiet", "--no-html"]) == 2
    err = capsys.readouterr().err
    assert err.count("error:") == 1 and "no_such_arm.urdf" in err
    assert list((tmp_path / "out").iterdir()) == []


_EXPORT = """
import sys
import robust_impedance as ri
from robust_impedance.loop.record import Run
from robust_impedance.viz.meshcat import export_html
run = Run.load(sys.argv[1])
for _ in range(int(sys.argv[3])):
    export_html(run, sys.argv[2])
print("ok")
"""


def test_two_processes_exporting_one_replay(tmp_path):
    """export_html writes through a temporary of its own: two processes writing the same
    replay many times never fail (a fixed NAME.html.tmp did, about 1 in 50)."""
    assert main(["run", "paper_elastic", "--duration", "0.02", "--out", str(tmp_path), "--quiet", "--no-html"]) == 0
    src = tmp_path / "paper_elastic.npz"
    script = tmp_path / "export.py"
    script.write_text(_EXPORT)
    html = tmp_path / "replay.html"
    cmd = [sys.executable, str(script), str(src), str(html), "25"]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    outs = [p.communicate(timeout=300) for p in procs]
    assert [p.returncode for p in procs] == [0, 0], [o[1][-2000:] for o in outs]
    assert html.read_text().rstrip().endswith("</html>")
    assert not [p for p in tmp_path.iterdir() if p.name.endswith(".tmp")]


_WRITER = """
import sys, time
from pathlib import Path
from robust_impedance._files import write_atomically
def slow(fh):
    fh.write(b"x" * 100000)
    fh.flush()
    print("writing", flush=True)
    time.sleep(600)
write_atomically(Path(sys.argv[1]), slow)
"""


def _writer(tmp_path, target):
    script = tmp_path / "writer.py"
    script.write_text(_WRITER)
    proc = subprocess.Popen([sys.executable, str(script), str(target)], stdout=subprocess.PIPE, text=True)
    assert proc.stdout.readline().strip() == "writing"
    tmp = next(p for p in target.parent.iterdir() if p.name.startswith(f".{target.name}.") and p.name.endswith(".tmp"))
    return proc, tmp


def test_kill_9_during_a_save_leaves_no_temporary_after_the_next_write(tmp_path):
    """A writer killed with SIGKILL leaves its .NAME.XXXXXXXX.tmp; the next write into the
    folder removes it (once it is a few seconds old), and never a live writer's."""
    import os

    from robust_impedance._files import STALE_AFTER, write_atomically

    folder = tmp_path / "out"
    folder.mkdir()
    dead, dead_tmp = _writer(tmp_path, folder / "a.npz")
    dead.send_signal(signal.SIGKILL)
    dead.wait(timeout=30)
    live, live_tmp = _writer(tmp_path, folder / "b.npz")
    try:
        other = folder / ".notes.tmp"  # not of the library's naming: never touched
        other.write_text("mine")
        old = time.time() - 2 * STALE_AFTER
        for p in (dead_tmp, live_tmp, other):
            os.utime(p, (old, old))
        write_atomically(folder / "c.json", lambda fh: fh.write(b"{}"))
        assert not dead_tmp.exists()  # the dead writer's: removed
        assert live_tmp.exists()  # the live writer holds its lock: kept
        assert other.exists()
    finally:
        live.kill()
        live.wait(timeout=30)
    # a young temporary (its writer may be between creating and locking it) is kept
    young, young_tmp = _writer(tmp_path, folder / "d.npz")
    young.kill()
    young.wait(timeout=30)
    write_atomically(folder / "c.json", lambda fh: fh.write(b"{}"))
    assert young_tmp.exists()


def test_check_write_onto_a_folder_is_refused(tmp_path, capsys):
    (tmp_path / "d").mkdir()
    assert main(["check", "paper_elastic", "--fast", "--write", str(tmp_path / "d")]) == 2
    err = capsys.readouterr().err
    assert "is a folder" in err and "Traceback" not in err


@pytest.mark.parametrize("where", ["callback", "controller", "disturbance"])
def test_a_foreign_exception_that_stops_a_run_keeps_the_record(where):
    """A user's code raising (a RuntimeError in the callback, a custom controller's ValueError,
    a disturbance's ZeroDivisionError) stops the run with RunStopped: the original chained,
    the record up to then in exc.run."""
    b = ri.build("paper_elastic")
    kw, integration = {}, b.integration
    ctl = b.controller

    def boom(t, *_):
        if t >= 0.05:
            raise {"callback": RuntimeError, "controller": ValueError, "disturbance": ZeroDivisionError}[where]("mine")
        return np.zeros(2)

    if where == "callback":
        kw["callback"] = boom
    elif where == "controller":
        compute = ctl.compute

        def compute_then_boom(t, q, v, F, **k):
            boom(t)
            return compute(t, q, v, F, **k)

        ctl.compute = compute_then_boom
    else:
        integration = ri.Integration(integration.substeps, boom)
    with pytest.raises(ri.RunStopped, match="mine") as info:
        options = ri.RunOptions(duration=0.2, q0=b.q0, progress=False, **kw)
        ri.simulate(b.plant, ctl, options, environment=b.environment, integration=integration)
    exc = info.value
    assert type(exc.__cause__).__name__ in ("RuntimeError", "ValueError", "ZeroDivisionError")
    assert exc.run is not None and exc.run.status == "failed" and len(exc.run) >= 40
    assert exc.run.t[-1] < 0.051 and np.all(np.isfinite(exc.run.tau))


def _long_scenario(tmp_path, duration=300.0):
    from pathlib import Path

    text = (Path(ri.__file__).parent / "studies/scenarios/data/paper_elastic.toml").read_text()
    text = text.replace("duration = 3.0", f"duration = {duration}").replace('name = "paper_elastic"', 'name = "long"')
    path = tmp_path / "long.toml"
    path.write_text(text)
    return path


def test_kill_9_during_a_run_keeps_its_record_and_the_next_run_is_numbered(tmp_path):
    """The flight recorder: a run killed with SIGKILL leaves NAME.npz holding every tick but
    at most the last 0.1 s of run time (a journal: Run.load reads it, marked not closed
    cleanly), and the next run of the name is NAME_2."""
    scn = _long_scenario(tmp_path)
    args = ["run", str(scn), "--out", str(tmp_path / "out"), "--quiet", "--no-html", "--no-figures"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "robust_impedance.cli", *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL
    )
    journal = tmp_path / "out" / "long.npz"
    deadline = time.monotonic() + 120.0
    while time.monotonic() < deadline and not (journal.exists() and journal.stat().st_size > 200_000):
        time.sleep(0.05)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    run = Run.load(journal)
    assert run.status == "interrupted" and "not closed cleanly" in run.info.error
    assert len(run) >= 100 and np.all(np.diff(run.t) > 0)
    size = journal.stat().st_size
    assert main([*args, "--duration", "0.1"]) == 0
    assert (tmp_path / "out" / "long_2.npz").is_file() and journal.stat().st_size == size


def test_a_journal_cut_mid_row_loses_only_that_row_and_matches_the_run(tmp_path):
    b = ri.build("paper_elastic")
    from dataclasses import replace as _replace

    from robust_impedance.loop.simulation import run_loop

    path = tmp_path / "j.npz"
    run = run_loop(
        b.run_plant, b.controller, b.q0, b.v0, _replace(b.options, duration=0.5, journal=path, progress=False), {}
    )
    whole = Run.load(path)
    for name in run.series:
        np.testing.assert_array_equal(whole.series[name], run.series[name])
    raw = path.read_bytes()
    path.write_bytes(raw[:-100])  # a kill in the middle of the last row's write
    cut = Run.load(path)
    assert len(cut) == len(run) - 1 and cut.status == "interrupted"
    empty = tmp_path / "empty.npz"
    import struct

    from robust_impedance._files import JOURNAL_MAGIC

    at = len(JOURNAL_MAGIC)
    (size,) = struct.unpack("<Q", raw[at : at + 8])
    empty.write_bytes(raw[: at + 8 + size])  # a header, no tick
    with pytest.raises(ri.errors.RunFileError, match="before its first tick"):
        Run.load(empty)


def test_a_full_disk_keeps_what_was_recorded_and_exits_1(tmp_path, monkeypatch, capsys):
    """ENOSPC injected into the journal's writes after a few batches, then into the save: the
    run goes on in memory (a warning), the journal keeps what was written, the CLI exits 1
    with the library's error naming the path."""
    import errno
    import os as _os

    from robust_impedance.loop import record

    calls = {"n": 0}
    real_write = _os.write

    def full(fd, data):
        calls["n"] += 1
        if calls["n"] > 5:
            raise OSError(errno.ENOSPC, "No space left on device")
        return real_write(fd, data)

    monkeypatch.setattr(record.os, "write", full)
    from robust_impedance import _files

    def no_space(*a, **k):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(_files.os, "fsync", no_space)
    out = tmp_path / "out"
    with warnings.catch_warnings():  # the CLI says the warning on stderr; the run goes on
        warnings.simplefilter("always", ri.errors.RobustImpedanceWarning)
        code = main(
            ["run", "paper_elastic", "--out", str(out), "--quiet", "--no-html", "--no-figures", "--duration", "1.0"]
        )
    err = capsys.readouterr().err
    assert code == 1 and "No space left on device" in err and str(out / "paper_elastic.npz") in err
    assert "warning: cannot write the run's journal" in err  # said, and the run went on
    kept = Run.load(out / "paper_elastic.npz")
    assert kept.status == "interrupted" and 100 <= len(kept) < 1001


def test_a_dead_process_s_empty_reservation_is_taken_again(tmp_path):
    import os as _os

    from robust_impedance._files import STALE_AFTER, release, reserve_free_name

    stale = tmp_path / "run.npz"
    stale.write_bytes(b"")
    old = time.time() - 2 * STALE_AFTER
    _os.utime(stale, (old, old))
    name, path = reserve_free_name(tmp_path, "run", ".npz")
    assert name == "run"  # nobody holds it: taken again
    other, path2 = reserve_free_name(tmp_path, "run", ".npz")
    assert other == "run_2"  # ours is held while we live
    release(path)
    release(path2)


def test_the_writer_refuses_a_device_writes_a_pipe_directly_and_keeps_the_umask(tmp_path):
    import os as _os
    import threading

    from robust_impedance._files import write_bytes

    with pytest.raises(ri.errors.RunFileError, match="it is a device"):
        write_bytes(Path("/dev/null"), b"x")
    fifo = tmp_path / "pipe"
    _os.mkfifo(fifo)
    got = []
    reader = threading.Thread(target=lambda: got.append(open(fifo, "rb").read()))
    reader.start()
    write_bytes(fifo, b"through the pipe")
    reader.join(5)
    assert got == [b"through the pipe"] and fifo.exists()
    old = _os.umask(0o027)
    try:
        write_bytes(tmp_path / "f.json", b"{}")
    finally:
        _os.umask(old)
    assert (tmp_path / "f.json").stat().st_mode & 0o777 == 0o640


def test_a_callback_raising_system_exit_keeps_the_partial_run_on_the_exception():
    """SystemExit (a BaseException) from a callback is re-raised, with the record up to then in
    ``exc.run``: it is not swallowed, and nothing recorded is lost."""
    b = ri.build("paper_elastic")

    def leave(t, q):
        if t >= 0.05:
            raise SystemExit(3)

    with pytest.raises(SystemExit) as info:
        ri.simulate(
            b.plant,
            b.controller,
            ri.RunOptions(duration=0.5, q0=b.q0, progress=False, callback=leave),
            environment=b.environment,
        )
    run = info.value.run
    assert run.status == "failed" and "SystemExit" in run.info.error and 45 <= len(run) <= 52


class _SmallDisk:
    """A disk of ``budget`` bytes, emulated (no mount): the journal's os.write and every
    write of the atomic writer's file take from it; past it they raise ENOSPC."""

    def __init__(self, monkeypatch, budget: int):
        import errno
        import io
        import os as _os

        self.left = budget
        real_write, real_fdopen = _os.write, _os.fdopen
        disk = self

        def take(n: int) -> None:
            if n > disk.left:
                disk.left = 0
                raise OSError(errno.ENOSPC, "No space left on device")
            disk.left -= n

        def write(fd, data):
            take(len(data))
            return real_write(fd, data)

        class Full(io.BufferedWriter):
            def write(self, data):
                take(len(data))
                return super().write(data)

        def fdopen(fd, mode="r", *a, **k):
            if "w" in mode and "b" in mode:
                return Full(io.FileIO(fd, "wb", closefd=True))
            return real_fdopen(fd, mode, *a, **k)

        monkeypatch.setattr(_os, "write", write)
        monkeypatch.setattr(_os, "fdopen", fdopen)


def test_compare_on_a_full_disk_exits_1_and_keeps_the_runs_it_saved(tmp_path, monkeypatch, capsys):
    """The disk fills during compare's third run: the library's error naming the file, exit 1,
    the runs saved before it readable and whole."""
    out = tmp_path / "cmp"
    _SmallDisk(monkeypatch, 300_000)  # of the 717 kB the six runs write: a few runs, then full
    code = main(["compare", "paper_elastic", "--out", str(out), "--quiet", "--duration", "0.5"])
    err = capsys.readouterr().err
    assert code == 1 and "No space left on device" in err and str(out) in err and "Traceback" not in err
    kept = sorted(out.glob("*.npz"))
    assert kept, err
    for path in kept:
        run = Run.load(path)
        assert run.status in ("completed", "interrupted") and len(run) > 0


def test_a_sweep_on_a_full_disk_exits_1_and_keeps_its_verified_rows(tmp_path, monkeypatch, capsys):
    """The disk fills while the sweep writes its report: exit 1 naming the file; the rows of
    results.csv already written verify, and a resume on a freed disk reruns none of them."""
    from robust_impedance.studies.sweeps import read_results

    out = tmp_path / "sw"
    args = ["sweep", "paper_elastic", "--out", str(out), "--samples", "2", "--vertices", "2", "--duration", "0.1",
            "--controllers", "vsmrc", "--quiet"]  # fmt: skip
    disk = _SmallDisk(monkeypatch, 40_000)
    code = main(args)
    err = capsys.readouterr().err
    assert code == 1 and "No space left on device" in err and str(out) in err and "Traceback" not in err
    rows = read_results(out)
    assert rows  # the rows are appended as they come (not through the emulated writer): they verify
    disk.left = 10**9  # freed
    assert main(args) == 0
    again = read_results(out)
    assert len(again) >= len(rows)


def test_a_real_small_tmpfs_gets_the_library_s_error(tmp_path):
    """A real 300 kB tmpfs as the output folder of run, compare and sweep (needs the right to
    mount: root, else skipped; the emulated disks above always run)."""
    import os as _os

    mnt = tmp_path / "full"
    mnt.mkdir()
    if _os.geteuid() != 0 or subprocess.run(["mount", "-t", "tmpfs", "-o", "size=300k", "tmpfs", str(mnt)],
                                            capture_output=True).returncode != 0:  # fmt: skip
        pytest.skip("cannot mount a tmpfs here")
    try:
        for argv in (
            ["run", "paper_elastic", "--out", str(mnt / "r"), "--quiet", "--no-html", "--no-figures"],
            ["compare", "paper_elastic", "--out", str(mnt / "c"), "--quiet", "--duration", "0.5"],
            ["sweep", "paper_elastic", "--out", str(mnt / "s"), "--samples", "2", "--vertices", "2",
             "--duration", "0.3", "--quiet"],
        ):  # fmt: skip
            proc = subprocess.run([sys.executable, "-m", "robust_impedance.cli", *argv], capture_output=True, text=True)
            assert proc.returncode == 1 and "No space left on device" in proc.stderr, (argv, proc.stderr[-500:])
            assert "Traceback" not in proc.stderr
            for path in Path(argv[argv.index("--out") + 1]).glob("*.npz"):
                assert len(Run.load(path)) > 0
    finally:
        subprocess.run(["umount", str(mnt)], capture_output=True)


def test_the_progress_rate_leaves_the_first_tick_out_and_a_cold_cache_is_said(tmp_path, capsys, monkeypatch):
    """The bar's real-time rate is counted from its second update (the first whole tick, where
    the kernels load or compile, the plant's step's too, is not in it); a module without numba's
    cache is found cold."""
    import io
    import time as _time

    from robust_impedance._files import compiled_cache_present
    from robust_impedance.loop.simulation import Progress

    stream = io.StringIO()
    bar = Progress(1.0, enabled=True, stream=stream)
    bar.update(0.001, force=True)  # the first tick's controller: no rate yet
    _time.sleep(0.2)  # the plant's first step compiling: not in the rate
    bar.update(0.002, force=True)  # the rate's clock starts here
    assert "real time" not in stream.getvalue()
    _time.sleep(0.05)
    bar.update(0.5, force=True)
    rate = float(stream.getvalue().rsplit("(", 1)[1].split("x")[0])
    assert 1.0 < rate < 20.0  # 0.499 s simulated in about 0.05 s of wall time
    cold = tmp_path / "kernel.py"
    cold.write_text("")
    assert not compiled_cache_present(str(cold))
    (tmp_path / "__pycache__").mkdir()
    (tmp_path / "__pycache__" / "kernel.f-1.py311.nbi").write_text("")
    assert compiled_cache_present(str(cold))
