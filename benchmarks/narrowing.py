"""The narrowing controller's cost (docs/derivations.md D26): its tick on the control path (the
active controller's tick plus keeping the tick for the estimator) against the plain controller's
tick and the bare Pinocchio calls that tick makes, measured in the same run; and the work beside
the tick (the regressors of 0.1 s of ticks and the linear programmes), against the 0.1 s it has.

    python benchmarks/narrowing.py [--repeat N] [--quick]
"""

import time

import numpy as np

from _common import parse, progress
from robust_impedance.arm.set_membership import ReadingErrors
from robust_impedance.bench import format_table, median_times
from robust_impedance.bench.cases import tick_cases, tick_reference_calls
from robust_impedance.controllers.narrowing import NarrowingConfig, NarrowingController

#: The readings' error bounds the error model takes (rad, rad/s, N): paper_elastic_narrowing's.
ERRORS = ReadingErrors(1e-5, 1e-4, 0.05)


def _never(_box):
    raise AssertionError("the benchmark designs nothing")


def bench(repeat: int) -> list[dict]:
    rows = []
    for case in tick_cases(("two_link", "panda"), ("composed", "lumped")):
        progress(f"narrowing tick {case.label} {case.bound}")
        plain = case.controller
        unc = plain.uncertainty
        wrapped = NarrowingController(plain.fork(), unc, _never, NarrowingConfig(every=1e9, designs=0, errors=ERRORS))
        wrapped.reset(0.0, case.q, case.v, case.F)
        clocks = {"plain": [0.0], "narrowing": [0.0]}

        def tick(ctl, clock, case=case):
            def run():
                clock[0] += 1e-3
                ctl.compute(clock[0], case.q, case.v, case.F, diagnostics=True, check=False)

            return run

        refs = tick_reference_calls(case)
        times = median_times(
            {
                "plain": tick(plain, clocks["plain"]),
                "narrowing": tick(wrapped, clocks["narrowing"]),
                "own": refs["own"],
            },
            repeat,
        )
        # the work beside the tick: 0.1 s of kept ticks fed and the box narrowed (fresh each time)
        beside = NarrowingController(plain.fork(), unc, _never, NarrowingConfig(every=0.1, designs=0, errors=ERRORS))
        beside.reset(0.0, case.q, case.v, case.F)
        rng = np.random.default_rng(0)
        for k in range(1, 100):  # 99 ticks kept, none fed yet
            beside.compute(k * 1e-3, case.q + 1e-3 * rng.standard_normal(plain.n), case.v, case.F)
        start = time.perf_counter()
        beside.compute(0.1, case.q, case.v, case.F)  # the 100th: feeds and narrows
        work = time.perf_counter() - start
        rows.append(
            {
                "arm": case.label,
                "bound": case.bound,
                "plain_us": 1e6 * times["plain"],
                "narrowing_us": 1e6 * times["narrowing"],
                "growth": times["narrowing"] / times["plain"] - 1.0,
                "own_us": 1e6 * times["own"],
                "ratio_own": times["narrowing"] / times["own"],
                "beside_ms": 1e3 * work,
                "beside_share": work / 0.1,
            }
        )
    return rows


COLUMNS = [
    ("arm", "arm", "{}"),
    ("bound", "bound", "{}"),
    ("plain_us", "plain tick [us]", "{:.1f}"),
    ("narrowing_us", "narrowing tick [us]", "{:.1f}"),
    ("growth", "growth", "{:+.1%}"),
    ("own_us", "own Pinocchio calls [us]", "{:.1f}"),
    ("ratio_own", "narrowing / own", "{:.2f}"),
    ("beside_ms", "beside, per 0.1 s [ms]", "{:.1f}"),
    ("beside_share", "share of the 0.1 s", "{:.0%}"),
]

if __name__ == "__main__":
    args = parse(__doc__)
    print("The narrowing controller's tick (median, the loop's call) and its work beside the tick:")
    print(format_table(bench(args.repeat), COLUMNS))
