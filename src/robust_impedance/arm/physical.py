"""Physical consistency of one rigid body's inertial parameters (what a URDF link, a
perturbed body and every vertex of an uncertainty box must satisfy; docs/derivations.md D1).
"""

from __future__ import annotations

import numpy as np

from robust_impedance.errors import InertialParameterError


def check_physical(mass: float, com, inertia, name: str = "body", tol: float = 1e-9) -> None:
    """Physical consistency of one rigid body's parameters.

    Requires mass >= 0, a finite COM, and an inertia at the COM that is symmetric with
    principal moments >= 0 satisfying the triangle inequalities (I1 + I2 >= I3, ...).

    Raises:
        InertialParameterError: naming the body and the violated condition.
    """
    com = np.asarray(com, dtype=float)
    inertia = np.asarray(inertia, dtype=float)
    if not np.isfinite(mass) or mass < 0:
        raise InertialParameterError(f"{name}: mass must be finite and >= 0 kg, got {mass}")
    if com.shape != (3,) or not np.all(np.isfinite(com)):
        raise InertialParameterError(f"{name}: com must be 3 finite numbers [m], got {com}")
    if inertia.shape != (3, 3) or not np.all(np.isfinite(inertia)):
        raise InertialParameterError(f"{name}: inertia must be a finite 3x3 matrix, got {inertia}")
    scale = max(1.0, float(np.abs(inertia).max()))
    if np.abs(inertia - inertia.T).max() > tol * scale:
        raise InertialParameterError(f"{name}: inertia must be symmetric, got {inertia.tolist()}")
    p = np.linalg.eigvalsh(inertia)
    if p.min() < -tol * scale:
        raise InertialParameterError(f"{name}: inertia has a negative principal moment {p.min():.6g} kg m^2")
    s = p.sum()
    if np.any(s - 2 * p < -tol * scale):
        raise InertialParameterError(f"{name}: principal moments {p.tolist()} kg m^2 violate the triangle inequality")


__all__ = ["check_physical"]
