"""The narrowed box's soundness online (docs/derivations.md D26), on random plants of a stated box:
``paper_elastic_narrowing`` on plants of the paper's box (m2 in [0, 10] kg, I2 in [0, 2] kg m²),
and a Panda moving 10 cm with a payload of the box (mass 0-2 kg, its centre of mass ±5 cm); each
run's truth against every box it reported, its empty sets, switches and settled force error. Then
the same paper plants with the readings' noise at 3 × the bound the estimator assumes: how often
the run falls back, how often a reported box left the truth out, and how the gains certified for
the boxes it believed did on the true plant.

    python benchmarks/narrowing_soundness.py [--count N] [--quick]
"""

import argparse
import time
import warnings

import numpy as np

import robust_impedance as ri
from robust_impedance.arm.set_membership import ReadingErrors
from robust_impedance.loop.series import windowed_variation
from robust_impedance.loop.simulation import run_loop


def inside(history, theta) -> bool:
    slack = 1e-9 * np.maximum(1.0, np.abs(history.hi[0] - history.lo[0]))
    return bool(np.all(history.lo <= theta + slack) and np.all(theta <= history.hi + slack))


def paper_run(plant, seed, noise=1.0):
    data = ri.load_scenario("paper_elastic_narrowing").data
    faults = dict(data["faults"], seed=seed)
    for key in ("position_noise", "velocity_noise", "force_noise"):
        faults[key] = noise * faults[key]
    told = {"position": 1e-5, "velocity": 1e-4, "force": 0.05}  # the stated bounds, whatever the noise is
    scn = {**data, "faults": faults, "plant": {"physical": {"link2.mass": plant[0], "link2.Izz": plant[1]}},
           "uncertainty": {**data["uncertainty"], "narrow_errors": told}}  # fmt: skip
    built = ri.build(scn)
    return built, ri.run_scenario(built, progress=False)


def panda_run(mass, com, seed):
    """The 10 cm move, its gains designed for the payload's mass alone (a box of free centres of
    mass has non-physical corners no gain set holds), the estimator on the mass and the centre of
    mass (designs = 0: the box narrows, the gains stay)."""
    data = ri.load_scenario("panda_narrowing").data
    data = {**data, "uncertainty": {**data["uncertainty"], "narrow": False},
            "plant": {"payload": [{"frame": "panda_hand_tcp", "mass": mass, "com": com}]},
            "faults": {**data["faults"], "seed": seed}}  # fmt: skip
    built = ri.build(data)
    payload = ri.PayloadUncertainty("panda_hand_tcp", mass=(0.0, 2.0), com=[(-0.05, 0.05)] * 3)
    box = ri.Uncertainty(built.reference, payloads=[payload], parameterization="physical")
    ctl = ri.NarrowingController(
        built.controller, box, _no_design, ri.NarrowingConfig(errors=ReadingErrors(1e-5, 1e-4), designs=0, age=3)
    )
    run = run_loop(built.run_plant, ctl, built.q0, built.v0, built.run_options(progress=False))
    return box, built.plant, built.impedance, run


def _no_design(_box):
    raise AssertionError("designs = 0")


def paper_row(built, run):
    return row(built.uncertainty, built.plant, built.impedance, run)


def summary(label, rows):
    n = len(rows)
    print(f"{label}: {n} plants")
    print(f"  the truth inside every reported box: {sum(r['inside'] for r in rows)} of {n}")
    print(f"  runs with an empty set (fell back):  {sum(r['empty'] > 0 for r in rows)} of {n}")
    print(f"  runs that switched gains:             {sum(r['switches'] > 0 for r in rows)} of {n}")
    print(f"  completed:                            {sum(r['status'] == 'completed' for r in rows)} of {n}")
    force = [r["force"] for r in rows if r["force"] == r["force"]]
    if force:
        print(f"  settled force error [N]: median {np.median(force):.3g}, max {max(force):.3g}, "
              f"<= 1 N on {sum(f <= 1.0 for f in force)} of {len(force)}")  # fmt: skip
    tv = [r["tv"] for r in rows if r["tv"] == r["tv"]]
    if tv:
        print(f"  torque variation at the switches [N m/s]: max {max(tv):.0f}, <= 100 on {sum(v <= 100 for v in tv)}")


def row(unc, plant, impedance, run):
    history = ri.history_of_run(run)
    theta = unc.coordinates_of(plant)
    m = run.metrics()
    force = m["force_error_settled"][0] if m.get("force_error_settled") and impedance.force_axes else np.nan
    t, tau, tv = run.t, run.tau, np.nan
    for at in history.switches:
        near = (t >= at - 0.1) & (t <= at + 0.4)
        tv = max(tv if tv == tv else 0.0, float(windowed_variation(t[near], tau[near]).max()))
    return {"inside": inside(history, theta), "empty": len(history.empty), "switches": len(history.switches),
            "status": run.status, "force": force, "tv": tv}  # fmt: skip


def reported_gains_on_truth(plant, seed, noise=3.0):
    """The noise at ``noise`` × the bound: the narrowest box the run reported before its first
    empty set, its gains designed and certified (the scenario's design on that box, no
    narrowing), run on the true plant with the same readings. (ok, settled force error [N],
    peak motion error [m], whether that box held the truth), or None when no box narrowed."""
    built, run = paper_run(plant, seed, noise)
    history = ri.history_of_run(run)
    before = history.t < (history.empty[0] if history.empty else np.inf)
    if before.sum() < 2:
        return None
    lo, hi = history.lo[before][-1], history.hi[before][-1]
    theta = built.uncertainty.coordinates_of(built.plant)
    held = bool(np.all(lo <= theta) and np.all(theta <= hi))
    data = ri.load_scenario("paper_elastic_narrowing").data
    faults = dict(data["faults"], seed=seed)
    for key in ("position_noise", "velocity_noise", "force_noise"):
        faults[key] = noise * faults[key]
    unc = {
        "parameterization": "physical",
        "bodies": {"link2": {"mass": [lo[0], hi[0]], "inertia": {"zz": [lo[1], hi[1]]}}},
    }
    scn = {**data, "uncertainty": unc, "faults": faults,
           "plant": {"physical": {"link2.mass": plant[0], "link2.Izz": plant[1]}}}  # fmt: skip
    try:
        again = ri.run_scenario(scn, progress=False)
    except ri.RobustImpedanceError as exc:
        return ("no design: " + str(exc)[:80], np.nan, np.nan, held)
    m = again.metrics()
    return (again.status, m["force_error_settled"][0], float(np.abs(again.e[:, 1]).max()), held)


if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--count", type=int, default=100)
    p.add_argument("--quick", action="store_true", help="two plants each: proves the script runs")
    args = p.parse_args()
    count = 2 if args.quick else args.count
    warnings.simplefilter("ignore")
    rng = np.random.default_rng(2026)
    start = time.time()
    rows = [paper_row(*paper_run(tuple(rng.uniform([0.0, 0.0], [10.0, 2.0])), 100 + i)) for i in range(count)]
    summary("paper_elastic_narrowing, plants uniform in m2 [0, 10] kg x I2 [0, 2] kg m^2", rows)
    rows = [
        row(*panda_run(float(rng.uniform(0.0, 2.0)), rng.uniform(-0.05, 0.05, 3).tolist(), 200 + i))
        for i in range(count)
    ]
    summary("Panda, 10 cm move, payload mass 0-2 kg and its centre of mass +-5 cm", rows)
    rows = [
        paper_row(*paper_run(tuple(rng.uniform([0.0, 0.0], [10.0, 2.0])), 300 + i, noise=3.0)) for i in range(count)
    ]
    summary("paper_elastic_narrowing with the readings' noise at 3 x the bound", rows)
    print("  the gains of the narrowest box each run reported before falling back, run on the true plant:")
    for i in range(min(count, 20)):
        out = reported_gains_on_truth(tuple(rng.uniform([0.0, 0.0], [10.0, 2.0])), 400 + i)
        if out is not None:
            status, force, motion, held = out
            print(f"    {status}: |F - F_d| settled {force:.3g} N, peak |e_y| {1e3 * motion:.3g} mm "
                  f"(the box {'held' if held else 'left out'} the truth)")  # fmt: skip
    print(f"({time.time() - start:.0f} s)")
