"""The paper's closed forms for its two-link arm (eq 39 and the bounds of section 4),
written out independently of the library so tests can compare against them."""

import numpy as np

L1, L2, lc1, lc2 = 1.0, 0.5, 0.5, 0.25
m1, m2, I1, I2 = 10.0, 10.0, 2.0, 2.0
g = 9.81


def M(q, m2=m2, I2=I2):
    c2 = np.cos(q[1])
    a = m1 * lc1**2 + m2 * (L1**2 + lc2**2) + I1 + I2 + 2 * m2 * L1 * lc2 * c2
    b = m2 * L1 * lc2 * c2 + m2 * lc2**2 + I2
    d = m2 * lc2**2 + I2
    return np.array([[a, b], [b, d]])


def C(q, v, m2=m2):
    h = m2 * L1 * lc2 * np.sin(q[1])
    return np.array([[-h * v[1], -h * (v[0] + v[1])], [h * v[0], 0.0]])


def G(q, m2=m2):
    c1, c12 = np.cos(q[0]), np.cos(q[0] + q[1])
    return np.array([(m1 * lc1 + m2 * L1) * g * c1 + m2 * lc2 * g * c12, m2 * lc2 * g * c12])


def J(q):
    s1, c1 = np.sin(q[0]), np.cos(q[0])
    s12, c12 = np.sin(q[0] + q[1]), np.cos(q[0] + q[1])
    return np.array([[-L1 * s1 - L2 * s12, -L2 * s12], [L1 * c1 + L2 * c12, L2 * c12]])


def x(q):
    return np.array([L1 * np.cos(q[0]) + L2 * np.cos(q[0] + q[1]), L1 * np.sin(q[0]) + L2 * np.sin(q[0] + q[1])])


def dM(q, dm2, dI2):
    """Section 4's δM (printed)."""
    c2 = abs(np.cos(q[1]))
    a = dm2 * (L1**2 + lc2**2 + 2 * L1 * lc2 * c2) + dI2
    b = dm2 * (L1 * lc2 * c2 + lc2**2) + dI2
    d = dm2 * lc2**2 + dI2
    return np.array([[a, b], [b, d]])


def dC(q, v, dm2):
    """Section 4's δC, with the absolute value on entry (1,2) (DESIGN.md note 3)."""
    h = dm2 * L1 * lc2 * abs(np.sin(q[1]))
    return np.array([[h * abs(v[1]), h * abs(v[0] + v[1])], [h * abs(v[0]), 0.0]])


def dG(q, dm2):
    """Section 4's δG."""
    return np.array(
        [dm2 * g * abs(L1 * np.cos(q[0]) + lc2 * np.cos(q[0] + q[1])), dm2 * lc2 * g * abs(np.cos(q[0] + q[1]))]
    )
