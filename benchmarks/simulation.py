"""One simulated second of the paper elastic scenario and of the Panda wall scenario: wall time,
real-time factor, ratio to the bare Pinocchio calls of the same run, and the change of the
metrics when the integration step is halved.

    python benchmarks/simulation.py [--quick]
"""

from _common import parse, progress
from robust_impedance.bench import SIM_COLUMNS, bench_simulation, format_table

if __name__ == "__main__":
    args = parse(__doc__)
    rows = bench_simulation(duration=0.02 if args.quick else 1.0, progress=progress, repeat=1 if args.quick else 5)
    print("Simulation (1 ms control period):")
    print(format_table(rows, SIM_COLUMNS))
