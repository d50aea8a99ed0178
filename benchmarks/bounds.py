"""One bounds evaluation: the composed joint-space bounds δM, δC, δG (eq 4) and the lumped bound,
against their bare regressor calls and one computeAllTerms, measured in the same run.

    python benchmarks/bounds.py [--repeat N] [--quick]
"""

from _common import parse, progress

from robust_impedance.bench import BOUNDS_COLUMNS, bench_bounds, format_table

if __name__ == "__main__":
    args = parse(__doc__)
    rows = bench_bounds(args.repeat, progress=progress)
    print("Bounds evaluation (median):")
    print(format_table(rows, BOUNDS_COLUMNS))
