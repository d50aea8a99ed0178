"""``robust-impedance robot SCENARIO --franka HOST``: a scenario's controller on a real robot
(docs/franka.md), or ``--simulated`` on the scenario's own plant through the same robot seam.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path
from typing import Any


def add_robot_parser(sub: Any) -> None:
    """The ``robot`` command's arguments."""
    sp = sub.add_parser(
        "robot",
        help="run a scenario's controller on a real robot (a Franka FR3 through libfranka)",
        description="Run a scenario's controller in the robot's 1 kHz torque loop: the start state read from the "
        "robot, the gains checked on its model and the tick timed on this host before any torque (refused unless "
        "both hold), a controlled stop at the end, on the envelope and on Ctrl-C; the run saved as `run` saves it.",
    )
    sp.add_argument("scenario", help="a .toml file or a shipped scenario name (fr3_hold, fr3_move)")
    where = sp.add_mutually_exclusive_group(required=True)
    where.add_argument("--franka", metavar="HOST", default=None, help="the FR3's address (libfranka, port 1337)")
    where.add_argument(
        "--simulated",
        action="store_true",
        help="the scenario's own plant behind the robot seam, its readings through the scenario's [faults] (a dry run)",
    )
    sp.add_argument("--duration", type=float, default=None, help="control time [s] (default: the scenario's)")
    sp.add_argument("--urdf", default=None, help="the URDF the robot is (default: the scenario's [robot] source)")
    sp.add_argument(
        "--realtime",
        choices=("ignore", "enforce"),
        default="ignore",
        help="libfranka's RealtimeConfig: enforce on a real-time kernel; ignore elsewhere and on franka-sim "
        "(default %(default)s)",
    )
    sp.add_argument("--no-check", action="store_true", help="run even when the pre-flight refuses (at your own risk)")
    sp.add_argument("--out", default="robust_impedance_out", help="output folder (default %(default)s)")
    sp.add_argument("--overwrite", action="store_true", help="replace an earlier run of the same name")
    sp.add_argument("--no-figures", action="store_true", help="skip the figures")
    sp.add_argument("--no-html", action="store_true", help="skip the meshcat replay")
    sp.add_argument("--quiet", action="store_true", help="no pre-flight lines")
    sp.set_defaults(func=cmd_robot)


def _link(args: Any, scn: Any) -> Any:
    """What makes the robot's link: the FR3 at ``--franka``, or the scenario's plant."""
    if args.franka:
        from robust_impedance.hardware.franka import FrankaLink

        why = (
            "a real-time kernel"
            if args.realtime == "enforce"
            else "no real-time kernel needed: franka-sim, or a host without one"
        )
        print(f"  realtime: {args.realtime} ({why})", file=sys.stderr)
        return lambda robot: FrankaLink(args.franka, robot, realtime=args.realtime)
    from robust_impedance.hardware.simulated import SimulatedLink
    from robust_impedance.studies.scenarios import build

    b = build(scn)
    b.run_plant.reset(b.q0, b.v0, 0.0)
    return SimulatedLink(b.run_plant, b.controller.period, faults=b.options.faults)  # the readings' faults


def cmd_robot(args: Any) -> int:
    """Pre-flight, run, controlled stop, save (exit 0, 3, 5 the robot stopped, 6 refused, 130)."""
    from robust_impedance.cli import _finish_run, _out_folder, _reserved_stem
    from robust_impedance.errors import RobotError
    from robust_impedance.hardware.preflight import PreflightError
    from robust_impedance.hardware.robot_run import run_on_robot
    from robust_impedance.hardware.runner import RobotRunOptions
    from robust_impedance.studies.scenarios import load_scenario
    from robust_impedance.studies.scenarios.loading import Scenario

    scn = load_scenario(args.scenario)
    if args.urdf:
        if not Path(args.urdf).is_file():
            print(f"error: --urdf {args.urdf}: no such file", file=sys.stderr)
            return 2
        scn = Scenario(
            {**scn.data, "robot": {**scn.section("robot"), "source": os.path.abspath(args.urdf)}}, scn.origin
        )
    out = _out_folder(args.out)
    stem, reservation = _reserved_stem(out, f"{scn.name}_{'franka' if args.franka else 'simulated'}", args.overwrite)
    say = (lambda text: None) if args.quiet else (lambda text: print(text, file=sys.stderr))
    print(f"robust_impedance robot: {scn.name} on {args.franka or 'the scenario plant (simulated)'}", file=sys.stderr)
    try:
        link = _link(args, scn)
        options = RobotRunOptions(journal=out / f"{stem}.npz", progress=False if args.quiet else None)
        run = run_on_robot(scn, link, options, duration=args.duration, check=not args.no_check, say=say)
    except PreflightError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 6
    except RobotError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 5
    finally:
        if reservation is not None:
            from robust_impedance._files import release

            release(reservation)
    timing = run.info.extra.get("timing", {})
    if timing.get("compute_p50") is not None:
        print(
            f"  timing: compute p50 {1e6 * timing['compute_p50']:.1f} µs, p99 {1e6 * timing['compute_p99']:.1f} µs, "
            f"p99.9 {1e6 * timing['compute_p99_9']:.1f} µs, max {1e6 * timing['compute_max']:.1f} µs; "
            f"{100 * timing['on_time']:.2f} % of cycles on time; lowest success rate {timing['success_rate_min']:.3f}"
        )
    for note in run.info.extra.get("stop", []):
        print(f"  {note}")
    if run.status == "robot_stopped":
        print(f"robot stopped the motion: {run.info.error}", file=sys.stderr)
    return _finish_run(run, out, stem, None if args.no_figures else "generic", html=not args.no_html)
