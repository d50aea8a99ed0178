"""How far the loop-rate check is from the truth, per arm (docs/derivations.md D19).

For each scenario, with gains designed for the 1 ms loop (``design = "auto"``): the largest
scale c of the designable gains (D and D_N × c, the boundary layers ÷ c) that the one-tick
certificate passes over the stated box (every vertex, the tool-less corner included: the plants
``check`` certifies), and the smallest c at which the run chatters on the stated plant or on
any vertex of the box (after the first 0.2 s, a torque variation past 100 N m/s over a joint's
worst 0.2 s window, or |s| out of its boundary layer), with the scenario's faults, both by
bisection. A check that is right and not far off has c_pass < c_chatter <= 1.3 c_pass. Also
the time of the check and of the design, and what one column of the certificate's finite
differences (``TickMap.jacobian``) costs against the bare tick it makes (``TickMap.tick``, the
controller's compute and the plant's step), measured in the same run.

    python benchmarks/certificate.py [--quick]
"""

import argparse
import time
import warnings

import numpy as np

import robust_impedance as ri
from robust_impedance.loop.certificate import CertificateCase, TickMap, box_plants, certify, operating_points
from robust_impedance.loop.record import windowed_variation
from robust_impedance.studies.scenarios.build import clear_design_cache

GAINS = ("D", "eps", "boundary_layer", "null_damping", "null_boundary_layer")


def designed(name: str, **controller) -> dict:
    data = ri.load_scenario(name).data
    ctl = {k: v for k, v in data["controller"].items() if k not in GAINS}
    return {**data, "controller": {**ctl, "design": "auto", **controller}}


def ur5_hold() -> dict:
    data = ri.load_scenario("tiago_pro_hold").data
    unc = {
        "parameterization": "physical",
        "bodies": {"wrist_3_link": {"mass": "±20%"}, "wrist_2_link": {"mass": "±20%"}},
        "payloads": [{"frame": "tool0", "mass": [0.0, 1.5]}],
    }
    plant = {"scale": {"wrist_3_link": {"mass": 1.2}}, "payload": [{"frame": "tool0", "mass": 1.5}]}
    return {
        **data,
        "name": "ur5_hold",
        "robot": {"source": "ur5", "task": "pose"},
        "initial": {"q": [0.0, -1.2, 1.4, -1.8, -1.57, 0.3]},
        "uncertainty": unc,
        "plant": plant,
    }


def ur10_hold() -> dict:
    """The UR10 pose hold of the certificate-box issue: a 0-1.5 kg tool, ±20 % wrist masses."""
    data = ur5_hold()
    unc = {
        "parameterization": "physical",
        "bodies": {name: {"mass": "±20%"} for name in ("wrist_1_link", "wrist_2_link", "wrist_3_link")},
        "payloads": [{"frame": "tool0", "mass": [0.0, 1.5]}],
    }
    robot = {"source": "ur10", "frame": "tool0", "task": "pose"}
    return {**data, "name": "ur10_hold", "robot": robot, "uncertainty": unc, "duration": 2.0, "settle_time": 1.0}


def chatter(robot, ctl, b) -> float:
    """How far the run on ``robot`` is from chatter: the largest windowed torque variation
    after the first 0.2 s over the joints [N m/s] (inf: it diverged, or |s| left its layer).
    """
    try:
        run = ri.simulate(
            robot, ctl.fork(), b.environment, duration=b.options.duration, q0=b.q0, v0=b.v0,
            substeps=int(b.sim["substeps"]), loop_check=False, faults=b.options.faults,
            envelope=ri.Envelope(torque_factor=1e9, joint_limits=False, task_error=1e3, rotation_error=1e3),
        )  # fmt: skip
    except ri.SimulationDiverged:
        return float("inf")
    if run.status != "completed":
        return float("inf")
    late = run.t >= 0.2
    layer = np.asarray(ctl.boundary_layer, dtype=float)
    if np.any(np.abs(run.s[late]) > layer * (1 + 1e-9) + 1e-12):
        return float("inf")
    return float(windowed_variation(run.t, run.tau, after=0.2).max())


def bisect(ok, lo: float, hi: float, steps: int) -> tuple[float, float]:
    for _ in range(steps):
        mid = float(np.sqrt(lo * hi))
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo, hi


def column_cost(name: str, repeat: int) -> tuple[int, float, float]:
    """(N, µs per column of ``TickMap.jacobian``, µs per bare ``TickMap.tick``) at a point
    along the scenario's start, medians over ``repeat``."""
    b = ri.build(name)
    plant = ri.PinocchioPlant(b.nominal, b.environment, max_step=b.controller.period / int(b.sim["substeps"]))
    loop = TickMap(plant, b.controller.fork(), (0, 0))
    point = operating_points(loop, b.q0, b.v0, 0.1, 1)[0][1]
    N = loop.vector(point).size
    per_column, per_tick = [], []
    for _ in range(repeat):
        t = time.perf_counter()
        loop.jacobian(point)
        per_column.append((time.perf_counter() - t) / (N + 1))
        loop.restore(point)
        t = time.perf_counter()
        for k in range(N + 1):
            loop.tick(point.t + k * b.controller.period)
        per_tick.append((time.perf_counter() - t) / (N + 1))
    return N, 1e6 * float(np.median(per_column)), 1e6 * float(np.median(per_tick))


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one tiny case (CI)")
    parser.add_argument("--scenario", action="append", default=[], help="a scenario file to add (repeatable)")
    parser.add_argument("--only", action="store_true", help="only the --scenario files")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    cases = [
        ("paper_elastic", designed("paper_elastic", certify={"link2.mass": [0.5, 10.0], "link2.Izz": [0.05, 2.0]}))
    ]
    if not args.quick:
        cases += [
            ("panda_wall", designed("panda_wall")),
            ("ur10_hold", ur10_hold()),
            ("tiago_pro_hold", designed("tiago_pro_hold")),
            ("ur5_hold", ur5_hold()),
        ]
    cases = [] if args.only else cases
    cases += [(path, ri.load_scenario(path).data) for path in args.scenario]
    steps = 1 if args.quick else 6
    if not args.only:
        print(f"{'scenario':<16}{'N':>4}{'column [us]':>13}{'bare tick [us]':>16}{'ratio':>7}")
    for name in (
        () if args.only else ("paper_elastic",) if args.quick else ("paper_elastic", "panda_wall", "paper_rigid")
    ):
        N, column, tick = column_cost(name, 1 if args.quick else 15)
        print(f"{name:<16}{N:>4}{column:>13.0f}{tick:>16.0f}{column / tick:>7.2f}", flush=True)
    print(f"{'scenario':<16}{'design [s]':>11}{'check [s]':>10}{'c_pass':>8}{'c_chatter':>10}{'ratio':>7}")
    for name, scn in cases:
        clear_design_cache()
        t = time.perf_counter()
        b = ri.build(scn)
        t_design = time.perf_counter() - t
        t = time.perf_counter()
        report = ri.check_scenario(b)
        t_check = time.perf_counter() - t
        ctl = b.controller
        plants, _ = box_plants(b.uncertainty, ctl.loop_spec().certify_box)
        arms = [("stated", b.plant, False), *plants]
        subs = int(b.sim["substeps"])
        delays = (max(report.delay - 1, 0), report.state_delay)

        def passes(c, ctl=ctl, b=b, plants=plants, subs=subs, delays=delays):
            case = CertificateCase(
                b.nominal, b.q0, plants, b.environment, b.v0, b.options.duration, delays, subs,
                settle_time=b.scenario.get("", "settle_time"),
            )  # fmt: skip
            cert = certify(ctl.scaled(c), case)
            return cert.ok

        def smooth(c, ctl=ctl, b=b, arms=arms):
            scaled = ctl.scaled(c)
            return all(chatter(robot, scaled, b) <= 100.0 for _, robot, _ in arms)

        hi = 2.0
        while passes(hi) and hi < 64:
            hi *= 2.0
        c_pass, _ = bisect(passes, hi / 2.0 if passes(hi / 2.0) else 0.05, hi, steps)
        honest = smooth(c_pass)  # where the check passes, the hold must be smooth
        hi = 1.3 * c_pass
        while smooth(hi) and hi < 128:
            hi *= 2.0
        _, c_chatter = bisect(smooth, c_pass, hi, steps)
        print(
            f"{name:<16}{t_design:>11.1f}{t_check:>10.1f}{c_pass:>8.3f}{c_chatter:>10.3f}{c_chatter / c_pass:>7.2f}"
            f"  (smooth at c_pass: {honest}; check {'ok' if report.ok else 'FAILS'} at c = 1)",
            flush=True,
        )


if __name__ == "__main__":
    main()
