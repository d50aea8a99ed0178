"""All benchmarks, printed as tables (``robust-impedance bench`` writes the same as JSON).

python benchmarks/run_all.py [--repeat N] [--quick]
"""

import json
import sys

from _common import parse, progress
from robust_impedance.bench import (
    BOUNDS_COLUMNS,
    SIM_COLUMNS,
    TICK_COLUMNS,
    bench_bounds,
    bench_lumped_vs_composed,
    bench_simulation,
    bench_ticks,
    format_table,
    machine_description,
)

if __name__ == "__main__":
    args = parse(__doc__)
    print(json.dumps(machine_description()))
    print("\nController tick (median; ratio to the bare Pinocchio calls):")
    print(format_table(bench_ticks(args.repeat, progress=progress), TICK_COLUMNS))
    print("\nBounds evaluation (median):")
    print(format_table(bench_bounds(args.repeat, progress=progress), BOUNDS_COLUMNS))
    print("\nSimulation (1 ms control period):")
    print(
        format_table(
            bench_simulation(duration=0.02 if args.quick else 1.0, progress=progress, repeat=1 if args.quick else 5),
            SIM_COLUMNS,
        )
    )
    lc = bench_lumped_vs_composed(duration=0.05 if args.quick else None)
    print(
        f"\nLumped / composed delta_T along {lc['scenario']}: median per axis {lc['bound_ratio_median']},"
        f" robust term median ratio {lc['robust_term_ratio_median']}"
    )
    sys.exit(0)
