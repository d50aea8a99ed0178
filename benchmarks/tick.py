"""One VSMRC controller tick (two-link, UR5, Panda with fingers locked; lumped and composed
bounds) against the bare Pinocchio calls it needs, measured in the same run.

    python benchmarks/tick.py [--repeat N] [--quick]
"""

from _common import parse, progress
from robust_impedance.bench import TICK_COLUMNS, bench_ticks, format_table

if __name__ == "__main__":
    args = parse(__doc__)
    rows = bench_ticks(args.repeat, progress=progress)
    print("Controller tick (median; 'terms' = kinematics + crba + Coriolis + gravity + the bound's regressors,")
    print("'own' = the Pinocchio calls this tick makes):")
    print(format_table(rows, TICK_COLUMNS))
