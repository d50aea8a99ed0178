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
   docs/derivations.md D3: never larger);
6. τ = M̂ q̈_r + Ĉ q̇_r + Ĝ - Jᵀ (T_d + D s + ε sat(s/Δ)) + Jᵀ F (eq 26), with
   (T_d)_i = δT_i sat(s_i/Δ_i) (Remark 5's boundary layer; Δ = 0 gives sgn).

Redundant arms (n > m, docs/derivations.md D6): σ = q̇ - q̇_r satisfies J σ = s, and V = ½ σᵀ M σ
gives the same finite-time argument if the null-space part of σ is also driven to zero; the
law adds -N (D_N N σ + β sat(N σ / Δ_N)) with β the joint-space bound, and ν = -K_ν (q - q_p)
a posture velocity that keeps the null space from drifting. For square J, N = 0 and the law
is exactly eqs 26-27.

The compensator state z integrates at the control period with a zero-order hold (the exact
discretisation of eq 12 with the input held over the period, docs/derivations.md D8).

How a tick is computed (it is the hot path of a 1 kHz loop): every linear step (eqs 11-13,
18, the D s term and the z update) is one precomputed matrix applied to one stacked vector
(:meth:`VSMRCController._tick_map`); the references come from one table product
(:class:`~robust_impedance.controllers.references.ReferenceTable`); J⁺ from one LAPACK solve with an exact
but cheap singularity test (:func:`~robust_impedance.controllers.task_inverse`); M̂ q̈_r +
Ĉ q̇_r + Ĝ and the bound from the same Pinocchio calls
(:class:`~robust_impedance.arm.bounds.RegressorModel`: two regressor calls for the lumped bound,
the nominal and stepped models' M, C, G for the composed one), never crba and the regressors
both. ``benchmarks/tick.py`` measures it against the bare Pinocchio calls.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any, ClassVar

import numpy as np
import numpy.typing as npt

from robust_impedance._checks import as_matrix, as_vector, require
from robust_impedance.arm.bounds import Uncertainty, composed_task_bound, sub_box, task_inertia_bound
from robust_impedance.arm.robot import Robot, check_rotation_vector
from robust_impedance.compat import deprecated, keyword_form, legacy_arguments
from robust_impedance.controllers import kernel
from robust_impedance.controllers.base import (
    Controller,
    ControllerData,
    ControllerInfo,
    Diagnostics,
    LoopSpec,
    task_inverse,
)
from robust_impedance.controllers.contact_task import APPROACH
from robust_impedance.controllers.impedance import (
    CompensatorGains,
    DesiredImpedance,
    ReachingBound,
    zero_order_hold,
)
from robust_impedance.controllers.vsmrc_config import VSMRCConfig
from robust_impedance.controllers.vsmrc_state import (  # noqa: F401 (the module's names, here as before the split)
    StartCheck,
    VSMRCState,
    _Slices,
    _slices,
    register_start_check,
    registered_start_check,
)
from robust_impedance.errors import ConfigurationError, SingularJacobianError

#: The controller's keyword form of 0.1 (deprecated): its arguments in order.
_LEGACY_NAMES = (
    "robot", "impedance", "gains", "D", "eps", "boundary_layer", "uncertainty", "bound", "period", "z0",
    "posture", "posture_gain", "null_damping", "null_boundary_layer", "inertia_range", "min_singular_value",
    "strict", "check_loop_rate", "torque_limit", "torque_rate_limit", "anti_windup", "certify", "q0",
    "constrained_axes", "reading_ages", "task",
)  # fmt: skip


_NEW_NAMES = frozenset(("robot", "impedance", "config", "uncertainty", "q0"))


_LEGACY_KEY = "VSMRCController(robot, impedance, gains, D, eps, ...)"


def _is_new_form(args: tuple, kwargs: dict) -> bool:
    """Whether a constructor call (``args[0]`` the instance) is the typed form."""
    return not ((len(args) > 3 and not isinstance(args[3], VSMRCConfig)) or not _NEW_NAMES.issuperset(kwargs))


def _translate_legacy(args: tuple, kwargs: dict) -> tuple[tuple, dict]:
    """The typed call of a 0.1 keyword-form constructor call."""
    given = legacy_arguments("VSMRCController", _LEGACY_NAMES, args[1:], kwargs)
    if "gains" in given and not isinstance(given["gains"], CompensatorGains):
        raise ConfigurationError(
            f"config must be a VSMRCConfig (the gains, period, bound, limits), got {type(given['gains']).__name__}"
        )
    head = []
    for name in ("robot", "impedance"):
        if name not in given:
            raise ConfigurationError(f"VSMRCController needs {name}")
        head.append(given.pop(name))
    uncertainty, q0 = given.pop("uncertainty", None), given.pop("q0", None)
    missing = [name for name in ("gains", "D", "eps") if name not in given]
    if missing:
        raise ConfigurationError(f"VSMRCController needs {', '.join(missing)} (or config=VSMRCConfig(...))")
    return (args[0], *head, VSMRCConfig(**given), uncertainty, q0), {}


def _identity(x: np.ndarray) -> np.ndarray:
    return x


class VSMRCController(Controller):
    """Variable structure model reaching control of a desired impedance.

    Args:
        robot: The controller's model (M̂, Ĉ, Ĝ): the nominal robot, e.g.
            ``uncertainty.nominal_robot()``.
        impedance: Desired impedance (eq 11).
        config: The gains, period, bound, limits, reading ages and contact task
            (:class:`~robust_impedance.controllers.vsmrc_config.VSMRCConfig`, checked against
            the robot's m task axes and n joints here).
        uncertainty: The bounds; None means no modelling-error term (T_d = 0).
        q0: A start configuration (n,) [rad]: the loop-rate check then runs here, when the
            controller is built (at rest, the reference at t = 0), instead of at the first start.

    The 0.1 keyword form ``VSMRCController(robot, impedance, gains, D, eps, ...)`` (the
    configuration's fields as arguments) still works, deprecated until 0.3.
    """

    #: A start check of this class's own (None: the one the analysis layer registered with
    #: :func:`register_start_check`, if any).
    start_check: ClassVar[StartCheck | None] = None
    state: VSMRCState
    # the tick's scratch (run-time data, :meth:`create_data`; bound by :meth:`attach`)
    _scratch: np.ndarray
    _tick_J: list[np.ndarray]  # [J] of the last tick (m, n)
    _w: np.ndarray
    _y: np.ndarray
    _frame_rot: np.ndarray
    _r_last: np.ndarray
    _rvec: np.ndarray
    _land: np.ndarray
    _Jp: np.ndarray
    _N: np.ndarray
    _qd_r: np.ndarray
    _qdd_r: np.ndarray
    _up: np.ndarray
    _um: np.ndarray
    _work: np.ndarray
    _delta_T: np.ndarray
    _robust_task: np.ndarray
    _null_sw: np.ndarray
    _beta: np.ndarray
    _no_df: np.ndarray
    _stacks: tuple[np.ndarray, ...]

    @keyword_form(_LEGACY_KEY, _is_new_form, _translate_legacy)
    def __init__(
        self,
        robot: Robot,
        impedance: DesiredImpedance,
        config: VSMRCConfig,
        uncertainty: Uncertainty | None = None,
        q0: npt.ArrayLike | None = None,
    ):
        require(config, VSMRCConfig, "config", "a VSMRCConfig (the controller's gains, period, bound, limits)")
        c = self.config = config
        super().__init__(
            robot, impedance, c.period, c.min_singular_value, c.torque_limit, c.torque_rate_limit, c.anti_windup, c.task
        )
        gains, D, eps, boundary_layer, bound, z0 = c.gains, c.D, c.eps, c.boundary_layer, c.bound, c.z0
        self.reading_ages = c.reading_ages
        self.certify_box = None if c.certify is None or uncertainty is None else sub_box(uncertainty, c.certify)
        self.constrained_axes = c.constrained_axes
        m, n = self.m, self.n
        if uncertainty is not None:
            require(uncertainty, Uncertainty, "uncertainty", "an Uncertainty or None")
        for name in ("A", "F1", "F2", "Kpz", "Kvz", "Kfz"):
            if np.shape(getattr(gains, name)) != (m, m):
                raise ConfigurationError(
                    f"gains.{name} must have shape ({m}, {m}), got {np.shape(getattr(gains, name))}"
                )
        self.gains = gains
        self.D = as_matrix(D, (m, m), "D")
        if np.abs(self.D - self.D.T).max() > 1e-12 * np.abs(self.D).max() or np.linalg.eigvalsh(self.D).min() <= 0:
            raise ConfigurationError(f"D must be symmetric positive definite, got {self.D.tolist()}")
        self.eps = float(eps)
        try:
            delta = np.broadcast_to(np.asarray(boundary_layer, dtype=float), (m,)).copy()
        except (TypeError, ValueError):
            raise ConfigurationError(
                f"boundary_layer must be one number or {m} (one per task axis {list(robot.task.axes)}) [m/s], "
                f"got {boundary_layer!r}"
            ) from None
        if np.any(delta < 0) or not np.all(np.isfinite(delta)):
            raise ConfigurationError(f"boundary_layer must be >= 0 (per task axis), got {delta}")
        self._layer = delta
        self._smooth = bool(np.all(delta > 0))
        self._inv_delta = 1.0 / np.where(delta > 0, delta, 1.0)
        if uncertainty is not None and uncertainty.n != n:
            raise ConfigurationError(f"uncertainty is for {uncertainty.n} joints, the robot has {n}")
        self.uncertainty = uncertainty
        self.bound = bound
        self.z0 = z0 if isinstance(z0, str) else as_vector(z0, m, "z0")
        self.posture = None if c.posture is None else as_vector(c.posture, n, "posture")
        self.posture_gain = float(c.posture_gain)
        self.null_damping = float(c.null_damping)
        self.null_boundary_layer = float(c.null_boundary_layer)
        self._inv_null_layer = 1.0 / self.null_boundary_layer if self.null_boundary_layer > 0 else 0.0
        self.inertia_range = c.inertia_range
        self.strict = bool(c.strict)
        self._loop_checked = not c.check_loop_rate
        #: The start check's failure, said as a note when the configuration expects it (None: none).
        self.loop_rate_note: str | None = None
        # Exact zero-order-hold discretisation of ż = A z + u over one period.
        self._Phi, self._Gamma = zero_order_hold(gains.A, self.period)
        self._zoh_cache: tuple[float, np.ndarray, np.ndarray] = (self.period, self._Phi, self._Gamma)
        A_abs = np.abs(gains.A)
        #: Compensator axes that are pure integrators (no leak, no coupling): what windup affects.
        self._integrating = (A_abs.sum(axis=0) == 0) & (A_abs.sum(axis=1) == 0)
        self._sl = _slices(m)
        self._K = self._tick_map()
        #: F2⁻¹ (m, m): the bumpless landing's z shift for a jump of s (docs/derivations.md D20)
        self._F2inv = np.linalg.pinv(gains.F2)
        # the bound is built about the controller's own model (docs/derivations.md D2: sound off-centre)
        self._model = None if uncertainty is None else uncertainty.model_for(robot)
        self._has_disturbance = uncertainty is not None and uncertainty.has_disturbance
        self._linear = False  # the switching terms as if inside their layers (in_layer)
        self.attach(self.create_data())
        if q0 is not None and not self._loop_checked:  # the check at construction
            q = as_vector(q0, n, "q0").copy()
            self.state.q_posture = q if self.posture is None else self.posture
            self._loop_check(0.0, q, np.zeros(n), robot.terms(q, np.zeros(n)))

    # ------------------------------------------------------------------ state and spec
    def new_state(self) -> VSMRCState:
        """A fresh run state: z = 0, no posture, no reaching bound (:meth:`start` sets them)."""
        n, m = self.n, self.m
        return VSMRCState(
            last_in=(np.zeros(n), np.zeros(n), np.zeros(m)),
            last_out=(np.zeros(n), None),
            z=np.zeros(m),
            z_prev=np.zeros(m),
            u_prev=np.zeros(m),
            q_posture=np.zeros(n),
            s_last=np.full(m, math.nan),
        )

    #: The names of the tick's scratch views (kernel.scratch_views' order).
    _SCRATCH = (
        "w", "y", "frame_rot", "r_last", "rvec", "land", "Jp", "N", "qd_r", "qdd_r", "up", "um", "work",
        "delta_T", "robust_task", "null_sw",
    )  # fmt: skip

    def _buffers(self) -> dict[str, Any]:
        """The tick's scratch, fresh: the stacked w and y, J⁺, N, q̇_r, q̈_r, δT, the robust
        terms, the landing record (views of one buffer, passed to the compiled calls as one
        argument) and the stepped models' M, C, G, δM, δC, δG.
        """
        m, n = self.m, self.n
        scratch = np.zeros(kernel.scratch_size(m, n))
        out: dict[str, Any] = {**super()._buffers(), "scratch": scratch}
        out.update(zip(self._SCRATCH, kernel.scratch_views(scratch, m, n), strict=True))
        out["beta"], out["no_df"] = np.zeros(n), np.zeros(0)
        out["tick_J"] = [np.zeros((m, n))]  # the last tick's J, for the anti-windup of a limited tick
        # the error's rotation: R_dᵀ for the r_d last seen (NaN: none yet), or a partial task's R_cᵀ
        task_space = self.robot.task
        out["frame_rot"][:] = task_space.origin_transpose if task_space.error_mode == 2 else np.eye(3)
        out["r_last"][:] = np.nan
        out["land"][3 + m :] = self._F2inv.ravel()  # the landing's F2⁻¹, set once
        #: The composed bound's M̂, Ĉ, Ĝ, δM, δC, δG, filled by the kernel each tick.
        out["stacks"] = tuple(np.zeros(shape) for shape in ((n, n), (n, n), n, (n, n), (n, n), n))
        return out

    def attach(self, data: ControllerData) -> None:
        """:meth:`Controller.attach`, and the lumped bound's constants as the kernel takes them
        (Π, the armature, r, c, centred).
        """
        super().attach(data)
        rm = self._model
        self._box_map: tuple[Any, ...] = (
            ()
            if rm is None
            else (
                rm.parameter_map, self._no_df if rm.armature is None else rm.armature, rm.half_widths,
                rm.centre_offset, rm.centred,
            )
        )  # fmt: skip

    @property
    def z(self) -> np.ndarray:
        """The compensator state for the next tick (m,) [m/s] (the run state's)."""
        return self.state.z

    @z.setter
    def z(self, value: npt.ArrayLike) -> None:
        self.state.z = as_vector(value, self.m, "z").copy()

    @property
    def reaching(self) -> ReachingBound | None:
        """The reaching-phase bound of eqs 19-20 of the current run (None before a start)."""
        return self.state.reaching

    @property
    def scalable(self) -> bool:
        """D, D_N, and the boundary layers scale (:meth:`scaled`)."""
        return True

    def scaled(self, c: float) -> VSMRCController:
        """A fork with the designable gains scaled by c > 0: D and the null-space damping × c,
        the boundary layers ÷ c (so the switching gains (δT + ε)/Δ and β/Δ_N × c); ε, the
        impedance and the compensator unchanged (the scaling the loop-rate limits are stated in).
        The fork does not run the start check: it is a probe of the certificate, which scales
        past the limits on purpose (check a gain set with :func:`check` or ``robust-impedance check``).
        """
        if isinstance(c, bool) or not (isinstance(c, (int, float)) and math.isfinite(c) and c > 0):
            raise ConfigurationError(f"the gain scale must be a finite number > 0, got {c!r}")
        out = self.fork()
        out.config = self.config.replace(
            D=self.D * c,
            null_damping=self.null_damping * c,
            boundary_layer=self._layer / c,
            null_boundary_layer=self.null_boundary_layer / c,
        )
        out.D = self.D * c
        out.null_damping = self.null_damping * c
        out._layer = self._layer / c
        out._inv_delta = 1.0 / np.where(out._layer > 0, out._layer, 1.0)
        out.null_boundary_layer = self.null_boundary_layer / c
        out._inv_null_layer = 1.0 / out.null_boundary_layer if out.null_boundary_layer > 0 else 0.0
        out._K = out._tick_map()
        out._loop_checked = True
        return out

    def integrators(self) -> int:
        """The base's (axes with K_m zero), one per task axis whose compensator has A zero (z
        integrates there, eq 16), and the null space's n - m positions when no posture gain
        holds them (docs/derivations.md D19).
        """
        count = super().integrators() + int(np.count_nonzero(np.diag(self.gains.A) == 0.0))
        return count + (self.n - self.m if self.posture_gain == 0.0 else 0)

    @contextmanager
    def in_layer(self) -> Iterator[None]:
        """Within the block, the switching terms act as if inside their boundary layers:
        sat(s/Δ) is s/Δ, a linear gain (δT + ε)/Δ (and β/Δ_N in the null space). The loop's
        linearisation is then exact wherever the real switching is inside its layer
        (docs/derivations.md D19). Axes with Δ = 0 keep the sign function.
        """
        self._linear = True
        try:
            yield
        finally:
            self._linear = False

    @property
    def sign_axes(self) -> tuple[int, ...]:
        """Task axes with a zero boundary layer (the sign function there)."""
        return tuple(int(i) for i in np.flatnonzero(self.boundary_layer <= 0))

    def loop_spec(self) -> LoopSpec:
        """What the loop-rate analysis needs of this controller (:class:`LoopSpec`)."""
        return LoopSpec(
            self.robot,
            self.impedance,
            self.gains,
            self.period,
            np.diag(self.D).copy(),
            self.eps,
            self._layer.copy(),
            self.null_damping,
            self.null_boundary_layer,
            self.uncertainty,
            self.certify_box,
            self.constrained_axes,
            self.reading_ages,
        )

    @property
    def boundary_layer(self) -> np.ndarray:
        """Δ per task axis (m,) [m/s] of Remark 5 (0: the pure sign function)."""
        return self._layer

    def describe(self) -> ControllerInfo:
        """The run record's description: period, Δ, the reaching bound, the gains' sizes."""
        note = {} if self.loop_rate_note is None else {"loop_rate_note": self.loop_rate_note}
        return self._info(
            self.reaching,
            eps=self.eps,
            bound=self.bound,
            D=np.diag(self.D).tolist(),
            uncertainty=self.uncertainty is not None,
            **note,
        )

    # ------------------------------------------------------------------ run control
    def start(self, t: float, q: np.ndarray, v: np.ndarray, F: np.ndarray) -> None:
        """Set z0 (on the sliding surface, zero or given), the posture and the reaching bound."""
        t = float(t)
        terms = self.robot.terms(q, v, check=False)
        x_d, xd_d, _, _ = self.impedance.reference(t)
        e = self.robot.task.error_at(terms.position, terms.rotation, x_d)
        edot = terms.xdot - xd_d
        g = self.gains
        st = self.state = self.new_state()
        if isinstance(self.z0, str):
            st.z = -np.linalg.solve(g.F2, edot + g.F1 @ e) if self.z0 == "surface" else np.zeros(self.m)
        else:
            st.z = self.z0.copy()
        st.q_posture = q.copy() if self.posture is None else self.posture
        st.t0 = t
        s0 = edot + g.F1 @ e + g.F2 @ st.z
        st.reaching = self._reaching_bound(q, v, terms, s0)
        if not self._loop_checked:  # once: the loop-rate conditions at the start (docs/derivations.md D15)
            self._loop_check(t, q, v, terms)

    def _loop_check(self, t: float, q: np.ndarray, v: np.ndarray, terms: Any) -> None:
        """The loop-rate check at a configuration, with the bound there (warns, raises with
        ``strict``, or, when the configuration expects the failure, keeps it as
        :attr:`loop_rate_note`); it runs once.
        """
        self._loop_checked = True
        run_check = type(self).start_check or registered_start_check()
        if run_check is None:
            return
        inv = task_inverse(terms.J, self.min_singular_value, q)
        zn, zm = np.zeros(self.n), np.zeros(self.m)
        kinematics = (terms.J, inv.Jp, terms.Jdot, inv.N)
        _, dT, _ = self._model_and_bounds(t, q, v, kinematics, (zn, zn, zm, zm))
        why = self.config.expected_loop_rate_failure
        expected = why is not None and not self.strict
        report = run_check(self.loop_spec(), q, dT, "note" if expected else self.strict)
        if expected and report is not None and not report.ok:  # a CheckReport (StartCheck's contract)
            self.loop_rate_note = f"{why}: {report.summary()}"

    def _reaching_bound(self, q, v, terms, s0) -> ReachingBound:
        inv = task_inverse(terms.J, self.min_singular_value, q)
        Mx = inv.Jp.T @ terms.M @ inv.Jp
        if self._model is not None:
            dMx = task_inertia_bound(self._model.composed(q, v).dM, inv.Jp)  # eq 8's δM(x)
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
        """The tick's linear part as one matrix K (7m, 8m): y = K w with
        w = [e, ẋ, F, z, x_d, ẋ_d, ẍ_d, F_d] and y = [s, s/Δ, ẋ_eq, ẍ_eq, F - D s, z⁺, u]:
        eqs 11-13 and 18, the damping term of eq 26, the zero-order-hold step of z over one
        period, and the compensator's input u (for a tick that comes after another interval).
        """
        m, g = self.m, self.gains
        I, sl = np.eye(8 * m), self._sl
        e, xdot, F, z = I[sl.e], I[sl.xdot], I[sl.F], I[sl.z]
        _, xd_d, xdd_d, F_d = np.split(I[sl.ref], 4)  # the reference table's block: x_d, ẋ_d, ẍ_d, F_d
        edot, ef = xdot - xd_d, F - F_d  # eq 11
        u = g.Kpz @ e + g.Kvz @ edot + g.Kfz @ ef
        zdot = g.A @ z + u  # eq 12
        s = edot + g.F1 @ e + g.F2 @ z  # eq 13
        xd_eq = xd_d - g.F1 @ e - g.F2 @ z  # eq 18
        xdd_eq = xdd_d - g.F1 @ edot - g.F2 @ zdot
        return np.vstack(
            [s, self._inv_delta[:, None] * s, xd_eq, xdd_eq, F - self.D @ s, self._Phi @ z + self._Gamma @ u, u]
        )

    # ------------------------------------------------------------------ the tick
    def tick(
        self, t: float, q: np.ndarray, v: np.ndarray, F: np.ndarray, diagnostics: bool
    ) -> tuple[np.ndarray, Diagnostics | None]:
        """Joint torque of eq 26 for this tick (checked inputs), and advance z by one period.

        Pinocchio's calls here, the arithmetic between and after them in the compiled
        functions of :mod:`~robust_impedance.controllers.kernel` on the controller's buffers;
        tests/oracles.py states the same tick in plain numpy (the tests' oracle).

        Returns:
            τ (n,) [N m] and, with ``diagnostics``, the tick's :class:`Diagnostics`.
        """
        m, robot = self.m, self.robot
        J, Jdot, placement = robot.frame_jacobians(q, v)
        self._tick_J[0] = J  # for hold_integrators on a limited tick (fresh each tick: kept, not copied)
        ref = self.reference_block(t)
        st = self.state
        dt = st.interval
        if dt == dt and abs(dt - self.period) > 1e-9 * self.period:  # not one period since the last tick
            Phi, Gamma = self._zoh(dt)  # the exact zero-order hold over the real interval
            st.z = Phi.dot(st.z_prev) + Gamma.dot(st.u_prev)
        z = st.z.copy()
        land, task, task_space = self._land, self.task, robot.task
        if task is not None and st.task is not None and st.task.phase == APPROACH:
            land[:3] = (task.axis, task.approach_speed, st.edot_axis)
            land[3 : 3 + m] = st.s_last
        else:
            land[0] = -1.0
        y = self._y
        position, rotation = placement.translation, placement.rotation
        if task_space.frame is not None:  # the task's frame (D24)
            position, rotation = task_space.to_frame(position, rotation)
        frob = kernel.reference_motion(
            self._K, self._scratch, ref, position, rotation, task_space.error_layout,
            task_space.error_mode, J, Jdot, q, v, F, z, st.q_posture, self.posture_gain,
        )  # fmt: skip
        if task_space.error_mode == 2:
            check_rotation_vector(self._rvec)
        if land[0] >= 0:
            st.edot_axis = float(land[2])
            st.s_last[:] = land[3 : 3 + m]
        msv = self.min_singular_value
        if not frob * msv * msv <= 1.0:  # the exact test of task_inverse, only when the cheap bound fails
            task_inverse(J, msv, q)
            if not math.isfinite(frob):
                raise SingularJacobianError(f"task Jacobian is singular at q = {np.round(q, 4).tolist()}")
        tau = self._torque(t, q, v, J, Jdot)
        sl = self._sl
        st.z_prev, st.u_prev = z, y[sl.u].copy()
        st.z = y[sl.z_next].copy()
        if not diagnostics:
            return tau, None
        return tau, self._diagnostics(t, ref, F, J, v, z, frob, tau)

    def _torque(self, t: float, q: np.ndarray, v: np.ndarray, J: np.ndarray, Jdot: np.ndarray) -> np.ndarray:
        """τ of eq 26 (n,) [N m] from the tick's references in the buffers: the model's torque
        and the robust terms, by the bound's compiled path.
        """
        n, robot = self.n, self.robot
        y, Jp, N, qd_r, qdd_r, up, um = self._y, self._Jp, self._N, self._qd_r, self._qdd_r, self._up, self._um
        tau = np.empty(n)
        df = self._no_df
        if self._has_disturbance:
            df = np.asarray(self.uncertainty.disturbance(t), dtype=float)  # type: ignore[union-attr]
        common = (df, self.eps, self._layer, self._linear, self.null_damping, self.null_boundary_layer)
        rm = self._model
        if rm is None:
            tau[:] = robot.model_torque(q, v, qdd_r, qd_r)
            delta_T = self._delta_T
            delta_T[:] = 0.0
            beta = self._beta  # no model error, only the disturbance's part
            beta[:] = 0.0
            kernel.robust_terms(
                tau, delta_T, beta, y, J, Jp, N, v, qd_r, *common, self._robust_task, self._null_sw
            )  # fmt: skip
        elif self.bound == "lumped":
            Y, Y0 = rm.regressors_at(q, up, um, qdd_r)
            Pi, arm, r, c, centred = self._box_map
            kernel.lumped_torque(Y, Y0, Pi, arm, r, c, centred, J, v, self._scratch, *common, tau)
        else:
            if rm.method == "models":
                M, C, G, dM, dC, dG = self._stacks
                kernel.stepped_bounds(*rm.stepped_terms(q, v), rm.centred, M, C, G, dM, dC, dG)
            else:
                M, C, G, dM, dC, dG = rm.composed(q, v)
            kernel.composed_torque(M, C, G, dM, dC, dG, J, Jdot, v, self._scratch, *common, tau)
        return tau

    def _diagnostics(self, t, ref, F, J, v, z, frob, tau) -> Diagnostics:
        """The tick's :class:`Diagnostics`, views of its fresh record and reference block."""
        m, n, st = self.m, self.n, self.state
        dt = st.interval
        d = kernel.diagnostics(self._scratch, ref, F, J, v)
        r = 5 * m
        rb = st.reaching
        assert rb is not None  # set by start()
        return Diagnostics(  # views of the fresh record d and of the fresh reference block
            float(t),
            d[:m],
            z,
            d[m : 2 * m],
            d[2 * m : 3 * m],
            d[3 * m : 4 * m],
            ref[:m],
            ref[3 * m :],
            d[4 * m : r],
            d[r : r + n],
            d[r + n : r + 2 * n],
            d[r + 2 * n : r + 3 * n],
            d[r + 3 * n : r + 4 * n],
            1.0 / math.sqrt(frob) if frob > 0 else math.inf,
            rb.t_max,
            rb.envelope_at(t - st.t0),
            dt,
            tau,  # commanded; nothing limited yet (the actuator limits replace these two when they act)
            d[r + 4 * n :],
        )

    def tick_reference(
        self, t: float, q: np.ndarray, v: np.ndarray, F: np.ndarray, diagnostics: bool
    ) -> tuple[np.ndarray, Diagnostics | None]:
        """Deprecated (until 0.3): :meth:`tick` itself. The plain numpy tick it was is now the
        tests' oracle (tests/oracles.py); the compiled tick is the one implementation.
        """
        deprecated("VSMRCController.tick_reference")
        return self.tick(t, q, v, F, diagnostics)

    def hold_integrators(self, excess: np.ndarray | None = None) -> None:
        """Anti-windup (docs/derivations.md D16): the compensator's pure integrators (the axes
        where A has a zero row and column) that this tick's integration moves deeper into the
        limit keep the z of this tick, their input set so that ż = 0 over whatever interval
        comes next; one whose integration unwinds the limit integrates (else a limit its own z
        holds never lifts). Leaky axes (A_ii < 0) are bounded by their leak.

        Args:
            excess: τ_cmd - τ (n,) [N m] (None: every pure integrator held); z acts on τ
                through the tick's own J.
        """
        hold = self._integrating
        if not hold.any():
            return
        st = self.state
        if excess is not None:
            J = self._tick_J[0]
            # the next tick's torque from this tick's Δz on axis i: -Jᵀ D F2 e_i Δz_i (through D s)
            push = -(J.T @ (self.D @ self.gains.F2)) * (st.z - st.z_prev)[None, :]
            hold = hold & (np.sign(excess) @ push > 0.0)
            if not hold.any():
                return
        z = st.z.copy()
        z[hold] = st.z_prev[hold]
        st.z = z
        u = st.u_prev.copy()
        u[hold] = -self.gains.A.dot(st.z_prev)[hold]
        st.u_prev = u

    def _zoh(self, dt: float) -> tuple[np.ndarray, np.ndarray]:
        """Φ = exp(A dt) and Γ = ∫₀^dt exp(A τ) dτ: the exact zero-order hold of eq 12 over an
        interval other than the period (the last one kept).
        """
        cached = self._zoh_cache
        if cached[0] == dt:
            return cached[1], cached[2]
        Phi, Gamma = zero_order_hold(self.gains.A, dt)
        self._zoh_cache = (dt, Phi, Gamma)
        return Phi, Gamma

    def _model_and_bounds(self, t, q, v, kinematics, reference):
        """τ̂ = M̂ q̈_r + Ĉ q̇_r + Ĝ (n,), δT (m,) for the task part and β (n,) for the
        null-space part (None if J is square), from one set of regressor calls:
        ``kinematics`` = (J, J⁺, J̇, N), ``reference`` = (q̇_r, q̈_r, ẋ_eq, ẍ_eq).
        """
        _, Jp, Jdot, N = kinematics
        qd_r, qdd_r, xd_eq, xdd_eq = reference
        unc = self.uncertainty
        if unc is None:
            tau = self.robot.model_torque(q, v, qdd_r, qd_r)
            return tau, self._zero_m, (None if N is None else np.zeros(self.n))
        rm = self._model
        assert rm is not None  # built with the uncertainty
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
            if N is None:
                delta_T = composed_task_bound(mt, Jp, Jdot, xd_eq, xdd_eq)
            else:  # the parts of q̇_r, q̈_r that eq 8 does not see (docs/derivations.md D5)
                p_xd = Jp.dot(xd_eq)
                delta_T = composed_task_bound(
                    mt, Jp, Jdot, xd_eq, xdd_eq, abs(qdd_r - Jp.dot(xdd_eq - Jdot.dot(p_xd))), abs(qd_r - p_xd)
                )
                beta = mt.dM.dot(abs(qdd_r)) + mt.dC.dot(abs(qd_r)) + mt.dG
        if unc.has_disturbance:
            df = unc.disturbance(t)
            delta_T = delta_T + abs(Jp.T).dot(df)
            if beta is not None:
                beta = beta + df
        return tau, delta_T, beta
