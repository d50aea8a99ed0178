"""The discrete-time conditions of the sampled loop and the pre-flight check (docs/derivations.md
D15): the s loop, the null-space loop and the force path, per :mod:`robust_impedance.analysis.loop_rate`'s
overview; and the check a VSMRC controller runs at its first start, registered through the
controllers' seam.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, NamedTuple, Protocol

import numpy as np
import numpy.typing as npt

from robust_impedance._checks import warn
from robust_impedance.analysis.inertia_range import InertiaRange, InertiaSample, inertia_range
from robust_impedance.arm.bounds import Uncertainty, certified_box
from robust_impedance.arm.robot import Robot
from robust_impedance.compat import keyword_form, legacy_arguments
from robust_impedance.controllers.base import Controller
from robust_impedance.controllers.impedance import CompensatorGains, DesiredImpedance
from robust_impedance.controllers.vsmrc import LoopSpec, VSMRCController, register_start_check
from robust_impedance.errors import ConfigurationError, RobustImpedanceWarning

#: Largest T ω_n of the contact impedance M_m ë + B_m ė + (K_m + K_e) e = 0 on a force axis
#: (sampled, with a one-tick-old force reading); the design keeps half of it.
CONTACT_LIMIT = 0.5


class SampledDataWarning(RobustImpedanceWarning):
    """The gains do not meet the loop-rate conditions (:func:`check`); ``report`` is the check
    (a :class:`CheckReport`, None when made without one).
    """

    report: CheckReport | None = None


@dataclass(frozen=True)
class Condition:
    """One loop-rate condition.

    Attributes:
        name: Which loop (``"s loop"``, ``"null-space loop"``, ``"force path x"``).
        value: 1/c*, c* the factor the loop's gains could be scaled by before the sampled
            loop goes unstable: below 1 it holds (with margin 1/value).
        limit: 1.
        holds: ``value < limit``.
        what: What was evaluated.
        fix: When it fails, a parameter to change and a value that would pass.
    """

    name: str
    value: float
    limit: float
    holds: bool
    what: str
    fix: str | None = None

    @property
    def ratio(self) -> float:
        """Value / limit."""
        return self.value / self.limit


class Verdict(Protocol):
    """What a report needs of a certificate of the whole loop (the loop layer's
    :class:`~robust_impedance.loop.certificate.Certificate`).
    """

    @property
    def ok(self) -> bool:
        """Whether the loop holds."""
        ...

    def text(self) -> str:
        """Lines for the terminal."""
        ...

    def to_dict(self) -> dict[str, Any]:
        """JSON-able data."""
        ...


@dataclass(frozen=True)
class CheckReport:
    """The loop-rate conditions of one controller, and the part of the box they certify.

    Attributes:
        conditions: Each condition.
        period: Control period [s]; delay: force-sensing delay [ticks].
        stiffness: Contact stiffness assumed on the force axes [N/m] (inf: rigid; None: none).
        certified: The sub-box the conditions were evaluated on, physical-ish names ->
            (lo, hi) in box coordinates (the whole box when nothing was excluded).
        inertia: The apparent-inertia range behind them.
        state_delay: Age of the joint readings q, q̇ the torque is computed from [ticks].
        certificate: The one-tick certificate of the whole loop (docs/derivations.md D19), when
            one was made (:func:`robust_impedance.studies.scenario_check.check_scenario` makes
            it): then it is the verdict, and the per-loop conditions explain it (which loop
            limits, which gain to lower).
        accuracy: The settled force error and peak motion error predicted over the certified
            box, against the design tolerance (not part of the verdict), when made.
    """

    conditions: list[Condition]
    period: float
    delay: int
    stiffness: float | None
    certified: dict[str, tuple[float, float]]
    inertia: InertiaRange
    state_delay: int = 0
    certificate: Verdict | None = None
    accuracy: Verdict | None = None

    @property
    def ok(self) -> bool:
        """The certificate's verdict when there is one; else whether every per-loop condition
        holds (and the range is not vacuous).
        """
        if self.certificate is not None:
            return bool(self.certificate.ok)
        return self.conditions_hold

    @property
    def conditions_hold(self) -> bool:
        """Whether every per-loop condition holds (and the range is not vacuous)."""
        return self.inertia.vacuous is None and all(c.holds for c in self.conditions)

    def summary(self) -> str:
        """One line: the period and which loops fail by how much (a note's text)."""
        failing = [c for c in self.conditions if not c.holds]
        what = ", ".join(f"{c.name} at {c.value:.3g}x its limit" for c in failing)
        if self.inertia.vacuous:
            what = ", ".join(filter(None, (what, f"vacuous: {self.inertia.vacuous}")))
        verdict = "hold" if self.ok else "fail"
        return f"the gains {verdict} the {self.period * 1e3:g} ms loop" + (f" ({what})" if what else "")

    def text(self) -> str:
        """A human-readable report (the CLI's and the warning's)."""
        lines = [
            f"loop-rate check at T = {self.period * 1e3:g} ms, force reading {self.delay} tick(s) old"
            + (f", joint readings {self.state_delay} tick(s) old" if self.state_delay else "")
            + ("" if self.stiffness is None else f", contact stiffness {self.stiffness:g} N/m")
            + ":"
        ]
        if self.certificate is not None:
            lines.append("  " + self.certificate.text().replace("\n", "\n  "))
        if self.accuracy is not None:
            lines.append("  " + self.accuracy.text().replace("\n", "\n  "))
        if self.certificate is not None:
            lines.append("  the per-loop conditions (D15), which explain it:")
        if self.inertia.vacuous:
            lines.append(f"  VACUOUS: {self.inertia.vacuous}")
        for c in self.conditions:
            mark = "ok  " if c.holds else "FAIL"
            lines.append(f"  {mark} {c.name}: gains at {c.value:.3g} of the loop-rate limit - {c.what}")
            if c.fix:
                lines.append(f"       fix: {c.fix}")
        box = ", ".join(f"{k} in [{lo:g}, {hi:g}]" for k, (lo, hi) in self.certified.items())
        lines.append(f"  certified for: {box or 'the model only (no uncertainty)'}")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        return {
            "ok": self.ok,
            "period": self.period,
            "delay": self.delay,
            "state_delay": self.state_delay,
            "stiffness": self.stiffness,
            "vacuous": self.inertia.vacuous,
            "certified": {k: list(v) for k, v in self.certified.items()},
            "k_lo": self.inertia.k_lo,
            "k_hi": self.inertia.k_hi,
            "axis_lo": self.inertia.axis_lo.tolist(),
            "conditions_hold": self.conditions_hold,
            "certificate": None if self.certificate is None else self.certificate.to_dict(),
            "accuracy": None if self.accuracy is None else self.accuracy.to_dict(),
            "conditions": [
                {
                    "name": c.name,
                    "value": c.value,
                    "limit": c.limit,
                    "ratio": c.ratio,
                    "holds": c.holds,
                    "what": c.what,
                    "fix": c.fix,
                }
                for c in self.conditions
            ],
        }


def _stack(
    samples: Sequence[InertiaSample], constrained: Sequence[int] = ()
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(Λ⁻¹, Λ̂, Λ) of the light samples, stacked (S, m, m). With ``constrained`` task axes (a
    bilateral wall holds them), Λ⁻¹ is the constrained one, Λ⁻¹ - Λ⁻¹ Nᵀ (N Λ⁻¹ Nᵀ)⁻¹ N Λ⁻¹
    (N: those axes' rows): the arm cannot accelerate along them, and the force loops
    (the force path and the force integrator) hold the gain there (docs/derivations.md D15).
    """
    light = [s for s in samples if s.light]
    Linv = np.array([s.Lambda_inv for s in light])
    Lam = np.linalg.inv(Linv)
    if constrained and len(Linv):
        c = list(constrained)
        cols = Linv[:, :, c]
        Linv = Linv - cols @ np.linalg.inv(Linv[:, c][:, :, c]) @ np.transpose(cols, (0, 2, 1))
    return Linv, np.array([s.Lambda_hat for s in light]), Lam


def state_limit(state_delay: int = 0) -> float:
    """The largest real loop gain a of s_(k+1) = s_k - a s_(k-d) that is stable, for joint
    readings d ticks old: 2 sin(π / (2 (2d + 1))), i.e. 2, 1, 0.618, ... (docs/derivations.md
    D15). The s loop's and the null-space loop's sampling limits (T Λ⁻¹ K < 2 without delay).
    """
    d = int(state_delay)
    if d < 0:
        raise ConfigurationError(f"state_delay must be >= 0 ticks, got {state_delay!r}")
    return 2.0 * math.sin(math.pi / (2.0 * (2 * d + 1)))


def _delayed_radius(mu: np.ndarray, d: int) -> float:
    """The largest root modulus of z^(d+1) - z^d + μ over the eigenvalues μ (|1 - μ| for d = 0)."""
    if d == 0:
        return float(np.max(np.abs(1.0 - mu)))
    # the roots of every polynomial at once: the eigenvalues of its companion matrix (as np.roots)
    mu = np.asarray(mu, dtype=complex).ravel()
    if not mu.size:
        return 0.0
    C = np.zeros((mu.size, d + 1, d + 1), dtype=complex)
    C[:, 0, 0] = 1.0
    C[:, 0, d] = -mu
    C[:, np.arange(1, d + 1), np.arange(d)] = 1.0
    return float(np.max(np.abs(np.linalg.eigvals(C))))


def _s_radius(
    samples: Sequence[InertiaSample] | tuple, T: float, K: np.ndarray, Kv: np.ndarray, state_delay: int = 0
) -> float:
    """The s loop's over-gain radius: max over the samples of the loop's root modulus, for the
    eigenvalues μ of T Λ⁻¹ (K + (Λ̂ - Λ) K_v) with Re μ past the middle of the stable range
    (too much gain for the period: below 1 stable). The loop is s_(k+1) = s_k - μ s_(k-d) with
    joint readings d ticks old: |1 - μ| without delay, stable for real μ < :func:`state_limit`.
    Eigenvalues on the slow side are the loop being too slow for a heavier plant than the model
    (K below (Λ - Λ̂) K_v): inside the boundary layer that costs accuracy, not stability, since
    the switching term is bounded outside it (docs/derivations.md D15).
    """
    Linv, Lhat, Lam = samples if isinstance(samples, tuple) else _stack(samples)
    if not len(Linv):
        return 0.0
    mu = np.linalg.eigvals(T * Linv @ (K + (Lhat - Lam) @ Kv)).ravel()
    over = mu[mu.real > 0.5 * state_limit(state_delay)]
    return _delayed_radius(over, int(state_delay)) if over.size else 0.0


def _force_radius(g: float, k: float, phi: float, gamma_kfz: float, delay: int) -> float:
    """Spectral radius of the force-error loop on a stiff surface with the reading ``delay``
    ticks old (d >= 1: on a constraint the sensor reads the force under the previous torque):
    e_k = (1 - g) e_(k-d) - k z_k, z_(k+1) = φ z_k + γ K_fz e_(k-d) (docs/derivations.md D15).
    For d = 1 it is the 2 x 2 matrix [[1 - g, -k], [γ K_fz, φ]].
    """
    d = max(int(delay), 1)
    A = np.zeros((d + 1, d + 1))  # state: e_(k-1), ..., e_(k-d), z_k
    A[0, d - 1] = 1.0 - g
    A[0, d] = -k
    for i in range(1, d):
        A[i, i - 1] = 1.0
    A[d, d - 1] = gamma_kfz
    A[d, d] = phi
    return float(np.max(np.abs(np.linalg.eigvals(A))))


def _stiff_factor(stiffness: float, T: float, lam: float) -> float:
    """κ/(1 + κ), κ = K_e T² / λ: how much of the rigid-surface loop a compliant one keeps."""
    if math.isinf(stiffness):
        return 1.0
    kappa = stiffness * T * T / max(lam, 1e-12)
    return kappa / (1.0 + kappa)


@dataclass(frozen=True)
class Gains:
    """The gains the loop-rate conditions are about (a :class:`VSMRCController`'s)."""

    D: np.ndarray  # (m,) diagonal
    eps: float
    boundary_layer: np.ndarray  # (m,)
    null_damping: float
    null_boundary_layer: float


def gain_margin(radius, c_min: float = 1e-4, c_max: float = 1e4) -> tuple[float, float]:
    """(c_lo, c_hi): the factors the loop's designable gains can be scaled by, down and up,
    before its per-tick spectral radius ``radius(c)`` reaches 1 (the loop is stable for c in
    (c_lo, c_hi); a plant heavier than the model makes c_lo > 0). When c = 1 is unstable, the
    stable interval nearest it, or (inf, inf) when there is none.
    """

    def stable(c: float) -> bool:
        return radius(c) < 1.0

    def edge(inside: float, outside: float) -> float:
        for _ in range(16):  # a factor 2 bracket to 1e-5 relative
            mid = math.sqrt(inside * outside)
            inside, outside = (mid, outside) if stable(mid) else (inside, mid)
        return inside

    start = 1.0
    if not stable(start):
        grid = np.geomspace(c_min, c_max, 81)
        ok = [c for c in grid if stable(c)]
        if not ok:
            return math.inf, math.inf
        start = min(ok, key=lambda c: abs(math.log(c)))
    c = start
    while c < c_max and stable(2.0 * c):
        c *= 2.0
    hi = math.inf if c >= c_max else edge(c, 2.0 * c)
    c = start
    while c > c_min and stable(0.5 * c):
        c *= 0.5
    lo = 0.0 if c <= c_min else edge(c, 0.5 * c)
    return lo, hi


def _margin_value(lo: float, hi: float) -> float:
    """max(c_lo, 1/c_hi): below 1 exactly when the gains as given (c = 1) are stable."""
    return max(lo, 1.0 / hi if hi > 0 else math.inf)


class LoopSetting(NamedTuple):
    """The sampled loop the conditions are for.

    Attributes:
        period: The control period T [s].
        delta_T_max: The largest δT per task axis (m,) [N].
        beta_max: The largest null-space bound β (n,) [N m].
        delay: Age of the force reading [ticks].
        stiffness: The contact stiffness of the force path [N/m] (None: no contact; inf: rigid).
        constrained: Task axes a bilateral wall holds (the s loop is the constrained one there).
        state_delay: Age of the joint readings [ticks] (the s and null-space loops).
    """

    period: float
    delta_T_max: np.ndarray
    beta_max: npt.ArrayLike = 0.0
    delay: int = 1
    stiffness: float | None = None
    constrained: Sequence[int] = ()
    state_delay: int = 0


_LEGACY_CONDITIONS = ("irange", "impedance", "comp", "gains", *LoopSetting._fields)


def _conditions_is_new(args: tuple, kwargs: dict) -> bool:
    return (len(args) == 5 and isinstance(args[4], LoopSetting)) or isinstance(kwargs.get("loop"), LoopSetting)


def _conditions_translate(args: tuple, kwargs: dict) -> tuple[tuple, dict]:
    given = legacy_arguments("conditions", _LEGACY_CONDITIONS, args, kwargs)
    head = tuple(given.pop(k) for k in ("irange", "impedance", "comp", "gains"))
    return (*head, LoopSetting(**given)), {}


@keyword_form(
    "conditions(irange, impedance, comp, gains, period, delta_T_max, ...)", _conditions_is_new, _conditions_translate
)
def conditions(
    irange: InertiaRange, impedance: DesiredImpedance, comp: CompensatorGains, gains: Gains, loop: LoopSetting
) -> list[Condition]:
    """The loop-rate conditions (docs/derivations.md D15) for given gains. Each condition's
    value is 1/c*, c* the factor its loop's gains could be scaled by before the sampled loop
    goes unstable (:func:`gain_margin`): below 1 it holds, with margin 1/value. ``loop``: the
    period, the bounds, the readings' ages, the contact and the constrained axes
    (:class:`LoopSetting`). The 0.1 form with those as arguments still works (deprecated).
    """
    out, K = _s_loop(irange, comp, gains, loop)
    out += _null_loop(irange, gains, loop)
    if loop.stiffness is not None:
        for f in impedance.force_axes or ():
            out += _force_axis(f, irange, impedance, comp, gains, loop, K)
    return out


def _s_loop(
    irange: InertiaRange, comp: CompensatorGains, gains: Gains, loop: LoopSetting
) -> tuple[list[Condition], np.ndarray]:
    """The s loop's condition per task axis, and the total gain K it is about."""
    T, constrained, state_delay = loop.period, loop.constrained, loop.state_delay
    out: list[Condition] = []
    layer = np.asarray(gains.boundary_layer, dtype=float)
    push = np.asarray(loop.delta_T_max, dtype=float) + gains.eps
    Kv = comp.F1 + comp.F2 @ comp.Kvz
    if np.any((layer == 0) & (push > 0)):
        axes = np.flatnonzero((layer == 0) & (push > 0)).tolist()
        out.append(
            Condition(
                "s loop",
                math.inf,
                1.0,
                False,
                f"pure sign switching (boundary layer 0) on axes {axes} chatters at the loop rate",
                "give every axis a boundary layer > 0 (design = 'auto' picks one)",
            )
        )
        K = np.diag(gains.D)
    else:
        K = np.diag(gains.D + np.where(layer > 0, push / np.where(layer > 0, layer, 1.0), 0.0))
        stack = _stack(irange.samples, constrained)
        lo, hi = gain_margin(lambda c: _s_radius(stack, T, c * K, Kv, state_delay))
        value = _margin_value(lo, hi)
        fix = None
        if not value < 1.0:
            f = 0.8 * hi if hi <= 1.0 else 1.25 * lo
            if math.isfinite(f):
                fix = (
                    f"scale D and the switching gain (δT+ε)/Δ by {f:.3g}: D = {np.round(gains.D * f, 4).tolist()}, "
                    f"boundary_layer = {np.round(layer / f, 5).tolist()} (or design = 'auto')"
                )
            else:
                fix = (
                    "no scaling of D and (δT+ε)/Δ holds every plant: certify a smaller box, shorten the period, "
                    "or lower F1 + F2 K_vz (the (Λ̂ - Λ) K_v part of K_eff does not scale)"
                )
        n_s = sum(smp.light for smp in irange.samples)
        out.append(
            Condition(
                "s loop",
                value,
                1.0,
                value < 1.0,
                ("ρ(I - T Λ⁻¹ K_eff) < 1" if not state_delay else f"s_k+1 = s_k - T Λ⁻¹ K_eff s_k-{state_delay} stable")
                + f" over {n_s} plant/configuration samples, "
                f"K_eff = D + (δT+ε)/Δ + (Λ̂ - Λ) K_v ("
                + (f"stable for gains scaled by {lo:.3g} to {hi:.3g}" if math.isfinite(lo) else "no scaling is stable")
                + ")",
                fix,
            )
        )
    return out, K


def _null_loop(irange: InertiaRange, gains: Gains, loop: LoopSetting) -> list[Condition]:
    """The null-space loop's condition of a redundant arm (none for a square one)."""
    T, state_delay = loop.period, loop.state_delay
    if math.isnan(irange.null_lo):
        return []
    beta = np.asarray(loop.beta_max, dtype=float)
    layer_n = gains.null_boundary_layer

    def null_gain(smp: InertiaSample) -> float:  # T λ_max(Zᵀ M⁻¹ Z Zᵀ K_N Z), K_N = D_N + diag(β)/Δ_N
        assert smp.null_basis is not None and smp.null_inv is not None
        Z = smp.null_basis
        KN = gains.null_damping * np.eye(Z.shape[1])
        if layer_n > 0:
            KN = KN + Z.T @ (np.broadcast_to(beta, (Z.shape[0],))[:, None] * Z) / layer_n
        return float(np.max(np.abs(np.linalg.eigvals(T * smp.null_inv @ KN))))

    worst = max(null_gain(smp) for smp in irange.samples if smp.light and smp.null_basis is not None)
    cn = state_limit(state_delay) / worst if worst > 0 else math.inf
    fix = None
    if not cn > 1.0:
        f = 0.8 * cn
        fix = (
            f"scale D_N and β/Δ_N by {f:.3g}: null_damping = {gains.null_damping * f:.4g}, "
            f"null_boundary_layer = {layer_n / f:.4g} (or design = 'auto')"
        )
    return [
        Condition(
            "null-space loop",
            1.0 / cn,
            1.0,
            cn > 1.0,
            f"T λ_max(Zᵀ M⁻¹ Z · Zᵀ (D_N + β/Δ_N) Z) < {state_limit(state_delay):.3g} over the null space Z of J",
            fix,
        )
    ]


def _contact_sampling(f: int, impedance: DesiredImpedance, loop: LoopSetting) -> Condition:
    """The contact impedance's own sampling on force axis f: T ω_n < :data:`CONTACT_LIMIT`."""
    T, delay, stiffness = loop.period, loop.delay, loop.stiffness
    assert stiffness is not None
    wT = T * math.sqrt((stiffness + impedance.Km[f, f]) / impedance.Mm[f, f])
    fix_c = None
    if not wT < CONTACT_LIMIT:
        s_need = (
            stiffness / (impedance.Mm[f, f] * ((0.8 * CONTACT_LIMIT / T) ** 2) - impedance.Km[f, f])
            if (0.8 * CONTACT_LIMIT / T) ** 2 * impedance.Mm[f, f] > impedance.Km[f, f]
            else math.inf
        )
        fix_c = f"raise M_m on axis {f} by {s_need:.3g}x (B_m and K_m with it), or design = 'auto'"
    return Condition(
        f"contact sampling axis {f}",
        wT / CONTACT_LIMIT,
        1.0,
        wT < CONTACT_LIMIT,
        f"T sqrt((K_e + K_m)/M_m) = {wT:.3g} < {CONTACT_LIMIT} (the contact's impedance "
        + (
            "sampled with a one-tick-old force)"
            if delay <= 1
            else f"sampled: the limit is a one-tick-old force's, this reading is {delay} ticks old; "
            "the certificate decides)"
        ),
        fix_c,
    )


def _force_axis(
    f: int,
    irange: InertiaRange,
    impedance: DesiredImpedance,
    comp: CompensatorGains,
    gains: Gains,
    loop: LoopSetting,
    K: np.ndarray,
) -> list[Condition]:
    """The force path's conditions on force axis f: the contact's sampling, the feed-through,
    the compensator's integral of the force error.
    """
    T, delay, stiffness = loop.period, loop.delay, loop.stiffness
    assert stiffness is not None
    layer = np.asarray(gains.boundary_layer, dtype=float)
    A_d = np.diag(comp.A)
    out: list[Condition] = []
    g = k = 0.0
    for smp in irange.samples:
        if not smp.light:
            continue
        c_ = _stiff_factor(stiffness, T, 1.0 / smp.Lambda_inv[f, f])
        g = max(g, c_ * float((smp.Lambda_hat @ comp.F2 @ comp.Kfz)[f, f]))
        k = max(k, c_ * float(K[f, f] * comp.F2[f, f]))
    phi = math.exp(A_d[f] * T)
    gk = (T if A_d[f] == 0 else (phi - 1.0) / A_d[f]) * float(comp.Kfz[f, f])
    # the feed-through alone (K apart: the next condition): e_k = (1 - g) e_(k-d), stable
    # while |1 - g| < 1 whatever the delay: M_m could be divided by c* = 2/g
    cf = 2.0 / g if g > 0 else math.inf
    fix = None
    if not cf > 1.0:
        scale = 1.0 / (0.8 * cf)
        fix = (
            f"raise M_m on this axis by {scale:.3g}x (to {impedance.Mm[f, f] * scale:.4g}, "
            f"B_m and K_m with it) or design = 'auto'"
        )
    if math.isfinite(stiffness):
        out.append(_contact_sampling(f, impedance, loop))
    out.append(
        Condition(
            f"force path axis {f}",
            1.0 / cf,
            1.0,
            cf > 1.0,
            f"e_k = (1 - g) e_(k-{max(delay, 1)}) - K z_k stable, g = Λ̂/M_m <= {g:.3g}",
            fix,
        )
    )
    # the compensator's integral of the force error fed back through K: a gain limit
    _, ck = gain_margin(lambda c, g=g, k=k, p=phi, gk=gk: _force_radius(g, c * k, p, gk, delay))
    fix_k = None
    if not ck > 1.0:
        fk = 0.8 * ck
        fix_k = (
            f"scale D and the switching gain (δT+ε)/Δ on axis {f} by {fk:.3g}: D = {gains.D[f] * fk:.4g}, "
            f"boundary_layer = {layer[f] / fk if layer[f] > 0 else 0.0:.4g} (or design = 'auto')"
        )
    out.append(
        Condition(
            f"force integrator axis {f}",
            1.0 / ck,
            1.0,
            ck > 1.0,
            f"the same loop with K = D + (δT+ε)/Δ <= {k:.4g} on the axis "
            f"(K γ K_fz against g: the compensator's integral of the force error)",
            fix_k,
        )
    )
    return out


# ---------------------------------------------------------------------- check
def controller_gains(spec: LoopSpec | VSMRCController) -> Gains:
    """The :class:`Gains` of a VSMRC controller (its :class:`LoopSpec`, or the controller)."""
    spec = as_spec(spec)
    return Gains(spec.D.copy(), spec.eps, spec.boundary_layer.copy(), spec.null_damping, spec.null_boundary_layer)


def as_spec(what: LoopSpec | Controller) -> LoopSpec:
    """The :class:`LoopSpec` of ``what`` (a spec, or a controller's own: :meth:`Controller.loop_spec`).

    Raises:
        ConfigurationError: anything else (the loop-rate conditions are VSMRC's).
    """
    if isinstance(what, LoopSpec):
        return what
    spec = what.loop_spec() if isinstance(what, Controller) else None
    if spec is not None:
        return spec
    raise ConfigurationError(
        f"the loop-rate check is for a VSMRC controller or its LoopSpec, not {type(what).__name__}"
    )


def _certified_range(
    model: Robot,
    uncertainty: Uncertainty | None,
    configurations: Sequence[npt.ArrayLike],
    box: tuple[np.ndarray, np.ndarray] | None,
):
    """The inertia range of the box (or ``box``), or of the box without its massless corners
    when the whole is vacuous; with the sub-box's description.
    """
    sub, names = certified_box(uncertainty, box)
    irange = inertia_range(model, uncertainty, configurations, box=sub)
    if irange.vacuous and uncertainty is not None and sub is not None:
        # a massless corner has no gain set: the per-loop conditions take the box with each
        # mass interval from 0 raised to 5 % of its upper end (the certificate cuts the corner)
        lo, hi = sub[0].copy(), sub[1]
        for i, name in enumerate(uncertainty.names):
            if name.endswith((".mass", ".m")) and lo[i] <= 0.0 < hi[i]:
                lo[i] = 0.05 * hi[i]
        sub, names = certified_box(uncertainty, (lo, hi))
        irange = inertia_range(model, uncertainty, configurations, box=sub)
    return irange, names


def check(
    ctl: LoopSpec | Controller,
    configurations: Sequence[npt.ArrayLike],
    delta_T_max: npt.ArrayLike,
    beta_max: npt.ArrayLike = 0.0,
    delay: int | None = None,
    stiffness: float | None = None,
    box: tuple[np.ndarray, np.ndarray] | None = None,
    state_delay: int | None = None,
) -> CheckReport:
    """The loop-rate conditions of a VSMRC controller at its period (docs/derivations.md D15).

    Args:
        ctl: The controller, or its :class:`LoopSpec`.
        configurations: Configurations (n,) [rad] to certify (the start, and any the run visits).
        delta_T_max: The largest δT per task axis [N] the run will see (a nominal run's, say).
        beta_max: The largest joint-space bound β [N m] along the run, per joint (n,) or one
            number (redundant arms: the null-space switching gain).
        delay: Age of the force reading [ticks] (default: the controller's ``reading_ages``).
        stiffness: Contact stiffness on the force axes [N/m] (``math.inf``: rigid; None: no contact).
        box: The sub-box of θ to certify (default :func:`certified_box`).
        state_delay: Age of the joint readings q, q̇ [ticks] (the s and null-space loops;
            default: the controller's ``reading_ages``).
    """
    spec = as_spec(ctl)
    ages = spec.reading_ages
    delay = ages[0] if delay is None else delay
    state_delay = ages[1] if state_delay is None else state_delay
    if box is None:
        box = spec.certify_box
    irange, names = _certified_range(spec.robot, spec.uncertainty, configurations, box)
    loop = LoopSetting(
        spec.period,
        np.broadcast_to(np.asarray(delta_T_max, dtype=float), (spec.m,)),
        np.asarray(beta_max, dtype=float),
        delay,
        stiffness,
        spec.constrained_axes,
        state_delay,
    )
    conds = conditions(irange, spec.impedance, spec.gains, controller_gains(spec), loop)
    return CheckReport(conds, spec.period, delay, stiffness, names, irange, state_delay)


# ---------------------------------------------------------------------- design


def start_check(
    ctl: LoopSpec | VSMRCController, q: np.ndarray, delta_T: np.ndarray, strict: bool | str
) -> CheckReport | None:
    """The check a VSMRC controller runs once, when a run starts: at the start configuration
    with the bound there. When a condition fails: warns (:class:`SampledDataWarning`); with
    ``strict`` True raises :class:`ConfigurationError`; with ``"note"`` (the
    configuration expects the failure) only returns the report. ``robust-impedance check``
    sizes the bound along the whole run and is the one to trust.
    """
    report = check(ctl, [q], delta_T)  # at the controller's reading ages
    if report.ok or strict == "note":
        return report
    text = report.text()
    if strict is True:
        raise ConfigurationError(f"the controller's gains fail the loop-rate conditions:\n{text}")
    warning = SampledDataWarning(f"the controller's gains fail the loop-rate conditions:\n{text}")
    warning.report = report
    warn(warning, SampledDataWarning)
    return report


# the controllers sit below this layer: the check they run at their first start is registered from here
register_start_check(start_check)
