"""The commands around the runs: ``view`` (a replay in the browser), ``bench`` (the
benchmarks as JSON), ``list`` (the shipped scenarios) and ``init`` (a scenario for your own
arm). Their heavy imports happen inside them (``--help`` stays light).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

from robust_impedance._files import write_atomically
from robust_impedance._jsonable import jsonable


def write_json(path: Path, data: Any) -> Path:
    """Write JSON atomically (a temporary file of its own, flushed, renamed)."""
    text = json.dumps(data, indent=2, default=jsonable).encode()
    write_atomically(path, lambda fh: fh.write(text))
    return path


def cmd_view(args) -> int:
    """``robust-impedance view RUN.npz``: a meshcat replay in the browser."""
    from robust_impedance.loop.simulation import Run
    from robust_impedance.viz.meshcat import export_html, open_in_browser

    run = Run.load(args.run)
    others = [Run.load(p) for p in args.compare]
    html = Path(args.html) if args.html else Path(args.run).with_suffix(".html")
    export_html(run, html, others=others)
    print(f"replay written to {html}")
    if not args.no_browser and not open_in_browser(html):
        print(
            f"no browser could be opened here (a headless machine?): open {html.resolve()} in a browser "
            "(it is self-contained: copy it anywhere)",
            file=sys.stderr,
        )
    return 0


def cmd_bench(args) -> int:
    """``robust-impedance bench``: the benchmarks as JSON with the machine description."""
    from robust_impedance.bench import run_benchmarks

    def progress(label: str) -> None:
        print(f"  measuring {label} ...", file=sys.stderr, flush=True)

    results = run_benchmarks(repeat=args.repeat, quick=args.quick, progress=progress)
    write_json(Path(args.out), results)
    print(bench_table(results))
    print(f"benchmark results written to {args.out}")
    return 0


def bench_table(results: dict) -> str:
    """The benchmarks' headline figures as a table: the tick's median and p99 [µs] and the median's
    ratio to the bare Pinocchio calls of its terms (measured in the same run), and each simulation's
    real-time factor and ratio to bare Pinocchio.
    """
    rows = ["tick            bound     median [µs]   p99 [µs]   median / bare terms"]
    for r in results.get("tick", []):
        ratio = r["tick_p50_us"] / r["bare_terms_us"]
        rows.append(
            f"{r['arm']:<15} {r['bound']:<9} {r['tick_p50_us']:>11.1f} {r['tick_p99_us']:>10.1f} {ratio:>20.2f}"
        )
    rows.append("simulation      substeps  x real time   / bare Pinocchio")
    for r in results.get("simulation", []):
        rows.append(f"{r['scenario']:<15} {r['substeps']:<9} {r['real_time_factor']:>11.2f} {r['ratio']:>16.2f}")
    return "\n".join(rows)


def cmd_list(args) -> int:
    """``robust-impedance list``: the shipped scenarios."""
    from robust_impedance.studies.scenarios import list_scenarios, load_scenario

    names = list_scenarios()
    width = max((len(n) for n in names), default=0) + 2  # every description starts in one column
    for name in names:
        print(f"{name:<{width}}{load_scenario(name).data.get('description', '')}")
    return 0


def cmd_init(args) -> int:
    """``robust-impedance init URDF_OR_NAME``: a commented scenario for that arm, on stdout (or
    ``--out``); what the template chose (the chain, the frame) on stderr.
    """
    from robust_impedance.studies.scenarios.template import template

    text, chain = template(args.source, frame=args.frame, task=args.task)
    locked = f"; {len(chain.locked)} other joints locked" if chain.locked else ""
    print(
        f"arm: the {len(chain.joints)}-joint chain {chain.joints[0]} .. {chain.joints[-1]}{locked}; "
        f"frame: {chain.frame} (--frame NAME to choose another)",
        file=sys.stderr,
    )
    if args.out is None:
        sys.stdout.write(text)
    else:
        write_atomically(Path(args.out), lambda fh: fh.write(text.encode()))
        print(f"scenario written to {args.out}: `robust-impedance check {args.out}`, then `run`", file=sys.stderr)
    return 0
