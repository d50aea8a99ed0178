"""MuJoCo's simulation speed beside the library's own plant, in the same run: paper_elastic and
panda_wall at their own step, the analytic wall on both (the same physics), and MuJoCo's own
contact (its RK4 and constraint solver) beside them.

python benchmarks/engines.py [--quick]
"""

import argparse
import statistics
import time
import warnings

import robust_impedance as ri
from robust_impedance.loop.mujoco_plant import MujocoContact, MujocoPlant
from robust_impedance.studies.scenarios import build

if __name__ == "__main__":
    p = argparse.ArgumentParser(description=__doc__)
    p.add_argument("--quick", action="store_true", help="one short run each: proves the script runs")
    args = p.parse_args()
    duration, repeat = (0.02, 1) if args.quick else (1.0, 5)
    warnings.simplefilter("ignore")
    for name in ("paper_elastic", "panda_wall"):
        times: dict[str, list[float]] = {"pinocchio": [], "mujoco": [], "mujoco contact": []}
        for _ in range(repeat):  # interleaved
            for engine in times:
                b = build(name)
                step = b.controller.period / b.sim["substeps"]
                plant = ri.PinocchioPlant(b.plant, b.environment, max_step=step)
                if engine != "pinocchio":
                    contact = MujocoContact() if engine == "mujoco contact" else None
                    plant = MujocoPlant(b.plant, b.environment, max_step=step, contact=contact)
                t = time.perf_counter()
                ri.simulate(plant, b.controller, q0=b.q0, v0=b.v0, duration=duration, progress=False, loop_check=False)
                times[engine].append(time.perf_counter() - t)
        pin_t, mj_t, mc_t = (statistics.median(times[k]) for k in times)
        print(
            f"{name}: {duration:g} s simulated in {pin_t:.3f} s on the library's plant, {mj_t:.3f} s on MuJoCo "
            f"({duration / pin_t:.1f}x and {duration / mj_t:.1f}x real time; MuJoCo / library {mj_t / pin_t:.2f}); "
            f"on MuJoCo's contact {mc_t:.3f} s ({mc_t / pin_t:.2f})"
        )
