"""The VSMRC tick's arithmetic between and after Pinocchio's calls, compiled with numba.

:meth:`VSMRCController.tick <robust_impedance.controllers.vsmrc.VSMRCController.tick>` is the
hot path of a 1 kHz loop. Its Pinocchio calls (kinematics, J, J̇, the regressors or the stepped
models' M, C, G) cost a fixed amount; what was left, about twenty small matrix products and
their Python dispatch, cost three times as much. The functions here do that arithmetic in one
compiled call each, on buffers the controller owns:

1. :func:`reference_motion`, before the model's terms: the task error (its log3 and exp3
   here), the stacked input w and y = K w (eqs 11-13 and 18, the D s term, the zero-order
   hold of z), the contact task's bumpless landing (docs/derivations.md D20), J⁺ and N (by
   Gauss-Jordan elimination), q̇_r and q̈_r (eq 27; D6 for a redundant arm);
2. :func:`lumped_torque` / :func:`composed_torque`, after them: τ̂ and δT from the
   regressors (D3) or from M̂, Ĉ, Ĝ and δM, δC, δG (eq 18 with eq 8), then the robust and
   null-space terms of eq 26 (:func:`robust_terms`);
3. around the tick: the input check, the repeated tick's copy, the reference block, the
   actuator limits and the tick's record (D21).

This is the tick's one implementation. The tests state the same tick in plain numpy
(tests/oracles.py, their oracle) and compare this path with it (tests/test_kernel.py, to 1e-12
on every controller option); nothing in the library falls back to another path. numba compiles each function at its
first call and caches the machine code beside this file (``cache=True``), so a new process
pays the compilation once per installation.

Shapes: m task coordinates, n joints; y's blocks are those of
:meth:`VSMRCController._tick_map <robust_impedance.controllers.vsmrc.VSMRCController._tick_map>`:
[s, s/Δ, ẋ_eq, ẍ_eq, F - D s, z⁺, u], each (m,).
"""

from __future__ import annotations

import math

import numba
import numpy as np

#: Compiled once per signature and cached beside this file; ``reassoc`` and ``contract`` let
#: the loops' sums vectorise and fuse (a change in the last bits; NaN and infinity keep their
#: IEEE meaning, so a non-finite input is still seen).
_jit = numba.njit(cache=True, nogil=True, error_model="numpy", fastmath={"reassoc", "contract"})

# Small dense algebra as loops: at these sizes (m, n <= 7 or so) a loop beats a BLAS call
# and its temporaries; the sums run in the natural order, which may differ from BLAS in the
# last bits (the tests' 1e-12).


@_jit
def _mv(A, x, out):  # pragma: no cover - compiled
    """Write A x into out."""
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(A.shape[1]):
            acc += A[i, j] * x[j]
        out[i] = acc


@_jit
def _mtv(A, x, out, absolute=False):  # pragma: no cover - compiled
    """Write Aᵀ x (|A|ᵀ x with ``absolute``) into out."""
    for j in range(A.shape[1]):
        out[j] = 0.0
    for i in range(A.shape[0]):
        xi = x[i]
        for j in range(A.shape[1]):
            out[j] += (abs(A[i, j]) if absolute else A[i, j]) * xi


@_jit
def _amv(A, x, out):  # pragma: no cover - compiled
    """Add |A| x to out."""
    for i in range(A.shape[0]):
        acc = 0.0
        for j in range(A.shape[1]):
            acc += abs(A[i, j]) * x[j]
        out[i] += acc


@_jit
def _abs(x):  # pragma: no cover - compiled
    """|x| (k,), fresh, element by element (no array expression to compile)."""
    out = np.empty(x.shape[0])
    for i in range(x.shape[0]):
        out[i] = abs(x[i])
    return out


@_jit
def _inverse(A, out, work) -> bool:  # pragma: no cover - compiled
    """Write A⁻¹ (k, k) into out by Gauss-Jordan elimination with partial pivoting (``work``: (k, k)
    scratch); False when a pivot is zero or not finite (A singular or not finite).
    """
    k = A.shape[0]
    for i in range(k):
        for j in range(k):
            work[i, j] = A[i, j]
            out[i, j] = 1.0 if i == j else 0.0
    for c in range(k):
        p, big = c, abs(work[c, c])
        for r in range(c + 1, k):
            if abs(work[r, c]) > big:
                p, big = r, abs(work[r, c])
        if not (big > 0.0) or not math.isfinite(big):
            return False
        if p != c:
            for j in range(k):
                work[c, j], work[p, j] = work[p, j], work[c, j]
                out[c, j], out[p, j] = out[p, j], out[c, j]
        inv = 1.0 / work[c, c]
        for j in range(k):
            work[c, j] *= inv
            out[c, j] *= inv
        for r in range(k):
            if r != c:
                f = work[r, c]
                if f != 0.0:
                    for j in range(k):
                        work[r, j] -= f * work[c, j]
                        out[r, j] -= f * out[c, j]
    return True


@numba.njit(cache=True, nogil=True, error_model="numpy")
def minimum_jerk_block(table, laws, t):  # pragma: no cover - compiled
    """The reference table's [x_d, ẋ_d, ẍ_d, F_d] (4m,) at t [s], fresh: table (4m, 1 + 3k)
    times φ = [1, φ_i(t), φ_i'(t), φ_i''(t)] of k minimum-jerk laws (``laws`` (k, 2): their
    start t0 [s] and duration T [s]; ``MinimumJerkLaw``'s formulas, in the same order).
    """
    k = laws.shape[0]
    phi = np.zeros(1 + 3 * k)
    phi[0] = 1.0
    for i in range(k):
        T = laws[i, 1]
        u = (t - laws[i, 0]) / T
        if u <= 0.0:
            continue
        if u >= 1.0:
            phi[1 + i] = 1.0
            continue
        phi[1 + i] = u * u * u * (10.0 - 15.0 * u + 6.0 * u * u)
        phi[1 + k + i] = 30.0 * u * u * (1.0 - u) ** 2 / T
        phi[1 + 2 * k + i] = 60.0 * u * (1.0 - u) * (1.0 - 2.0 * u) / (T * T)
    out = np.empty(table.shape[0])
    _mv(table, phi, out)
    return out


@numba.njit(cache=True, nogil=True, error_model="numpy")
def minimum_jerk_peak(table, laws, times, rows) -> float:  # pragma: no cover - compiled
    """The largest |entry| of the ``rows`` of :func:`minimum_jerk_block` over ``times`` [s]
    (0 with none; NaN entries are passed over).
    """
    peak = 0.0
    for t in times:
        block = minimum_jerk_block(table, laws, t)
        for r in rows:
            a = abs(block[r])
            if a > peak:
                peak = a
    return peak


@_jit
def diagnostics(scratch, ref, F, J, v):  # pragma: no cover - compiled
    """The tick's record in one fresh array (5m + 5n,): [s, e, ė, F - F_d, δT] (m each) then
    [the robust torque -Jᵀ robust_task - N null_sw, σ = q̇ - q̇_r, q̇_r, q̈_r, 0] (n each: the
    zeros are the record's ``limited``, which the actuator limits replace when they act), from
    the tick's scratch buffer (:func:`scratch_views`); N is read only for a redundant arm.
    """
    m, n = J.shape
    w, y, _, _, _, _, _, N, qd_r, qdd_r, _, _, _, delta_T, robust_task, null_sw = scratch_views(scratch, m, n)
    out = np.empty(5 * m + 5 * n)
    for i in range(m):
        out[i] = y[i]
        out[m + i] = w[i]
        out[2 * m + i] = w[m + i] - ref[m + i]
        out[3 * m + i] = F[i] - ref[3 * m + i]
        out[4 * m + i] = delta_T[i]
    r = 5 * m
    for j in range(n):
        acc = 0.0
        for i in range(m):
            acc -= J[i, j] * robust_task[i]
        if m != n:
            for k in range(n):
                acc -= N[j, k] * null_sw[k]
        out[r + j] = acc
        out[r + n + j] = v[j] - qd_r[j]
        out[r + 2 * n + j] = qd_r[j]
        out[r + 3 * n + j] = qdd_r[j]
        out[r + 4 * n + j] = 0.0
    return out


@_jit
def limit_torque(tau, limit, rate, previous, interval, out) -> bool:  # pragma: no cover - compiled
    """Write τ within |τ| <= ``limit`` (n,) [N m] and then within |τ - previous| <= ``rate``
    × ``interval`` [N m/s × s] into out (n,), as ``limits.limited_torque`` does (``limit``,
    ``rate`` or ``previous`` of size 0, or a NaN interval: that limit off); returns whether
    any entry changed.
    """
    changed = False
    stepped = rate.shape[0] > 0 and previous.shape[0] > 0 and interval == interval
    for j in range(tau.shape[0]):
        x = tau[j]
        if limit.shape[0] > 0:
            if x > limit[j]:
                x, changed = limit[j], True
            elif x < -limit[j]:
                x, changed = -limit[j], True
        if stepped:
            step = rate[j] * interval
            if x > previous[j] + step:
                x, changed = previous[j] + step, True
            elif x < previous[j] - step:
                x, changed = previous[j] - step, True
        out[j] = x
    return changed


@_jit
def keep_inputs(q, v, F, kq, kv, kF) -> None:  # pragma: no cover - compiled
    """Copy a tick's inputs q, v (n,) and F (m,) into kq, kv, kF (a repeated tick's test),
    element by element (a slice assignment's broadcasting costs numba a second to compile).
    """
    if q.shape[0] != kq.shape[0] or v.shape[0] != kv.shape[0] or F.shape[0] != kF.shape[0]:
        raise ValueError("keep_inputs: the inputs and their copies differ in size")
    for i in range(q.shape[0]):
        kq[i] = q[i]
        kv[i] = v[i]
    for i in range(F.shape[0]):
        kF[i] = F[i]


@_jit
def _finite(x) -> bool:  # pragma: no cover - compiled
    for i in range(x.shape[0]):
        if not math.isfinite(x[i]):
            return False
    return True


@_jit
def all_finite(q, v, F) -> bool:  # pragma: no cover - compiled
    """Whether every entry of the three float arrays (any strides) is finite (a tick's inputs)."""
    return _finite(q) and _finite(v) and _finite(F)


@_jit
def exp3(r, out) -> None:  # pragma: no cover - compiled
    """Write the rotation matrix of the rotation vector r (3,) [rad] into out (3, 3):
    Rodrigues' formula, with its Taylor series below 1e-4 rad.
    """
    th2 = r[0] * r[0] + r[1] * r[1] + r[2] * r[2]
    th = math.sqrt(th2)
    if th < 1e-4:
        a = 1.0 - th2 / 6.0
        b = 0.5 - th2 / 24.0
    else:
        a = math.sin(th) / th
        b = (1.0 - math.cos(th)) / th2
    x, y, z = r[0], r[1], r[2]
    out[0, 0] = 1.0 - b * (y * y + z * z)
    out[1, 1] = 1.0 - b * (x * x + z * z)
    out[2, 2] = 1.0 - b * (x * x + y * y)
    out[0, 1] = b * x * y - a * z
    out[1, 0] = b * x * y + a * z
    out[0, 2] = b * x * z + a * y
    out[2, 0] = b * x * z - a * y
    out[1, 2] = b * y * z - a * x
    out[2, 1] = b * y * z + a * x


@_jit
def log3(R, out) -> None:  # pragma: no cover - compiled
    """Write the rotation vector (3,) [rad] of a rotation matrix R into out (Pinocchio's log3):
    θ = atan2(sin θ, cos θ) from the antisymmetric and symmetric parts (accurate near 0, where
    θ/sin θ takes its Taylor series), and within 1e-2 of a half-turn the axis from the symmetric part
    R + Rᵀ - 2 cos θ I = 2 (1 - cos θ) a aᵀ, its sign from the antisymmetric part.
    """
    vx = R[2, 1] - R[1, 2]
    vy = R[0, 2] - R[2, 0]
    vz = R[1, 0] - R[0, 1]
    s = 0.5 * math.sqrt(vx * vx + vy * vy + vz * vz)
    c = 0.5 * (R[0, 0] + R[1, 1] + R[2, 2] - 1.0)
    th = math.atan2(s, c)
    if th < math.pi - 1e-2:
        f = 0.5 * (1.0 + th * th / 6.0 + 7.0 * th**4 / 360.0) if th < 1e-4 else 0.5 * th / s
        out[0], out[1], out[2] = f * vx, f * vy, f * vz
        return
    k = 0 if R[0, 0] >= R[1, 1] and R[0, 0] >= R[2, 2] else (1 if R[1, 1] >= R[2, 2] else 2)
    col0 = 0.5 * (R[0, k] + R[k, 0]) - (c if k == 0 else 0.0)
    col1 = 0.5 * (R[1, k] + R[k, 1]) - (c if k == 1 else 0.0)
    col2 = 0.5 * (R[2, k] + R[k, 2]) - (c if k == 2 else 0.0)
    norm = math.sqrt(col0 * col0 + col1 * col1 + col2 * col2)
    a0, a1, a2 = col0 / norm, col1 / norm, col2 / norm
    if a0 * vx + a1 * vy + a2 * vz < 0.0:
        a0, a1, a2 = -a0, -a1, -a2
    out[0], out[1], out[2] = th * a0, th * a1, th * a2


def scratch_size(m: int, n: int) -> int:
    """The length of a tick's scratch buffer (:func:`scratch_views`) for m task axes, n joints."""
    return 8 * m + 7 * m + 9 + 3 + 3 + (3 + m + m * m) + n * m + n * n + 4 * n + 3 * m * m + 2 * m + n


@_jit
def scratch_views(buf, m, n):  # pragma: no cover - compiled
    """The tick's scratch arrays as views of one buffer (:func:`scratch_size`), in this order:
    w (8m,), y (7m,), the error's frame rotation (3, 3), the r_d last seen (3,), r (3,), the
    landing record (3 + m + m², :func:`reference_motion`), J⁺ (n, m), N (n, n), q̇_r, q̈_r, up,
    um (n each), work (3, m, m), δT (m,), the robust task term (m,) and the null-space switching term (n,). One buffer
    passes them to the tick's compiled calls as one argument.
    """
    o = 0
    w = buf[o : o + 8 * m]
    o += 8 * m
    y = buf[o : o + 7 * m]
    o += 7 * m
    frame_rot = buf[o : o + 9].reshape((3, 3))
    o += 9
    r_last = buf[o : o + 3]
    o += 3
    r = buf[o : o + 3]
    o += 3
    land = buf[o : o + 3 + m + m * m]
    o += 3 + m + m * m
    Jp = buf[o : o + n * m].reshape((n, m))
    o += n * m
    N = buf[o : o + n * n].reshape((n, n))
    o += n * n
    qd_r = buf[o : o + n]
    o += n
    qdd_r = buf[o : o + n]
    o += n
    up = buf[o : o + n]
    o += n
    um = buf[o : o + n]
    o += n
    work = buf[o : o + 3 * m * m].reshape((3, m, m))
    o += 3 * m * m
    delta_T = buf[o : o + m]
    o += m
    robust_task = buf[o : o + m]
    o += m
    null_sw = buf[o : o + n]
    if o + n != buf.shape[0]:  # scratch_size and this layout disagree, or the buffer is another's
        raise ValueError("scratch_views: the buffer's size is not scratch_size(m, n)")
    return w, y, frame_rot, r_last, r, land, Jp, N, qd_r, qdd_r, up, um, work, delta_T, robust_task, null_sw


@_jit
def reference_motion(
    K, scratch, ref, position, rotation, layout, mode, J, Jdot, q, v, F, z, q_posture, posture_gain
) -> float:  # fmt: skip
    """Compute the tick up to the model's terms, in place on the controller's buffers (the
    ``scratch`` buffer's views, :func:`scratch_views`: w, y, frame_rot, r_last, r, land, J⁺,
    N, q̇_r, q̈_r, up, um, work).

    1. the task error e (eq 11, docs/derivations.md D13) from the frame's position (3,) [m] and
       rotation (3, 3) per the task's ``error_layout`` (m, 2) (``TaskSpace.error_at``): with
       ``mode`` 1 (a full orientation) r = log3(R R_dᵀ), R_dᵀ kept in ``frame_rot`` for the
       r_d in ``r_last`` and recomputed when the reference's r_d differs; ``mode`` 2 (a
       partial one) r = log3(R R_cᵀ), R_cᵀ in ``frame_rot``; 0: no rotation axes; r (3,) is
       written (the caller checks a partial task's distance to the chart's cut);
    2. w = [e, J v, F, z, ref] (8m,) and y = K w (7m,) (eqs 11-13 and 18, D s, z's step), with
       the contact task's bumpless landing: ``land`` (3 + m + m²) = [axis, approach speed,
       ė_axis of the previous tick, s of the previous tick (m,), F2⁻¹ (m × m, row-major, set
       once)]; axis >= 0 (the approach phase): an impact (ė on the axis jumps by more than
       half the approach speed) moves z (in place) by -F2⁻¹ (s - s_prev), so that s on every
       axis goes on from where it was (D20), and land takes this tick's ė_axis and s;
    3. J⁺ (n, m), N = I - J⁺ J (n, n; untouched when square), q̇_r and q̈_r (n,): eq 27 for a
       square J, D6's q̇_r = J⁺ ẋ_eq + N ν with ν = -K_ν (q - q_p) and its exact derivative
       for a redundant one; and up, um (n,) = (v ± q̇_r)/2, the lumped bound's regressor
       velocities. ``work``: (3, m, m) scratch.

    Returns:
        ‖J⁺‖_F² = trace((J Jᵀ)⁻¹), the caller's singularity test as in ``task_inverse``;
        infinity when J (or J Jᵀ) is singular or not finite.
    """
    m, n = J.shape
    w, y, frame_rot, r_last, r, land, Jp, N, qd_r, qdd_r, up, um, work, _, _, _ = scratch_views(scratch, m, n)
    if mode > 0:
        if mode == 1:
            changed = False
            for i in range(m):
                if layout[i, 0] == 1 and ref[i] != r_last[layout[i, 1]]:
                    changed = True
            if changed:
                rd = np.zeros(3)
                for i in range(m):
                    if layout[i, 0] == 1:
                        rd[layout[i, 1]] = ref[i]
                Rd = np.empty((3, 3))
                exp3(rd, Rd)
                for i in range(3):
                    r_last[i] = rd[i]
                    for j in range(3):
                        frame_rot[i, j] = Rd[j, i]
        E = np.empty((3, 3))
        for i in range(3):
            for j in range(3):
                acc = 0.0
                for k in range(3):
                    acc += rotation[i, k] * frame_rot[k, j]
                E[i, j] = acc
        log3(E, r)
    for i in range(m):
        acc = 0.0
        for j in range(n):
            acc += J[i, j] * v[j]
        kind, row = layout[i, 0], layout[i, 1]
        if kind == 0:
            w[i] = position[row] - ref[i]
        elif kind == 1:
            w[i] = r[row]
        else:
            w[i] = r[row] - ref[i]
        w[m + i] = acc
        w[2 * m + i] = F[i]
        w[3 * m + i] = z[i]
    for i in range(4 * m):
        w[4 * m + i] = ref[i]
    _mv(K, w, y)
    axis = int(land[0])
    if axis >= 0:
        edot = w[m + axis] - ref[m + axis]
        if land[2] == land[2] and abs(edot - land[2]) > 0.5 * land[1]:
            for i in range(m):
                acc = 0.0
                for j in range(m):
                    acc += land[3 + m + i * m + j] * (y[j] - land[3 + j])
                z[i] -= acc
                w[3 * m + i] = z[i]
            _mv(K, w, y)
        land[2] = edot
        for i in range(m):
            land[3 + i] = y[i]
    frob = _reference_velocities(J, Jdot, q, v, q_posture, posture_gain, y, Jp, N, qd_r, qdd_r, work)
    for i in range(n):
        up[i] = (v[i] + qd_r[i]) * 0.5
        um[i] = up[i] - qd_r[i]
    return frob


@_jit
def _reference_velocities(
    J, Jdot, q, v, q_posture, posture_gain, y, Jp, N, qd_r, qdd_r, work
) -> float:  # pragma: no cover - compiled
    """Step 3 of :func:`reference_motion`."""
    m, n = J.shape
    xd_eq = y[2 * m : 3 * m]
    xdd_eq = y[3 * m : 4 * m]
    tm = np.empty(m)
    if m == n:
        if not _inverse(J, Jp, work[0]):
            return math.inf
        _mv(Jp, xd_eq, qd_r)
        _mv(Jdot, qd_r, tm)
        for i in range(m):
            tm[i] = xdd_eq[i] - tm[i]
        _mv(Jp, tm, qdd_r)
    else:
        A, AAinv = work[1], work[2]
        for i in range(m):
            for j in range(m):
                acc = 0.0
                for k in range(n):
                    acc += J[i, k] * J[j, k]
                A[i, j] = acc
        if not _inverse(A, AAinv, work[0]):
            return math.inf
        for i in range(n):  # J⁺ = Jᵀ (J Jᵀ)⁻¹
            for j in range(m):
                acc = 0.0
                for k in range(m):
                    acc += J[k, i] * AAinv[k, j]
                Jp[i, j] = acc
        for i in range(n):  # N = I - J⁺ J
            for j in range(n):
                acc = 0.0
                for k in range(m):
                    acc += Jp[i, k] * J[k, j]
                N[i, j] = (1.0 if i == j else 0.0) - acc
        nu = np.empty(n)
        for i in range(n):
            nu[i] = (q[i] - q_posture[i]) * -posture_gain
        _mv(J, nu, tm)
        for i in range(m):
            tm[i] = xd_eq[i] - tm[i]
        wv = np.empty(m)
        _mv(AAinv, tm, wv)
        _mtv(J, wv, qd_r)
        for i in range(n):
            qd_r[i] += nu[i]
        g = np.empty(n)
        _mtv(Jdot, wv, g)
        for i in range(n):
            g[i] -= posture_gain * v[i]
        _mv(Jdot, qd_r, tm)
        for i in range(m):
            tm[i] = xdd_eq[i] - tm[i]
        _mv(Jp, tm, qdd_r)
        tn = np.empty(n)
        _mv(N, g, tn)
        for i in range(n):
            qdd_r[i] += tn[i]
    frob = 0.0
    for i in range(n):
        for j in range(m):
            frob += Jp[i, j] * Jp[i, j]
    return frob


@_jit
def _box(W, r, c, centred, out):  # pragma: no cover - compiled
    """Write the max over the box c ± r of |W Δθ| per row of W into out: |W| r + |W c| (``box_bound``,
    docs/derivations.md D2).
    """
    for i in range(W.shape[0]):
        acc = 0.0
        lin = 0.0
        for j in range(W.shape[1]):
            acc += abs(W[i, j]) * r[j]
            lin += W[i, j] * c[j]
        out[i] = acc if centred else acc + abs(lin)


@_jit
def _clip(a, linear):  # pragma: no cover - compiled
    """sat(a) = min(max(a, -1), 1), or a itself with ``linear`` (the in-layer probe)."""
    return a if linear else min(max(a, -1.0), 1.0)


@_jit
def robust_terms(
    tau, delta_T, beta, y, J, Jp, N, v, qd_r, df, eps, layer, linear, null_damping, null_layer, robust_task, null_sw
):  # pragma: no cover - compiled
    """The end of eq 26 (and D6's null-space term), in place on τ (n,): the disturbance's part
    of δT and β (``df`` of size 0: none), T_d + ε sat(s/Δ) into ``robust_task`` (m,) (sgn
    where Δ = 0, Remark 5), τ += Jᵀ (F - D s - robust_task), and for a redundant arm
    τ -= N (D_N σ_N + β sw(σ_N/Δ_N)) with β sw into ``null_sw`` (n,).
    """
    m, n = J.shape
    if df.shape[0] > 0:
        _mtv(Jp, df, robust_task, True)  # |J⁺ᵀ| df, robust_task as scratch
        for i in range(m):
            delta_T[i] += robust_task[i]
        if m != n:
            for i in range(n):
                beta[i] += df[i]
    for i in range(m):
        sat = _clip(y[m + i], linear) if layer[i] > 0 else np.sign(y[i])
        robust_task[i] = (delta_T[i] + eps) * sat
    for j in range(n):
        acc = 0.0
        for i in range(m):
            acc += J[i, j] * (y[4 * m + i] - robust_task[i])
        tau[j] += acc
    if m != n:
        d = np.empty(n)
        for i in range(n):
            d[i] = v[i] - qd_r[i]
        sigma_N = np.empty(n)
        _mv(N, d, sigma_N)
        for i in range(n):
            sw = _clip(sigma_N[i] / null_layer, linear) if null_layer > 0 else np.sign(sigma_N[i])
            null_sw[i] = beta[i] * sw
            d[i] = null_damping * sigma_N[i] + null_sw[i]
        _mv(N, d, sigma_N)
        for i in range(n):
            tau[i] -= sigma_N[i]


@_jit
def lumped_torque(
    Y, Y0, Pi, armature, r, c, centred, J, v, scratch, df, eps, layer, linear, null_damping, null_layer, tau
):  # fmt: skip
    """τ (n,) of eq 26 with the lumped bound (docs/derivations.md D3), in place, from the two
    regressors Y = Y(q, (v + q̇_r)/2, q̈_r) and Y0 = Y(q, (v - q̇_r)/2, 0) of the gravity-free
    model (n, 10n): R = (Y - Y0) Π gives τ̂ = R[:, 0] (+ armature q̈_r) and W = R[:, 1:];
    δT = box(J⁺ᵀ W), β = box(W); ``armature`` of size 0: none. y, J⁺, N, q̇_r, q̈_r, δT and the
    robust terms are the ``scratch`` buffer's (:func:`scratch_views`).
    """
    m, n = J.shape
    _, y, _, _, _, _, Jp, N, qd_r, qdd_r, _, _, _, delta_T, robust_task, null_sw = scratch_views(scratch, m, n)
    cols = Pi.shape[1]
    R = np.zeros((n, cols))
    for i in range(n):
        for p in range(Pi.shape[0]):
            d = Y[i, p] - Y0[i, p]
            if d != 0.0:
                for j in range(cols):
                    R[i, j] += d * Pi[p, j]
    W = R[:, 1:]
    for i in range(n):
        tau[i] = R[i, 0]
    if armature.shape[0] > 0:
        for i in range(n):
            tau[i] += armature[i] * qdd_r[i]
    JW = np.zeros((m, cols - 1))
    for i in range(m):
        for k in range(n):
            a = Jp[k, i]
            for j in range(cols - 1):
                JW[i, j] += a * W[k, j]
    _box(JW, r, c, centred, delta_T)
    beta = np.empty(n if m != n else 0)
    if m != n:
        _box(W, r, c, centred, beta)
    robust_terms(
        tau, delta_T, beta, y, J, Jp, N, v, qd_r, df, eps, layer, linear, null_damping, null_layer, robust_task, null_sw
    )


@_jit
def _add_steps(Mk, Ck, Gk, Mc, Cc, Gc, dM, dC, dG) -> None:  # pragma: no cover - compiled
    """δM += |M_k - M_c|, δC += |C_k - C_c|, δG += |G_k - G_c|, element by element, in place."""
    n = dG.shape[0]
    for i in range(n):
        for j in range(n):
            dM[i, j] += abs(Mk[i, j] - Mc[i, j])
            dC[i, j] += abs(Ck[i, j] - Cc[i, j])
        dG[i] += abs(Gk[i] - Gc[i])


@_jit
def stepped_bounds(Ms, Cs, Gs, centred, M, C, G, dM, dC, dG) -> None:  # pragma: no cover - compiled
    """M̂, Ĉ, Ĝ and δM, δC, δG (eq 4) from the stepped models' M, C, G (k of each: stacks
    (k, n, n), (k, n, n), (k, n), or tuples of k arrays, as ``RegressorModel.stepped_terms``
    gives them), in place: entry 0 the nominal model, then (when the nominal point is not the box's
    centre) the centre, then the centre stepped by each half-width; M, C, G being linear in π,
    max |T(θ) - T̂| over the box = |T_c - T̂| + Σ_i |T_i - T_c|.

    Element by element (no array expressions): numba compiles it in a tenth of the time, once
    per tuple length k (each arm and box gives its own).
    """
    n = G.shape[0]
    M0, C0, G0 = Ms[0], Cs[0], Gs[0]
    for i in range(n):
        for j in range(n):
            M[i, j] = M0[i, j]
            C[i, j] = C0[i, j]
            dM[i, j] = 0.0
            dC[i, j] = 0.0
        G[i] = G0[i]
        dG[i] = 0.0
    c = 0
    if not centred:
        c = 1
        _add_steps(Ms[1], Cs[1], Gs[1], M0, C0, G0, dM, dC, dG)
    Mc, Cc, Gc = Ms[c], Cs[c], Gs[c]
    for k in range(c + 1, len(Ms)):
        _add_steps(Ms[k], Cs[k], Gs[k], Mc, Cc, Gc, dM, dC, dG)


@_jit
def composed_torque(
    M, C, G, dM, dC, dG, J, Jdot, v, scratch, df, eps, layer, linear, null_damping, null_layer, tau
):  # fmt: skip
    """τ (n,) of eq 26 with the composed bound, in place: τ̂ = M̂ q̈_r + Ĉ q̇_r + Ĝ and eq 18's
    δT from eq 8 evaluated right to left (``composed_task_bound``), with D5's parts of |q̈_r|,
    |q̇_r| that J⁺ does not see and β = δM |q̈_r| + δC |q̇_r| + δG for a redundant arm. y, J⁺,
    N, q̇_r, q̈_r, δT and the robust terms are the ``scratch`` buffer's (:func:`scratch_views`).
    """
    m, n = J.shape
    _, y, _, _, _, _, Jp, N, qd_r, qdd_r, _, _, _, delta_T, robust_task, null_sw = scratch_views(scratch, m, n)
    xd_eq = y[2 * m : 3 * m]
    xdd_eq = y[3 * m : 4 * m]
    tn = np.empty(n)
    _mv(M, qdd_r, tau)
    _mv(C, qd_r, tn)
    for i in range(n):
        tau[i] += tn[i]
        tau[i] += G[i]
    axd = _abs(xd_eq)
    qa = np.zeros(n)
    qv = np.zeros(n)
    _amv(Jp, _abs(xdd_eq), qa)
    JdJp = np.zeros((m, m))  # J̇ J⁺, then |J⁺ J̇ J⁺| |ẋ_eq|
    for i in range(m):
        for k in range(n):
            a = Jdot[i, k]
            for j in range(m):
                JdJp[i, j] += a * Jp[k, j]
    JpJdJp = np.zeros((n, m))
    for i in range(n):
        for k in range(m):
            a = Jp[i, k]
            for j in range(m):
                JpJdJp[i, j] += a * JdJp[k, j]
    _amv(JpJdJp, axd, qa)
    _amv(Jp, axd, qv)
    beta = np.empty(n if m != n else 0)
    if m != n:
        p_xd = np.empty(n)
        _mv(Jp, xd_eq, p_xd)
        tm = np.empty(m)
        _mv(Jdot, p_xd, tm)
        for i in range(m):
            tm[i] = xdd_eq[i] - tm[i]
        _mv(Jp, tm, tn)
        for i in range(n):
            qa[i] += abs(qdd_r[i] - tn[i])
            qv[i] += abs(qd_r[i] - p_xd[i])
        for i in range(n):
            beta[i] = dG[i]
        _amv(dM, _abs(qdd_r), beta)  # δM, δC >= 0: |δM| = δM
        _amv(dC, _abs(qd_r), beta)
    for i in range(n):
        tn[i] = dG[i]
    _amv(dM, qa, tn)
    _amv(dC, qv, tn)
    _mtv(Jp, tn, delta_T, True)
    robust_terms(
        tau, delta_T, beta, y, J, Jp, N, v, qd_r, df, eps, layer, linear, null_damping, null_layer, robust_task, null_sw
    )


__all__ = [
    "all_finite",
    "composed_torque",
    "diagnostics",
    "exp3",
    "keep_inputs",
    "limit_torque",
    "log3",
    "lumped_torque",
    "minimum_jerk_block",
    "minimum_jerk_peak",
    "reference_motion",
    "robust_terms",
    "scratch_size",
    "scratch_views",
    "stepped_bounds",
]
