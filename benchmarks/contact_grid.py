"""Contact tasks over arms, tables, approach speeds and plants (docs/derivations.md D20).

For each arm (the Panda and a UR5, each with a 0-2 kg tool and ±20 % on three wrist masses;
designed gains, 1 ms), each table (elastic 1e4, 1e5, 1e6 N/m or rigid one-sided, the tool
2 cm above it), each approach speed and each plant (the stated one, the box's light and heavy
corners): the task's outcome, the impact against its printed prediction, the bounces, and
the largest |F - F_d| from 0.5 s after the first contact to the release. A task that works on
any surface ends "done" on every row, never loses contact, lands within its prediction and
holds the force to 1 N.

    python benchmarks/contact_grid.py [--quick]
"""

import argparse
import math
import warnings

import numpy as np

import robust_impedance as ri

#: (source, frame, q0 [rad], wrist bodies, stated plant's scales) per arm.
ARMS = {
    "panda": (
        "panda",
        "panda_hand_tcp",
        [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785],
        ("panda_link5", "panda_link6", "panda_link7"),
        {"panda_link6": 1.2, "panda_link7": 1.15},
    ),
    "ur5": (
        "ur5",
        "tool0",
        [0.0, -1.2, 1.5, -1.87, -1.57, 0.0],
        ("wrist_1_link", "wrist_2_link", "wrist_3_link"),
        {"wrist_2_link": 1.2, "wrist_3_link": 1.15},
    ),
}
RELEASE = 3  # the contact task's release phase (controllers/contact_task.PHASES)


def scenario(arm: str, table, speed: float, plant: str) -> dict:
    """panda_touch's task on ``arm`` over ``table`` (a stiffness [N/m] or "rigid")."""
    source, frame, q0, bodies, scales = ARMS[arm]
    base = ri.load_scenario("panda_touch").data
    robot = ri.load_robot(source, frame=frame)
    p = robot.forward(np.array(q0)).translation
    env = {"point": [float(p[0]), float(p[1]), float(p[2]) - 0.02], "normal": [0.0, 0.0, -1.0], "friction": 0.1}
    imp, task = dict(base["impedance"]), {**base["task"], "approach_speed": speed}
    if table == "rigid":
        env.update(type="rigid", bilateral=False)
        imp.update(form="constrained", Bm=[60.0, 60.0, 80.0, 30.0, 30.0, 30.0])
        task["contact_threshold"] = 0.5
    else:
        env.update(type="elastic", stiffness=float(table))
    unc = {
        "parameterization": "physical",
        "bodies": {b: {"mass": "±20%"} for b in bodies},
        "payloads": [{"frame": frame, "mass": [0.0, 2.0]}],
    }
    if plant == "stated":
        plant_spec = {"scale": {b: {"mass": s} for b, s in scales.items()}, "payload": [{"frame": frame, "mass": 1.5}]}
    else:
        names = [f"{b}.mass" for b in bodies] + [f"payload@{frame}.mass"]
        plant_spec = {"at": "vertex", "corner": {n: plant for n in names}}
    return {
        **base,
        "name": f"{arm}_{table}_{speed}_{plant}",
        "robot": {"source": source, "frame": frame, "task": "pose"},
        "initial": {"q": q0},
        "environment": env,
        "impedance": imp,
        "uncertainty": unc,
        "plant": plant_spec,
        "task": task,
        "duration": 6.0,
    }


def figures(run) -> tuple[str, float, float, int, float]:
    """(outcome, impact peak [N], predicted [N], bounces, |F - F_d| held [N])."""
    m = run.metrics()
    task = run.info.controller.parameters["task"]
    axis, sign = task["axis"], np.sign(task["force"])
    phase = run.series["phase"]
    released = np.flatnonzero(phase >= RELEASE)
    end = int(released[0]) if released.size else len(run)
    held = (run.t >= m["first_contact"] + 0.5) & (np.arange(len(run)) < end)
    err = sign * (run.F[:, axis] - run.F_d[:, axis])
    worst = float(np.abs(err[held]).max()) if held.any() else math.nan
    return str(m["outcome"]), m["impact_peak"], m["impact_predicted"], int(m["bounces"]), worst


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="one case (CI)")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    arms = ("panda",) if args.quick else tuple(ARMS)
    tables = (1e5,) if args.quick else (1e4, 1e5, 1e6, "rigid")
    speeds = (0.01,) if args.quick else (0.01, 0.03)
    plants = ("stated",) if args.quick else ("stated", "lower", "upper")
    print(f"{'case':<34}{'outcome':>14}{'impact [N]':>12}{'predicted':>11}{'bounces':>9}{'|F-F_d| [N]':>13}")
    for arm in arms:
        for table in tables:
            for speed in speeds:
                for plant in plants:
                    label = f"{arm} {table} {1e3 * speed:g} mm/s {plant}"
                    try:
                        outcome, peak, predicted, bounces, err = figures(
                            ri.run_scenario(scenario(arm, table, speed, plant), progress=False)
                        )
                    except ri.RobustImpedanceError as exc:
                        print(f"{label:<34}  error: {exc}"[:160], flush=True)
                        continue
                    print(
                        f"{label:<34}{outcome:>14}{peak:>12.3g}{predicted:>11.3g}{bounces:>9d}{err:>13.3g}", flush=True
                    )


if __name__ == "__main__":
    main()
