"""The gains follow the narrowed box (docs/derivations.md D26): ``paper_elastic_narrowing`` (the
paper's box, m2 in [0, 10] kg and I2 in [0, 2] kg m², designed gains, bounded reading noise) on the
paper's four plants. The run narrows the box from its own ticks, designs and certifies gains for
each narrowed box, and switches to them; the prior design alone (``narrow = false``) for comparison.

    python examples/06_narrowing_online.py
    NARROWING_FIGURE=narrowing_paper.png python examples/06_narrowing_online.py   (the figure: [viz] extra)

Units: [kg], [kg m^2], [N], [s].
"""

import os
import warnings

import robust_impedance as ri
from robust_impedance.errors import RobustImpedanceWarning

data = ri.load_scenario("paper_elastic_narrowing").data
print("plant (m2, I2)   settled |F - F_d| [N]: narrowed / prior alone   switches [s]   last box")
shown = None
for m2, I2 in [(0.5, 0.05), (1.0, 0.1), (2.0, 0.0), (10.0, 2.0)]:
    plant = {"physical": {"link2.mass": m2, "link2.Izz": I2}}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RobustImpedanceWarning)  # the builds' own notes stay out of the table
        run = ri.run_scenario({**data, "plant": plant}, progress=False)
        prior = ri.run_scenario(
            {**data, "plant": plant, "uncertainty": {**data["uncertainty"], "narrow": False}}, progress=False
        )
    history = ri.history_of_run(run)
    box = ", ".join(f"[{a:.3g}, {b:.3g}]" for a, b in zip(history.lo[-1], history.hi[-1], strict=True))
    narrowed, alone = run.metrics()["force_error_settled"][0], prior.metrics()["force_error_settled"][0]
    switches = ", ".join(f"{t:.2f}" for t in history.switches)
    print(f"({m2:4.1f}, {I2:4.2f})      {narrowed:8.3f} / {alone:6.2f}" + " " * 19 + f"{switches:12s}   {box}")
    shown = shown or history
figure = os.environ.get("NARROWING_FIGURE")
if figure and shown is not None:
    from robust_impedance.viz.figures import narrowing_figure

    print(f"figure: {narrowing_figure(shown, figure)}")
