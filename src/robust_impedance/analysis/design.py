"""The gain design for the loop rate (docs/derivations.md D15): D, ε, Δ, D_N, Δ_N (and M_m on the
force axes when the force path needs it) for the period, the box, the delay and the contact;
and the scale that fits the readings' noise to a torque-rate limit (D22).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt

from robust_impedance._checks import as_matrix, number, whole
from robust_impedance._config import setting
from robust_impedance.analysis.conditions import (
    CONTACT_LIMIT,
    CheckReport,
    Gains,
    LoopSetting,
    Verdict,
    _certified_range,
    _s_radius,
    _stack,
    _stiff_factor,
    conditions,
    gain_margin,
    state_limit,
)
from robust_impedance.arm.bounds import Uncertainty, sub_box
from robust_impedance.arm.robot import Robot
from robust_impedance.compat import keyword_form, legacy_arguments
from robust_impedance.controllers.impedance import DesiredImpedance, compensator_gains
from robust_impedance.controllers.vsmrc import VSMRCController
from robust_impedance.errors import ConfigurationError


@dataclass(frozen=True)
class Design:
    """Gains designed for the loop rate (:func:`design`).

    Attributes:
        gains: D, ε, Δ, D_N, Δ_N.
        mass_scale: Factor applied to M_m (and B_m, K_m) per task axis (1 where unchanged).
        report: The check of the designed gains.
        axis_gain: The total gain K_i = D_i + (δT_i + ε)/Δ_i chosen per axis [N s/m].
        scale: The factor the whole loop's certificate scaled the per-loop design by (1: none;
            docs/derivations.md D19).
        certificate: That certificate, of the gains times its gain margin (None: not made).
    """

    gains: Gains
    mass_scale: np.ndarray
    report: CheckReport
    axis_gain: np.ndarray
    scale: float = 1.0
    certificate: Verdict | None = None

    def scaled(self, c: float, certificate: Verdict | None = None) -> Design:
        """The design with its gains scaled by c (D, D_N × c; Δ, Δ_N ÷ c; ε unchanged)."""
        g = self.gains
        gains = Gains(g.D * c, g.eps, g.boundary_layer / c, g.null_damping * c, g.null_boundary_layer / c)
        return replace(self, gains=gains, axis_gain=self.axis_gain * c, scale=self.scale * c, certificate=certificate)

    def to_dict(self) -> dict[str, Any]:
        """The designed values, as scenario ``[controller]`` keys (plus the M_m scale)."""
        g = self.gains
        return {
            "D": g.D.tolist(),
            "eps": g.eps,
            "boundary_layer": g.boundary_layer.tolist(),
            "null_damping": g.null_damping,
            "null_boundary_layer": g.null_boundary_layer,
            "Mm_scale": self.mass_scale.tolist(),
        }


class RateFit(NamedTuple):
    """How a controller's torque noise fits a torque-rate limit (:func:`rate_limit_scale`).

    Attributes:
        scale: The largest c in (0, 1] of the designable gains (:meth:`VSMRCController.scaled`)
            whose per-tick torque noise fits (1: the gains as they are; 0: none does, the
            readings' noise alone takes the whole limit).
        joint: The joint that sets it.
        step: Its torque step, ``sigmas`` standard deviations, at that c [N m].
        allowed: The rate limit times the period there [N m].
    """

    scale: float
    joint: int
    step: float
    allowed: float


def rate_limit_scale(
    controller: VSMRCController,
    q: npt.ArrayLike,
    rate: npt.ArrayLike,
    velocity_noise: float,
    force_noise: npt.ArrayLike,
    sigmas: float = 3.0,
) -> RateFit:
    """The gain scale at which the torque the readings' noise makes fits a torque-rate limit
    (docs/derivations.md D22): per joint, ``sigmas`` standard deviations of the tick-to-tick
    torque change caused by independent noise on q̇ (σ_v [rad/s] on every joint) and on F
    (``force_noise`` (m,) [N, N m]) stay within ``rate`` (n,) [N m/s] × the period.

    The tick's response to the readings is linear inside the boundary layers
    (:meth:`VSMRCController.in_layer`) and affine in the gain scale c (D and the switching
    gains scale with c, the model terms and the force feedback do not): G(c) = G₀ + c G₁,
    found by finite differences of the tick at q at rest, at c = 1 and c = 1/2. The
    tick-to-tick change of independent noise has twice its variance, so the step's variance on
    joint j is 2 Σ_k (σ_k G(c)_jk)², and c is the largest in (0, 1] that fits every joint.
    """
    n, m = controller.n, controller.m
    q = np.asarray(q, dtype=float)
    rate = np.broadcast_to(np.asarray(rate, dtype=float), (n,))
    sig = np.r_[np.full(n, float(velocity_noise)), np.broadcast_to(np.asarray(force_noise, dtype=float), (m,))]
    allowed = rate * controller.period

    def response(c: float) -> np.ndarray:
        """∂τ/∂(q̇, F) (n, n + m) of the first tick at q, at rest, with the gains × c."""
        ctl = controller.scaled(c)
        ctl.torque_limit = ctl.torque_rate_limit = None
        out = np.empty((n, n + m))
        h = 1e-6
        with ctl.in_layer():
            ctl.reset(0.0, q, np.zeros(n))
            start = ctl.snapshot()
            base = ctl.compute(controller.period, q, np.zeros(n), np.zeros(m))
            for k in range(n + m):
                x = np.zeros(n + m)
                x[k] = h
                ctl.restore(start)
                out[:, k] = (ctl.compute(controller.period, q, x[:n], x[n:]) - base) / h
        return out

    at_one = response(1.0)
    G1 = 2.0 * (at_one - response(0.5))
    G0 = at_one - G1

    def fit(c: float) -> RateFit:
        steps = sigmas * np.sqrt(2.0 * (((G0 + c * G1) * sig) ** 2).sum(axis=1))
        j = int(np.argmax(steps / allowed))
        return RateFit(c, j, float(steps[j]), float(allowed[j]))

    def fits(c: float) -> bool:
        f = fit(c)
        return f.step <= f.allowed

    if fits(1.0):
        return fit(1.0)
    if not fits(0.0):
        return fit(0.0)._replace(scale=0.0)
    # each joint's step is the norm of an affine function of c, convex: the c that fit are an
    # interval holding 0, and bisection finds its end
    lo, hi = 0.0, 1.0
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if fits(mid) else (lo, mid)
    return fit(lo)


def scaled_impedance(impedance: DesiredImpedance, scale: np.ndarray) -> DesiredImpedance:
    """The impedance with M_m, B_m and K_m scaled per axis (same time constants, slower force
    response): how the design makes the force path stable on stiff contact.
    """
    S = np.diag(np.sqrt(scale))
    return replace(impedance, Mm=S @ impedance.Mm @ S, Bm=S @ impedance.Bm @ S, Km=S @ impedance.Km @ S)


@dataclass(frozen=True, eq=False)
class DesignConfig:
    """What a gain design is for (docs/derivations.md D15): the compensator, the loop, the
    margins and the noise; and, for the design by simulation
    (:func:`~robust_impedance.studies.designed.design_and_controller`), its sizing run and the
    whole loop's certificate. The analysis's :func:`design` reads the first group.

    Attributes:
        A, F1, F2: The compensator's matrices of eq 16 (a number, m numbers or (m, m)).
        period: The control period T [s].
        delay: Age of the force reading [ticks] (>= 1).
        state_delay: Age of the joint readings q, q̇ the torque is computed from [ticks]: the s
            loop's limit falls from T Λ⁻¹ K < 2 to < 1 for a tick (:func:`state_limit`).
        margin: Fraction of the loop-rate limits to use, in (0, 1].
        damping_share: Share of the total gain K given to D (the rest to the switching), in (0, 1).
        stiffness: The contact stiffness the force path is designed for [N/m]: a number,
            ``math.inf`` (a contact that acts as a constraint within a tick), None (no contact),
            or ``"environment"`` (the design by simulation takes the environment's).
        certify: The sub-box to design for (:func:`~robust_impedance.arm.bounds.sub_box`'s
            spec, or its (lo, hi)); None: the box without its massless corners.
        constrained: Task axes a bilateral wall holds (None: the design by simulation takes
            the environment's; the analysis: none).
        velocity_noise: σ of the joint velocity readings [rad/s]: on a bilateral wall's
            normal K σ_v ‖J_f‖ is kept below ``force_noise`` [N].
        force_noise: That force noise allowance [N].
        q0: The sizing run's start configuration (n,) [rad] (the design by simulation needs it).
        v0: Its start velocity (n,) [rad/s] (None: at rest).
        duration: Length of the sizing run [s].
        substeps: Plant RK4 steps per period in the sizing run's and the certificate's plants.
        gain_margin: The whole loop's certificate (D19) must hold with the designed gains times
            this (None: the per-loop design only).
        no_robust: Without the robust term (T_d = ε = 0), for comparison.
        rate_fit: (torque-rate limit (n,) [N m/s], σ_v [rad/s], σ_F (m,) [N, N m], σ count):
            scale the gains until the noise's torque steps fit the rate limit (D22); None: not.
        controller: The designed controller's other configuration (fields of
            :class:`~robust_impedance.controllers.vsmrc_config.VSMRCConfig` other than the
            designed gains: ``bound``, ``z0``, ``torque_limit``, ...).
    """

    A: npt.ArrayLike = setting(doc="the compensator's A (eq 16)")
    F1: npt.ArrayLike = setting(0.0, doc="the compensator's F1 (eq 13)")
    F2: npt.ArrayLike = setting(1.0, doc="the compensator's F2 (eq 13)")
    period: float = setting(1e-3, doc="control period", unit="s", range="> 0")
    delay: int = setting(1, doc="force reading age", unit="ticks", range=">= 1")
    state_delay: int = setting(0, doc="joint reading age", unit="ticks", range=">= 0")
    margin: float = setting(0.8, doc="fraction of the loop-rate limits used", range="(0, 1]")
    damping_share: float = setting(0.5, doc="share of the gain given to D", range="(0, 1)")
    stiffness: float | str | None = setting("environment", doc="contact stiffness designed for", unit="N/m")
    certify: Any = setting(None, doc="the sub-box designed for")
    constrained: tuple[int, ...] | None = setting(None, doc="task axes a bilateral wall holds")
    velocity_noise: float = setting(0.0, doc="σ of the joint velocity readings", unit="rad/s", range=">= 0")
    force_noise: float = setting(0.25, doc="the contact-force noise allowed", unit="N", range="> 0")
    q0: npt.ArrayLike | None = setting(None, doc="the sizing run's start", unit="rad")
    v0: npt.ArrayLike | None = setting(None, doc="the sizing run's start velocity", unit="rad/s")
    duration: float = setting(1.0, doc="length of the sizing run", unit="s", range="> 0")
    substeps: int = setting(2, doc="plant RK4 steps per period", range=">= 1")
    gain_margin: float | None = setting(1.25, doc="the certificate's gain margin", range="> 1 or None")
    no_robust: bool = setting(False, doc="without the robust term")
    rate_fit: tuple | None = setting(None, doc="fit the noise's torque steps to a rate limit (D22)")
    controller: Mapping[str, Any] = setting(doc="the controller's other configuration", factory=dict)

    def __post_init__(self) -> None:
        number(self.period, "period", "s", positive=True)
        whole(self.delay, "delay", 1, unit="ticks")
        whole(self.state_delay, "state_delay", 0, unit="ticks")
        if not 0 < number(self.margin, "margin") <= 1:
            raise ConfigurationError(f"margin must lie in (0, 1], got {self.margin!r}")
        if not 0 < number(self.damping_share, "damping_share") < 1:
            raise ConfigurationError(f"damping_share must lie in (0, 1), got {self.damping_share!r}")
        number(self.velocity_noise, "velocity_noise", "rad/s", nonneg=True)
        number(self.force_noise, "force_noise", "N", positive=True)
        number(self.duration, "duration", "s", positive=True)
        whole(self.substeps, "substeps", 1)
        if isinstance(self.stiffness, str) and self.stiffness != "environment":
            raise ConfigurationError(f"stiffness must be a number [N/m], None or 'environment', got {self.stiffness!r}")
        if not isinstance(self.controller, Mapping):
            raise ConfigurationError(f"controller must map VSMRCConfig fields to values, got {self.controller!r:.80}")

    def compensator(self, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A, F1, F2 as (m, m) matrices."""
        return tuple(as_matrix(x, (m, m), name) for x, name in ((self.A, "A"), (self.F1, "F1"), (self.F2, "F2")))  # type: ignore[return-value]

    def replace(self, **changes: Any) -> DesignConfig:
        """A copy with ``changes`` (checked again)."""
        return replace(self, **changes)


class DesignPath(NamedTuple):
    """Where a design is sized: the configurations visited and the bounds along them."""

    configurations: Sequence[npt.ArrayLike]  # (n,) each [rad]
    delta_T_max: npt.ArrayLike  # the largest δT per task axis (m,) [N]
    beta_max: npt.ArrayLike = 0.0  # the largest null-space bound β (n,) [N m]


#: design's positional form of 0.1 (deprecated), in order.
_LEGACY_DESIGN = (
    "model", "impedance", "comp_A", "comp_F1", "comp_F2", "uncertainty", "period", "configurations",
    "delta_T_max", "beta_max", "delay", "stiffness", "box", "margin", "damping_share", "constrained",
    "velocity_noise", "force_noise", "state_delay",
)  # fmt: skip
_RENAMED = {"comp_A": "A", "comp_F1": "F1", "comp_F2": "F2", "box": "certify"}


def _design_is_new(args: tuple, kwargs: dict) -> bool:
    return (len(args) > 2 and isinstance(args[2], DesignConfig)) or isinstance(kwargs.get("config"), DesignConfig)


def _design_translate(args: tuple, kwargs: dict) -> tuple[tuple, dict]:
    given = legacy_arguments("design", _LEGACY_DESIGN, args, kwargs)
    head = [given.pop(k, None) for k in ("model", "impedance", "uncertainty")]
    path = DesignPath(given.pop("configurations"), given.pop("delta_T_max"), given.pop("beta_max", 0.0))
    fields = {_RENAMED.get(k, k): v for k, v in given.items()}
    fields.setdefault("stiffness", None)
    fields["constrained"] = tuple(fields.get("constrained") or ())
    return (head[0], head[1], DesignConfig(**fields), path, head[2]), {}


@keyword_form("design(model, impedance, comp_A, comp_F1, comp_F2, ...)", _design_is_new, _design_translate)
def design(
    model: Robot,
    impedance: DesiredImpedance,
    config: DesignConfig,
    path: DesignPath,
    uncertainty: Uncertainty | None = None,
) -> Design:
    """Gains for the loop rate (docs/derivations.md D15).

    Per task axis i, with λ_i the lightest apparent inertia along it over the (certified) box
    and the configurations, λ̂_i the model's and k_v = (F1 + F2 K_vz)_ii, the total gain is
    K_i = margin · a λ_i / T - (λ̂_i - λ_i) k_v (``margin`` of the s loop's sampling limit
    a = :func:`state_limit`: 2 for fresh joint readings, 1 for readings a tick old),
    shared as D_i = ``damping_share`` K_i and (δT_i + ε)/Δ_i = the rest, which sets Δ_i. The
    null-space gains follow the same rule with the null-space inertia. On a stiff contact the
    force axes' M_m (with B_m, K_m) is raised until the force path has the same margin. The
    whole is then checked, and scaled into the middle of its stable range if needed.

    Args:
        model: The controller's model.
        impedance: The desired impedance (its M_m, B_m, K_m may be raised on the force axes).
        config: The design's targets (:class:`DesignConfig`; its ``stiffness`` a number or None).
        path: The configurations and the bounds the gains are sized on (:class:`DesignPath`).
        uncertainty: The box (None: the model alone).

    The 0.1 form ``design(model, impedance, comp_A, comp_F1, comp_F2, uncertainty, period,
    configurations, delta_T_max, ...)`` still works, deprecated until 0.3.

    Raises:
        ConfigurationError: the (certified) box holds a plant no gain set holds at this period
            (the message says so and what to change).
    """
    if isinstance(config.stiffness, str):
        raise ConfigurationError("design needs the contact stiffness as a number [N/m] or None, not 'environment'")
    box = None if config.certify is None or uncertainty is None else sub_box(uncertainty, config.certify)
    irange, names = _certified_range(model, uncertainty, path.configurations, box)
    T = float(config.period)
    if irange.vacuous:
        raise ConfigurationError(f"no gain set holds this box at T = {config.period} s: {irange.vacuous}")
    m = impedance.dim
    dT = np.broadcast_to(np.asarray(path.delta_T_max, dtype=float), (m,)).copy()
    eps = float(max(0.02 * dT.max(), 1e-3))
    A, F1, F2 = config.compensator(m)
    imp = impedance
    comp = compensator_gains(imp, A, F1, F2)
    scale = _force_path_scale(irange, impedance, comp, config)
    if np.any(scale != 1.0):
        imp = scaled_impedance(impedance, scale)
        comp = compensator_gains(imp, A, F1, F2)
    held = list(config.constrained or ())
    K = _axis_gains(model, irange, comp, config, held, path.configurations)
    share = config.damping_share
    null_damping, null_layer = _null_gains(irange, config, path.beta_max)

    def gains_of(K: np.ndarray) -> Gains:
        return Gains(share * K, eps, (dT + eps) / ((1.0 - share) * K), null_damping, null_layer)

    loop = LoopSetting(T, dT, path.beta_max, config.delay, config.stiffness, held, config.state_delay)
    gains = gains_of(K)
    conds = conditions(irange, imp, comp, gains, loop)
    if config.stiffness is not None:  # the force integrator's gain limit on each force axis, with the margin
        cut = np.ones(m)
        for c_ in conds:
            if c_.name.startswith("force integrator axis ") and c_.value > config.margin:
                cut[int(c_.name.rsplit(" ", 1)[1])] = config.margin / c_.value
        if np.any(cut < 1.0):
            K = K * cut
            gains = gains_of(K)
            conds = conditions(irange, imp, comp, gains, loop)
    s_loop = next(c for c in conds if c.name == "s loop")
    if not s_loop.holds:  # the full matrix loop: scale into its stable range
        c = _stable_scale(irange, comp, gains, dT, held, T, config.state_delay)
        gains = Gains(gains.D * c, eps, gains.boundary_layer / c, null_damping, null_layer)
        K = K * c
        conds = conditions(irange, imp, comp, gains, loop)
    report = CheckReport(conds, T, config.delay, config.stiffness, names, irange, config.state_delay)
    return Design(gains, scale, report, K)


def _null_gains(irange: Any, config: DesignConfig, beta_max: npt.ArrayLike) -> tuple[float, float]:
    """D_N and Δ_N: the s loop's rule with the null-space inertia (the defaults when there is none)."""
    if math.isnan(irange.null_lo):
        return 10.0, 0.05
    share = config.damping_share
    KN = config.margin * state_limit(config.state_delay) * irange.null_lo / float(config.period)
    return share * KN, max(float(np.max(beta_max)), 1e-6) / ((1.0 - share) * KN)


def _force_path_scale(irange: Any, impedance: DesiredImpedance, comp: Any, config: DesignConfig) -> np.ndarray:
    """The M_m scale per task axis the force path needs on a stiff contact (1: none)."""
    scale = np.ones(impedance.dim)
    stiffness, T, margin = config.stiffness, float(config.period), config.margin
    if stiffness is None:
        return scale
    assert not isinstance(stiffness, str)
    for f in impedance.force_axes or ():
        g = max(
            float((smp.Lambda_hat @ comp.F2 @ comp.Kfz)[f, f]) * _stiff_factor(stiffness, T, 1.0 / smp.Lambda_inv[f, f])
            for smp in irange.samples
            if smp.light
        )
        if g > margin:  # (1 - g) e: deadbeat at g = 1, unstable at 2; keep g <= margin
            scale[f] = g / margin
        if math.isfinite(stiffness):  # the contact's own sampling: T ω_n <= CONTACT_LIMIT / 2
            Mf, Kf_ = impedance.Mm[f, f], impedance.Km[f, f]
            room = (0.5 * CONTACT_LIMIT / T) ** 2 - Kf_ / Mf  # ω_n² = (K_e/s + K_m)/M_m after scaling by s
            need = stiffness / (Mf * room) if room > 0 else math.inf
            scale[f] = max(scale[f], need)
    return scale


def _axis_gains(
    model: Robot, irange: Any, comp: Any, config: DesignConfig, held: list[int], configurations: Sequence[Any]
) -> np.ndarray:
    """The total gain K per task axis (the s loop's sampling limit with the margin)."""
    T = float(config.period)
    Kv = np.diag(comp.F1 + comp.F2 @ comp.Kvz)
    lam_hat = np.min([1.0 / np.diag(np.linalg.inv(smp.Lambda_hat)) for smp in irange.samples], axis=0)
    lam = irange.axis_lo.copy()
    lam[held] = lam_hat[held]  # a bilateral wall holds these axes: the force loops size them (below)
    a = state_limit(config.state_delay)
    K = config.margin * a * lam / T - np.maximum(lam_hat - lam, 0.0) * np.maximum(Kv, 0.0)
    if config.velocity_noise > 0 and held:  # on a constraint, K s is the contact force: K σ_v ‖J_f‖ <= σ_F
        zeros = np.zeros(model.n)
        rows = max(
            float(np.max(np.linalg.norm(model.terms(np.asarray(q), zeros).J[held], axis=1))) for q in configurations
        )
        K[held] = np.minimum(K[held], config.force_noise / (config.velocity_noise * max(rows, 1e-12)))
    if np.any(K <= 0):
        bad = np.flatnonzero(K <= 0).tolist()
        raise ConfigurationError(
            f"no gain set holds the lightest plants along task axes {bad} at T = {T} s (apparent inertia "
            f"{lam[bad].round(4).tolist()} kg against the model's {lam_hat[bad].round(4).tolist()}): certify a smaller "
            f"box (a heavier lower end) or shorten the period"
        )
    return K


def _stable_scale(
    irange: Any, comp: Any, gains: Gains, dT: np.ndarray, held: list[int], T: float, state_delay: int
) -> float:
    """The scale into the middle of the full matrix s loop's stable range."""
    stack, Ktot = _stack(irange.samples, held), np.diag(gains.D + (dT + gains.eps) / gains.boundary_layer)
    Kv_full = comp.F1 + comp.F2 @ comp.Kvz
    lo, hi = gain_margin(lambda c: _s_radius(stack, T, c * Ktot, Kv_full, state_delay))
    if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
        raise ConfigurationError(
            f"no scaling of the designed gains holds every plant of the box at T = {T} s: "
            f"certify a smaller box or shorten the period"
        )
    return math.sqrt(max(lo, 1e-9) * hi) if lo > 0 else 0.8 * hi
