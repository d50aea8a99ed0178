"""The loop's per-tick arithmetic that numpy would spend a call per small array on, compiled
with numba (as :mod:`robust_impedance.controllers.kernel` is for the tick): the envelope's
test of a tick, the elastic wall's law and its integration stage, the rigid wall's held
contact (the plant's hot path) and the recorder's row.

Each function states the plain computation it replaces; tests/test_kernel.py compares them.
"""

from __future__ import annotations

import math

import numba
import numpy as np

_jit = numba.njit(cache=True, nogil=True, error_model="numpy")


def _write_row(table, k, widths, vectors, scalars) -> bool:  # pragma: no cover - compiled
    """Row k of a run's ``table`` (ticks, columns): the ``vectors`` (each of its ``widths``
    entry's length) one after another, then the ``scalars``. False, with the row part written,
    when a vector's length is not its width or the row's is not the table's: the caller then
    writes the row its own way, which says which series does not fit.
    """
    row = table[k]
    col = 0
    i = 0
    for a in vectors:
        size = a.shape[0]
        if size != widths[i] or col + size > row.shape[0]:
            return False
        for j in range(size):
            row[col + j] = a[j]
        col += size
        i += 1
    if col + len(scalars) != row.shape[0]:
        return False
    for x in scalars:
        row[col] = x
        col += 1
    return True


def row_writer(vectors: int, scalars: int):
    """:func:`_write_row` compiled for ``vectors`` float arrays (any strides, read-only or not)
    and ``scalars`` floats: the recorder's per-tick row (loop/record.py). Other inputs (lists,
    other dtypes, a shape (1,) number) raise TypeError, for the caller to convert them.
    """
    t = numba.types
    vector = t.Array(t.float64, 1, "A", readonly=True)
    signature = t.boolean(
        t.Array(t.float64, 2, "C"),
        t.int64,
        t.Array(t.int64, 1, "C", readonly=True),
        t.UniTuple(vector, vectors),
        t.UniTuple(t.float64, scalars),
    )
    return numba.njit([signature], cache=True, nogil=True, error_model="numpy")(_write_row)


@_jit
def within_envelope(
    e, tau_cmd, q, v, F, F_d, bounds, force_idx, scale, force_error, force_factor, joints
) -> bool:  # pragma: no cover - compiled
    """Whether a tick is inside the envelope (``Envelope.checker``'s test, without its
    message): |F - F_d| on the force axes within ``force_error`` [N] (or, when that is
    negative, ``force_factor`` × the force scale, the largest |F_d| seen, kept in ``scale``
    (1,) and raised here), |e| <= e_max, |τ_cmd| <= τ_max, and with ``joints`` q within
    [lower, upper] and |q̇| <= v_max, ``bounds`` being [e_max (m), τ_max, lower, upper, v_max
    (n each)]. F, F_d of size 0: no force test. NaN fails every test.
    """
    m, n = e.shape[0], q.shape[0]
    if F.shape[0] > 0:
        for i in force_idx:
            fd = abs(F_d[i])
            if fd > scale[0]:
                scale[0] = fd
        bound = force_error if force_error >= 0.0 else force_factor * scale[0]
        for i in force_idx:
            if not abs(F[i] - F_d[i]) <= bound:
                return False
    for i in range(m):
        if not abs(e[i]) <= bounds[i]:
            return False
    for j in range(n):
        if not abs(tau_cmd[j]) <= bounds[m + j]:
            return False
    if joints:
        for j in range(n):
            if not (bounds[m + n + j] <= q[j] <= bounds[m + 2 * n + j]) or not abs(v[j]) <= bounds[m + 3 * n + j]:
                return False
    return True


@_jit
def elastic_force(normal, offset, k_e, b_e, mu, v_s, frozen, position, vel, out) -> bool:  # pragma: no cover
    """The elastic wall's force (``ElasticWall.force``, eq 30 with regularised Coulomb
    friction) at contact position (3,) [m] and velocity (3,) [m/s] into out (3,) [N]; returns
    whether it is a contact (False: out untouched, no force). ``frozen``: -1 contacts come and
    go, 1 held in contact (the spring may pull), 0 held free.

    With v_n = n·vel, f_n = k_e depth + b_e v_n and g = μ f_n / sqrt(|v_t|² + v_s²):
    F = (f_n - g v_n) n + g vel.
    """
    nx, ny, nz = normal[0], normal[1], normal[2]
    depth = nx * position[0] + ny * position[1] + nz * position[2] - offset
    if frozen == 0 or (depth <= 0.0 and frozen < 0):
        return False
    vx, vy, vz = vel[0], vel[1], vel[2]
    vn = nx * vx + ny * vy + nz * vz
    f_n = k_e * depth + b_e * vn
    if f_n <= 0.0 and frozen < 0:
        return False
    g = 0.0
    if mu != 0.0:
        vt2 = max(vx * vx + vy * vy + vz * vz - vn * vn, 0.0)
        g = mu * f_n / math.sqrt(vt2 + v_s * v_s)
    c = f_n - g * vn
    out[0] = c * nx + g * vx
    out[1] = c * ny + g * vy
    out[2] = c * nz + g * vz
    return True


@_jit
def elastic_stage(
    J6, position, v, tau, normal, offset, k_e, b_e, mu, v_s, frozen, tau_out, F_out
) -> bool:  # pragma: no cover - compiled
    """One integration stage's generalized force against the elastic wall: the contact
    point's velocity J v (J6's linear rows, (6, n) ``LOCAL_WORLD_ALIGNED``), its force
    (:func:`elastic_force`) into F_out (3,), and τ - Jᵀ F into tau_out (n,); returns whether
    there is a force (False: tau_out = τ, F_out untouched).
    """
    n = v.shape[0]
    vel = np.zeros(3)
    for i in range(3):
        acc = 0.0
        for j in range(n):
            acc += J6[i, j] * v[j]
        vel[i] = acc
    if not elastic_force(normal, offset, k_e, b_e, mu, v_s, frozen, position, vel, F_out):
        for j in range(n):
            tau_out[j] = tau[j]
        return False
    for j in range(n):
        tau_out[j] = tau[j] - (J6[0, j] * F_out[0] + J6[1, j] * F_out[1] + J6[2, j] * F_out[2])
    return True


@_jit
def rigid_constraint(
    J, drift, position, v, a_free, Minv, normal, offset, omega, mu, v_s, sign, bilateral, a_out, direction_out
) -> tuple[float, float]:  # pragma: no cover - compiled
    """The rigid wall's held contact after Pinocchio's calls (docs/derivations.md D10, D23).

    ``RigidWall._constrained`` calls it; tests/oracles.py states it in numpy, the tests'
    oracle. From the contact point's Jacobian J ((6, n) or (3, n): its linear
    rows), its classical acceleration drift (3,) and position (3,), q̇, q̈_free = M⁻¹ (τ - h)
    and M⁻¹, the Schur complement's

        c = -n·drift - 2ω Jn q̇ - ω² depth,    Jn = nᵀ J,  t̂ = v_t / sqrt(|v_t|² + v_s²),
        λ = (Jn q̈_free - c) / (Jn M⁻¹ Jnᵀ + s μ Jn M⁻¹ Jᵀ t̂),
        q̈ = q̈_free - (M⁻¹ Jnᵀ + s μ M⁻¹ Jᵀ t̂) λ,   direction = n + s μ t̂,

    q̈ into a_out (n,), the direction into direction_out (3,); returns (λ, s), with a bilateral
    wall's friction sign s turned when λ changes sign. Sums run in index order (numpy's BLAS
    may fuse or reorder them: the two agree to rounding).
    """
    n = v.shape[0]
    nx, ny, nz = normal[0], normal[1], normal[2]
    depth = nx * position[0] + ny * position[1] + nz * position[2] - offset
    vel0, vel1, vel2 = 0.0, 0.0, 0.0
    Jn = np.empty(n)
    Jt = np.empty(n)
    jn_v = 0.0
    for j in range(n):
        vel0 += J[0, j] * v[j]
        vel1 += J[1, j] * v[j]
        vel2 += J[2, j] * v[j]
        Jn[j] = nx * J[0, j] + ny * J[1, j] + nz * J[2, j]
        jn_v += Jn[j] * v[j]
    c = -(nx * drift[0] + ny * drift[1] + nz * drift[2]) - 2.0 * omega * jn_v - omega * omega * depth
    vn = nx * vel0 + ny * vel1 + nz * vel2
    t0, t1, t2 = vel0 - vn * nx, vel1 - vn * ny, vel2 - vn * nz
    scale = 1.0 / math.sqrt(t0 * t0 + t1 * t1 + t2 * t2 + v_s * v_s)
    t0, t1, t2 = t0 * scale, t1 * scale, t2 * scale
    free_n = 0.0
    for j in range(n):
        Jt[j] = t0 * J[0, j] + t1 * J[1, j] + t2 * J[2, j]
        free_n += Jn[j] * a_free[j]
    free_n -= c
    MJn = np.empty(n)
    MJt = np.empty(n)
    nMn, nMt = 0.0, 0.0
    for i in range(n):
        an, at = 0.0, 0.0
        for j in range(n):
            an += Minv[i, j] * Jn[j]
            at += Minv[i, j] * Jt[j]
        MJn[i], MJt[i] = an, at
    for i in range(n):
        nMn += Jn[i] * MJn[i]
        nMt += Jn[i] * MJt[i]
    mu_s = sign * mu
    lam = free_n / (nMn + mu_s * nMt)
    if bilateral and lam * sign < 0.0 and mu > 0.0:  # λ changed sign: friction too
        sign = -sign
        mu_s = sign * mu
        lam = free_n / (nMn + mu_s * nMt)
    for i in range(n):
        a_out[i] = a_free[i] - (MJn[i] + mu_s * MJt[i]) * lam
    direction_out[0] = nx + mu_s * t0
    direction_out[1] = ny + mu_s * t1
    direction_out[2] = nz + mu_s * t2
    return lam, sign


@_jit
def rk4_first(XK, q, v, a, c) -> None:  # pragma: no cover - compiled
    """Classical Runge-Kutta's bookkeeping after the first stage of a step from (q, q̇), in the
    stages' states X = XK[0] and derivatives K = XK[1] (4, 2n each): X[0] = (q, q̇) (2n,),
    K[0] = (q̇, q̈ ``a``) and the second stage's state X[1] = X[0] + c K[0] (element by element,
    as numpy rounds ``x + c * K[0]``: no fused multiply-add here).
    """
    X, K = XK[0], XK[1]
    n = q.shape[0]
    for j in range(n):
        X[0, j] = q[j]
        X[0, n + j] = v[j]
        K[0, j] = v[j]
        K[0, n + j] = a[j]
    for j in range(2 * n):
        X[1, j] = X[0, j] + c * K[0, j]


@_jit
def rk4_next(XK, a, i, c) -> None:  # pragma: no cover - compiled
    """Classical Runge-Kutta's bookkeeping after stage ``i`` (0-3; the plant's step calls it for
    the middle two, :func:`rk4_first` and :func:`rk4_last` for the ends) of a step from
    X[0] = (q, q̇) (2n,): K[i] = (stage i's q̇, its q̈ ``a``) and, for i < 3, the next stage's
    state X[i + 1] = X[0] + c K[i] (the plant's ``x + c * K[i]``, element by element, as numpy
    rounds it: no fused multiply-add here); X = XK[0], K = XK[1] as in :func:`rk4_first`.
    """
    X, K = XK[0], XK[1]
    n = a.shape[0]
    for j in range(n):
        K[i, j] = X[i, n + j]
        K[i, n + j] = a[j]
    if i < 3:
        for j in range(2 * n):
            X[i + 1, j] = X[0, j] + c * K[i, j]


@_jit
def rk4_last(XK, a, h, out) -> None:  # pragma: no cover - compiled
    """Classical Runge-Kutta's last stage and its sum: K[3] = (stage 4's q̇, its q̈ ``a``)
    and the step's end state out = X[0] + (h / 6) (K[0] + 2 K[1] + 2 K[2] + K[3]) (2n,), the
    weighted sum in that order (numpy's BLAS ``[1, 2, 2, 1] · K``, which it replaces, may
    group the four terms otherwise: the two agree to rounding, docs/derivations.md D23);
    X = XK[0], K = XK[1] as in :func:`rk4_first`.
    """
    X, K = XK[0], XK[1]
    n = a.shape[0]
    for j in range(n):
        K[3, j] = X[3, n + j]
        K[3, n + j] = a[j]
    w = h / 6.0
    for j in range(2 * n):
        out[j] = X[0, j] + w * (((K[0, j] + 2.0 * K[1, j]) + 2.0 * K[2, j]) + K[3, j])


@_jit
def speed_squared(q, v) -> float:  # pragma: no cover - compiled
    """|q̇|² [rad²/s²] of a state, or NaN when q or q̇ is not finite (the plant's test of a
    step's end state: NaN fails every comparison).
    """
    s = 0.0
    for j in range(v.shape[0]):
        s += v[j] * v[j]
    for j in range(q.shape[0]):
        if not math.isfinite(q[j]):
            return math.nan
    return s if math.isfinite(s) else math.nan


__all__ = [
    "elastic_force",
    "elastic_stage",
    "rigid_constraint",
    "rk4_first",
    "rk4_last",
    "rk4_next",
    "row_writer",
    "speed_squared",
    "within_envelope",
]
