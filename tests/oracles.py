"""The tests' oracles: the compiled kernels' laws restated in plain numpy and Python floats.

The library has one implementation of each law, compiled (controllers/kernel.py: the VSMRC
tick; loop/kernel.py: the elastic wall's force, the rigid wall's constrained dynamics). These
functions state the same laws step by step, as the docs write them, for the tests to check the
kernels against, tick by tick (tests/test_kernel.py). A change to a law is made in its kernel
and here, and the tests say whether the two agree (docs/architecture.md, "One law, one place").
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np

from robust_impedance.controllers.base import Diagnostics, task_inverse
from robust_impedance.controllers.contact_task import APPROACH
from robust_impedance.controllers.impedance import saturate, switching
from robust_impedance.controllers.vsmrc import VSMRCController
from robust_impedance.loop.environments import _NO_FORCE, ElasticWall, PlantState, RigidWall, _held_terms


def _identity(x: np.ndarray) -> np.ndarray:
    return x


def tick(
    ctl: VSMRCController, t: float, q: np.ndarray, v: np.ndarray, F: np.ndarray, diagnostics: bool
) -> tuple[np.ndarray, Diagnostics | None]:
    """VSMRCController.tick in plain numpy, step by step as controllers/vsmrc.py's docstring
    lists (eqs 11-13, 18, 26-27; D6, D8, D20): the oracle the compiled tick is tested against.
    Same arguments, same result, same effect on the run state.
    """
    sat_fn: Callable[[np.ndarray], np.ndarray] = _identity if ctl._linear else saturate
    sl = ctl._sl
    robot = ctl.robot
    J, Jdot, placement = robot.frame_jacobians(q, v)
    ctl._tick_J[0] = J  # the tick's J, which a limited tick's anti-windup reads (as the tick keeps it)
    # Small arrays: ndarray.dot rather than @ (numpy's matmul costs ~0.5 µs more a call).
    w = ctl._w
    w[sl.ref] = ref = ctl.reference_block(t)
    st = ctl.state
    dt = st.interval
    if dt == dt and abs(dt - ctl.period) > 1e-9 * ctl.period:  # not one period since the last tick
        Phi, Gamma = ctl._zoh(dt)  # the exact zero-order hold over the real interval
        st.z = z = Phi.dot(st.z_prev) + Gamma.dot(st.u_prev)
    else:
        z = st.z
    w[sl.e] = robot.task.error_at(placement.translation, placement.rotation, ref[sl.e])
    w[sl.xdot] = J.dot(v)
    w[sl.F] = F
    w[sl.z] = z
    y = ctl._K.dot(w)
    task = ctl.task
    if task is not None and st.task is not None and st.task.phase == APPROACH:
        # An impact stops the normal motion within a tick: ė_i jumps by about v_a, and so
        # would s_i; z_i takes the jump instead, s_i goes on from where it was (a bumpless
        # landing, docs/derivations.md D20)
        i = task.axis
        edot_i = float(w[sl.xdot][i] - ref[ctl.m + i])
        if st.edot_axis == st.edot_axis and abs(edot_i - st.edot_axis) > 0.5 * task.approach_speed:
            z = z - ctl._F2inv.dot(y[sl.s] - st.s_last)
            w[sl.z] = z
            y = ctl._K.dot(w)
        st.edot_axis = edot_i
        st.s_last[:] = y[sl.s]
    s, xd_eq, xdd_eq = y[sl.s], y[sl.xd_eq], y[sl.xdd_eq]

    inv = task_inverse(J, ctl.min_singular_value, q)
    Jp, N = inv.Jp, inv.N
    if N is None:  # eq 27
        qd_r = Jp.dot(xd_eq)
        qdd_r = Jp.dot(xdd_eq - Jdot.dot(qd_r))
    else:  # docs/derivations.md D6: q̇_r = J⁺ẋ_eq + Nν and its exact derivative
        nu = (q - st.q_posture) * -ctl.posture_gain
        wv = inv.AAinv.dot(xd_eq - J.dot(nu))  # type: ignore[union-attr]
        qd_r = J.T.dot(wv) + nu  # = J⁺ ẋ_eq + N ν
        g = Jdot.T.dot(wv) - ctl.posture_gain * v
        qdd_r = Jp.dot(xdd_eq - Jdot.dot(qd_r)) + N.dot(g)

    if ctl._smooth:
        sat = sat_fn(y[sl.s_scaled])
    else:  # the sign function where Δ = 0
        sat = switching(s, ctl._layer)
        pos = ctl._layer > 0
        sat[pos] = sat_fn(y[sl.s_scaled][pos])
    tau_model, delta_T, beta = ctl._model_and_bounds(t, q, v, (J, Jp, Jdot, N), (qd_r, qdd_r, xd_eq, xdd_eq))
    robust_task = (delta_T + ctl.eps) * sat
    tau = tau_model + J.T.dot(y[sl.force_term] - robust_task)  # eq 26
    if N is not None:  # drive the null-space part of σ to zero too
        sigma_N = N.dot(v - qd_r)
        if ctl.null_boundary_layer > 0:
            sw_N = sat_fn(sigma_N * ctl._inv_null_layer)
        else:
            sw_N = np.sign(sigma_N)
        null_sw = beta * sw_N
        tau -= N.dot(ctl.null_damping * sigma_N + null_sw)
    st.z_prev, st.u_prev = z, y[sl.u]
    st.z = y[sl.z_next]
    if not diagnostics:
        return tau, None
    robust = -J.T.dot(robust_task)
    if N is not None:
        robust -= N.dot(null_sw)
    m = ctl.m
    x_d, xd_d, F_d = ref[:m], ref[m : 2 * m], ref[3 * m :]  # ref is fresh each tick
    rb = st.reaching
    assert rb is not None  # set by start()
    return tau, Diagnostics(
        float(t),
        s,
        z,
        w[sl.e].copy(),
        w[sl.xdot] - xd_d,
        F - F_d,
        x_d,
        F_d,
        delta_T,
        robust,
        v - qd_r,
        qd_r,
        qdd_r,
        inv.sigma_bound,
        rb.t_max,
        rb.envelope_at(t - st.t0),
        dt,
        tau,
        np.zeros(ctl.n),
    )


def elastic_force(wall: ElasticWall, p: np.ndarray, vel: np.ndarray) -> np.ndarray:
    """ElasticWall.force on Python floats (the compiled law, loop/kernel.elastic_force, its oracle)."""
    nx, ny, nz = wall._n
    px, py, pz = p.tolist()
    depth = nx * px + ny * py + nz * pz - wall._offset
    frozen = wall._frozen
    if frozen is False or (depth <= 0.0 and frozen is None):
        return _NO_FORCE
    vx, vy, vz = vel.tolist()
    vn = nx * vx + ny * vy + nz * vz
    f_n = wall.k_e * depth + wall.b_e * vn
    if f_n <= 0.0 and frozen is None:
        return _NO_FORCE
    g = 0.0
    if wall.mu != 0.0:
        vt2 = max(vx * vx + vy * vy + vz * vz - vn * vn, 0.0)
        g = wall.mu * f_n / math.sqrt(vt2 + wall.v_s * wall.v_s)
    c = f_n - g * vn
    return np.array((c * nx + g * vx, c * ny + g * vy, c * nz + g * vz))


def rigid_constrained(wall: RigidWall, ps: PlantState, q, v, tau, sign: float):
    """RigidWall._constrained in numpy (the compiled law, loop/kernel.rigid_constraint, its oracle).

    The KKT system [[M, Jdᵀ], [Jn, 0]] [q̈; λ] = [τ - h; c] by its Schur complement: with
    q̈_free = M⁻¹ (τ - h) (Pinocchio's ``aba``) and M⁻¹ (Pinocchio's ``computeMinverse``),
    λ = (Jn q̈_free - c) / (Jn M⁻¹ Jdᵀ) and q̈ = q̈_free - M⁻¹ Jdᵀ λ (Jd = J'(n + s μ t̂)).
    """
    placement, J6, drift_acc, a_free, Minv = _held_terms(ps, q, v, tau)
    J = J6[:3]
    depth = wall.penetration(placement.translation)
    vel = J.dot(v)
    n = wall.normal
    Jn = n.dot(J)
    c = -n.dot(drift_acc) - 2.0 * wall.omega * Jn.dot(v) - wall.omega**2 * depth
    MJn = Minv.dot(Jn)
    slip = wall._slip_direction(vel)
    MJt = Minv.dot(slip.dot(J))
    free_n = Jn.dot(a_free) - c

    def solve(sgn):
        mu = sgn * wall.mu
        lam = free_n / (Jn.dot(MJn) + mu * Jn.dot(MJt))
        return a_free - (MJn + mu * MJt) * lam, lam, n + mu * slip  # so that the force is λ n + μ |λ| t̂

    a, lam, direction = solve(sign)
    if wall.bilateral and lam * sign < 0.0 and wall.mu > 0.0:  # λ changed sign: friction too
        sign = -sign
        a, lam, direction = solve(sign)
    return a, float(lam), direction, sign
