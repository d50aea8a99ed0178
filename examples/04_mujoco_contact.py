"""The paper's elastic-wall run on three plants: the library's own, MuJoCo with the library's
analytic wall (the same physics, another engine), and MuJoCo's own soft contact tuned to the
wall's stiffness (docs/derivations.md D18).

    python examples/04_mujoco_contact.py        (needs the [mujoco] extra)

Units: [m], [N], [s]. The force error is taken after the scenario's settling time.
"""

import importlib.util

import numpy as np

import robust_impedance as ri
from robust_impedance.loop.mujoco_plant import MujocoContact, MujocoPlant
from robust_impedance.studies.scenarios import build

if importlib.util.find_spec("mujoco") is None:
    print("skipped: MuJoCo is not installed (pip install 'robust_impedance[mujoco]')")
    raise SystemExit(0)

plants = {
    "library plant": lambda b, step: ri.PinocchioPlant(b.plant, b.environment, max_step=step),
    "MuJoCo, analytic wall": lambda b, step: MujocoPlant(b.plant, b.environment, max_step=step),
    "MuJoCo's contact": lambda b, step: MujocoPlant(
        b.plant,
        b.environment,
        max_step=step,
        contact=MujocoContact(),  # k_e, mu from the wall
    ),
}
runs = {}
for name, make in plants.items():
    b = build("paper_elastic")  # a fresh controller per run
    plant = make(b, b.controller.period / b.sim["substeps"])
    runs[name] = run = ri.simulate(plant, b.controller, b.run_options(duration=3.0, progress=False))
    after = run.t >= 1.5
    err = np.abs(run.F[after, 0] - run.F_d[after, 0]).max()
    print(f"{name:22s} {run.info.plant.engine:14s} |F - F_d| after 1.5 s: {err:.3f} N")
    if isinstance(plant, MujocoPlant) and plant.contact is not None:
        added = plant.contact.added_mass(b.environment, plant.contact_mass)
        print(f"{'':22s} solref {np.round(plant.contact_solver['solref'], 4)}, added mass {added:.3f} kg")

ref = runs["library plant"]
for name in ("MuJoCo, analytic wall", "MuJoCo's contact"):
    dx = np.abs(runs[name].x - ref.x).max()
    print(f"{name}: path within {dx:.2e} m of the library plant's")
