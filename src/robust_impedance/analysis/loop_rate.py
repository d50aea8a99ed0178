"""The controller at its loop rate: the apparent-inertia range over the box, the discrete-time
conditions of the sampled loop, the pre-flight check and the gain design (docs/derivations.md
D15).

The paper's guarantee is for continuous time with an instant force reading. A real loop holds
the torque over a period T (zero-order hold) and reads the force one tick (or d ticks) late.
Three loops then have limits the continuous theorem hides:

- the **s loop** per task axis: inside the boundary layer the switching term is a linear gain,
  so Λ ṡ ≈ -K_eff s with K_eff = D + diag((δT + ε)/Δ) + (Λ̂ - Λ)(F1 + F2 K_vz), sampled:
  s⁺ = (I - T Λ⁻¹ K_eff) s, stable while its spectral radius stays below 1 for every plant of
  the box and every configuration visited;
- the **null-space loop** of a redundant arm: the same with the null-space inertia and
  K_N = D_N + β/Δ_N;
- the **force path** on stiff contact: the reading enters the torque directly and through
  ẍ_eq, so on a rigid surface the force error obeys e⁺ = (1 - g) e(k - d) - K z with
  g = Λ̂_ff / M_m,ff, and the compensator integrates it; stable while that loop's spectral
  radius stays below 1.

:func:`check` evaluates them (margins, what part of the box they certify, a fix for each that
fails); :func:`design` picks D, ε, Δ, D_N, Δ_N (and M_m on the force axes, if the force path
needs it) for the period, the box, the delay and the contact.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple, Protocol

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from robust_impedance.arm.bounds import Uncertainty, certified_box
from robust_impedance.arm.robot import Robot
from robust_impedance.controllers.base import Controller, task_inverse
from robust_impedance.controllers.impedance import CompensatorGains, DesiredImpedance, compensator_gains
from robust_impedance.controllers.vsmrc import LoopSpec, VSMRCController, register_start_check
from robust_impedance.errors import ConfigurationError, RobustImpedanceWarning

#: Largest number of box vertices enumerated exactly (beyond: a sound Weyl bound).
VERTEX_LIMIT = 256
#: Largest T ω_n of the contact impedance M_m ë + B_m ė + (K_m + K_e) e = 0 on a force axis
#: (sampled, with a one-tick-old force reading); the design keeps half of it.
CONTACT_LIMIT = 0.5


class SampledDataWarning(RobustImpedanceWarning):
    """The gains do not meet the loop-rate conditions (:func:`check`)."""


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
        free = np.flatnonzero(hi > lo)
        if 2 ** len(free) > vertex_limit:
            method = "weyl"
    for q in qs:
        J, M_hat = _model_terms(model, q)
        inv = task_inverse(J, 1e-9)
        Lambda_hat = np.linalg.inv(J @ np.linalg.solve(M_hat, J.T))
        if uncertainty is None:
            mats: list[tuple[np.ndarray | None, np.ndarray]] = [(None, M_hat)]
        else:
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
                mats = [(th, M_c + dM @ (th - center)) for th in verts]
            else:  # Weyl: M(θ) within M_c ± ‖δM‖₂ I for θ in the box
                r_ = np.maximum(np.abs(hi - center), np.abs(lo - center))
                spread = float(np.linalg.norm(np.abs(dM) @ r_, 2))
                mats = [(None, M_c - spread * np.eye(model.n)), (None, M_c + spread * np.eye(model.n))]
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


# ---------------------------------------------------------------------- the conditions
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


def conditions(
    irange: InertiaRange,
    impedance: DesiredImpedance,
    comp: CompensatorGains,
    gains: Gains,
    period: float,
    delta_T_max: np.ndarray,
    beta_max: npt.ArrayLike,
    delay: int = 1,
    stiffness: float | None = None,
    constrained: Sequence[int] = (),
    state_delay: int = 0,
) -> list[Condition]:
    """The loop-rate conditions (docs/derivations.md D15) for given gains. Each condition's
    value is 1/c*, c* the factor its loop's gains could be scaled by before the sampled loop
    goes unstable (:func:`gain_margin`): below 1 it holds, with margin 1/value. ``constrained``:
    task axes a bilateral wall holds (the s loop is the constrained one there).
    ``state_delay``: age of the joint readings [ticks] (the s and null-space loops).
    """
    T = period
    out: list[Condition] = []
    layer = np.asarray(gains.boundary_layer, dtype=float)
    push = np.asarray(delta_T_max, dtype=float) + gains.eps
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
    if not math.isnan(irange.null_lo):
        beta = np.asarray(beta_max, dtype=float)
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
        out.append(
            Condition(
                "null-space loop",
                1.0 / cn,
                1.0,
                cn > 1.0,
                f"T λ_max(Zᵀ M⁻¹ Z · Zᵀ (D_N + β/Δ_N) Z) < {state_limit(state_delay):.3g} over the null space Z of J",
                fix,
            )
        )
    if stiffness is not None:
        A_d = np.diag(comp.A)
        for f in impedance.force_axes or ():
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
                wT = T * math.sqrt((stiffness + impedance.Km[f, f]) / impedance.Mm[f, f])
                fix_c = None
                if not wT < CONTACT_LIMIT:
                    s_need = (
                        stiffness / (impedance.Mm[f, f] * ((0.8 * CONTACT_LIMIT / T) ** 2) - impedance.Km[f, f])
                        if (0.8 * CONTACT_LIMIT / T) ** 2 * impedance.Mm[f, f] > impedance.Km[f, f]
                        else math.inf
                    )
                    fix_c = f"raise M_m on axis {f} by {s_need:.3g}x (B_m and K_m with it), or design = 'auto'"
                out.append(
                    Condition(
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
                )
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
    conds = conditions(
        irange,
        spec.impedance,
        spec.gains,
        controller_gains(spec),
        spec.period,
        np.broadcast_to(np.asarray(delta_T_max, dtype=float), (spec.m,)),
        np.asarray(beta_max, dtype=float),
        delay,
        stiffness,
        spec.constrained_axes,
        state_delay,
    )
    return CheckReport(conds, spec.period, delay, stiffness, names, irange, state_delay)


# ---------------------------------------------------------------------- design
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


def design(
    model: Robot,
    impedance: DesiredImpedance,
    comp_A: np.ndarray,
    comp_F1: np.ndarray,
    comp_F2: np.ndarray,
    uncertainty: Uncertainty | None,
    period: float,
    configurations: Sequence[npt.ArrayLike],
    delta_T_max: npt.ArrayLike,
    beta_max: npt.ArrayLike = 0.0,
    delay: int = 1,
    stiffness: float | None = None,
    box: tuple[np.ndarray, np.ndarray] | None = None,
    margin: float = 0.8,
    damping_share: float = 0.5,
    constrained: Sequence[int] = (),
    velocity_noise: float = 0.0,
    force_noise: float = 0.25,
    state_delay: int = 0,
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

    Raises:
        ConfigurationError: the (certified) box holds a plant no gain set holds at this period
            (the message says so and what to change).
    """
    irange, names = _certified_range(model, uncertainty, configurations, box)
    if irange.vacuous:
        raise ConfigurationError(f"no gain set holds this box at T = {period} s: {irange.vacuous}")
    T = period
    m = impedance.dim
    dT = np.broadcast_to(np.asarray(delta_T_max, dtype=float), (m,)).copy()
    eps = float(max(0.02 * dT.max(), 1e-3))
    scale = np.ones(m)
    imp = impedance
    comp = compensator_gains(imp, comp_A, comp_F1, comp_F2)
    if stiffness is not None:  # the force path first: it sets M_m on the force axes
        for f in imp.force_axes or ():
            g = max(
                float((smp.Lambda_hat @ comp.F2 @ comp.Kfz)[f, f])
                * _stiff_factor(stiffness, T, 1.0 / smp.Lambda_inv[f, f])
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
        if np.any(scale != 1.0):
            imp = scaled_impedance(impedance, scale)
            comp = compensator_gains(imp, comp_A, comp_F1, comp_F2)
    Kv = np.diag(comp.F1 + comp.F2 @ comp.Kvz)
    lam_hat = np.min([1.0 / np.diag(np.linalg.inv(smp.Lambda_hat)) for smp in irange.samples], axis=0)
    lam = irange.axis_lo.copy()
    held = list(constrained)
    lam[held] = lam_hat[held]  # a bilateral wall holds these axes: the force loops size them (below)
    a = state_limit(state_delay)
    K = margin * a * lam / T - np.maximum(lam_hat - lam, 0.0) * np.maximum(Kv, 0.0)
    if velocity_noise > 0 and held:  # on a constraint, K s is the contact force: K σ_v ‖J_f‖ <= σ_F
        zeros = np.zeros(model.n)
        rows = max(
            float(np.max(np.linalg.norm(model.terms(np.asarray(q), zeros).J[held], axis=1))) for q in configurations
        )
        K[held] = np.minimum(K[held], force_noise / (velocity_noise * max(rows, 1e-12)))
    if np.any(K <= 0):
        bad = np.flatnonzero(K <= 0).tolist()
        raise ConfigurationError(
            f"no gain set holds the lightest plants along task axes {bad} at T = {T} s (apparent inertia "
            f"{lam[bad].round(4).tolist()} kg against the model's {lam_hat[bad].round(4).tolist()}): certify a smaller "
            f"box (a heavier lower end) or shorten the period"
        )
    D = damping_share * K
    layer = (dT + eps) / ((1.0 - damping_share) * K)
    null_damping, null_layer = 10.0, 0.05
    if not math.isnan(irange.null_lo):
        KN = margin * a * irange.null_lo / T
        null_damping = damping_share * KN
        null_layer = max(float(np.max(beta_max)), 1e-6) / ((1.0 - damping_share) * KN)
    gains = Gains(D, eps, layer, null_damping, null_layer)
    conds = conditions(irange, imp, comp, gains, T, dT, beta_max, delay, stiffness, held, state_delay)
    if stiffness is not None:  # the force integrator's gain limit on each force axis, with the margin
        cut = np.ones(m)
        for c_ in conds:
            if c_.name.startswith("force integrator axis ") and c_.value > margin:
                cut[int(c_.name.rsplit(" ", 1)[1])] = margin / c_.value
        if np.any(cut < 1.0):
            K = K * cut
            D = damping_share * K
            layer = (dT + eps) / ((1.0 - damping_share) * K)
            gains = Gains(D, eps, layer, null_damping, null_layer)
            conds = conditions(irange, imp, comp, gains, T, dT, beta_max, delay, stiffness, held, state_delay)
    s_loop = next(c for c in conds if c.name == "s loop")
    if not s_loop.holds:  # the full matrix loop: scale into its stable range
        stack, Ktot = _stack(irange.samples, held), np.diag(D + (dT + eps) / layer)
        Kv_full = comp.F1 + comp.F2 @ comp.Kvz
        lo, hi = gain_margin(lambda c: _s_radius(stack, T, c * Ktot, Kv_full, state_delay))
        if not (math.isfinite(lo) and math.isfinite(hi)) or lo >= hi:
            raise ConfigurationError(
                f"no scaling of the designed gains holds every plant of the box at T = {T} s: "
                f"certify a smaller box or shorten the period"
            )
        c = math.sqrt(max(lo, 1e-9) * hi) if lo > 0 else 0.8 * hi
        gains = Gains(D * c, eps, layer / c, null_damping, null_layer)
        K = K * c
        conds = conditions(irange, imp, comp, gains, T, dT, beta_max, delay, stiffness, held, state_delay)
    report = CheckReport(conds, T, delay, stiffness, names, irange, state_delay)
    return Design(gains, scale, report, K)


def start_check(
    ctl: LoopSpec | VSMRCController, q: np.ndarray, delta_T: np.ndarray, strict: bool
) -> CheckReport | None:
    """The check a VSMRC controller runs once, when a run starts: at the start configuration
    with the bound there. Warns (:class:`SampledDataWarning`) or, with ``strict``, raises
    :class:`ConfigurationError` when a condition fails. ``robust-impedance check`` sizes the
    bound along the whole run and is the one to trust.
    """
    report = check(ctl, [q], delta_T)  # at the controller's reading ages
    if report.ok:
        return report
    text = report.text()
    if strict:
        raise ConfigurationError(f"the controller's gains fail the loop-rate conditions:\n{text}")
    warnings.warn(f"the controller's gains fail the loop-rate conditions:\n{text}", SampledDataWarning, stacklevel=4)
    return report


# the controllers sit below this layer: the check they run at their first start is registered from here
register_start_check(start_check)
