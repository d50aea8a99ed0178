"""Robustness sweeps: a scenario's controllers over its whole uncertainty box (and any other
axes), run on a Dask cluster (a local one by default), with results that survive.

A sweep samples plants from the scenario's physical box: every physical vertex (or a seeded
random subset of them when there are too many) and a scrambled Sobol design of the interior
(:mod:`scipy.stats.qmc`); other axes (``--vary section.key=lo:hi[:n]``: the wall's stiffness,
the period, a fault's level, a gain) are either part of the Sobol design (no ``n``) or a grid
crossed with every plant (``n`` values). Each (plant, values) point runs once per controller;
a sample is the whole description of one run, and re-running it gives the same row.

Results: each finished sample's row is appended to ``DIR/results.csv`` as it finishes (and
flushed to disk); ``DIR/sweep.json`` keeps the sweep's fingerprint, so re-running the same
sweep resumes it (finished samples are skipped) and a different sweep into the same folder is
refused. A sample that diverges, leaves its envelope, raises or passes its time limit is a
row with its reason; a sample whose worker is lost is retried once, then recorded as failed
(the row's ``attempts`` says how often it ran).
:func:`summarize` writes ``summary.json``, the figures, ``report.html`` and the worst samples
as scenario files that ``robust-impedance run`` reproduces.

The worst case found is the worst *sample*, not a bound over the box.
"""

from __future__ import annotations

import copy
import hashlib
import json
import math
import os
import sys
import time
import warnings
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np

from robust_impedance._checks import warn
from robust_impedance.errors import RobustImpedanceError, RobustImpedanceWarning, SimulationDiverged
from robust_impedance.studies.scenarios.build import (
    build,
    run_scenario,
    scenario_robot,
    scenario_uncertainty,
    settle_for,
)
from robust_impedance.studies.scenarios.schema import SCHEMA, Scenario, ScenarioError, load_scenario
from robust_impedance.studies.sweep_options import (  # noqa: F401 (the module's names, here as before the split)
    _NUMERIC_KINDS,
    _SCALAR_KINDS,
    DEFAULT_CONTROLLERS,
    METRICS,
    Axis,
    Sample,
    SampleTimeout,
    SweepError,
    SweepOptions,
)
from robust_impedance.studies.sweep_results import (  # noqa: F401 (the module's names, here as before the split)
    _HEAD,
    _TAIL,
    CHECK_COLUMN,
    Results,
    _verified,
    read_results,
    row_check,
)


def plan(scenario: Scenario, options: SweepOptions) -> list[Sample]:
    """The sweep's samples, in id order (vertices first, then the interior, each crossed with
    the grid axes and the controllers).
    """
    from scipy.stats import qmc

    reference = scenario_robot(scenario)
    unc = scenario_uncertainty(scenario, reference)
    names: list[str] = [] if unc is None else unc.physical_names
    lo = np.zeros(0) if unc is None else unc.physical_lo
    hi = np.zeros(0) if unc is None else unc.physical_hi
    k = len(names)
    free = [a for a in options.vary if a.n is None]
    grid = [a for a in options.vary if a.n is not None]
    rng = np.random.default_rng(options.seed)
    points: list[tuple[str, np.ndarray, list[float]]] = []  # (kind, plant point, free-axis u's)
    if k and options.vertices != 0:
        count = 2**k
        limit = options.max_vertices if options.vertices == "all" else int(options.vertices)
        idx = np.arange(count) if count <= limit else np.sort(rng.choice(count, size=limit, replace=False))
        for i in idx:
            bits = np.array([(int(i) >> j) & 1 for j in range(k)], dtype=bool)
            points.append(("vertex", np.where(bits, hi, lo), [0.5] * len(free)))
    d = k + len(free)
    if options.samples > 0 and d > 0:
        sobol = qmc.Sobol(d, scramble=True, seed=np.random.default_rng(options.seed + 1))
        m = max(int(math.ceil(math.log2(options.samples))), 0)
        u = sobol.random_base2(m)[: options.samples]
        for row in u:
            points.append(("interior", lo + row[:k] * (hi - lo), row[k:].tolist()))
    if not points:
        points.append(("interior", lo, [0.5] * len(free)))
    combos: list[dict[str, float]] = [{}]
    for a in grid:
        combos = [{**c, a.key: v} for c in combos for v in a.grid()]
    samples = []
    sid = 0
    for kind, x, us in points:
        plant = {n: float(v) for n, v in zip(names, x, strict=True)}
        skip = None if unc is None or kind != "vertex" else _not_physical(unc, x)
        base = {a.key: a.value(u) for a, u in zip(free, us, strict=True)}
        for combo in combos:
            for ctl in options.controllers:
                seed = int(np.random.SeedSequence([options.seed, sid]).generate_state(1)[0])
                samples.append(Sample(sid, kind, ctl, plant, {**base, **combo}, seed, skip))
                sid += 1
    return samples


def _not_physical(unc: Any, x: np.ndarray) -> str | None:
    """Why a corner is not a plant that can be run (None: it is)."""
    try:
        unc.physical_parameters(x)
    except RobustImpedanceError as exc:
        return f"not a physical plant: {exc}"
    return None


#: The ``[plant]`` keys that say which plant of the box it is (a sample replaces them).
_PLANT_POINT = ("set", "scale", "payload", "at", "corner", "physical")


def sample_scenario(scenario: Scenario, sample: Sample, duration: float | None = None) -> Scenario:
    """The scenario one sample runs: the plant at its point of the box, its values set, its
    seed on the faults (what the worst sample's TOML holds).
    """
    data = copy.deepcopy(scenario.data)
    data.pop("sweep", None)
    if sample.plant:  # the plant's parameters are the sample's; how it is simulated stays the scenario's
        kept = {k: v for k, v in data.get("plant", {}).items() if k not in _PLANT_POINT}
        data["plant"] = {**kept, "physical": dict(sample.plant)}
    for key, value in sample.values.items():
        section, _, name = key.partition(".")
        data.setdefault(section, {})[name] = int(value) if SCHEMA[section][name].kind in ("index", "count") else value
    if "faults" in data:
        data["faults"]["seed"] = sample.seed
    if duration is not None:
        data["duration"] = float(duration)
        if data.get("settle_time") is not None:  # a shortened run: settle over its second half
            data["settle_time"] = settle_for(data["settle_time"], float(duration))
    data.setdefault("controller", {})["type"] = sample.controller
    data["name"] = f"{scenario.name}_sample_{sample.id}"
    return Scenario(data, scenario.origin)


def run_sample(
    scenario: Scenario,
    sample: Sample,
    duration: float | None = None,
    time_limit: float | None = None,
    keep: str | None = None,
) -> dict[str, Any]:
    """Run one sample and return its row (every outcome is a row; nothing is raised)."""
    row = _row(sample, "skipped", sample.skip or "")
    if sample.skip:
        return row
    start = time.perf_counter()
    deadline = math.inf if time_limit is None else start + float(time_limit)

    def watch(t: float, q: np.ndarray) -> None:
        if time.perf_counter() > deadline:
            raise SampleTimeout(f"past the time limit of {time_limit:g} s at t = {t:.4f} s")

    run = None
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            scn = sample_scenario(scenario, sample, duration)
            run = run_scenario(scn, progress=False, callback=watch if time_limit else None)
        if run.status == "interrupted":  # Ctrl-C: not an outcome; the sweep stops and a resume runs it
            raise KeyboardInterrupt
        row["status"], row["reason"] = run.status, run.info.error or ""
    except SimulationDiverged as exc:
        run = exc.run
        row["status"], row["reason"] = "diverged", str(exc)
    except SampleTimeout as exc:
        run = exc.run
        row["status"], row["reason"] = "timeout", str(exc)
    except ScenarioError as exc:  # a corner the scenario cannot build (a singular mass matrix)
        row["status"], row["reason"] = "skipped", str(exc)
    except Exception as exc:  # noqa: BLE001 - a sample that raises is recorded, never fatal
        run = exc.run if isinstance(exc, RobustImpedanceError) else None
        row["status"], row["reason"] = "failed", f"{type(exc).__name__}: {exc}"
    row["wall_time"] = time.perf_counter() - start
    if run is not None and len(run) > 1:
        row.update(_metrics(run))
        if keep:
            run.save(Path(keep) / f"sample_{sample.id}.npz")
    row["reason"] = " ".join(str(row["reason"]).split())[:500]
    return row


def _metrics(run: Any) -> dict[str, float]:
    m = run.metrics()
    axes, force = run.info.task_axes, set(run.info.force_axes)
    motion = [i for i, a in enumerate(axes) if a in ("x", "y", "z") and i not in force]
    e_peak = np.asarray(m["e_peak"], dtype=float)
    fe = np.asarray(m["force_error_settled"], dtype=float)
    return {
        "e_peak": float(np.max(e_peak[motion])) if motion else math.nan,
        "force_error": float(np.max(fe[list(force)])) if force and fe.size else math.nan,
        "tau_tv": float(np.max(m["tau_total_variation"])),
        "ticks": int(len(run)),
        "t_end": float(run.t[-1]),
    }


@dataclass
class SweepResult:
    """What :func:`sweep` did.

    Attributes:
        folder: The sweep's folder.
        rows: Every row, sorted by id.
        ran: Samples run by this call (the others were resumed from the file).
        interrupted: Whether Ctrl-C stopped it (the rows done are kept).
        startup: Cluster start-up time [s]; elapsed: from the first sample submitted to the
            last result [s] (the cluster's shutdown not in it).
        extra: ``shutdown``: the cluster's shutdown time [s], when there was a cluster.
    """

    folder: Path
    rows: list[dict[str, Any]]
    ran: int
    interrupted: bool = False
    startup: float = 0.0
    elapsed: float = 0.0
    extra: dict[str, Any] = field(default_factory=dict)


def fingerprint(scenario: Scenario, options: SweepOptions) -> str:
    """SHA-256 of the scenario's content and the options (what resuming must match). The
    report's own ``[sweep] map`` is not in it: choosing another map resumes the same sweep.
    """
    data = dict(scenario.data)
    if "map" in data.get("sweep", {}):
        data["sweep"] = {k: v for k, v in data["sweep"].items() if k != "map"}
        if not data["sweep"]:
            del data["sweep"]
    text = json.dumps({"scenario": data, "options": options.to_dict()}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def options_from(scenario: Scenario, **given: Any) -> SweepOptions:
    """The options: the scenario's ``[sweep]`` section, overridden by what is given (None: not given)."""
    section = dict(scenario.data.get("sweep", {}))
    section.pop("map", None)  # the report's, not the runs': not in the fingerprint
    vary = [
        Axis(k, float(v[0]), float(v[1]), int(v[2]) if len(v) > 2 else None) for k, v in section.pop("vary", {}).items()
    ]
    if given.get("vary"):
        vary = list(given.pop("vary"))
    given.pop("vary", None)
    kw: dict[str, Any] = {k: v for k, v in section.items()}
    kw.update({k: v for k, v in given.items() if v is not None})
    if "controllers" in kw:
        kw["controllers"] = tuple(kw["controllers"])
    try:
        return SweepOptions(vary=tuple(a.check() for a in vary), **kw)
    except TypeError as exc:
        raise SweepError(f"[sweep]: {exc}") from None


def map_columns(scenario: Scenario, options: SweepOptions, names: Sequence[str] | None) -> tuple[str, str] | None:
    """The results' columns of the pass/fail map's two parameters (``names``: a plant
    parameter such as ``link2.mass`` or a varied key; None: the scenario's ``[sweep] map``,
    else the first two).

    Raises:
        SweepError: not two names, or a name that is neither a parameter nor a varied key.
    """
    names = names if names is not None else scenario.data.get("sweep", {}).get("map")
    if names is None:
        return None
    if isinstance(names, str) or len(names) != 2:
        raise SweepError(f"the pass/fail map takes two parameters, got {names!r}")
    samples = plan(scenario, replace(options, samples=1, vertices=0))
    columns = {**{n: f"p:{n}" for n in samples[0].plant}, **{a.key: f"v:{a.key}" for a in options.vary}}
    bad = [n for n in names if n not in columns]
    if bad:
        raise SweepError(f"cannot map {bad}: the sweep's parameters are {', '.join(columns) or 'none'}")
    return columns[names[0]], columns[names[1]]


def _worker_count(workers: int | None, scheduler: str | None) -> int | None:
    """The local cluster's worker count, checked (more than the cores: the cores, with a warning)."""
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or workers < 0):
        raise SweepError(f"workers must be an integer >= 0, got {workers!r}")
    cores = os.cpu_count() or 1
    if workers is not None and workers > cores and scheduler is None:
        warn(
            f"workers={workers} is more than this machine's {cores} cores: the local cluster starts {cores} "
            f"(more processes than cores only wait for one another)",
            RobustImpedanceWarning,
        )
        return cores
    return workers


def _runs_folder(folder: Path) -> str:
    """``DIR/runs``, made, where each sample's run file is kept."""
    keep = folder / "runs"
    keep.mkdir(exist_ok=True)
    return str(keep)


def sweep(
    scenario: str | os.PathLike | Mapping | Scenario,
    out: str | os.PathLike,
    options: SweepOptions | None = None,
    *,
    workers: int | None = None,
    scheduler: str | None = None,
    keep_runs: bool = False,
    progress: bool | None = None,
    on_row: Callable[[dict[str, Any]], None] | None = None,
) -> SweepResult:
    """Run a sweep into ``out`` (resuming it if it is there).

    Args:
        scenario: A shipped name, a path, a dict or a :class:`Scenario`.
        out: The sweep's folder.
        options: What to run (default: the scenario's ``[sweep]`` section, else the defaults).
        workers: Worker processes of the local Dask cluster (default: one per core; 0: run
            in this process, serially, without Dask).
        scheduler: A running Dask scheduler's address (``tcp://HOST:PORT``) instead of a
            local cluster.
        keep_runs: Also keep each sample's run file (``DIR/runs/sample_ID.npz``).
        progress: A progress bar on stderr (default: when it is a terminal).
        on_row: Called with each finished row (after it is on disk).

    Raises:
        SweepError: bad axes or options, a folder holding another sweep, a scheduler that does
            not answer; all before any sample runs.
    """
    scn = scenario if isinstance(scenario, Scenario) else load_scenario(scenario)  # type: ignore[arg-type]
    opts = (options if options is not None else options_from(scn)).check()
    workers = _worker_count(workers, scheduler)
    samples = plan(scn, opts)
    _preflight(scn, opts.controllers)
    names = list(samples[0].plant) if samples else []
    columns = [*_HEAD, *(f"p:{n}" for n in names), *(f"v:{a.key}" for a in opts.vary), *_TAIL]
    fp = fingerprint(scn, opts)
    serial = workers == 0 and scheduler is None
    if sys.stderr.isatty() if progress is None else progress:  # said at once: the cluster takes seconds to start
        per = max(len(opts.controllers), 1)
        where = "serially" if serial else (f"on {scheduler}" if scheduler else f"on {workers} local worker(s)")
        sys.stderr.write(
            f"sweep of {scn.name}: {len(samples) // per} plant/value samples x {per} controller(s) = "
            f"{len(samples)} runs, {where}" + ("" if serial else "; starting the cluster ...") + "\n"
        )
        sys.stderr.flush()
    t0 = time.perf_counter()
    client, close = (None, None) if serial else _client(workers, scheduler)  # a dead scheduler: refused now
    startup = time.perf_counter() - t0
    try:
        results = Results(
            Path(out), fp, columns, {"scenario": scn.name, "origin": scn.origin, "options": opts.to_dict()}
        )
    except BaseException:
        if close is not None:
            close()
        raise
    keep = _runs_folder(results.folder) if keep_runs else None
    todo = [s for s in samples if s.id not in results.done]
    bar = _Bar(len(samples), len(samples) - len(todo), progress)
    ran, interrupted, elapsed, shutdown = _run_all(scn, opts, todo, (client, close), results, keep, fp, bar, on_row)
    result = SweepResult(results.folder, read_results(results.folder), ran, interrupted, startup, elapsed)
    if close is not None:
        result.extra["shutdown"] = shutdown
    return result


def _run_all(scn, opts, todo, cluster, results, keep, fp, bar, on_row) -> tuple[int, bool, float, float]:
    """Run ``todo`` (serially without a cluster, else on it), each row appended as it finishes;
    (rows run, interrupted, the samples' wall time [s], the cluster's shutdown time [s]).
    """
    client, close = cluster
    ran, interrupted = 0, False

    def finish(row: dict[str, Any]) -> None:
        nonlocal ran
        results.append(row)
        ran += 1
        bar.update(row["status"] not in ("completed", "skipped"))
        if on_row is not None:
            on_row(row)

    t0 = time.perf_counter()
    elapsed, shutdown = math.nan, 0.0
    try:
        if client is None:
            for s in todo:
                finish(run_sample(scn, s, opts.duration, opts.time_limit, keep))
        elif todo:
            _run_on(client, scn, todo, opts, keep, fp, finish)
        elapsed = time.perf_counter() - t0  # the last result in: the cluster's shutdown is not the samples'
    except KeyboardInterrupt:
        interrupted = True
    finally:
        if close is not None:
            t1 = time.perf_counter()
            close()
            shutdown = time.perf_counter() - t1
    bar.close()
    if math.isnan(elapsed):
        elapsed = time.perf_counter() - t0
    return ran, interrupted, elapsed, shutdown


def _preflight(scn: Scenario, controllers: Sequence[str]) -> None:
    """Build the scenario's own plant with each controller once, so that a scenario no
    sample could run (the library's own error: an inconsistent controller table, a bad plant
    option) is refused before any sample starts, not recorded once per sample. A user's
    controller factory that raises is left to the samples, which record it.
    """
    for c in controllers:
        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                build(scn, controller=c)
        except RobustImpedanceError as exc:
            raise SweepError(f"the scenario cannot run with controller {c!r}: {exc}") from None
        except Exception:  # noqa: BLE001 - a user's controller that raises: each sample records it
            pass


def _client(workers: int | None, scheduler: str | None):
    """A Dask client: on the given scheduler, or on a local cluster of worker processes."""
    try:
        import dask
        from dask.distributed import Client, LocalCluster
    except ImportError:
        raise SweepError("sweeps run on Dask: pip install 'robust_impedance[sweep]'") from None
    import logging

    if scheduler is not None:
        try:
            client = Client(scheduler, timeout="5s")
        except (OSError, TimeoutError) as exc:
            raise SweepError(f"the Dask scheduler at {scheduler} does not answer: {exc}") from None
        except ValueError as exc:  # not an address: "missing port number", an unknown protocol
            raise SweepError(f"--scheduler {scheduler!r} is not a scheduler address (tcp://HOST:PORT): {exc}") from None
        client.run(_warm_up)
        return client, client.close
    n = workers or os.cpu_count() or 1
    quiet = {
        "distributed.scheduler.allowed-failures": 0,  # a lost worker's sample: the sweep retries it (_run_on)
        # each worker holds only the sample it runs (Dask's 1.1 queues a second one there, which
        # a lost worker would take with it); the next one comes in a round trip of ~1 ms
        "distributed.scheduler.worker-saturation": 1.0,
        "distributed.worker.profile.enabled": False,  # the stack sampler costs a CPU-bound sample
        # Dask's default makes malloc return freed memory at 64 kB: a control loop's many small
        # arrays then cost the worker ~40 % against the same run in one process
        "distributed.nanny.pre-spawn-environ.MALLOC_TRIM_THRESHOLD_": 128 * 1024 * 1024,
        # A worker's event loop wakes (and takes the GIL from the sample's thread) on every
        # tick, monitor and stealing round. With as many workers as cores, the woken thread
        # waits for a core while the sample waits for the GIL: 10-20 % of each sample on 2
        # cores at Dask's defaults (20 ms ticks, 100 ms monitors). Samples are uniform and
        # queued by the scheduler, so stealing buys nothing; a second between checks is plenty.
        "distributed.admin.tick.interval": "1s",
        "distributed.admin.system-monitor.interval": "5s",
        "distributed.worker.memory.monitor-interval": "1s",
        "distributed.scheduler.work-stealing": False,
    }
    with dask.config.set(quiet):
        # Every sample's outcome is a row (a lost worker's too), so Dask's own log lines are
        # noise here; at ERROR, a worker's heartbeat racing the shutdown printed a traceback.
        # The scheduler's HTTP server (its health and metrics routes, and the dashboard when bokeh
        # is there) on a free port: Dask's own 8787 may be taken by another cluster, and it says so.
        cluster = LocalCluster(
            n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0", silence_logs=logging.CRITICAL
        )
        client = Client(cluster)
    from robust_impedance.studies._dask_workers import IgnoreCtrlC  # the sweep extra (dask), imported with it

    client.register_plugin(IgnoreCtrlC(), name="robust_impedance-ignore-ctrl-c")
    client.run(_warm_up)  # each worker imports the library now: part of the start-up, not of the first sample

    def close() -> None:
        client.close()
        cluster.close()

    return client, close


def _warm_up() -> None:
    """Import what a sample needs (Pinocchio, the scenario builder) on a worker: unpickling this
    function there imports this module, and with it the builder.
    """
    return None


def _run_on(
    client: Any, scn: Scenario, todo: list[Sample], opts: SweepOptions, keep: str | None, fp: str, finish
) -> None:
    """Run the samples on the cluster. A sample whose worker is lost (Dask's ``KilledWorker``,
    or any other failure to return its row) is submitted once more; a second loss is a failed
    row. The retry is the sweep's own, so that ``attempts`` says how often it ran, on a local
    cluster or on a running scheduler (whose ``allowed-failures`` retries come first).
    """
    from dask.distributed import as_completed

    def submit(samples: list[Sample], attempt: int) -> list[Any]:
        n = len(samples)
        return client.map(
            run_sample, [scn] * n, samples, [opts.duration] * n, [opts.time_limit] * n, [keep] * n,
            key=[f"sample-{fp[:12]}-{s.id}-{attempt}" for s in samples], pure=False,
        )  # fmt: skip

    # one submission for all: the scheduler sees one group and queues it, handing each worker one
    # sample at a time (submitted one by one, the first few went straight to a worker)
    first = submit(todo, 1)
    futures = {f: (s, 1) for f, s in zip(first, todo, strict=True)}
    # with_results: each row is fetched as soon as it is done (a result left on a worker that is
    # lost later is computed again by Dask); raise_errors=False: a lost sample is a value here
    pending = as_completed(first, with_results=True, raise_errors=False)
    del first  # a row's future is dropped once the row is in: the worker frees it
    try:
        for fut, value in pending:
            s, attempt = futures.pop(fut)
            if isinstance(value, dict):
                row = value
            else:  # (type, exception, traceback): the worker was lost (KilledWorker), or worse
                exc = value[1] if isinstance(value, tuple) and len(value) == 3 else value
                if attempt < 2:
                    (again,) = submit([s], attempt + 1)
                    futures[again] = (s, attempt + 1)
                    pending.add(again)
                    continue
                row = _row(s, "failed", f"the worker was lost {attempt} times: {type(exc).__name__}: {exc}", attempt)
            row["attempts"] = attempt
            finish(row)
    except KeyboardInterrupt:
        client.cancel(list(futures))
        raise


def _row(sample: Sample, status: str, reason: str, attempts: int = 1) -> dict[str, Any]:
    """A results row for ``sample`` with its outcome and no metrics yet."""
    row: dict[str, Any] = {"id": sample.id, "kind": sample.kind, "controller": sample.controller}
    row.update({"status": status, "reason": reason[:500], "seed": sample.seed})
    row.update({f"p:{k}": v for k, v in sample.plant.items()})
    row.update({f"v:{k}": v for k, v in sample.values.items()})
    row.update({k: math.nan for k in _TAIL})
    row["attempts"] = attempts
    return row


class _Bar:
    """done / total, failed, and the time left, on stderr."""

    def __init__(self, total: int, done: int, enabled: bool | None):
        self.total, self.done, self.failed = total, done, 0
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.start = time.perf_counter()
        self.first = done

    def update(self, failed: bool) -> None:
        self.done += 1
        self.failed += int(failed)
        if not self.enabled:
            return
        ran = self.done - self.first
        rate = ran / max(time.perf_counter() - self.start, 1e-9)
        left = (self.total - self.done) / rate if rate > 0 else math.inf
        bar = "#" * int(30 * self.done / max(self.total, 1))
        sys.stderr.write(
            f"\rsweep [{bar:<30}] {self.done}/{self.total}  not completed: {self.failed}  left: {_hms(left)}"
        )
        sys.stderr.flush()

    def close(self) -> None:
        if self.enabled:
            sys.stderr.write("\n")


def _hms(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "?"
    s = int(seconds)
    return f"{s // 3600}:{s // 60 % 60:02d}:{s % 60:02d}"


__all__ = [
    "Axis",
    "DEFAULT_CONTROLLERS",
    "METRICS",
    "Results",
    "Sample",
    "SampleTimeout",
    "SweepError",
    "SweepOptions",
    "SweepResult",
    "fingerprint",
    "options_from",
    "plan",
    "read_results",
    "run_sample",
    "sample_scenario",
    "sweep",
]
