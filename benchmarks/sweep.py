"""Sweep throughput: samples per second per worker against the single-run speed measured in the
same run, and 2 workers against 1, timed from the first sample submitted to the last result
(the local cluster's start-up reported apart).

Four settings run the same samples, interleaved round by round (the order rotated), because
this machine's speed drifts by up to 1.7x between minutes:

- ``serial``: the samples one after the other in this process, without Dask (``workers = 0``:
  each run alone, with the same bookkeeping). This is the single-run speed.
- ``1 worker`` and ``2 workers``: a local Dask cluster, started apart.
- ``2 plain processes``: two processes, no Dask, each running all the samples serially, started
  together. Their speed against ``serial`` is what this machine gives two CPU-bound processes at
  once (its parallel ceiling): a 2-vCPU virtual machine need not give two of them 2x.
  Dask's 2-against-1 is then read against that ceiling (its parallel efficiency).

Each round's ratios are taken within the round (the slow drift cancels); the medians over the
rounds are the figures. Within each setting, its overhead (the elapsed time against the samples'
own time per worker: scheduling, transfers, an idle worker at the end) does not depend on the
machine's drift between settings. The per-sample time inside a worker (the row's ``wall_time``) is printed
too: it separates Dask's overhead from the machine's.

python benchmarks/sweep.py [--quick] [--samples N] [--duration S] [--rounds R]
"""

import argparse
import multiprocessing as mp
import statistics
import tempfile
from dataclasses import replace

from robust_impedance.studies.scenarios import load_scenario
from robust_impedance.studies.sweeps import SweepOptions, sweep

SCENARIO = "paper_elastic"


def _serial(opts: SweepOptions) -> float:
    """The samples one after the other in this process: elapsed [s]."""
    return _timed(opts, workers=0)["elapsed"]


def _timed(opts: SweepOptions, workers: int) -> dict[str, float]:
    """A sweep of the samples: elapsed, the median time per sample inside, the cluster's
    start-up and shutdown [s]."""
    with tempfile.TemporaryDirectory() as out:
        r = sweep(load_scenario(SCENARIO), out, opts, workers=workers, progress=False)
    assert all(row["status"] == "completed" for row in r.rows), "a benchmark sample did not complete"
    inner = statistics.median(row["wall_time"] for row in r.rows)
    # the engine's overhead within this one setting: elapsed against the samples' own time per
    # worker (the scheduling, the transfers, an idle worker at the end), free of the machine's drift
    # between settings
    busy = sum(row["wall_time"] for row in r.rows) / max(workers, 1)
    return {
        "elapsed": r.elapsed,
        "inner": inner,
        "overhead": r.elapsed / busy - 1.0,
        "startup": r.startup,
        "shutdown": r.extra.get("shutdown", 0.0),
    }


def _warm_up(opts: SweepOptions) -> None:
    """One short sample, untimed: the imports and first-call costs a worker pays at start-up."""
    _serial(replace(opts, samples=1, duration=min(opts.duration or 0.05, 0.05)))


def _plain(opts: SweepOptions, ready, results) -> None:  # a plain process of the ceiling (no Dask)
    _warm_up(opts)
    ready.wait()
    results.put(_serial(opts))


def _plain_processes(opts: SweepOptions, count: int) -> float:
    """``count`` plain processes started together, each running every sample: the slowest
    one's elapsed time [s]."""
    ctx = mp.get_context("spawn")
    ready, results = ctx.Barrier(count + 1), ctx.Queue()
    procs = [ctx.Process(target=_plain, args=(opts, ready, results)) for _ in range(count)]
    for p in procs:
        p.start()
    ready.wait()
    elapsed = [results.get(timeout=600) for _ in procs]
    for p in procs:
        p.join()
    return max(elapsed)


def _cpu_ticks() -> list[int] | None:
    """The machine's CPU time so far (/proc/stat's first line), None where there is none."""
    try:
        with open("/proc/stat") as fh:
            return [int(x) for x in fh.readline().split()[1:9]]
    except (OSError, ValueError):
        return None


def _steal(before: list[int] | None, after: list[int] | None) -> float:
    """The share of the wanted CPU time the hypervisor took (steal / (busy + steal))."""
    if before is None or after is None:
        return float("nan")
    user, nice, system, _idle, _iowait, irq, softirq, steal = (b - a for a, b in zip(before, after, strict=True))
    wanted = user + nice + system + irq + softirq + steal
    return steal / wanted if wanted else 0.0


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--quick", action="store_true", help="4 short samples, 1 round: proves it runs")
    p.add_argument("--samples", type=int, default=32)
    p.add_argument("--duration", type=float, default=1.0, help="simulated seconds per sample")
    p.add_argument("--rounds", type=int, default=5)
    args = p.parse_args()
    n, duration, rounds = (4, 0.05, 1) if args.quick else (args.samples, args.duration, args.rounds)
    opts = SweepOptions(samples=n, vertices=0, controllers=("vsmrc",), duration=duration)
    settings = ("serial", "1 worker", "2 workers", "1 plain process", "2 plain processes")
    ratios: dict[str, list[float]] = {k: [] for k in ("1w", "2v1", "ceiling", "efficiency", "o0", "o1", "o2")}
    _warm_up(opts)
    print(f"{n} samples of {duration:g} s of {SCENARIO} (VSMRC), {rounds} round(s), times from the first submitted")
    for k in range(rounds):
        elapsed: dict[str, float] = {}
        inner: dict[str, dict[str, float]] = {}
        steal: dict[str, float] = {}
        for name in settings[k % 5 :] + settings[: k % 5]:  # rotated: no setting always runs first
            before = _cpu_ticks()
            if "plain" in name:
                elapsed[name] = _plain_processes(opts, int(name[0]))
            else:
                inner[name] = _timed(opts, workers=settings.index(name))
                elapsed[name] = inner[name]["elapsed"]
            steal[name] = _steal(before, _cpu_ticks())
        one = elapsed["serial"] / elapsed["1 worker"]
        two = elapsed["1 worker"] / elapsed["2 workers"]
        ceiling = 2 * elapsed["1 plain process"] / elapsed["2 plain processes"]
        for key, value in (("1w", one), ("2v1", two), ("ceiling", ceiling), ("efficiency", two / ceiling)):
            ratios[key].append(value)
        for w in (0, 1, 2):
            ratios[f"o{w}"].append(inner[settings[w]]["overhead"])
        print(f"round {k + 1}:")
        for name in settings:
            per = ""
            if name in inner:
                mine = inner[name]
                per = f", {mine['inner'] * 1e3:.0f} ms per sample inside, overhead {100 * mine['overhead']:.1f} %"
            if name in inner and name != "serial":
                up, down = inner[name]["startup"], inner[name]["shutdown"]
                per += f"; cluster start-up {up:.2f} s, shutdown {down:.2f} s apart"
            print(f"  {name}: {elapsed[name]:.2f} s ({100 * steal[name]:.0f} % of the CPU time taken by the host{per})")
        print(
            f"  1 worker {one:.2f}x the single-run speed; 2 workers {two:.2f}x 1 worker; "
            f"2 plain processes {ceiling:.2f}x one (the machine's ceiling), Dask {two / ceiling:.2f} of it"
        )
    med = {k: statistics.median(v) for k, v in ratios.items()}
    print(f"median over {rounds} round(s):")
    print(f"  1 worker: {med['1w']:.2f}x the single-run speed (target 0.9x)")
    print(f"  2 workers against 1: {med['2v1']:.2f}x (target 1.8x)")
    print(f"  2 plain processes against one, no Dask (this machine's ceiling): {med['ceiling']:.2f}x")
    print(f"  Dask's 2-against-1 as a fraction of that ceiling: {med['efficiency']:.2f}")
    print(f"  per worker with 2 workers: {med['1w'] * med['2v1'] / 2:.2f}x the single-run speed")
    print(
        "  overhead within each setting (elapsed against the samples' own time per worker): "
        f"serial {100 * med['o0']:.1f} %, 1 worker {100 * med['o1']:.1f} %, 2 workers {100 * med['o2']:.1f} %"
    )
