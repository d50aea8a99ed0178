"""Benchmarks: what a controller tick, a bounds evaluation and a simulated second cost, each
beside the bare Pinocchio calls the same work needs, measured in the same run.

Python overhead on top of Pinocchio's C++ is what this library adds, so every figure is given
as a ratio to the bare calls, which makes runs on different machines comparable. Times are
medians over many repetitions (:func:`median_time`). Two references are used for a tick:

- ``terms``: the calls a straightforward tick needs: the task kinematics
  (``computeJointJacobiansTimeVariation``, the frame placement, J and J̇), ``crba``,
  ``computeCoriolisMatrix``, ``computeGeneralizedGravity``, plus the regressor calls of the
  bound (3 for the lumped bound, 3n + 1 for the composed one, docs/derivations.md D3);
- ``own``: the calls this library's tick actually makes (it forms M̂, Ĉ, Ĝ from the same
  regressors instead of calling ``crba`` and friends, and needs 2 regressor calls for the
  lumped bound; see :mod:`robust_impedance.arm.bounds`).

The scripts in ``benchmarks/`` print these tables; ``robust-impedance bench`` writes them
as JSON with :func:`machine_description`.
"""

from __future__ import annotations

import functools
import gc
import statistics
import time
import warnings
from collections.abc import Callable
from dataclasses import replace

import numpy as np
import pinocchio as pin

from robust_impedance._checks import whole
from robust_impedance.bench.cases import (  # noqa: F401 (the module's names, here as before the split)
    TickCase,
    _scenario_controller,
    _ur5_controller,
    tick_cases,
    tick_reference_calls,
)
from robust_impedance.bench.timing import (  # noqa: F401 (the module's names, here as before the split)
    LWA,
    _loop_count,
    _sequence,
    bare_kinematics,
    bare_regressors,
    bare_terms,
    machine_description,
    median_time,
    median_times,
)
from robust_impedance.controllers import Controller
from robust_impedance.controllers.base import Diagnostics, task_inverse
from robust_impedance.loop.simulation import simulate
from robust_impedance.studies.scenario_check import check_scenario
from robust_impedance.studies.scenarios import build, load_scenario
from robust_impedance.studies.scenarios.build import clear_design_cache


def bench_ticks(
    repeat: int = 31, arms=("two_link", "ur5", "panda"), progress: Callable[[str], None] | None = None
) -> list[dict]:
    """Median tick time [µs] of each case (the law alone, without actuator limits), its 99th
    percentile over single calls, the tick with the URDF's effort limits and with those and a
    1000 N m/s rate limit (the limits engage at these states), its bare references and ratios.
    """
    rows = []
    for case in tick_cases(arms):
        if progress:
            progress(f"tick {case.label} {case.bound}")
        ctl = case.controller
        t = [0.0]

        def tick(ctl=ctl, case=case, t=t):
            t[0] += 1e-3
            ctl.compute(t[0], case.q, case.v, case.F)

        def tick_diag(ctl=ctl, case=case, t=t):
            t[0] += 1e-3
            ctl.compute(t[0], case.q, case.v, case.F, diagnostics=True, check=False)

        limits = ctl.torque_limit  # the URDF's effort limits: the ticks above run without them
        ctl.torque_limit = ctl.torque_rate_limit = None

        def tick_limited(ctl=ctl, case=case, t=t, limits=limits):
            ctl.torque_limit = limits
            t[0] += 1e-3
            ctl.compute(t[0], case.q, case.v, case.F)
            ctl.torque_limit = None

        def tick_franka(ctl=ctl, case=case, t=t, limits=limits):
            ctl.torque_limit, ctl.torque_rate_limit = limits, np.full(ctl.n, 1000.0)  # effort + 1000 N m/s
            t[0] += 1e-3
            ctl.compute(t[0], case.q, case.v, case.F)
            ctl.torque_limit = ctl.torque_rate_limit = None

        refs = tick_reference_calls(case)
        times = median_times(
            {"tick": tick, "diag": tick_diag, "limited": tick_limited, "franka": tick_franka, **refs}, repeat
        )
        tick_s, diag_s, terms_s, own_s = times["tick"], times["diag"], times["terms"], times["own"]
        singles = []
        for _ in range(max(50, 20 * repeat)):  # one call each: what a 1 kHz deadline sees
            t0 = time.perf_counter()
            tick()
            singles.append(time.perf_counter() - t0)
        p50, p99 = np.percentile(singles, [50, 99])
        rows.append(
            {
                "arm": case.label,
                "bound": case.bound,
                "n": ctl.n,
                "m": ctl.m,
                "tick_us": 1e6 * tick_s,
                "tick_p50_us": 1e6 * p50,
                "tick_p99_us": 1e6 * p99,
                "tick_effort_limits_us": 1e6 * times["limited"],
                "tick_franka_limits_us": 1e6 * times["franka"],
                "ratio_limits": times["franka"] / tick_s,
                "tick_diagnostics_us": 1e6 * diag_s,
                "bare_mcgj_us": 1e6 * times["mcgj"],
                "ratio_mcgj": tick_s / times["mcgj"],
                "bare_terms_us": 1e6 * terms_s,
                "bare_own_us": 1e6 * own_s,
                "ratio_terms": tick_s / terms_s,
                "ratio_own": tick_s / own_s,
            }
        )
    return rows


def bench_bounds(repeat: int = 31, arms=("two_link", "ur5", "panda"), progress=None) -> list[dict]:
    """One evaluation of the model terms with the joint-space bounds (composed: M̂, Ĉ, Ĝ with
    δM, δC, δG of eq 4) and of the lumped bound (τ̂ and its bound), against the bare Pinocchio
    calls each makes, against the 3n + 1 regressor calls of the plain composed evaluation, and
    one ``computeAllTerms`` for scale.
    """
    rows = []
    for case in tick_cases(arms, bounds=("lumped",)):
        if progress:
            progress(f"bounds {case.label}")
        spec = case.controller.loop_spec()
        assert spec is not None and spec.uncertainty is not None
        unc = spec.uncertainty
        robot = case.robot
        model, data = robot.model, robot.model.createData()
        q, v, n = case.q, case.v, robot.n
        a = np.full(n, 0.1)
        rm = unc.regressor_model()
        own = (
            _sequence(*[bare_terms(model, data, q, v)] * rm.model_count)
            if rm.method == "models"
            else bare_regressors(model, data, q, v, 3 * n + 1)
        )
        calls: dict[str, Callable[[], object]] = {
            "composed": functools.partial(rm.composed, q, v),
            "lumped": lambda: rm.bound(rm.lumped(q, v, a, v)[1]),  # noqa: B023 (timed at once)
            "composed_own": own,
            "regressors": bare_regressors(model, data, q, v, 3 * n + 1),
            "lumped_own": bare_regressors(model, data, q, v, 2),
            "all_terms": functools.partial(pin.computeAllTerms, model, data, q, v),
        }
        times = median_times(calls, repeat)
        composed_s, lumped_s = times["composed"], times["lumped"]
        regs_composed, regs_lumped, all_terms = times["composed_own"], times["lumped_own"], times["all_terms"]
        rows.append(
            {
                "arm": case.label,
                "n": n,
                "k": len(unc.names),
                "method": rm.method,
                "composed_us": 1e6 * composed_s,
                "composed_calls_us": 1e6 * regs_composed,
                "ratio_composed": composed_s / regs_composed,
                "regressors_3n1_us": 1e6 * times["regressors"],
                "ratio_composed_3n1": composed_s / times["regressors"],
                "lumped_us": 1e6 * lumped_s,
                "lumped_regressors_us": 1e6 * regs_lumped,
                "ratio_lumped": lumped_s / regs_lumped,
                "computeAllTerms_us": 1e6 * all_terms,
                "ratio_composed_allterms": composed_s / all_terms,
                "ratio_lumped_allterms": lumped_s / all_terms,
            }
        )
    return rows


_SIM_METRICS = ("e_peak", "e_rms", "force_error_settled", "tau_peak", "s_peak")


def _relative_change(a: dict, b: dict) -> float:
    """Largest relative change between two runs' metrics, each relative to the metric's scale
    (its largest component), over :data:`_SIM_METRICS`.
    """
    worst = 0.0
    for key in _SIM_METRICS:
        x, y = np.asarray(a[key], float), np.asarray(b[key], float)
        if x.size == 0:
            continue
        scale = max(np.abs(x).max(), np.abs(y).max(), 1e-12)
        worst = max(worst, float(np.abs(x - y).max() / scale))
    return worst


def bench_simulation(
    scenarios=("paper_elastic", ("paper_elastic", 2), "panda_wall"),
    duration: float = 1.0,
    convergence: bool = True,
    progress=None,
    repeat: int = 5,
) -> list[dict]:
    """Median wall time (over ``repeat`` runs) of ``duration`` simulated seconds of each
    scenario (a name, or (name, substeps) to override the scenario's integration steps per
    control period); the real-time factor; the
    bare Pinocchio calls of the same run (ticks x (tick's own calls + plant calls), each call
    repeated on one state: ``ratio``) and the same calls made in the run's order over its states
    (``ratio_sequence``); and the integration-step convergence: the metrics with the step
    halved (twice the substeps).
    """
    rows = []
    for entry in scenarios:
        name, substeps = (entry, None) if isinstance(entry, str) else entry
        if progress:
            progress(f"simulation {name}")
        walls = []
        for _ in range(repeat):  # a fresh build each time: the controller and wall keep state
            b = build(name)
            kwargs = {"substeps": int(b.sim["substeps"]) if substeps is None else substeps}
            options = b.run_options(duration=duration, progress=False, loop_check=False)
            how = replace(b.integration, substeps=kwargs["substeps"])
            b.controller.reset(0.0, b.q0, b.v0)  # its one-off loop-rate check, outside the timed loop
            t = time.perf_counter()
            run = simulate(b.plant, b.controller, options, environment=b.environment, integration=how)
            walls.append(time.perf_counter() - t)
        wall = statistics.median(walls)
        ticks = len(run)
        row = {
            "scenario": name,
            "simulated_s": duration,
            "wall_s": wall,
            "real_time_factor": duration / wall,
            "ticks": ticks,
            "substeps": kwargs["substeps"],
            "status": run.status,
        }
        # the bare Pinocchio work of the same run, at one state of it
        plant = b.plant
        model, data = plant.model, plant.model.createData()
        q, v = run.q[ticks // 2], run.v[ticks // 2]
        case = TickCase(
            name,
            str(b.controller.describe().parameters.get("bound", "lumped")),
            b.controller,
            q,
            v,
            np.zeros(plant.m),
        )
        tick_bare = median_time(tick_reference_calls(case)["own"], 15)
        stage = _plant_stage_calls(model, data, plant.frame_id, q, v)
        stage_bare = median_time(stage, 15)
        stages = 4 * kwargs["substeps"] + 2  # RK4 stages, plus the sensor reading and the record
        bare = ticks * (tick_bare + stages * stage_bare)
        row.update({"bare_pinocchio_s": bare, "ratio": wall / bare, "pinocchio_share": bare / wall})
        sequence = _bare_sequence_s(b, run, case, model, data, stages, repeat)
        row.update({"bare_sequence_s": sequence, "ratio_sequence": wall / sequence})
        if convergence:
            b2 = build(name)
            how2 = replace(b2.integration, substeps=2 * kwargs["substeps"])
            options2 = b2.run_options(duration=duration, progress=False, loop_check=False)
            fine = simulate(b2.plant, b2.controller, options2, environment=b2.environment, integration=how2)
            row["halved_step_change"] = _relative_change(run.metrics(), fine.metrics())
        rows.append(row)
    return rows


def _bare_sequence_s(b, run, case: TickCase, model, data, stages: int, repeat: int) -> float:
    """The same bare calls as ``bare_pinocchio_s`` but made in the run's order over the run's own
    states (a tick's calls, then its plant stages' calls, tick after tick), median of ``repeat``
    passes [s]: what the calls cost when they follow one another on changing states, as in the
    loop, rather than one call repeated on one state (about 10 % more on this machine).
    """
    calls = []
    for q, v in zip(run.q, run.v, strict=True):
        at = replace(case, q=np.array(q), v=np.array(v))
        calls.append((tick_reference_calls(at)["own"], _plant_stage_calls(model, data, b.plant.frame_id, at.q, at.v)))
    walls = []
    for _ in range(max(1, repeat)):
        t = time.perf_counter()
        for tick, stage in calls:
            tick()
            for _ in range(stages):
                stage()
        walls.append(time.perf_counter() - t)
    return statistics.median(walls)


def _plant_stage_calls(model, data, frame_id, q, v):
    """One plant dynamics evaluation against a wall: contact-point kinematics and ``aba``."""
    tau = np.zeros(model.nv)

    def call():
        pin.forwardKinematics(model, data, q, v)
        pin.computeJointJacobians(model, data, q)
        pin.updateFramePlacement(model, data, frame_id)
        pin.getFrameJacobian(model, data, frame_id, LWA)
        pin.aba(model, data, q, v, tau)

    return call


def bench_lumped_vs_composed(scenario: str = "paper_elastic", duration: float | None = None) -> dict:
    """How much smaller the lumped bound's robust term is than the composed one along a run of
    the scenario with the composed bound: at every tick, both δT are evaluated at the same
    state and reference (q̇_r, q̈_r); returns the median (and range) per task axis of
    δT_lumped / δT_composed and of (δT + ε) ratios (the robust term's size at equal s).
    """
    b = _scenario_controller(scenario, "composed")
    ctl = b.controller
    rm = ctl._model
    ratios, robust_ratios = [], []

    class Probe(Controller):
        """The scenario's controller, with both bounds evaluated at each of its ticks."""

        def start(self, t, q, v, F):
            ctl.reset(t, q, v, F)

        def tick(self, t, q, v, F, diagnostics) -> tuple[np.ndarray, Diagnostics | None]:
            tau, d = ctl.compute(t, q, v, F, diagnostics=True, check=False)
            J, _, _ = ctl.robot.frame_jacobians(q, v)
            Jp = task_inverse(J, ctl.min_singular_value).Jp
            lumped = rm.bound(Jp.T.dot(rm.lumped(q, v, d.qdd_r, d.qd_r)[1]))
            with np.errstate(divide="ignore", invalid="ignore"):
                ratios.append(lumped / d.delta_T)
            robust_ratios.append((lumped + ctl.eps) / (d.delta_T + ctl.eps))
            return tau, d

        def describe(self):
            return ctl.describe()

    probe = Probe(ctl.robot, ctl.impedance, ctl.period, ctl.min_singular_value)
    options = b.run_options(progress=False, **({} if duration is None else {"duration": duration}))
    simulate(b.plant, probe, options, environment=b.environment, integration=b.integration)
    r, rr = np.array(ratios), np.array(robust_ratios)
    axes = list(b.reference.task.axes)
    return {
        "scenario": scenario,
        "ticks": len(r),
        "axes": axes,
        "bound_ratio_median": np.nanmedian(r, axis=0).tolist(),
        "bound_ratio_min": np.nanmin(r, axis=0).tolist(),
        "bound_ratio_max": np.nanmax(r, axis=0).tolist(),
        "robust_term_ratio_median": np.median(rr, axis=0).tolist(),
    }


def bench_realtime(ticks: int = 10_000, arm: str = "panda", bound: str = "lumped") -> dict:
    """Single ticks as a 1 kHz loop sees them: the median, p99, p99.9 and the largest of
    ``ticks`` calls [µs] after 2000 warm-up ticks (the first loads the compiled code), with
    Python's garbage collector as a user's loop has it, after ``gc.freeze()`` once the
    controller is set up (what the README's loop advises), and, frozen, paced at 1 kHz by a
    busy wait (the caches then go cold between ticks, as in a real loop that does other work).
    """
    (case,) = tick_cases((arm,), (bound,))
    ctl, t = case.controller, [0.0]

    def singles(count: int = ticks, paced: bool = False) -> np.ndarray:
        out = np.empty(count)
        due = time.perf_counter()
        for k in range(count):
            t[0] += 1e-3
            if paced:
                due += 1e-3
                while time.perf_counter() < due:
                    pass
            t0 = time.perf_counter()
            ctl.compute(t[0], case.q, case.v, case.F)
            out[k] = time.perf_counter() - t0
        return 1e6 * out

    def summary(x: np.ndarray) -> dict[str, float]:
        p50, p99, p999 = np.percentile(x, [50, 99, 99.9])
        return {"p50_us": p50, "p99_us": p99, "p99.9_us": p999, "max_us": float(x.max()), "p99_over_p50": p99 / p50}

    singles(min(2000, ticks))
    gc.collect()
    default = summary(singles())
    gc.freeze()  # the objects made so far are never scanned again
    try:
        frozen = summary(singles())
        paced = summary(singles(max(ticks // 5, 1), paced=True))
    finally:
        gc.unfreeze()
    return {
        "arm": arm,
        "bound": bound,
        "ticks": ticks,
        "gc_default": default,
        "gc_frozen": frozen,
        "gc_frozen_paced_1khz": paced,
    }


def bench_analysis(quick: bool = False) -> dict:
    """What the analysis costs [s]: ``check`` on tiago_pro_hold (the certificate over its box)
    and a design from scratch on panda_wall (``design = "auto"``, the sizing run, the per-loop
    design and the certificate's scaling).
    """
    out: dict[str, float] = {}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        t0 = time.perf_counter()
        check_scenario("paper_elastic" if quick else "tiago_pro_hold", certificate=not quick, accuracy=False)
        out["check_s"] = time.perf_counter() - t0
        data = load_scenario("panda_wall").data
        gains = ("D", "eps", "boundary_layer", "null_damping", "null_boundary_layer")
        designed = {k: v for k, v in data["controller"].items() if k not in gains}
        designed.update(design="auto", design_gain_margin=0.0 if quick else 1.25)
        clear_design_cache()
        t0 = time.perf_counter()
        build({**data, "duration": 0.05 if quick else data["duration"], "controller": designed})
        out["design_s"] = time.perf_counter() - t0
    return out


def run_benchmarks(
    repeat: int | None = None, quick: bool = False, progress: Callable[[str], None] | None = None
) -> dict:
    """All benchmarks; returns a JSON-ready dict with the machine description.

    Args:
        repeat: Samples per median (default 31; ``quick`` means 1, a smoke test, not a measurement).
        quick: Run each benchmark once with the smallest counts (CI).
        progress: Called with a label before each measurement.
    """
    if repeat is not None:
        repeat = whole(repeat, "bench: repeat", 1, 100_000, "samples")
    repeat = 1 if quick else (31 if repeat is None else repeat)
    duration = 0.02 if quick else 1.0
    return {
        "machine": machine_description(),
        "repeat": repeat,
        "quick": quick,
        "tick": bench_ticks(repeat, progress=progress),
        "bounds": bench_bounds(repeat, progress=progress),
        "simulation": bench_simulation(duration=duration, progress=progress, repeat=1 if quick else 5),
        "lumped_vs_composed": bench_lumped_vs_composed(duration=0.05 if quick else None),
        "realtime": bench_realtime(100 if quick else 10_000),
        "analysis": bench_analysis(quick),
    }


def format_table(rows: list[dict], columns: list[tuple[str, str, str]]) -> str:
    """Rows as an aligned text table; columns are (key, header, format)."""
    head = [h for _, h, _ in columns]
    body = [[(fmt.format(r[k]) if not isinstance(r[k], str) else r[k]) for k, _, fmt in columns] for r in rows]
    widths = [max(len(h), *(len(b[i]) for b in body)) if body else len(h) for i, h in enumerate(head)]
    lines = ["  ".join(h.rjust(w) for h, w in zip(head, widths, strict=True)), "  ".join("-" * w for w in widths)]
    lines += ["  ".join(c.rjust(w) for c, w in zip(b, widths, strict=True)) for b in body]
    return "\n".join(lines)


TICK_COLUMNS = [
    ("arm", "arm", "{}"),
    ("bound", "bound", "{}"),
    ("n", "n", "{}"),
    ("tick_us", "tick [us]", "{:.1f}"),
    ("tick_p99_us", "p99 [us]", "{:.1f}"),
    ("tick_effort_limits_us", "+effort lim [us]", "{:.1f}"),
    ("tick_franka_limits_us", "+rate lim [us]", "{:.1f}"),
    ("ratio_limits", "limits ratio", "{:.3f}"),
    ("tick_diagnostics_us", "+diag [us]", "{:.1f}"),
    ("bare_mcgj_us", "M,C,G,J,Jd [us]", "{:.1f}"),
    ("ratio_mcgj", "ratio", "{:.2f}"),
    ("bare_terms_us", "+bound regs [us]", "{:.1f}"),
    ("ratio_terms", "ratio terms", "{:.2f}"),
    ("bare_own_us", "bare own [us]", "{:.1f}"),
    ("ratio_own", "ratio own", "{:.2f}"),
]


BOUNDS_COLUMNS = [
    ("arm", "arm", "{}"),
    ("n", "n", "{}"),
    ("k", "k", "{}"),
    ("method", "method", "{}"),
    ("composed_us", "composed [us]", "{:.1f}"),
    ("composed_calls_us", "its calls [us]", "{:.1f}"),
    ("ratio_composed", "ratio", "{:.2f}"),
    ("regressors_3n1_us", "3n+1 regressors [us]", "{:.1f}"),
    ("ratio_composed_3n1", "ratio", "{:.2f}"),
    ("lumped_us", "lumped [us]", "{:.1f}"),
    ("lumped_regressors_us", "its regressors [us]", "{:.1f}"),
    ("ratio_lumped", "ratio", "{:.2f}"),
    ("computeAllTerms_us", "computeAllTerms [us]", "{:.1f}"),
    ("ratio_composed_allterms", "composed/allTerms", "{:.1f}"),
    ("ratio_lumped_allterms", "lumped/allTerms", "{:.1f}"),
]


SIM_COLUMNS = [
    ("scenario", "scenario", "{}"),
    ("simulated_s", "simulated [s]", "{:.2f}"),
    ("wall_s", "wall [s]", "{:.3f}"),
    ("real_time_factor", "x real time", "{:.1f}"),
    ("substeps", "substeps", "{}"),
    ("bare_pinocchio_s", "bare pin [s]", "{:.3f}"),
    ("ratio", "ratio", "{:.2f}"),
    ("ratio_sequence", "ratio in sequence", "{:.2f}"),
    ("pinocchio_share", "pin share", "{:.0%}"),
    ("halved_step_change", "halved step change", "{:.2e}"),
]


__all__ = [
    "bench_bounds",
    "bench_lumped_vs_composed",
    "bench_simulation",
    "bench_ticks",
    "format_table",
    "machine_description",
    "median_time",
    "median_times",
    "run_benchmarks",
    "tick_cases",
]
