"""The demo's own lines: the designed gains' run beside the paper's (whose failing 1 ms
check the scenario expects, said as a note), and the note that the kernels compile on a
first run.
"""

from __future__ import annotations

import sys


def _say_if_compiling() -> None:
    """Say so when the compiled kernels are not cached yet: the first run compiles them."""
    from robust_impedance._files import compiled_cache_present
    from robust_impedance.controllers import kernel as tick_kernel
    from robust_impedance.loop import kernel as loop_kernel

    if not all(compiled_cache_present(str(k.__file__)) for k in (tick_kernel, loop_kernel)):
        print(
            "compiling the kernels (the first run after an install only, about 10-20 s; the real-time rate "
            "leaves it out)",
            file=sys.stderr,
            flush=True,
        )


def _designed_beside(args) -> None:
    """The same scenario with its gains designed for the loop (``design = "auto"``): its
    metrics beside the paper's gains' (no files written).
    """
    from robust_impedance.studies.scenarios import load_scenario, run_scenario

    data = load_scenario("paper_elastic").data
    controller = {k: v for k, v in data["controller"].items() if k not in ("D", "eps", "boundary_layer")}
    scenario = {**data, "controller": {**controller, "design": "auto"}}
    run = run_scenario(scenario, duration=args.duration, progress=False)
    m = run.metrics()
    axes = run.info.task_axes
    peak = ", ".join(f"{a}={v:.4g}" for a, v in zip(axes, m["e_peak"], strict=False))
    force = m.get("force_error_settled")
    worst = max(force) if isinstance(force, (list, tuple)) else force
    force_text = "" if worst is None else f", |F - F_d| after settling {float(worst):.4g} N"
    print(
        f"designed gains (design = 'auto': they hold the 1 ms loop over the whole box, and buy that with accuracy "
        f"on this plant): status {run.status}, peak |e| {peak}{force_text}; `robust-impedance check "
        "paper_elastic` prints the trade"
    )
