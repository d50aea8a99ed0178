"""The apparent inertia along each task axis over an uncertainty box (docs/derivations.md D15):
what the loop-rate conditions (:mod:`~robust_impedance.analysis.conditions`) and the design
(:mod:`~robust_impedance.analysis.design`) take the lightest and heaviest plant from.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from robust_impedance.arm.bounds import Uncertainty
from robust_impedance.arm.robot import Robot
from robust_impedance.controllers.base import task_inverse
from robust_impedance.errors import ConfigurationError

#: Largest number of box vertices enumerated exactly (beyond: a sound Weyl bound).
VERTEX_LIMIT = 256


# ---------------------------------------------------------------------- the inertia range
@dataclass(frozen=True)
class InertiaSample:
    """The arm at one configuration and one plant of the box.

    Attributes:
        q: Configuration (n,) [rad].
        theta: Box coordinates of the plant (k,), or None for the Weyl enclosure.
        Lambda_inv: The plant's J M⁻¹ Jᵀ (m, m) (an upper bound for the enclosure).
        Lambda_hat: The controller model's task inertia Λ̂ (m, m).
        null_min: The plant's null-space inertia as a null-space torque meets it,
            1/λ_max(Zᵀ M⁻¹ Z) [kg m²] (Z a basis of J's null space; NaN when J is square).
        Lambda_hi: λ_max(J⁺ᵀ M J⁺) [kg], an upper bound on the plant's λ_max(Λ).
        light: Whether the sample bounds the lightest plants (a vertex, or Weyl's lower side).
    """

    q: np.ndarray
    theta: np.ndarray | None
    Lambda_inv: np.ndarray
    Lambda_hat: np.ndarray
    null_min: float
    Lambda_hi: float
    light: bool = True
    null_basis: np.ndarray | None = None  # Z (n, n - m), and Zᵀ M⁻¹ Z (n - m, n - m)
    null_inv: np.ndarray | None = None


@dataclass(frozen=True)
class InertiaRange:
    """Smallest and largest apparent inertia (k'_x, k''_x of eqs 9-10) over a box and a set of
    configurations, soundly.

    Attributes:
        k_lo: Lower bound on λ_min(Λ) [kg] (0 when the box holds a plant whose mass matrix is
            singular: the envelope of eq 20 is then vacuous, see ``vacuous``).
        k_hi: Upper bound on λ_max(Λ) [kg].
        axis_lo: Lower bound on the apparent inertia along each task axis, 1/max (Λ⁻¹)_ii (m,).
        null_lo: Lower bound on the null-space inertia's smallest eigenvalue (NaN if square).
        method: ``"vertices"`` (exact extremes: see docs/derivations.md D15) or ``"weyl"``.
        vacuous: Why the range is vacuous, or None.
        samples: The samples behind it.
    """

    k_lo: float
    k_hi: float
    axis_lo: np.ndarray
    null_lo: float
    method: str
    vacuous: str | None
    samples: list[InertiaSample] = field(repr=False)


def _model_terms(robot: Robot, q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    J = robot.frame_jacobians(q, np.zeros(robot.n))[0]
    M = pin.crba(robot.model, robot.data, q)
    return J, 0.5 * (M + M.T)


def _box_mass_matrices(
    model: Robot, uncertainty: Uncertainty | None, q: np.ndarray, M_hat: np.ndarray, method: str, box: Any
) -> list[tuple[np.ndarray | None, np.ndarray]]:
    """The mass matrices of the box's plants at q, each with its coordinates θ: the model's
    alone (no box), every vertex's (``"vertices"``), or Weyl's two bounds M_c ± ‖δM‖₂ I
    (``"weyl"``: θ None).
    """
    if uncertainty is None:
        return [(None, M_hat)]
    lo, hi = box
    free = np.flatnonzero(hi > lo)
    center = uncertainty.center
    ref = uncertainty.nominal_robot()
    M_c = pin.crba(ref.model, ref.data, q)
    M_c = 0.5 * (M_c + M_c.T)
    dM = uncertainty.sensitivities(q, np.zeros(model.n))[0]
    if method == "vertices":
        verts = np.tile(center, (2 ** len(free), 1))
        for r in range(len(verts)):
            for b, i in enumerate(free):
                verts[r, i] = hi[i] if (r >> b) & 1 else lo[i]
        if not len(free):
            verts = np.array([np.clip(center, lo, hi)])
        return [(th, M_c + dM @ (th - center)) for th in verts]
    # Weyl: M(θ) within M_c ± ‖δM‖₂ I for θ in the box
    r_ = np.maximum(np.abs(hi - center), np.abs(lo - center))
    spread = float(np.linalg.norm(np.abs(dM) @ r_, 2))
    return [(None, M_c - spread * np.eye(model.n)), (None, M_c + spread * np.eye(model.n))]


def inertia_range(
    model: Robot,
    uncertainty: Uncertainty | None,
    configurations: Sequence[npt.ArrayLike],
    box: tuple[np.ndarray, np.ndarray] | None = None,
    vertex_limit: int = VERTEX_LIMIT,
) -> InertiaRange:
    """The apparent-inertia range of the box's plants at the given configurations.

    M(θ) is affine in the box coordinates θ, so J M⁻¹ Jᵀ is matrix-convex in θ: its largest
    eigenvalue and its diagonal are largest at a vertex, which makes λ_min(Λ) and the per-axis
    apparent inertia smallest at a vertex (exact over the vertices). λ_max(Λ) <= λ_max(J⁺ᵀ M J⁺)
    for any right inverse, affine in θ: largest at a vertex (sound). With more than
    ``vertex_limit`` vertices, Weyl's inequality on M̂ ± ‖δM‖₂ gives sound bounds instead.

    Args:
        model: The controller's model (its kinematics; Λ̂ from its inertials).
        uncertainty: The box (None: the model only).
        configurations: Configurations (n,) [rad] to cover (the start state, and any others).
        box: A sub-box (lo, hi) of θ to cover instead of the whole (for a certified part).
        vertex_limit: See above.
    """
    qs = [np.asarray(q, dtype=float) for q in configurations]
    if not qs:
        raise ConfigurationError("inertia_range needs at least one configuration")
    samples: list[InertiaSample] = []
    vacuous = None
    method = "vertices"
    if uncertainty is not None:
        lo, hi = (uncertainty.lo, uncertainty.hi) if box is None else box
        if 2 ** int(np.count_nonzero(hi > lo)) > vertex_limit:
            method = "weyl"
    for q in qs:
        J, M_hat = _model_terms(model, q)
        inv = task_inverse(J, 1e-9)
        Lambda_hat = np.linalg.inv(J @ np.linalg.solve(M_hat, J.T))
        mats = _box_mass_matrices(model, uncertainty, q, M_hat, method, (lo, hi) if uncertainty is not None else None)
        for k_, (th, M) in enumerate(mats):
            light = method == "vertices" or uncertainty is None or k_ == 0
            eig = np.linalg.eigvalsh(M)
            if not eig[0] > 1e-12 * max(1.0, eig[-1]):
                vacuous = (
                    f"the box holds a plant whose mass matrix is singular (smallest eigenvalue {eig[0]:.3g} at "
                    f"theta = {None if th is None else np.round(th, 6).tolist()}): a massless body, say; no gain set "
                    f"holds it, so certify a sub-box without it"
                )
                continue
            Linv = J @ np.linalg.solve(M, J.T)
            null_min = math.nan
            Z = ZMZ = None
            if inv.N is not None:
                _, _, Vt = np.linalg.svd(J)
                Z = Vt[J.shape[0] :].T
                # what a null-space torque meets: q̈ = M⁻¹ N τ_N, so 1/λ_max(Zᵀ M⁻¹ Z) (<= λ_min(Zᵀ M Z))
                ZMZ = Z.T @ np.linalg.solve(M, Z)
                null_min = float(1.0 / np.linalg.eigvalsh(ZMZ)[-1])
            hi_ = float(np.linalg.eigvalsh(inv.Jp.T @ M @ inv.Jp)[-1])
            samples.append(InertiaSample(q, th, Linv, Lambda_hat, null_min, hi_, light, Z, ZMZ))
    if not samples:
        return InertiaRange(0.0, math.inf, np.zeros(model.m), 0.0, method, vacuous, [])
    lightest = [s for s in samples if s.light]
    if not lightest:
        reason = vacuous or "no plant of the box could be evaluated"
        return InertiaRange(0.0, math.inf, np.zeros(model.m), 0.0, method, reason, samples)
    k_lo = min(1.0 / np.linalg.eigvalsh(s.Lambda_inv)[-1] for s in lightest)
    k_hi = max(s.Lambda_hi for s in samples)
    axis_lo = np.min([1.0 / np.diag(s.Lambda_inv) for s in lightest], axis=0)
    null = [s.null_min for s in lightest if not math.isnan(s.null_min)]
    null_lo = min(null) if null else math.nan
    return InertiaRange(float(k_lo if vacuous is None else 0.0), k_hi, axis_lo, null_lo, method, vacuous, samples)
