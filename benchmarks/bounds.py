"""One bounds evaluation: the composed joint-space bounds δM, δC, δG (eq 4) and the lumped bound,
against their bare Pinocchio calls and one computeAllTerms, measured in the same run; and how
much smaller the lumped bound's robust term is than the composed one along the paper elastic
scenario.

    python benchmarks/bounds.py [--repeat N] [--quick]
"""

from _common import parse, progress
from robust_impedance.bench import BOUNDS_COLUMNS, bench_bounds, bench_lumped_vs_composed, format_table

if __name__ == "__main__":
    args = parse(__doc__)
    rows = bench_bounds(args.repeat, progress=progress)
    print("Bounds evaluation (median):")
    print(format_table(rows, BOUNDS_COLUMNS))
    lc = bench_lumped_vs_composed(duration=0.05 if args.quick else None)
    print(f"\nLumped / composed delta_T along {lc['scenario']} ({lc['ticks']} ticks), per axis {lc['axes']}:")
    print(
        f"  median {[round(x, 3) for x in lc['bound_ratio_median']]},"
        f" min {[round(x, 3) for x in lc['bound_ratio_min']]},"
        f" max {[round(x, 3) for x in lc['bound_ratio_max']]}"
    )
    print(f"  robust term (delta_T + eps) median ratio {[round(x, 3) for x in lc['robust_term_ratio_median']]}")
