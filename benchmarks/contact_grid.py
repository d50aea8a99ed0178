"""Contact tasks over arms, tables, slopes, approach speeds and plants (docs/derivations.md
D20, D24).

For each arm (the Panda, a UR5 and the TIAGo arm, each with a tool inside a payload box and
±20 % on three wrist masses; designed gains, 1 ms), each table (elastic 1e4, 1e5, 1e6 N/m or
rigid one-sided, the tool 2 cm from it along its normal), each slope (flat; tilted 25° about
x, sliding along the level direction x; the same sliding up the slope), each approach speed
and each plant (the stated one, the box's light and heavy corners): the task's outcome, the
impact against its printed prediction, the bounces, and the largest |F - F_d| from 0.5 s
after the first contact to the release. A task that works on any surface ends "done" on
every row, never loses contact, lands within its prediction and holds the force to 1 N.

    python benchmarks/contact_grid.py [--quick] [--arms panda,ur5,tiago] [--jobs 2]
"""

import argparse
import math
import warnings
from concurrent.futures import ProcessPoolExecutor

import numpy as np
import pinocchio as pin

import robust_impedance as ri
from robust_impedance.arm.robot import example_robot_data_dir

TIAGO = str(example_robot_data_dir() / "tiago_description" / "robots" / "tiago.urdf")


def tiago_locked() -> dict:
    """The TIAGo's joints that are not the arm's, locked (the torso at 0.15 m)."""
    names = list(pin.buildModelFromUrdf(TIAGO).names)[1:]
    return {n: (0.15 if n == "torso_lift_joint" else 0.0) for n in names if not n.startswith("arm_")}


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
    "tiago": (
        TIAGO,
        "arm_tool_link",
        [0.2, -0.3, -1.2, 1.8, 1.57, 0.6, 0.0],
        ("arm_5_link", "arm_6_link", "arm_7_link"),
        {"arm_6_link": 1.2, "arm_7_link": 1.15},
    ),
    "ur10": (  # not in the issue's grid: an arm it does not name (../cases' ur10_hold pose)
        "ur10",
        "tool0",
        [0.0, -1.2, 1.4, -1.8, -1.57, 0.3],
        ("wrist_1_link", "wrist_2_link", "wrist_3_link"),
        {"wrist_3_link": 1.2},
    ),
}
#: The arms the grid runs unless told (``--arms``).
GRID_ARMS = ("panda", "ur5", "tiago")
#: The tool mass box's upper end and the stated tool [kg] per arm.
TOOLS = {"panda": (2.0, 1.5), "ur5": (2.0, 1.5), "tiago": (1.5, 1.0), "ur10": (1.5, 1.5)}
#: The table's slope [deg] about x, and the slide per slope (5 cm; task axes, the surface's frame).
TILT = 25.0
SLIDES = {"flat": (0.0, 0.05), "level": (0.05, 0.0), "up": (0.0, 0.05)}


def scenario(arm: str, table, speed: float, plant: str, slope: str = "flat") -> dict:
    """panda_touch's task on ``arm`` over ``table`` (a stiffness [N/m] or "rigid"), flat or
    tilted (``slope``: "flat", "level" or "up", :data:`SLIDES`).
    """
    source, frame, q0, bodies, scales = ARMS[arm]
    top, tool = TOOLS[arm]
    base = ri.load_scenario("panda_touch").data
    locked = tiago_locked() if arm == "tiago" else None
    robot = ri.load_robot(source, frame=frame, locked_joints=locked)
    p = robot.forward(np.array(q0)).translation
    a = 0.0 if slope == "flat" else math.radians(TILT)
    n = np.array([0.0, math.sin(a), -math.cos(a)])  # the push: down, the table tilted about x
    env = {"point": (p + 0.02 * n).tolist(), "normal": n.tolist(), "friction": 0.1}
    sx, sy = SLIDES[slope]
    imp = dict(base["impedance"])
    task = {**base["task"], "approach_speed": speed, "slide": [sx, sy, 0.0, 0.0, 0.0, 0.0]}
    if table == "rigid":
        env.update(type="rigid", bilateral=False)
        imp.update(form="constrained", Bm=[60.0, 60.0, 80.0, 30.0, 30.0, 30.0])
        task["contact_threshold"] = 0.5
    else:
        env.update(type="elastic", stiffness=float(table))
    unc = {
        "parameterization": "physical",
        "bodies": {b: {"mass": "±20%"} for b in bodies},
        "payloads": [{"frame": frame, "mass": [0.0, top]}],
    }
    if plant == "stated":
        plant_spec = {"scale": {b: {"mass": s} for b, s in scales.items()}, "payload": [{"frame": frame, "mass": tool}]}
    else:
        names = [f"{b}.mass" for b in bodies] + [f"payload@{frame}.mass"]
        plant_spec = {"at": "vertex", "corner": {n: plant for n in names}}
    robot_spec = {"source": source, "frame": frame, "task": "pose"}
    if locked:
        robot_spec["locked_joints"] = locked
    return {
        **base,
        "name": f"{arm}_{table}_{speed}_{plant}_{slope}",
        "robot": robot_spec,
        "initial": {"q": q0},
        "environment": env,
        "impedance": imp,
        "uncertainty": unc,
        "plant": plant_spec,
        "task": task,
        "duration": 6.0,
    }


def figures(run) -> tuple[str, float, float, int, float]:
    """(outcome, impact peak [N] and its prediction (on a rigid table the impulse [N s] and
    Λ_n v), bounces, |F - F_d| held [N])."""
    m = run.metrics()
    worst = m["force_error_held"]  # from 0.5 s after the first contact to the release
    if m["impact_predicted"] != m["impact_predicted"]:  # a rigid table: the impulse [N s] against Λ_n v
        return str(m["outcome"]), m["impact_impulse"], m["impact_impulse_predicted"], int(m["bounces"]), worst
    return str(m["outcome"]), m["impact_peak"], m["impact_predicted"], int(m["bounces"]), worst


def row(case: tuple) -> str:
    """One case's line of the table."""
    arm, table, speed, plant, slope = case
    label = f"{arm} {table} {slope} {1e3 * speed:g} mm/s {plant}"
    warnings.simplefilter("ignore")
    try:
        outcome, peak, predicted, bounces, err = figures(
            ri.run_scenario(scenario(arm, table, speed, plant, slope), progress=False)
        )
    except ri.RobustImpedanceError as exc:
        return f"{label:<40}  error: {exc}"[:200]
    return f"{label:<40}{outcome:>14}{peak:>12.3g}{predicted:>11.3g}{bounces:>9d}{err:>13.3g}"


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="two cases: flat and tilted (CI)")
    parser.add_argument("--arms", default=",".join(GRID_ARMS), help="comma-separated among " + ", ".join(ARMS))
    parser.add_argument("--slopes", default=",".join(SLIDES), help="comma-separated among " + ", ".join(SLIDES))
    parser.add_argument("--tables", default="1e4,1e5,1e6,rigid", help="comma-separated stiffnesses [N/m] or rigid")
    parser.add_argument("--jobs", type=int, default=2, help="processes")
    args = parser.parse_args(argv)
    warnings.simplefilter("ignore")
    arms = ("panda",) if args.quick else tuple(args.arms.split(","))
    tables: tuple = (1e5,) if args.quick else tuple(t if t == "rigid" else float(t) for t in args.tables.split(","))
    speeds = (0.01,) if args.quick else (0.01, 0.03)
    plants = ("stated",) if args.quick else ("stated", "lower", "upper")
    slopes = ("flat", "up") if args.quick else tuple(args.slopes.split(","))
    cases = [(a, t, v, p, s) for a in arms for t in tables for s in slopes for v in speeds for p in plants]
    print(f"{'case':<40}{'outcome':>14}{'impact [N]':>12}{'predicted':>11}{'bounces':>9}{'|F-F_d| [N]':>13}")
    print("(rigid tables: the impact's impulse [N s] and its prediction Λ_n v)")
    if args.jobs <= 1:
        for case in cases:
            print(row(case), flush=True)
        return
    with ProcessPoolExecutor(args.jobs) as pool:
        for line in pool.map(row, cases):
            print(line, flush=True)


if __name__ == "__main__":
    main()
