"""The bounds of a box at a state, from the joint torque regressor (docs/derivations.md D1-D4):
the vertex bound of a linear form over the box, and :class:`RegressorModel`, which evaluates
the lumped and the composed bounds with as few Pinocchio calls as they need.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
import pinocchio as pin

from robust_impedance.arm.inertia import (
    inertia_from_parameters,
)
from robust_impedance.errors import InertialParameterError


def box_bound(W: np.ndarray, r: np.ndarray, c: np.ndarray | None = None) -> np.ndarray:
    """Max over Δθ in the box c ± r of |W Δθ|, element-wise over the leading axes of W:
    ``|W| r + |W c|`` (docs/derivations.md D2; attained at a vertex).

    Args:
        W: Shape (..., k): linear forms in the k uncertain coordinates.
        r: The box's half-widths, shape (k,), >= 0.
        c: Its centre relative to the nominal point, shape (k,) (None: the nominal point is
            the centre, and the bound is |W| r).
    """
    out = abs(W).dot(r)
    if c is not None:
        out += abs(W.dot(c))
    return out


def worst_case(W: np.ndarray, dl: np.ndarray, dh: np.ndarray) -> np.ndarray:
    """Max over Δθ ∈ [dl, dh] of |W Δθ|, element-wise over the leading axes of W
    (:func:`box_bound` with r = (dh - dl)/2, c = (dh + dl)/2).

    Args:
        W: Shape (..., k): linear forms in the k uncertain coordinates.
        dl, dh: Box of Δθ, shape (k,), dl <= 0 <= dh.
    """
    return box_bound(W, 0.5 * (dh - dl), 0.5 * (dh + dl))


class ModelTerms(NamedTuple):
    """The controller's model and the element-wise bounds of eq 4 at one state, from one stack
    of regressor calls (:meth:`RegressorModel.composed`).

    Attributes:
        M, C, G: M̂(q) (n, n), Ĉ(q, q̇) (n, n), Ĝ(q) (n,) of the nominal parameters.
        dM, dC, dG: δM (n, n), δC (n, n), δG (n,) of eq 4.
    """

    M: np.ndarray
    C: np.ndarray
    G: np.ndarray
    dM: np.ndarray
    dC: np.ndarray
    dG: np.ndarray


class RegressorModel:
    """Nominal dynamics and their parameter sensitivities from Pinocchio's joint torque
    regressor Y (``M a + C(q, v) v + G = Y(q, v, a) π``), with preallocated buffers: the
    controller's hot path (docs/derivations.md D3-D4).

    A second copy of the model with zero gravity gives, with the polarisation identity,
    ``M a + C(q, v) b + G = (Y(q, (v+b)/2, a) - Y₀(q, (v-b)/2, 0)) π`` in two calls (Y₀ the
    gravity-free regressor), and the columns M e_j = Y₀(q, 0, e_j) π,
    C e_j = (Y₀(q, (v+e_j)/2, 0) - Y₀(q, (v-e_j)/2, 0)) π, G = Y(q, 0, 0) π in 3n + 1.
    Every product with π goes through one matrix Π = [π̂ | P] (10n, 1 + k), so the model
    terms and their derivatives along the k uncertain coordinates come out together.

    When the box has few coordinates (1.3 (k + 1) < 3n + 1, e.g. the paper's two or a few
    masses on a 7-joint arm), :meth:`composed` uses instead k + 1 copies of the model, the
    nominal one and one per coordinate at the box centre stepped by its half-width r_i (plus
    the centre itself when the nominal point is off it): ``crba``, ``computeCoriolisMatrix``
    and ``computeGeneralizedGravity`` on each give M̂, Ĉ, Ĝ and, by linearity in π,
    r_i ∂(M, C, G)/∂θ_i as differences: 3 (k + 1) cheap calls in place of 3n + 1 regressor
    calls. ``method`` says which is used.

    Args:
        model: The arm's Pinocchio model (its kinematics; its inertias are not used).
        pi_hat: Nominal dynamic parameters (10 n,).
        P: Map of the uncertain coordinates onto π, (10 n, k).
        dl, dh: The box of Δθ about the nominal point, (k,).
        armature: Rotor inertias added to M's diagonal (n,), default the model's.
    """

    def __init__(
        self,
        model: pin.Model,
        pi_hat: np.ndarray,
        P: np.ndarray,
        dl: np.ndarray,
        dh: np.ndarray,
        armature: np.ndarray | None = None,
    ):
        n = model.nv
        self.n = n
        self._model, self._data = model, model.createData()
        self._model0 = model.copy()
        self._model0.gravity = pin.Motion.Zero()
        self._data0 = self._model0.createData()
        self._Pi = np.ascontiguousarray(np.column_stack([pi_hat, P]))
        self.k = P.shape[1]
        self._r = 0.5 * (dh - dl)
        self._c = 0.5 * (dh + dl)
        self._c[np.abs(self._c) <= 1e-12 * self._r] = 0.0  # rounding of the box centre
        #: Whether the nominal point is the box's centre (the bound is then |W| r).
        self.centred = not np.any(self._c)
        arm = np.asarray(model.armature if armature is None else armature, dtype=float).reshape(n)
        self._armature = arm if np.any(arm) else None
        self._zero = np.zeros(n)
        self._eye = np.eye(n)
        self._half_eye = 0.5 * np.eye(n)
        self._stack = np.empty((3 * n + 1, n, 10 * n))
        self._models = self._stepped_models(model, pi_hat, P) if 1.3 * (self.k + 1) < 3 * n + 1 else None

    @property
    def method(self) -> str:
        """How :meth:`composed` evaluates: ``"models"`` or ``"regressors"`` (see above)."""
        return "regressors" if self._models is None else "models"

    @property
    def model_count(self) -> int:
        """Models whose M, C, G :meth:`composed` evaluates (0 with the regressor method)."""
        return 0 if self._models is None else len(self._models)

    def _stepped_models(self, model: pin.Model, pi_hat: np.ndarray, P: np.ndarray):
        """Models (with their data) at the nominal point, at the box centre π̂ + P c if that
        differs, and at the centre stepped by each non-degenerate coordinate's half-width;
        None if one of them cannot be represented as a ``pin.Inertia``. The models share one
        ``pin.Data`` (they differ only in their inertias, and Pinocchio's calls on them return
        copies): one workspace in the cache instead of one a model.
        """
        centre = pi_hat + P @ self._c
        points = [pi_hat] + ([] if self.centred else [centre])
        points += [centre + self._r[i] * P[:, i] for i in np.flatnonzero(self._r > 0)]
        out = []
        data = model.createData()  # one for all: Data holds the joints' structure, not inertias
        for pi in points:
            mk = model.copy()
            for j in range(1, self.n + 1):
                try:
                    mk.inertias[j] = inertia_from_parameters(pi[10 * (j - 1) : 10 * j])
                except InertialParameterError:
                    return None
            mk.armature = np.zeros(self.n) if self._armature is None else self._armature
            out.append((mk, data))
        return out

    def bound(self, W: np.ndarray) -> np.ndarray:
        """Max |W Δθ| over the box, element-wise over W's leading axes (:func:`box_bound`)."""
        return box_bound(W, self._r, None if self.centred else self._c)

    def regressors_at(self, q, up, um, a) -> tuple[np.ndarray, np.ndarray]:
        """The two regressors (n, 10n) of :meth:`lumped`, from up = (v + b)/2 and um = (v - b)/2
        (n,): Y(q, up, a) of the model and Y(q, um, 0) of the gravity-free one, with
        (Y - Y0) π = M a + C(q, v) b + G (docs/derivations.md D3).
        """
        Y = pin.computeJointTorqueRegressor(self._model, self._data, q, up, a)
        return Y, pin.computeJointTorqueRegressor(self._model0, self._data0, q, um, self._zero)

    @property
    def parameter_map(self) -> np.ndarray:
        """Π = [π̂ | P] (10n, 1 + k): the nominal parameters and the map of θ onto π."""
        return self._Pi

    @property
    def half_widths(self) -> np.ndarray:
        """The box's half-widths r (k,) in θ."""
        return self._r

    @property
    def centre_offset(self) -> np.ndarray:
        """The box's centre relative to the nominal point, c (k,) (zero when :attr:`centred`)."""
        return self._c

    @property
    def armature(self) -> np.ndarray | None:
        """The rotor inertias added to M's diagonal (n,), or None."""
        return self._armature

    def stepped_terms(
        self, q, v, Ms: np.ndarray | None = None, Cs: np.ndarray | None = None, Gs: np.ndarray | None = None
    ) -> tuple[tuple[np.ndarray, ...], tuple[np.ndarray, ...], tuple[np.ndarray, ...]]:
        """M, C, G of each stepped model (:attr:`model_count` of them, the nominal first): what
        :meth:`composed` reduces to its bounds with the ``"models"`` method (3 Pinocchio calls a
        model). Returns them as three tuples of Pinocchio's fresh arrays, (n, n), (n, n) and
        (n,) each, which :func:`~robust_impedance.controllers.kernel.stepped_bounds` takes as
        they are (no copy into a stack: the tick's path); given Ms, Cs (count, n, n) and Gs
        (count, n), also writes them there.
        """
        assert self._models is not None  # the caller checked the method
        crba, coriolis, gravity = pin.crba, pin.computeCoriolisMatrix, pin.computeGeneralizedGravity
        Ml, Cl, Gl = [], [], []
        for mk, dk in self._models:
            Ml.append(crba(mk, dk, q))
            Cl.append(coriolis(mk, dk, q, v))
            Gl.append(gravity(mk, dk, q))
        if Ms is not None and Cs is not None and Gs is not None:
            Ms[:], Cs[:], Gs[:] = Ml, Cl, Gl
        return tuple(Ml), tuple(Cl), tuple(Gl)

    def lumped(self, q, v, a, b) -> tuple[np.ndarray, np.ndarray]:
        """τ̂ = M̂ a + Ĉ(q, v) b + Ĝ (n,) [N m] and W (n, k) with ΔM a + ΔC b + ΔG = W Δθ:
        two regressor calls.
        """
        up = (v + b) * 0.5
        Y, Y0 = self.regressors_at(q, up, up - b, a)
        Y -= Y0
        R = Y.dot(self._Pi)
        tau = R[:, 0]
        if self._armature is not None:
            tau += self._armature * a
        return tau, R[:, 1:]

    def sensitivity_stack(self, q, v) -> np.ndarray:
        """S (3n + 1, n, 1 + k): S[0] = [G | ∂G/∂θ]; S[1 + j] = [M e_j | ∂(M e_j)/∂θ];
        S[1 + n + j] - S[1 + 2n + j] = [C e_j | ∂(C e_j)/∂θ]. 3n + 1 regressor calls.
        """
        n, B = self.n, self._stack
        reg = pin.computeJointTorqueRegressor
        m0, d0, zero, eye = self._model0, self._data0, self._zero, self._eye
        B[0] = reg(self._model, self._data, q, zero, zero)
        for j in range(n):
            B[1 + j] = reg(m0, d0, q, zero, eye[j])
        hv = 0.5 * v
        vp, vm = hv + self._half_eye, hv - self._half_eye
        for j in range(n):
            B[1 + n + j] = reg(m0, d0, q, vp[j], zero)
            B[1 + 2 * n + j] = reg(m0, d0, q, vm[j], zero)
        return B.reshape(-1, 10 * n).dot(self._Pi).reshape(3 * n + 1, n, 1 + self.k)

    def composed(self, q, v) -> ModelTerms:
        """M̂, Ĉ, Ĝ and δM, δC, δG of eq 4 at (q, q̇)."""
        if self._models is not None:
            return self._composed_models(q, v)
        n = self.n
        S = self.sensitivity_stack(q, v)
        Mc = S[1 : n + 1]  # Mc[j, i] = (M e_j)_i: the transpose of M's layout
        Cc = S[n + 1 : 2 * n + 1] - S[2 * n + 1 :]
        M = Mc[:, :, 0].T
        if self._armature is not None:
            M = M + np.diag(self._armature)
        return ModelTerms(
            M,
            Cc[:, :, 0].T,
            S[0, :, 0],
            self.bound(Mc[:, :, 1:]).T,
            self.bound(Cc[:, :, 1:]).T,
            self.bound(S[0, :, 1:]),
        )

    def _composed_models(self, q, v) -> ModelTerms:
        # M, C, G are linear in π: with T_c at the box centre and T_i at the centre stepped by
        # r_i along θ_i, max |T(θ) - T̂| over the box = |T_c - T̂| + Σ_i |T_i - T_c|
        crba, coriolis, gravity = pin.crba, pin.computeCoriolisMatrix, pin.computeGeneralizedGravity
        assert self._models is not None  # the caller checked
        (m0, d0), steps = self._models[0], self._models[1:]
        M, C, G = crba(m0, d0, q), coriolis(m0, d0, q, v), gravity(m0, d0, q)
        Mc, Cc, Gc = M, C, G
        bM = bC = bG = None
        if not self.centred:
            (mc, dc), steps = steps[0], steps[1:]
            Mc, Cc, Gc = crba(mc, dc, q), coriolis(mc, dc, q, v), gravity(mc, dc, q)
            bM, bC, bG = abs(Mc - M), abs(Cc - C), abs(Gc - G)
        for mk, dk in steps:
            dM, dC, dG = abs(crba(mk, dk, q) - Mc), abs(coriolis(mk, dk, q, v) - Cc), abs(gravity(mk, dk, q) - Gc)
            if bM is None:
                bM, bC, bG = dM, dC, dG
            else:
                bM += dM
                bC += dC
                bG += dG
        if bM is None or bC is None or bG is None:  # nothing uncertain
            bM, bC, bG = np.zeros_like(M), np.zeros_like(C), np.zeros_like(G)
        return ModelTerms(M, C, G, bM, bC, bG)
