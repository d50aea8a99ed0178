"""The VSMRC robust impedance controller (Theorems 1-2, eqs 12-18 and 26-27).

Per tick, from the time t, q, q̇ and the measured force F (world task axes, the force the robot
exerts on the environment):

1. e = x - x_d, ė = ẋ - ẋ_d, e_f = F - F_d (eq 11);
2. ż = A z + K_pz e + K_vz ė + K_fz e_f (eq 12), s = ė + F1 e + F2 z (eq 13);
3. ẋ_eq = ẋ_d - F1 e - F2 z, ẍ_eq = ẍ_d - F1 ė - F2 ż (eq 18);
4. q̇_r = J⁺ ẋ_eq + N ν, q̈_r = d(q̇_r)/dt (eq 27 when J is square: q̇_eq = J⁻¹ ẋ_eq,
   q̈_eq = J⁻¹ (ẍ_eq - J̇ q̇_eq));
5. δT bounds the task-space modelling error, either composed from the element-wise bounds
   as in eq 18 with eq 8 (``bound="composed"``, the paper's), or lumped (``bound="lumped"``,
   DESIGN.md note 5: never larger);
6. τ = M̂ q̈_r + Ĉ q̇_r + Ĝ - Jᵀ (T_d + D s + ε sat(s/Δ)) + Jᵀ F (eq 26), with
   (T_d)_i = δT_i sat(s_i/Δ_i) (Remark 5's boundary layer; Δ = 0 gives sgn).

Redundant arms (n > m, DESIGN.md note 7): σ = q̇ - q̇_r satisfies J σ = s, and V = ½ σᵀ M σ
gives the same finite-time argument if the null-space part of σ is also driven to zero; the
law adds -N (D_N N σ + β sat(N σ / Δ_N)) with β the joint-space bound, and ν = -K_ν (q - q_p)
a posture velocity that keeps the null space from drifting. For square J, N = 0 and the law
is exactly eqs 26-27.

The compensator state z integrates at the control period with a zero-order hold (the exact
discretisation of eq 12 with the input held over the period).

How a tick is computed (it is the hot path of a 1 kHz loop): every linear step (eqs 11-13,
18, the D s term and the z update) is one precomputed matrix applied to one stacked vector
(:meth:`VSMRCController._tick_map`); the references come from one table product
(:class:`~robust_impedance.references.ReferenceTable`); J⁺ from one LAPACK solve with an exact
but cheap singularity test (:func:`~robust_impedance.controllers.task_inverse`); M̂ q̈_r +
Ĉ q̇_r + Ĝ and the bound from the same Pinocchio calls
(:class:`~robust_impedance.bounds.RegressorModel`: two regressor calls for the lumped bound,
the nominal and stepped models' M, C, G for the composed one), never crba and the regressors
both. ``benchmarks/tick.py`` measures it against the bare Pinocchio calls.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from scipy.linalg import expm

from .._checks import as_matrix, as_vector
from ..bounds import Uncertainty
from ..errors import ConfigurationError
from ..impedance import CompensatorGains, DesiredImpedance, ReachingBound
from ..robot import Robot
from .base import Controller, task_inverse


class Diagnostics(NamedTuple):
    """What one VSMRC tick computed (all arrays fresh).

    Attributes:
        t: Time [s].
        s: Switching function (m,) (eq 13).
        z: Compensator state used this tick (m,).
        e, edot: Task error and its rate (m,).
        ef: Force error F - F_d (m,) [N].
        x_d, F_d: References at t (m,).
        delta_T: Task-space bound δT (m,) of eq 18 (or the lumped one).
        robust: The robust torque -Jᵀ (T_d + ε sat) + null-space part, (n,) [N m].
        sigma: Joint-space sliding variable q̇ - q̇_r (n,).
        qd_r, qdd_r: Reference joint velocity and acceleration (n,) (eq 27 / note 7).
        t_max: Reaching-time bound of eq 19 from the start of the run [s].
        envelope: Bound on ‖s‖ from eq 20 (corrected, see ``ReachingBound``) at this time.
        sigma_bound: A lower bound on σ_min(J) (:class:`~robust_impedance.controllers.TaskInverse`).
    """

    t: float
    s: np.ndarray
    z: np.ndarray
    e: np.ndarray
    edot: np.ndarray
    ef: np.ndarray
    x_d: np.ndarray
    F_d: np.ndarray
    delta_T: np.ndarray
    robust: np.ndarray
    sigma: np.ndarray
    qd_r: np.ndarray
    qdd_r: np.ndarray
    sigma_bound: float
    t_max: float
    envelope: float


class VSMRCController(Controller):
    """Variable structure model reaching control of a desired impedance.

    Args:
        robot: The controller's model (M̂, Ĉ, Ĝ): the nominal robot, e.g.
            ``uncertainty.nominal_robot()``.
        impedance: Desired impedance (eq 11).
        gains: Compensator gains from :func:`~robust_impedance.impedance.compensator_gains`.
        D: Positive-definite (m, m) gain on s [N s/m].
        eps: ε >= 0 of eq 17 [N].
        boundary_layer: Δ (m,) of Remark 5 (0 for the pure sign function) [m/s].
        uncertainty: The bounds; None means no modelling-error term (T_d = 0).
        bound: ``"composed"`` (eq 18 with eq 8, the paper's) or ``"lumped"``.
        period: Control period [s] at which z integrates (one ``compute`` call per period).
        z0: ``"surface"`` (default: z0 = -F2⁻¹(ė0 + F1 e0), so s0 = 0, no reaching phase),
            ``"zero"``, or an (m,) array.
        posture: Null-space posture q_p (n,) for redundant arms (default: q at reset).
        posture_gain: K_ν >= 0 [1/s] of the posture velocity ν = -K_ν (q - q_p).
        null_damping: D_N > 0 on the null-space part of σ [N m s/rad].
        null_boundary_layer: Δ_N for the null-space switching [rad/s].
        inertia_range: (k'_x, k''_x) for eqs 19-20; default: a sound estimate at the start
            state from M̂(x) and the bound on ΔM(x).
        min_singular_value: Smallest σ(J) accepted (else :class:`SingularJacobianError`).
    """

    def __init__(
        self,
        robot: Robot,
        impedance: DesiredImpedance,
        gains: CompensatorGains,
        D,
        eps: float,
        boundary_layer=0.0,
        uncertainty: Uncertainty | None = None,
        bound: str = "composed",
        period: float = 1e-3,
        z0="surface",
        posture=None,
        posture_gain: float = 1.0,
        null_damping: float = 10.0,
        null_boundary_layer: float = 0.05,
        inertia_range: tuple[float, float] | None = None,
        min_singular_value: float = 1e-3,
    ):
        super().__init__(robot, impedance, min_singular_value)
        m, n = self.m, self.n
        for name in ("A", "F1", "F2", "Kpz", "Kvz", "Kfz"):
            if np.shape(getattr(gains, name)) != (m, m):
                raise ConfigurationError(f"gains.{name} must have shape ({m}, {m}), got {np.shape(getattr(gains, name))}")
        self.gains = gains
        self.D = as_matrix(D, (m, m), "D")
        if np.abs(self.D - self.D.T).max() > 1e-12 * np.abs(self.D).max() or np.linalg.eigvalsh(self.D).min() <= 0:
            raise ConfigurationError(f"D must be symmetric positive definite, got {self.D.tolist()}")
        if not (np.isfinite(eps) and eps >= 0):
            raise ConfigurationError(f"eps must be >= 0, got {eps}")
        self.eps = float(eps)
        delta = np.broadcast_to(np.asarray(boundary_layer, dtype=float), (m,)).copy()
        if np.any(delta < 0) or not np.all(np.isfinite(delta)):
            raise ConfigurationError(f"boundary_layer must be >= 0 (per task axis), got {delta}")
        self.boundary_layer = delta
        self._smooth = bool(np.all(delta > 0))
        self._inv_delta = 1.0 / np.where(delta > 0, delta, 1.0)
        if bound not in ("composed", "lumped"):
            raise ConfigurationError(f"bound must be 'composed' or 'lumped', got {bound!r}")
        if uncertainty is not None and uncertainty.n != n:
            raise ConfigurationError(f"uncertainty is for {uncertainty.n} joints, the robot has {n}")
        self.uncertainty = uncertainty
        self.bound = bound
        if not (np.isfinite(period) and period > 0):
            raise ConfigurationError(f"period must be > 0 s, got {period}")
        self.period = float(period)
        if isinstance(z0, str) and z0 not in ("surface", "zero"):
            raise ConfigurationError(f"z0 must be 'surface', 'zero' or an array, got {z0!r}")
        self.z0 = z0 if isinstance(z0, str) else as_vector(z0, m, "z0")
        for name, val in (("posture_gain", posture_gain), ("null_damping", null_damping),
                          ("null_boundary_layer", null_boundary_layer)):
            if not (np.isfinite(val) and val >= 0):
                raise ConfigurationError(f"{name} must be >= 0, got {val}")
        self.posture = None if posture is None else as_vector(posture, n, "posture")
        self.posture_gain = float(posture_gain)
        self.null_damping = float(null_damping)
        self.null_boundary_layer = float(null_boundary_layer)
        self._inv_null_layer = 1.0 / self.null_boundary_layer if self.null_boundary_layer > 0 else 0.0
        self.inertia_range = inertia_range
        # Exact zero-order-hold discretisation of ż = A z + u over one period.
        aug = np.zeros((2 * m, 2 * m))
        aug[:m, :m] = gains.A * self.period
        aug[:m, m:] = np.eye(m) * self.period
        E = expm(aug)
        self._Phi, self._Gamma = E[:m, :m].copy(), E[:m, m:].copy()
        self._K = self._tick_map()
        self._w = np.zeros(8 * m)
        self._zero_m = np.zeros(m)
        self._model = None if uncertainty is None else uncertainty.regressor_model(robot.dynamic_parameters(), robot.model.armature)
        self.z = np.zeros(m)
        self.reaching: ReachingBound | None = None
        self._t0 = None
        self._q_posture = None

    # ------------------------------------------------------------------ run control
    def reset(self, t: float, q, v, F=None) -> None:
        t = float(t)
        q, v, F = self.check_inputs(t, q, v, F)
        terms = self.robot.terms(q, v, check=False)
        x_d, xd_d, _, _ = self.impedance.reference(t)
        e = self.robot.task.error_at(terms.position, terms.rotation, x_d)
        edot = terms.xdot - xd_d
        g = self.gains
        if isinstance(self.z0, str):
            self.z = (-np.linalg.solve(g.F2, edot + g.F1 @ e) if self.z0 == "surface" else np.zeros(self.m))
        else:
            self.z = self.z0.copy()
        self._q_posture = q.copy() if self.posture is None else self.posture
        self._t0 = t
        s0 = edot + g.F1 @ e + g.F2 @ self.z
        self.reaching = self._reaching_bound(q, v, terms, s0)

    def _reaching_bound(self, q, v, terms, s0) -> ReachingBound:
        inv = task_inverse(terms.J, self.min_singular_value, q)
        Mx = inv.Jp.T @ terms.M @ inv.Jp
        if self._model is not None:
            dMx = np.abs(inv.Jp.T) @ self._model.composed(q, v).dM @ np.abs(inv.Jp)
        else:
            dMx = np.zeros_like(Mx)
        spread = float(np.linalg.norm(dMx, 2))
        lam = np.linalg.eigvalsh(Mx)
        if self.inertia_range is not None:
            k_lo, k_hi = self.inertia_range
        else:
            k_lo, k_hi = max(lam[0] - spread, 1e-12), lam[-1] + spread
        V0 = 0.5 * (s0 @ Mx @ s0 + np.abs(s0) @ dMx @ np.abs(s0))
        return ReachingBound(float(V0), float(k_lo), float(k_hi), float(np.linalg.eigvalsh(self.D)[0]), self.eps)

    def _tick_map(self) -> np.ndarray:
        """The tick's linear part as one matrix K (6m, 8m): y = K w with
        w = [e, ẋ, F, z, x_d, ẋ_d, ẍ_d, F_d] and y = [s, s/Δ, ẋ_eq, ẍ_eq, F - D s, z⁺]:
        eqs 11-13 and 18, the damping term of eq 26, and the zero-order-hold step of z."""
        m, g = self.m, self.gains
        I = np.eye(8 * m)
        e, xdot, F, z, _, xd_d, xdd_d, F_d = (I[i * m:(i + 1) * m] for i in range(8))
        edot, ef = xdot - xd_d, F - F_d  # eq 11
        u = g.Kpz @ e + g.Kvz @ edot + g.Kfz @ ef
        zdot = g.A @ z + u  # eq 12
        s = edot + g.F1 @ e + g.F2 @ z  # eq 13
        xd_eq = xd_d - g.F1 @ e - g.F2 @ z  # eq 18
        xdd_eq = xdd_d - g.F1 @ edot - g.F2 @ zdot
        return np.vstack([s, self._inv_delta[:, None] * s, xd_eq, xdd_eq, F - self.D @ s,
                          self._Phi @ z + self._Gamma @ u])

    # ------------------------------------------------------------------ the tick
    def compute(self, t: float, q, v, F=None, diagnostics: bool = False, check: bool = True):
        """Joint torque of eq 26 for this tick, and advance z by one period.

        Args:
            t: Time [s].
            q, v: Joint positions (n,) [rad] and velocities (n,) [rad/s].
            F: Measured force on the environment, task axes (m,) [N] (None: zero).
            diagnostics: Also return a :class:`Diagnostics`.
            check: Validate the inputs (shapes, finiteness).

        Returns:
            τ (n,) [N m], or (τ, Diagnostics).
        """
        if check:
            q, v, F = self.check_inputs(t, q, v, F)
        elif F is None:
            F = self._zero_m
        if self._t0 is None:
            self.reset(t, q, v, F)
        m = self.m
        robot = self.robot
        J, Jdot, placement = robot.frame_jacobians(q, v)
        # Small arrays: ndarray.dot rather than @ (numpy's matmul costs ~0.5 µs more a call).
        w = self._w
        w[4 * m:] = ref = self.impedance.references.block(t)
        z = self.z
        w[:m] = robot.task.error_at(placement.translation, placement.rotation, ref[:m])
        w[m:2 * m] = J.dot(v)
        w[2 * m:3 * m] = F
        w[3 * m:4 * m] = z
        y = self._K.dot(w)
        s, xd_eq, xdd_eq = y[:m], y[2 * m:3 * m], y[3 * m:4 * m]

        inv = task_inverse(J, self.min_singular_value, q)
        Jp, N = inv.Jp, inv.N
        if N is None:  # eq 27
            qd_r = Jp.dot(xd_eq)
            qdd_r = Jp.dot(xdd_eq - Jdot.dot(qd_r))
        else:  # DESIGN.md note 7: q̇_r = J⁺ẋ_eq + Nν and its exact derivative
            nu = (q - self._q_posture) * -self.posture_gain
            wv = inv.AAinv.dot(xd_eq - J.dot(nu))
            qd_r = J.T.dot(wv) + nu  # = J⁺ ẋ_eq + N ν
            g = Jdot.T.dot(wv) - self.posture_gain * v
            qdd_r = Jp.dot(xdd_eq - Jdot.dot(qd_r)) + N.dot(g)

        sat = np.minimum(np.maximum(y[m:2 * m], -1.0), 1.0) if self._smooth else self._sat(s)
        tau_model, delta_T, beta = self._model_and_bounds(t, q, v, J, Jp, Jdot, N, qd_r, qdd_r, xd_eq, xdd_eq)
        robust_task = (delta_T + self.eps) * sat
        tau = tau_model + J.T.dot(y[4 * m:5 * m] - robust_task)  # eq 26
        if N is not None:  # drive the null-space part of σ to zero too
            sigma_N = N.dot(v - qd_r)
            if self.null_boundary_layer > 0:
                sw_N = np.minimum(np.maximum(sigma_N * self._inv_null_layer, -1.0), 1.0)
            else:
                sw_N = np.sign(sigma_N)
            null_sw = beta * sw_N
            tau -= N.dot(self.null_damping * sigma_N + null_sw)
        self.z = y[5 * m:]
        if not diagnostics:
            return tau
        robust = -J.T.dot(robust_task)
        if N is not None:
            robust -= N.dot(null_sw)
        x_d, xd_d, F_d = ref[:m], ref[m:2 * m], ref[3 * m:]  # ref is fresh each tick
        rb = self.reaching
        return tau, Diagnostics(float(t), s, z, w[:m].copy(), w[m:2 * m] - xd_d, F - F_d, x_d, F_d, delta_T,
                                robust, v - qd_r, qd_r, qdd_r, inv.sigma_bound, rb.t_max,
                                rb.envelope_at(t - self._t0))

    def _sat(self, s):
        """sat(s_i / Δ_i), with sgn where Δ_i = 0."""
        out = np.sign(s)
        pos = self.boundary_layer > 0
        out[pos] = np.clip(s[pos] / self.boundary_layer[pos], -1.0, 1.0)
        return out

    def _model_and_bounds(self, t, q, v, J, Jp, Jdot, N, qd_r, qdd_r, xd_eq, xdd_eq):
        """τ̂ = M̂ q̈_r + Ĉ q̇_r + Ĝ (n,), δT (m,) for the task part and β (n,) for the
        null-space part (None if J is square), from one set of regressor calls."""
        unc = self.uncertainty
        if unc is None:
            tau = self.robot.model_torque(q, v, qdd_r, qd_r)
            return tau, self._zero_m, (None if N is None else np.zeros(self.n))
        rm = self._model
        beta = None
        if self.bound == "lumped":
            tau, W = rm.lumped(q, v, qdd_r, qd_r)
            delta_T = rm.bound(Jp.T.dot(W))
            if N is not None:
                beta = rm.bound(W)
        else:
            mt = rm.composed(q, v)
            tau = mt.M.dot(qdd_r) + mt.C.dot(qd_r)
            tau += mt.G
            # eq 18 with eq 8, evaluated right to left (matrix-vector products only):
            # δT = |J⁻ᵀ| (δM (|J⁻¹||ẍ_eq| + |J⁻¹J̇J⁻¹||ẋ_eq|) + δC |J⁻¹||ẋ_eq| + δG)
            aJp = abs(Jp)
            axd = abs(xd_eq)
            p_xd = qd_r if N is None else Jp.dot(xd_eq)
            qa = aJp.dot(abs(xdd_eq)) + abs(Jp.dot(Jdot.dot(Jp))).dot(axd)
            qv = aJp.dot(axd)
            if N is not None:
                # the parts of q̇_r, q̈_r that eq 8 does not see (zero for a square J)
                qa += abs(qdd_r - Jp.dot(xdd_eq - Jdot.dot(p_xd)))
                qv += abs(qd_r - p_xd)
                beta = mt.dM.dot(abs(qdd_r)) + mt.dC.dot(abs(qd_r)) + mt.dG
            delta_T = aJp.T.dot(mt.dM.dot(qa) + mt.dC.dot(qv) + mt.dG)
        if unc.has_disturbance:
            df = unc.disturbance(t)
            delta_T = delta_T + abs(Jp.T).dot(df)
            if beta is not None:
                beta = beta + df
        return tau, delta_T, beta
