"""A Panda holding a pose against an unknown 1.5 kg tool: VSMRC against the nominal model-based
impedance controller, both on the perturbed ("true") arm.

    python examples/02_panda_nominal_vs_perturbed.py

The controller's model is the centre of the box the user states (wrist mass ±20 %, a payload
of 0-2 kg at the hand); the plant carries 1.5 kg. Units: [m], [rad], [N], [N m], [s].
"""

import numpy as np

import robust_impedance as ri

panda = ri.load_robot("panda")  # fingers locked, frame panda_hand_tcp, 6-D pose task
q0 = np.array([0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785])
unc = ri.Uncertainty(
    panda, bodies={"panda_link7": {"mass": "±20%"}}, payloads=[ri.PayloadUncertainty("panda_hand_tcp", mass=(0.0, 2.0))]
)
nominal = unc.nominal_robot()
plant = ri.perturbed(panda, payload=[ri.Payload("panda_hand_tcp", mass=1.5)])

x0 = panda.terms(q0, np.zeros(7)).x
imp = ri.DesiredImpedance(
    Mm=np.diag([2.0] * 3 + [1.0] * 3),
    Bm=np.diag([60.0] * 3 + [30.0] * 3),
    Km=np.diag([450.0] * 3 + [225.0] * 3),
    Kf=np.eye(6),
    motion=ri.Constant(x0),
)
gains = ri.compensator_gains(imp, A=-10.0 * np.eye(6))
controllers = {
    "VSMRC (lumped bound)": ri.VSMRCController(
        nominal,
        imp,
        ri.VSMRCConfig(
            gains, D=np.diag([200.0] * 3 + [2.0] * 3), eps=0.2, boundary_layer=[0.02] * 3 + [0.2] * 3, bound="lumped"
        ),
        unc,
    ),
    "nominal impedance": ri.NominalImpedanceController(nominal, imp),
}
for label, ctl in controllers.items():
    run = ri.simulate(plant, ctl, ri.RunOptions(duration=1.0, q0=q0))
    m = run.metrics()
    print(
        f"{label:>22}: peak position error {1e3 * max(m['e_peak'][:3]):.3f} mm, "
        f"peak orientation error {1e3 * max(m['e_peak'][3:]):.3f} mrad"
    )
