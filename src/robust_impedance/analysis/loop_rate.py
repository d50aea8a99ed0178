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

The analysis is three modules: the inertia range (:mod:`~robust_impedance.analysis.inertia_range`),
the conditions and the check (:mod:`~robust_impedance.analysis.conditions`) and the design
(:mod:`~robust_impedance.analysis.design`); this module gives their names under its path, as before.
"""

from robust_impedance.analysis.conditions import (  # noqa: F401 (the module's names, here as before)
    CONTACT_LIMIT,
    CheckReport,
    Condition,
    Gains,
    LoopSetting,
    SampledDataWarning,
    Verdict,
    _certified_range,
    _delayed_radius,
    _force_radius,
    _margin_value,
    _s_radius,
    _stack,
    _stiff_factor,
    as_spec,
    check,
    conditions,
    controller_gains,
    gain_margin,
    start_check,
    state_limit,
)
from robust_impedance.analysis.design import (  # noqa: F401 (the module's names, here as before)
    Design,
    RateFit,
    design,
    rate_limit_scale,
    scaled_impedance,
)
from robust_impedance.analysis.inertia_range import (  # noqa: F401 (the module's names, here as before)
    VERTEX_LIMIT,
    InertiaRange,
    InertiaSample,
    _model_terms,
    inertia_range,
)

__all__ = [
    "CONTACT_LIMIT",
    "CheckReport",
    "Condition",
    "Design",
    "Gains",
    "InertiaRange",
    "InertiaSample",
    "LoopSetting",
    "RateFit",
    "SampledDataWarning",
    "VERTEX_LIMIT",
    "Verdict",
    "as_spec",
    "check",
    "conditions",
    "controller_gains",
    "design",
    "gain_margin",
    "inertia_range",
    "rate_limit_scale",
    "scaled_impedance",
    "start_check",
    "state_limit",
]
