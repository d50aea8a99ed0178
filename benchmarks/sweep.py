"""Sweep throughput: samples per second per worker against the single-run speed measured in the
same run, and 2 workers against 1, timed from the first sample submitted to the last result
(the local cluster's start-up reported apart).

python benchmarks/sweep.py [--quick] [--samples N]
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
    args = p.parse_args()
    n, duration = (4, 0.05) if args.quick else (args.samples, 0.5)
    scn = load_scenario("paper_elastic")
    opts = SweepOptions(samples=n, vertices=0, controllers=("vsmrc",), duration=duration)
    samples = plan(scn, opts)
    # the single-run speed: the same samples' work in this process, one after the other
    singles = []
    for s in samples[: min(8, len(samples))]:
        t = time.perf_counter()
        run_sample(scn, s, duration)
        singles.append(time.perf_counter() - t)
    single = statistics.median(singles)
    print(f"single run ({duration} s of paper_elastic, built from the scenario): {single * 1e3:.1f} ms (median)")
    elapsed = {}
    for workers in (1, 2):
        with tempfile.TemporaryDirectory() as out:
            r = sweep(scn, out, opts, workers=workers, progress=False)
        elapsed[workers] = r.elapsed
        per_core = len(samples) / r.elapsed / workers
        print(
            f"{workers} worker(s): {len(samples)} samples in {r.elapsed:.2f} s "
            f"(cluster start-up {r.startup:.2f} s apart): "
            f"{per_core:.2f} samples/s per worker = {per_core * single:.2f}x the single-run speed"
        )
    print(f"2 workers against 1: {elapsed[1] / elapsed[2]:.2f}x")
