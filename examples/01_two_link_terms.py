"""Print the paper's two-link arm's dynamic terms at one state (eq 39 of the paper)."""

import numpy as np

import robust_impedance as ri

arm = ri.paper_arm()
q = np.array([0.3, 0.5])  # [rad]
v = np.array([0.1, -0.2])  # [rad/s]
t = arm.terms(q, v)
np.set_printoptions(precision=4, suppress=True)
print(arm)
print("M(q) [kg m^2] =\n", t.M)
print("C(q, v) [kg m^2/s] =\n", t.C)
print("G(q) [N m] =", t.G)
print("J(q) [m/rad] =\n", t.J)
print("Jdot [m/(rad s)] =\n", t.Jdot)
print("x [m] =", t.x, " xdot [m/s] =", t.xdot)
print("surface S at x = d =", ri.surface_position(arm), "m")
