"""The ``robust-impedance`` command.

    robust-impedance demo                      the paper's elastic simulation: figures, metrics, run, replay
    robust-impedance paper elastic|rigid       one of the paper's two simulations (figures 2-10)
    robust-impedance run SCENARIO.toml         any scenario file (or a shipped name)
    robust-impedance compare SCENARIO.toml     VSMRC against the nominal baseline, true and exact plant
    robust-impedance view RUN.npz              replay a saved run in meshcat (browser)
    robust-impedance bench                     the benchmarks, as JSON with the machine description
    robust-impedance list                      the shipped scenarios

Heavy imports happen inside the subcommands; ``main(argv)`` can be called from tests.
"""

from __future__ import annotations

import argparse
import json
import os
import signal
import sys
import threading
import warnings
from pathlib import Path
from typing import Any

from robust_impedance._files import drop_journal, release, reserve_free_name, write_atomically
from robust_impedance._jsonable import jsonable
from robust_impedance._version import __version__
from robust_impedance.cli.demo import _designed_beside, _say_if_compiling
from robust_impedance.cli.robot import add_robot_parser
from robust_impedance.cli.tools import cmd_bench, cmd_init, cmd_list, cmd_view, write_json
from robust_impedance.errors import RunFileError

#: The controller kinds a scenario runs (the builder's ``CONTROLLERS``; a test keeps them
#: equal): here as words, so that ``--help`` imports none of the numeric stack.
CONTROLLERS = ("vsmrc", "vsmrc_no_robust", "nominal")


def _print_metrics(
    label: str, metrics: dict, axes: list[str], force_axes: list[int] | None = None, where: str = "simulated"
) -> None:
    def fmt(values, scale=1.0, only=None):
        return ", ".join(
            f"{a}={v * scale:.4g}"
            for i, (a, v) in enumerate(zip(axes, values, strict=False))
            if only is None or i in only
        )

    print(f"{label}: status {metrics['status']}, {metrics['duration']:.3f} s {where}")
    print(f"  peak |e| [m, rad]:            {fmt(metrics['e_peak'])}")
    print(f"  rms e [m, rad]:               {fmt(metrics['e_rms'])}")
    if metrics.get("force_error_settled"):
        print(
            f"  |F - F_d| after {metrics['settle_time']:.2f} s [N]: "
            + fmt(metrics["force_error_settled"], only=force_axes)
            + ("  (force axes)" if force_axes else "")
        )
    if "first_contact" in metrics:  # a contact task (docs/derivations.md D20)
        m = metrics
        predicted = (
            f"predicted {m['impact_predicted']:.4g} N"
            if m["impact_predicted"] == m["impact_predicted"]
            else f"rigid: impulse {m['impact_impulse']:.4g} N s, predicted Λ_n v = "
            f"{m['impact_impulse_predicted']:.4g} N s"
        )
        print(
            f"  contact task: first contact {m['first_contact']:.3f} s, impact peak {m['impact_peak']:.4g} N "
            f"({predicted}), {m['bounces']} bounces, {m['off_surface_ticks']} ticks off the surface before release"
        )
    if metrics.get("outcome") is not None:
        print(f"  contact task outcome: {metrics['outcome']}")
    print(f"  peak |s|:                     {fmt(metrics['s_peak'])}")
    print(f"  peak |tau| [N m]:             {', '.join(f'{v:.4g}' for v in metrics['tau_peak'])}")
    print(f"  tau total variation [N m/s]:  {', '.join(f'{v:.4g}' for v in metrics['tau_total_variation'])}")


def _print_narrowing(run) -> None:
    """A run that narrowed its box (D26): the last box, the switches, what was said."""
    kept = run.info.extra.get("narrowing")
    if not kept:
        return
    ends = zip(kept["names"], kept["box_lo"][-1], kept["box_hi"][-1], strict=True)
    box = ", ".join(f"{n} [{a:.4g}, {b:.4g}]" for n, a, b in ends)
    switches = [f"{e['t']:.3f} s" for e in kept["events"] if e["event"] == "switch"]
    print(f"  narrowed box at {kept['t'][-1]:.2f} s: {box}")
    print(f"  gains switched at: {', '.join(switches) or 'never'} ({kept['designs']} designs)")
    for e in kept["events"]:
        if e["event"] != "switch":
            print(f"  narrowing, {e['t']:.3f} s: {e['said']}")


class _Stops:
    """Ctrl-C (SIGINT) and SIGTERM while the command runs: the first stops the simulation
    (which keeps its record); while results are being written, and after the first, a
    signal is noted and the writing finishes (a second Ctrl-C never loses a run).
    """

    def __init__(self) -> None:
        self.count = 0
        self.saving = False
        self._old: dict[int, Any] = {}

    def __enter__(self) -> _Stops:
        if threading.current_thread() is threading.main_thread():
            for sig in (signal.SIGINT, signal.SIGTERM):
                self._old[sig] = signal.signal(sig, self._handler)
        return self

    def __exit__(self, *exc: object) -> None:
        for sig, old in self._old.items():
            signal.signal(sig, old)

    def _handler(self, signum: int, frame: object) -> None:
        self.count += 1
        if self.count == 1 and not self.saving:
            raise KeyboardInterrupt
        print("\n(stopping: the results are being written; they will be kept)", file=sys.stderr, flush=True)

    @property
    def stopped(self) -> bool:
        return self.count > 0


STOPS = _Stops()


def _out_folder(path: str) -> Path:
    """The output folder, created now (before any simulation) or refused with the reason."""
    out = Path(path)
    if out.exists() and not out.is_dir():
        raise RunFileError(f"--out {out} is a file, not a folder")
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunFileError(f"cannot create the output folder {out}: {exc}") from None
    return out


def _reserved_stem(out: Path, stem: str, overwrite: bool) -> tuple[str, Path | None]:
    """``stem``, or ``stem_2``, ``stem_3``... when a run of that name is in ``out`` (said):
    the name is reserved atomically (two runs started at once never share it). Returns the
    stem and the reservation to release if the run is not saved (None with ``overwrite``).
    """
    if overwrite:
        return stem, None
    name, path = reserve_free_name(out, stem, ".npz")
    if name != stem:
        print(f"note: {out / (stem + '.npz')} exists: writing {name} (--overwrite replaces it)", file=sys.stderr)
    return name, path


def _finish_run(run, out: Path, stem: str, figures: str | None, html: bool) -> int:
    """Save a run, its metrics, figures and replay; report; return the exit code."""
    STOPS.saving = True
    try:
        path = run.save(out / f"{stem}.npz")
        metrics = run.metrics()
        write_json(out / f"{stem}_metrics.json", metrics)
        print(f"  run file: {path} ({run.status}, {len(run)} ticks)")
        note = run.info.controller.parameters.get("loop_rate_note")
        if note:  # a failure the scenario expects: one line, and where the full report is
            name = run.info.scenario.name if run.info.scenario is not None else "SCENARIO"
            print(f"  note: {note}; `robust-impedance check {name}` prints the full report")
        if len(run) > 1:
            where = "on the robot" if run.info.extra.get("robot", {}).get("driver") == "franka" else "simulated"
            _print_metrics(stem, metrics, list(run.info.task_axes), list(run.info.force_axes) or None, where)
            _print_narrowing(run)
        if figures is not None and len(run) > 1:
            from robust_impedance.viz.figures import paper_figures, plot_run

            try:
                paths = (
                    paper_figures(run, figures, out)
                    if figures in ("elastic", "rigid")
                    else plot_run(run, out, f"{stem}_")
                )
                print(f"  figures: {', '.join(p.name for p in paths)} in {out}")
            except ImportError as exc:
                print(f"  figures skipped: {exc}")
        if html and len(run) > 1:
            try:
                from robust_impedance.viz.meshcat import export_html

                print(f"  replay: {export_html(run, out / f'{stem}_replay.html')}")
            except ImportError as exc:
                print(f"  replay skipped: {exc}")
    finally:
        STOPS.saving = False
    if STOPS.stopped:
        return 130
    if run.status == "left_envelope":
        print(f"stopped: {run.info.error}", file=sys.stderr)
    if run.status == "unfinished":
        print(f"unfinished: {run.info.error}", file=sys.stderr)
    return _status_code(run.status)


def _simulate(args, scenario, controller=None, plant="true", stem=None, figures=None) -> int:
    out = _out_folder(args.out)
    stem, reservation = _reserved_stem(
        out, stem or f"{getattr(scenario, 'name', Path(str(scenario)).stem)}", args.overwrite
    )
    try:
        return _simulate_into(args, scenario, controller, plant, out, stem, None if args.no_figures else figures)
    finally:
        if reservation is not None:
            release(reservation)  # the run was not saved under it


def _simulate_into(args, scenario, controller, plant, out: Path, stem: str, figures: str | None) -> int:
    from robust_impedance.errors import RobustImpedanceError
    from robust_impedance.studies.scenarios import run_scenario

    callback = None
    journal = out / f"{stem}.npz"  # the flight recorder writes the run file as it goes; the clean end replaces it
    _say_if_compiling()
    try:
        if getattr(args, "live", False):  # one build: the viewer and the run share it (a design's sizing runs once)
            from robust_impedance.studies.scenarios import build
            from robust_impedance.viz.meshcat import LiveViewer

            b = build(scenario, controller, plant)
            callback = LiveViewer(b.plant, b.environment, open_browser=True)
            run = run_scenario(b, duration=args.duration, progress=not args.quiet, callback=callback, journal=journal)
        else:
            run = run_scenario(
                scenario, controller, plant, duration=args.duration, progress=not args.quiet, journal=journal
            )
    except RobustImpedanceError as exc:
        partial = exc.run  # a run stopped by a library error keeps its record
        if partial is None:
            raise  # bad input, before any tick: main says it once (exit 2)
        print(f"error: {exc}", file=sys.stderr)
        _finish_run(partial, out, f"{stem}_{partial.status}", None, False)
        drop_journal(journal)  # the partial run is NAME_STATUS.npz now
        return 1
    if run.status == "interrupted":
        print("interrupted: saving the run so far", file=sys.stderr)
    return _finish_run(run, out, stem, figures, html=not args.no_html)


def cmd_demo(args) -> int:
    """``robust-impedance demo``: the paper's elastic simulation with figures, metrics, run and
    replay; the paper's own gains checked against the 1 ms loop in one line, and the gains
    designed for it run beside them.
    """
    print(f"robust_impedance demo: the paper's elastic-wall simulation (section 4), results in {args.out}/")
    code = _simulate(args, "paper_elastic", stem="paper_elastic", figures="elastic")
    if code == 0:
        _designed_beside(args)
    return code


def cmd_paper(args) -> int:
    """``robust-impedance paper elastic|rigid``: one of the paper's two simulations."""
    return _simulate(args, f"paper_{args.kind}", stem=f"paper_{args.kind}", figures=args.kind)


def cmd_run(args) -> int:
    """``robust-impedance run SCENARIO``: any scenario file or shipped name."""
    from robust_impedance.studies.scenarios import load_scenario

    scn = load_scenario(args.scenario)
    return _simulate(args, scn, args.controller, args.plant, stem=scn.name, figures="generic")


#: A run's exit code by its status (``run``; ``compare --strict`` and ``sweep --strict``: the worst).
STATUS_CODES = {"completed": 0, "interrupted": 130, "left_envelope": 3, "unfinished": 4, "robot_stopped": 5}


def _status_code(status: str) -> int:
    return STATUS_CODES.get(status, 1)


def cmd_compare(args) -> int:
    """``robust-impedance compare SCENARIO``: the controllers on the true and the exact
    plant, each run's status printed; exit 0 when all ran (``--strict``: the worst run's code),
    130 when stopped. A second compare into a used folder gets new names (``NAME_2_...``).
    """
    from robust_impedance.studies.scenarios import compare_runs, load_scenario

    scn = load_scenario(args.scenario)
    out = _out_folder(args.out)
    stem, reservation = reserve_free_name(out, scn.name, "_compare.json")
    if stem != scn.name:
        print(f"note: a comparison of {scn.name} is in {out}: writing {stem}_*", file=sys.stderr)
    try:
        return _compare_into(args, scn, out, stem, compare_runs)
    finally:
        release(reservation)


def _compare_into(args, scn, out: Path, stem: str, compare_runs) -> int:
    runs, rows = {}, []
    for label, run in compare_runs(scn, duration=args.duration, progress=not args.quiet):
        why = f" ({run.info.error})" if run.status != "completed" and run.info.error else ""
        print(f"{label}: {run.status}{why}", file=sys.stderr if run.status != "completed" else sys.stdout)
        runs[label] = run
        STOPS.saving = True
        try:
            run.save(out / f"{stem}_{label.replace('/', '_')}.npz")
        finally:
            STOPS.saving = False
        rows.append((label, run.metrics()))
        if run.status == "interrupted" or STOPS.stopped:
            print(f"interrupted: {len(runs)} of {2 * len(CONTROLLERS)} runs done; the last is partial", file=sys.stderr)
            break
    STOPS.saving = True
    try:
        _compare_table(stem, runs, rows, out)
    finally:
        STOPS.saving = False
    if STOPS.stopped or any(r.status == "interrupted" for r in runs.values()):
        return 130
    if args.strict:
        return max((_status_code(r.status) for r in runs.values()), default=0)
    return 0


def _compare_table(name: str, runs: dict, rows: list, out: Path) -> None:
    first = next(iter(runs.values()))
    axes = list(first.info.task_axes)
    force_axes = list(first.info.force_axes)
    header = (
        f"{'controller/plant':<24}{'peak |e| pos [mm]':>19}{'rms |e| [mm]':>14}{'|F-F_d| settled [N]':>21}"
        f"{'peak |tau|':>12}{'TV(tau) [N m/s]':>17}"
    )
    print(header)
    print("-" * len(header))
    pos = [i for i, a in enumerate(axes) if not a.startswith("r")]
    table = {}
    for label, m in rows:
        if m.get("ticks", 0) < 2:
            print(f"{label:<24}  (too short: {m.get('ticks', 0)} tick)")
            table[label] = m
            continue
        e_peak = max(m["e_peak"][i] for i in pos) * 1e3
        e_rms = max(m["e_rms"][i] for i in pos) * 1e3
        ferr = (
            max((m["force_error_settled"][i] for i in force_axes), default=float("nan"))
            if m.get("force_error_settled")
            else float("nan")
        )
        status = "" if m["status"] == "completed" else f"  ({m['status']})"
        print(
            f"{label:<24}{e_peak:>19.4g}{e_rms:>14.4g}{ferr:>21.4g}{max(m['tau_peak']):>12.4g}"
            f"{sum(m['tau_total_variation']):>17.4g}{status}"
        )
        table[label] = m
    write_json(out / f"{name}_compare.json", table)
    try:
        from robust_impedance.viz.figures import comparison_figure

        print(f"figure: {comparison_figure(runs, out, f'{name}_compare')}")
    except ImportError as exc:
        print(f"figure skipped: {exc}")


def cmd_check(args) -> int:
    """``robust-impedance check SCENARIO``: the loop-rate certificate of its controller and the
    accuracy it buys (exit 0 when the loop holds and the predicted accuracy meets
    ``design_tolerance``, 1 when either fails, ``--stability-only``: the loop alone; 2 for bad
    input).
    """
    from robust_impedance.analysis.loop_rate import SampledDataWarning
    from robust_impedance.studies.scenario_check import check_scenario
    from robust_impedance.studies.scenarios import build, load_scenario
    from robust_impedance.studies.scenarios.schema import dump_toml

    scn = load_scenario(args.scenario)
    for flag, value, least in (("--delay", args.delay, 1), ("--state-delay", args.state_delay, 0)):
        if value is not None and value < least:
            print(f"error: {flag} must be >= {least} ticks, got {value}", file=sys.stderr)
            return 2
    with warnings.catch_warnings():  # the controller's own check on its first tick: the report says it all
        warnings.simplefilter("ignore", SampledDataWarning)
        b = build(scn, plant="exact")
        fast = bool(args.fast)
        report = check_scenario(
            b, delay=args.delay, state_delay=args.state_delay, certificate=not fast, accuracy=not fast
        )
    acc = report.accuracy
    trades = []
    if acc is not None and not acc.ok:  # past the tolerance: what another choice would give
        from robust_impedance.studies.scenarios.build import trade

        with warnings.catch_warnings():
            warnings.simplefilter("ignore", SampledDataWarning)
            trades = trade(b)
    frame = b.reference.task.frame
    if args.json:
        data = report.to_dict()
        data["task_axes"] = list(b.reference.task.axes)
        data["task_frame"] = None if frame is None else frame.tolist()  # columns: the task's axes, world axes
        data["trade"] = [
            {"choice": label, **(a.to_dict() if not isinstance(a, str) else {"error": a})} for label, a in trades
        ]
        print(json.dumps(data, indent=2, default=jsonable))
    else:
        print(report.text())
        if frame is not None:
            axes = ", ".join(f"{a} = {[round(float(c), 4) for c in frame[:, k]]}" for k, a in enumerate("xyz"))
            print(f"  task frame (the surface's; figures on its axes): {axes} in world axes")
        if trades:
            print("  the trade (predicted over each choice's certified box):")
            for label, a in trades:
                if isinstance(a, str):
                    print(f"    {label}: not designed ({a})")
                else:
                    mark = "meets" if a.meets else "past"
                    print(f"    {label}: {a.force_error:.3g} N, {1e3 * a.motion_error:.3g} mm ({mark} the tolerance)")
    if args.write:
        from robust_impedance.studies.scenarios.build import frozen_scenario

        data = frozen_scenario(b)
        write_atomically(Path(args.write), lambda fh: fh.write(dump_toml(data).encode()))
        print(f"scenario with these gains frozen: {args.write}")
    past = acc is not None and not acc.ok and not args.stability_only
    if past and not args.json:
        print(
            "FAIL: the predicted accuracy is past design_tolerance (the trade above; --stability-only judges the "
            "loop alone)",
            file=sys.stderr,
        )
    return 0 if report.ok and not past else 1


def cmd_sweep(args) -> int:
    """``robust-impedance sweep SCENARIO --out DIR``: the controllers over the uncertainty box."""
    from robust_impedance.studies.scenarios import load_scenario
    from robust_impedance.studies.sweep_report import write_report
    from robust_impedance.studies.sweeps import Axis, SweepError, map_columns, options_from, sweep

    scn = load_scenario(args.scenario)
    vertices: int | str | None = args.vertices
    if vertices is not None and vertices != "all":
        try:
            vertices = int(vertices)
        except ValueError:
            raise SweepError(f"--vertices must be 'all' or a count, got {args.vertices!r}") from None
    opts = options_from(
        scn,
        samples=args.samples,
        vertices=vertices,
        controllers=tuple(args.controllers.split(",")) if args.controllers else None,
        vary=[Axis.parse(v) for v in args.vary],
        duration=args.duration,
        seed=args.seed,
        time_limit=args.time_limit,
    )
    pair = map_columns(scn, opts.check(), args.map.split(",") if args.map else None)  # refused before any run
    result = sweep(
        scn,
        args.out,
        opts,
        workers=args.workers,
        scheduler=args.scheduler,
        keep_runs=args.keep_runs,
        progress=False if args.quiet else None,
    )
    STOPS.saving = True
    s = write_report(result.folder, scn, opts.duration, pair)
    runs, per = len(result.rows), max(len(opts.controllers), 1)
    print(
        f"sweep of {scn.name}: {runs} runs ({result.ran} run now): {per} controller(s) on {runs // per} "
        f"plant/value samples, in {result.folder}"
    )
    for ctl, entry in s["controllers"].items():
        counts = ", ".join(f"{k} {v}" for k, v in sorted(entry["counts"].items()))
        worst = "; ".join(
            f"worst {m} {v['worst']:.4g} {v['unit']} (sample {v['worst_sample']['id']})"
            for m, v in entry["metrics"].items()
        )
        print(f"  {ctl:<16} {counts}; {worst}")
    print(f"  {s['statement']}")
    print(f"  report: {result.folder / 'report.html'}")
    if result.interrupted:
        print("interrupted: the samples done are kept; run the same command again to resume", file=sys.stderr)
        return 130
    return 0


#: Every command's exit codes (``--help`` and the README show this table).
EXIT_CODES = """exit codes (every command):
  0    done: a run completed; check: the loop holds and the accuracy meets design_tolerance;
       compare and sweep ran to the end (each run's status printed; compare --strict: the worst run's code)
  1    a run diverged or a library error stopped it (saved as NAME_diverged / NAME_failed);
       check: the loop or the predicted accuracy fails; a full disk or an I/O error while writing
  2    bad input: a scenario, a flag, a file that cannot be read (nothing was run)
  3    a run left its envelope (saved, with the reason)
  4    a contact task did not end "done" (no contact, contact lost, not settled, side force, cut short)
  5    robot: the robot stopped the motion (a reflex, lost cycles, the connection; recorded, then recovered)
  6    robot: refused before any torque (the gains fail check on the robot's model, or the tick is too slow)
  130  stopped by Ctrl-C or SIGTERM (what was computed is saved; a sweep resumes)"""


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``robust-impedance`` command."""
    p = argparse.ArgumentParser(
        prog="robust-impedance",
        description="Robust impedance control (VSMRC) of robot arms.",
        epilog=EXIT_CODES,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    p.add_argument("--version", action="version", version=f"%(prog)s {__version__}")
    sub = p.add_subparsers(dest="command", required=True)

    def common(sp, out_default):
        sp.add_argument("--out", default=out_default, help=f"output folder (default {out_default})")
        sp.add_argument("--duration", type=float, default=None, help="override the scenario's duration [s]")
        sp.add_argument("--quiet", action="store_true", help="no progress bar")
        sp.add_argument("--no-html", action="store_true", help="do not write the meshcat replay HTML")
        sp.add_argument("--no-figures", action="store_true", help="do not draw the figures (a batch of runs)")
        sp.add_argument("--live", action="store_true", help="show the run live in meshcat while it simulates")
        sp.add_argument("--overwrite", action="store_true", help="replace a run of the same name in --out")

    sp = sub.add_parser("demo", help="the paper's elastic simulation with figures, metrics and run file")
    common(sp, "robust_impedance_demo")
    sp.set_defaults(func=cmd_demo)
    sp = sub.add_parser("paper", help="one of the paper's two simulations")
    sp.add_argument("kind", choices=["elastic", "rigid"], help="the elastic wall (figures 2-6) or the rigid one (7-10)")
    common(sp, "robust_impedance_paper")
    sp.set_defaults(func=cmd_paper)
    sp = sub.add_parser("run", help="run a scenario file")
    sp.add_argument("scenario", help="a .toml file or a shipped scenario name (see 'list')")
    sp.add_argument(
        "--controller",
        choices=list(CONTROLLERS),
        default=None,
        help="override the scenario's controller (vsmrc_no_robust: VSMRC with T_d = eps = 0)",
    )
    sp.add_argument(
        "--plant",
        choices=["true", "exact"],
        default="true",
        help="the true plant (the scenario's arm as it is, the default) or the exact one (the controller's model)",
    )
    common(sp, "robust_impedance_runs")
    sp.set_defaults(func=cmd_run)
    sp = sub.add_parser(
        "compare",
        help="VSMRC against the nominal baseline on the true plant and the exact one (the controller's model)",
    )
    sp.add_argument("scenario", help="a scenario file or a shipped name (robust-impedance list)")
    sp.add_argument("--out", default="robust_impedance_compare", help="output folder (default %(default)s)")
    sp.add_argument("--duration", type=float, default=None, help="override the scenario's duration [s]")
    sp.add_argument("--quiet", action="store_true", help="no progress bar")
    sp.add_argument(
        "--strict",
        action="store_true",
        help="exit with the worst run's code (1 diverged or failed, 3 envelope, 4 unfinished)",
    )
    sp.set_defaults(func=cmd_compare)
    sp = sub.add_parser(
        "check",
        help="the loop-rate certificate of a scenario's controller and the accuracy it buys (exit 1 if either fails)",
    )
    sp.add_argument(
        "--stability-only",
        action="store_true",
        help="exit 0 whenever the loop holds, whatever the predicted accuracy against design_tolerance",
    )
    sp.add_argument("scenario", help="a .toml file or a shipped scenario name")
    sp.add_argument("--json", action="store_true", help="the report as JSON")
    sp.add_argument(
        "--fast",
        action="store_true",
        help="the per-loop conditions only (docs/derivations.md D15): the pre-screen, without the one-tick "
        "certificate, the accuracy runs and the trade",
    )
    sp.add_argument(
        "--delay",
        type=int,
        default=None,
        help="age of the force reading [ticks] (default: 1 plus the scenario's [faults] force delay)",
    )
    sp.add_argument(
        "--state-delay",
        type=int,
        default=None,
        help="age of the joint readings [ticks] (default: the scenario's [faults] sensing_delay, else 0)",
    )
    sp.add_argument("--write", default=None, help="write the scenario with its (designed) gains frozen to this file")
    sp.set_defaults(func=cmd_check)
    sp = sub.add_parser("sweep", help="the controllers over the scenario's uncertainty box (Dask)")
    sp.add_argument("scenario", help="a .toml file or a shipped scenario name")
    sp.add_argument("--out", default="robust_impedance_sweep", help="the sweep's folder (resumed if it is there)")
    sp.add_argument("--samples", type=int, default=None, help="interior Sobol samples (default 16, or [sweep])")
    sp.add_argument("--vertices", default=None, help="'all' physical vertices (default) or at most this many")
    sp.add_argument("--vary", action="append", default=[], help="section.key=lo:hi[:n] (repeatable)")
    sp.add_argument("--map", default=None, help="the pass/fail map's two parameters: A,B (default: the first two)")
    sp.add_argument("--controllers", default=None, help="comma-separated (default vsmrc,vsmrc_no_robust,nominal)")
    sp.add_argument(
        "--workers", type=int, default=None, help="local worker processes (default: one per core; 0: serial)"
    )
    sp.add_argument("--scheduler", default=None, help="a running Dask scheduler, tcp://HOST:PORT")
    sp.add_argument("--duration", type=float, default=None, help="run length [s] (default: the scenario's)")
    sp.add_argument("--time-limit", type=float, default=None, help="wall-clock limit per sample [s]")
    sp.add_argument("--seed", type=int, default=None, help="the sweep's seed (default 0)")
    sp.add_argument("--keep-runs", action="store_true", help="also keep each sample's run file")
    sp.add_argument("--quiet", action="store_true", help="no progress bar")
    sp.set_defaults(func=cmd_sweep)
    sp = sub.add_parser("view", help="replay a saved run in meshcat")
    sp.add_argument("run", help="a .npz run file")
    sp.add_argument("--compare", nargs="*", default=[], help="other runs to show beside it (translucent)")
    sp.add_argument("--html", default=None, help="where to write the replay HTML (default: beside the run)")
    sp.add_argument("--no-browser", action="store_true", help="write the replay HTML only (no browser is opened)")
    sp.set_defaults(func=cmd_view)
    sp = sub.add_parser("bench", help="run the benchmarks and write a JSON of results")
    sp.add_argument("--out", default="bench_results.json", help="the results' JSON file (default %(default)s)")
    sp.add_argument("--repeat", type=int, default=None, help="repetitions per measurement")
    sp.add_argument("--quick", action="store_true", help="a few repetitions only (a smoke test)")
    sp.set_defaults(func=cmd_bench)
    add_robot_parser(sub)
    sp = sub.add_parser("list", help="the shipped scenarios")
    sp.set_defaults(func=cmd_list)
    sp = sub.add_parser(
        "init",
        help="write a commented scenario for your own arm (a URDF path or a robot name)",
        description="Write a commented scenario for an arm: the longest serial chain of its URDF, its tip as the "
        "tool frame, a start inside the joint ranges, a box on the last links and a payload, gains designed for "
        "the 1 ms loop; `check` and `run` take it as written.",
    )
    sp.add_argument(
        "source", metavar="URDF_OR_NAME", help="a .urdf file, or a robot name (ur10, panda, kinova, z1, tiago, ...)"
    )
    sp.add_argument("--frame", default=None, help="the tool frame (default: the tip of the longest serial chain)")
    sp.add_argument(
        "--task",
        choices=("hold", "touch"),
        default="hold",
        help="a pose hold in free space, or a touch of a table 2 cm below the tool",
    )
    sp.add_argument("--out", default=None, help="write the scenario to this file (default: stdout)")
    sp.set_defaults(func=cmd_init)
    return p


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """The library's own warnings as ``warning: ...`` lines (no file path, no source line: they
    are addressed to the user, not to the code); any other warning as Python shows it.
    """
    from robust_impedance.errors import RobustImpedanceWarning

    if issubclass(category, RobustImpedanceWarning):
        print(f"warning: {message}", file=sys.stderr if file is None else file)
    else:
        _PYTHON_SHOWWARNING(message, category, filename, lineno, file, line)


_PYTHON_SHOWWARNING = warnings.showwarning


def main(argv: list[str] | None = None) -> int:
    """Run the command line with ``argv`` (default: the process's); returns the exit code."""
    from robust_impedance.errors import OutputError, RobustImpedanceError

    args = build_parser().parse_args(argv)
    try:
        with STOPS, warnings.catch_warnings():
            warnings.showwarning = _show_warning
            STOPS.count, STOPS.saving = 0, False
            return int(args.func(args) or 0)
    except OutputError as exc:  # a full disk or an I/O error while writing: not bad input
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except RobustImpedanceError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into a reader that stopped (e.g. head): not a failure
        os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        return 0
