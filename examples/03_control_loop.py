"""The controller in a fixed-rate torque loop: one ``compute`` call per tick, state passed in.

    python examples/03_control_loop.py

A real loop (Franka FCI, KUKA FRI) would read q, q̇ and the wrist force from the robot and
send τ back; here a stand-in "robot" is the paper's two-link arm integrated by Pinocchio's
``aba``. The loop reports how long the controller's own call takes per tick.
"""

import time

import numpy as np
import pinocchio as pin

import robust_impedance as ri

b = ri.build("paper_elastic")  # the paper's controller, model and references
ctl, plant = b.controller, b.plant
q, v = b.q0.copy(), np.zeros(2)
period = ctl.period  # [s]
ctl.reset(0.0, q, v)
data = plant.model.createData()
cost = []
for k in range(2000):
    t = k * period
    F = np.zeros(2)  # free space in this stand-in (no wall: the force axis runs past x = 1 m)
    start = time.perf_counter()
    tau = ctl.compute(t, q, v, F)  # [N m]
    cost.append(time.perf_counter() - start)
    a = pin.aba(plant.model, data, q, v, tau)  # the stand-in robot (semi-implicit Euler)
    v = v + period * a
    q = q + period * v
cost = np.array(cost[100:]) * 1e6
print(
    f"controller call: median {np.median(cost):.1f} us, 99th percentile {np.percentile(cost, 99):.1f} us "
    f"of a {1e6 * period:.0f} us period"
)
print(f"tip after {2000 * period:.1f} s: {plant.forward(q).translation[:2].round(4)} m")
