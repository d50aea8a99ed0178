"""The loop: the Plant contract and the plants (the library's Pinocchio plant, MuJoCo's), the
environments they touch, the faults between plant and controller, the run record and files,
and :func:`~robust_impedance.loop.simulation.simulate`.
"""
