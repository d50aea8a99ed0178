"""The arm and what is unknown about it: the Pinocchio model and its task space
(:mod:`~robust_impedance.arm.robot`), its inertial parameters and perturbed copies
(:mod:`~robust_impedance.arm.inertia`), and the bounds on the modelling errors that an
uncertainty box implies (:mod:`~robust_impedance.arm.bounds`, eqs 4 and 8).

The lowest layer above the errors: it imports nothing else of the package.
"""
