"""Sweep throughput: samples per second per worker against the single-run speed measured in the
same run, and 2 workers against 1, timed from the first sample submitted to the last result
(the local cluster's start-up reported apart).

The single-run speed is the same samples run one after the other in this process, without
Dask (``workers = 0``: each run alone, with the same bookkeeping). The three settings are
interleaved, best of ``--rounds`` each, because this machine's speed drifts by up to 1.7x
between minutes. The per-sample time inside a worker (the row's ``wall_time``) is printed
too: it separates the engine's overhead from the machine's.

python benchmarks/sweep.py [--quick] [--samples N] [--duration S] [--rounds R]
"""

import argparse
import statistics
import tempfile

from robust_impedance.scenarios import load_scenario
from robust_impedance.sweeps import SweepOptions, sweep

if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--quick", action="store_true", help="4 short samples: proves the script runs, measures nothing")
    p.add_argument("--samples", type=int, default=64)
    p.add_argument(
        "--duration", type=float, default=None, help="simulated seconds per sample (default: the scenario's)"
    )
    p.add_argument("--rounds", type=int, default=2)
    args = p.parse_args()
    scn = load_scenario("paper_elastic")
    n, duration = (4, 0.05) if args.quick else (args.samples, args.duration or float(scn.data["duration"]))
    rounds = 1 if args.quick else args.rounds
    opts = SweepOptions(samples=n, vertices=0, controllers=("vsmrc",), duration=duration)
    elapsed: dict[int, list[float]] = {}
    for _ in range(rounds):
        for workers in (0, 1, 2):
            with tempfile.TemporaryDirectory() as out:
                r = sweep(scn, out, opts, workers=workers, progress=False)
            assert all(row["status"] == "completed" for row in r.rows), "a benchmark sample did not complete"
            elapsed.setdefault(workers, []).append(r.elapsed)
            inner = statistics.median(row["wall_time"] for row in r.rows)
            where = "in this process, serially" if workers == 0 else f"{workers} worker(s)"
            startup = "" if workers == 0 else f" (cluster start-up {r.startup:.2f} s apart)"
            print(f"{where}: {n} samples in {r.elapsed:.2f} s, {inner * 1e3:.0f} ms per sample (median){startup}")
    best = {w: min(t) for w, t in elapsed.items()}
    single = n / best[0]
    print(f"single-run speed ({duration:g} s of paper_elastic, built from the scenario): {single:.2f} samples/s")
    for workers in (1, 2):
        per = n / best[workers] / workers
        print(f"{workers} worker(s), best: {per:.2f} samples/s per worker = {per / single:.2f}x the single-run speed")
    print(f"2 workers against 1 (best of each): {best[1] / best[2]:.2f}x")
    if rounds > 1:  # each round's settings ran within a minute of each other: the slow drift cancels
        one = [elapsed[0][i] / elapsed[1][i] for i in range(rounds)]
        two = [elapsed[1][i] / elapsed[2][i] for i in range(rounds)]
        print(
            f"per round: 1 worker {', '.join(f'{x:.2f}' for x in one)}x the single-run speed; "
            f"2 against 1 {', '.join(f'{x:.2f}' for x in two)}x"
        )
