"""The verdict on a linearisation's eigenvalues (docs/derivations.md D19): fast and slow modes,
each mode's verdict and its name.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import NamedTuple

import numpy as np

from robust_impedance.errors import ConfigurationError
from robust_impedance.loop.tick_map import FAST_LIMIT, INTEGRATOR_TOLERANCE, OSCILLATION, SLOW


def split_modes(mu: np.ndarray) -> tuple[float, float]:
    """(largest fast |μ|, largest slow |μ|) of the eigenvalues μ (:data:`SLOW`: slow when
    |log μ| <= SLOW, a continuous-time rate below SLOW / T).
    """
    try:
        mu = np.asarray(mu, dtype=complex).ravel()
    except (TypeError, ValueError):
        raise ConfigurationError(f"split_modes takes eigenvalues (numbers), got {mu!r:.80}") from None
    if not mu.size or not np.all(np.isfinite(mu)):
        raise ConfigurationError(f"split_modes takes one or more finite eigenvalues, got {mu}")
    with np.errstate(divide="ignore"):
        slow = np.abs(np.log(mu)) <= SLOW
    fast_r = float(np.max(np.abs(mu[~slow]))) if np.any(~slow) else 0.0
    slow_r = float(np.max(np.abs(mu[slow]))) if np.any(slow) else 0.0
    return fast_r, slow_r


class ModeVerdict(NamedTuple):
    """What one Jacobian's eigenvalues say (:func:`mode_verdict`)."""

    fast: float
    slow: float
    bound: float
    outside: tuple[complex, ...]
    exempt: int
    drift: tuple[float, ...] = ()


def mode_verdict(
    mu: np.ndarray,
    nu: np.ndarray | None = None,
    integrators: int = 0,
    period: float = 1e-3,
    settled: bool = False,
    followed: bool = False,
) -> ModeVerdict:
    """The verdict on the eigenvalues ``mu`` of a one-tick map (docs/derivations.md D19):
    the largest fast and slow |μ|; each mode's finite-difference error bound from ``nu``, the
    eigenvalues of the Jacobian at :data:`SECOND_STEP` × the step (matched one to one; None: no
    bound); up to ``integrators`` real modes within :data:`INTEGRATOR_TOLERANCE` of 1 exempt
    (the design's own integrators); and the slow modes left whose |μ| minus their bound exceeds 1.
    Those fail (``outside``) where the loop has ``settled``; at a moment of a transient an
    oscillation faster than :data:`OSCILLATION` fails and a slower one is a drift, or, when the
    caller follows them through the run after the point (``followed``: :func:`_linearise`),
    every one is a drift, its verdict the run's.
    """
    mu = np.asarray(mu, dtype=complex).ravel()
    fast, slow = split_modes(mu)
    if nu is None:
        err = np.zeros(mu.size)
    else:
        nu = np.asarray(nu, dtype=complex).ravel()
        if nu.shape != mu.shape:
            raise ConfigurationError(f"mode_verdict: {mu.size} eigenvalues against {nu.size} at the second step")
        from scipy.optimize import linear_sum_assignment  # (scipy.optimize costs 0.1 s at import: when used)

        cost = np.abs(mu[:, None] - nu[None, :])
        rows, cols = linear_sum_assignment(cost)
        err = np.empty(mu.size)
        err[rows] = cost[rows, cols]
    with np.errstate(divide="ignore"):
        is_slow = np.abs(np.log(mu)) <= SLOW
    near_one = [
        i
        for i in np.flatnonzero(is_slow)
        if abs(mu[i].imag) <= err[i] + 1e-9 and abs(mu[i] - 1.0) <= INTEGRATOR_TOLERANCE * period + err[i]
    ]
    near_one.sort(key=lambda i: abs(mu[i] - 1.0))
    exempt = set(near_one[: max(int(integrators), 0)])
    past = [i for i in np.flatnonzero(is_slow) if i not in exempt and np.abs(mu[i]) - err[i] > 1.0]
    turn = 2.0 * math.pi * OSCILLATION * period  # [rad a tick]
    # where the loop has settled every mode past the circle fails; at a moment of a transient
    # the run after it decides (followed), or else only an oscillation does
    out = [i for i in past if settled or (not followed and abs(np.angle(mu[i])) > turn + err[i])]
    drift = sorted((float(abs(mu[i])) for i in past if i not in out), reverse=True)
    r = np.abs(mu)
    deciding = (np.abs(r - 1.0) <= 0.01) | (np.abs(r - FAST_LIMIT) <= 0.01)
    deciding[out] = True
    bound = float(err[deciding].max(initial=0.0))
    out.sort(key=lambda i: -np.abs(mu[i]))
    return ModeVerdict(fast, slow, bound, tuple(complex(mu[i]) for i in out), len(exempt), tuple(drift))


def name_mode(A: np.ndarray, mu: complex, labels: Sequence[str], period: float) -> str:
    """What the mode μ of the one-tick map A is: its growth per tick, its frequency [Hz] (0:
    real) and the state coordinates its eigenvector lives in most (the report's name for it).
    """
    w, V = np.linalg.eig(A)
    i = int(np.argmin(np.abs(w - mu)))
    v = np.abs(V[:, i])
    v = v / max(float(v.max()), 1e-300)
    top = [labels[j] for j in np.argsort(-v)[:4] if v[j] > 0.1]
    freq = abs(np.angle(mu)) / (2.0 * math.pi * period)
    kind = f"an oscillation at {freq:.3g} Hz" if freq > 0.0 else "a real mode"
    return f"|μ| = {abs(mu):.6g}, {kind}, in {', '.join(top)}"
