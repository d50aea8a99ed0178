"""The box narrows as the arm moves (docs/derivations.md D25): a Panda moves its tool 10 cm with a
1.3 kg payload its controller knows only as "0 to 2 kg"; the set-membership estimator, fed the
run's readings (bounded noise: ±1e-5 rad, ±1e-4 rad/s), narrows the payload's interval.

    python examples/05_narrowing.py
    NARROWING_FIGURE=narrowing.png python examples/05_narrowing.py     (the figure too: [viz] extra)

Units: [kg], [s]; the error bound ε [N m s] is per joint and 20-tick window.
"""

import os

import robust_impedance as ri
from robust_impedance.studies.narrowing import narrowing_of_run
from robust_impedance.studies.scenarios.loading import Scenario

base = ri.load_scenario("fr3_move")  # its 10 cm move in 2 s and designed gains, on the Panda
data = {key: value for key, value in base.data.items() if key != "extends"}
data |= {
    "name": "panda_narrowing",
    "duration": 2.0,
    "robot": {"source": "panda", "frame": "panda_hand_tcp", "task": "pose"},
    "initial": {"q": [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785]},
    "uncertainty": {"parameterization": "physical", "payloads": [{"frame": "panda_hand_tcp", "mass": [0.0, 2.0]}]},
    "plant": {"payload": [{"frame": "panda_hand_tcp", "mass": 1.3}]},
    "faults": {"noise": "bounded", "position_noise": 1e-5, "velocity_noise": 1e-4, "seed": 1},
}
built = ri.build(Scenario(data, base.origin))
run = ri.run_scenario(built, progress=False)
history = narrowing_of_run(run, built.uncertainty, epsilon=2e-3, window=20, every=0.05)
lo, hi = history.interval("payload@panda_hand_tcp.mass")
print("t [s]   payload mass interval [kg] (the plant's: 1.3)")
for t, a, b in zip(history.t[::5], lo[::5], hi[::5], strict=True):
    print(f"{t:5.2f}   [{a:.3f}, {b:.3f}]")
figure = os.environ.get("NARROWING_FIGURE")
if figure:
    from robust_impedance.viz.figures import narrowing_figure

    truth = built.uncertainty.coordinates_of(built.plant)
    print(f"figure: {narrowing_figure(history, figure, truth)}")
