"""The loop's per-tick arithmetic that numpy would spend a call per small array on, compiled
with numba (as :mod:`robust_impedance.controllers.kernel` is for the tick): the envelope's
test of a tick.

Each function states the plain computation it replaces; tests/test_kernel.py compares them.
"""

from __future__ import annotations

import numba

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


@_jit
def within_envelope(
    e, e_max, tau_cmd, tau_max, q, lower, upper, v, v_max, joints, F, F_d, force_idx, scale, force_error, force_factor
) -> bool:  # pragma: no cover - compiled
    """Whether a tick is inside the envelope (``Envelope.checker``'s test, without its
    message): |F - F_d| on the force axes within ``force_error`` [N] (or, when that is
    negative, ``force_factor`` × the force scale, the largest |F_d| seen, kept in ``scale``
    (1,) and raised here), |e| <= e_max, |τ_cmd| <= τ_max, and with ``joints`` q within
    [lower, upper] and |q̇| <= v_max. F, F_d of size 0: no force test. NaN fails every test.
    """
    if F.shape[0] > 0:
        for i in force_idx:
            fd = abs(F_d[i])
            if fd > scale[0]:
                scale[0] = fd
        bound = force_error if force_error >= 0.0 else force_factor * scale[0]
        for i in force_idx:
            if not abs(F[i] - F_d[i]) <= bound:
                return False
    for i in range(e.shape[0]):
        if not abs(e[i]) <= e_max[i]:
            return False
    for j in range(tau_cmd.shape[0]):
        if not abs(tau_cmd[j]) <= tau_max[j]:
            return False
    if joints:
        for j in range(q.shape[0]):
            if not (lower[j] <= q[j] <= upper[j]) or not abs(v[j]) <= v_max[j]:
                return False
    return True


__all__ = ["within_envelope"]
