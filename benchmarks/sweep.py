"""Sweep throughput: samples per second per worker against the single-run speed measured in the
same run, and 2 workers against 1, timed from the first sample submitted to the last result
(the local cluster's start-up reported apart).

python benchmarks/sweep.py [--quick] [--samples N] [--duration S]
"""

import argparse
import statistics
import tempfile
import time

from robust_impedance.scenarios import load_scenario
from robust_impedance.sweeps import SweepOptions, plan, run_sample, sweep

if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--quick", action="store_true", help="4 short samples: proves the script runs, measures nothing")
    p.add_argument("--samples", type=int, default=32)
    p.add_argument("--duration", type=float, default=None, help="simulated seconds per sample (default: the scenario's)")
    args = p.parse_args()
    scn = load_scenario("paper_elastic")
    n, duration = (4, 0.05) if args.quick else (args.samples, args.duration or float(scn.data["duration"]))
    opts = SweepOptions(samples=n, vertices=0, controllers=("vsmrc",), duration=duration)
    samples = plan(scn, opts)
    singles: list[float] = []

    def single_runs() -> None:
        """The single-run speed: the same samples' work in this process, one after the other
        (measured before and after the sweeps: the machine's speed drifts).
        """
        for s in samples[: min(8, len(samples))]:
            t = time.perf_counter()
            run_sample(scn, s, duration)
            singles.append(time.perf_counter() - t)

    single_runs()
    elapsed = {}
    for workers in (1, 2, 1, 2):
        with tempfile.TemporaryDirectory() as out:
            r = sweep(scn, out, opts, workers=workers, progress=False)
        elapsed.setdefault(workers, []).append(r.elapsed)
        print(
            f"{workers} worker(s): {len(samples)} samples in {r.elapsed:.2f} s "
            f"(cluster start-up {r.startup:.2f} s apart)"
        )
        single_runs()
    single = statistics.median(singles)
    print(f"single run ({duration} s of paper_elastic, built from the scenario): {single * 1e3:.1f} ms (median)")
    for workers, times in elapsed.items():
        per = len(samples) / min(times) / workers
        print(f"{workers} worker(s), best: {per:.2f} samples/s per worker = {per * single:.2f}x the single-run speed")
    print(f"2 workers against 1 (best of each): {min(elapsed[1]) / min(elapsed[2]):.2f}x")
