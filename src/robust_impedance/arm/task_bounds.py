"""The element-wise bounds in joint space (eq 4) and their task-space images (eq 8), and the
sub-boxes a design and a certificate are for.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from robust_impedance.arm.regressor_model import ModelTerms


class JointBounds(NamedTuple):
    """Element-wise joint-space bounds of eq 4 at one state.

    Attributes:
        dM: δM(q), shape (n, n).
        dC: δC(q, q̇), shape (n, n).
        dG: δG(q), shape (n,).
    """

    dM: np.ndarray
    dC: np.ndarray
    dG: np.ndarray


class TaskBounds(NamedTuple):
    """Element-wise task-space bounds of eq 8: δM(x) (m, m), δC(x, ẋ) (m, m), δG(x) (m,)."""

    dM: np.ndarray
    dC: np.ndarray
    dG: np.ndarray


def task_inertia_bound(dM: np.ndarray, Jinv: np.ndarray) -> np.ndarray:
    """Eq 8's δM(x) = |J⁻ᵀ| δM(q) |J⁻¹|, shape (m, m) (docs/derivations.md D5).

    Args:
        dM: δM(q), shape (n, n).
        Jinv: J⁻¹ (or a right inverse for a redundant arm), shape (n, m).
    """
    return abs(Jinv.T).dot(dM).dot(abs(Jinv))


def task_bounds(jb: JointBounds, Jinv: np.ndarray, Jdot: np.ndarray) -> TaskBounds:
    """Task-space images of the joint-space bounds, eq 8 (docs/derivations.md D5).

    δM(x) = |J⁻ᵀ| δM(q) |J⁻¹|, δC(x) = |J⁻ᵀ| δC(q) |J⁻¹| + |J⁻ᵀ| δM(q) |J⁻¹ J̇ J⁻¹|,
    δG(x) = |J⁻ᵀ| δG(q).

    Args:
        jb: Joint-space bounds.
        Jinv: J⁻¹ (or a right inverse for a redundant arm), shape (n, m).
        Jdot: J̇, shape (m, n).
    """
    aJinvT = np.abs(Jinv.T)
    dCx = aJinvT @ jb.dC @ np.abs(Jinv) + aJinvT @ jb.dM @ np.abs(Jinv @ Jdot @ Jinv)
    return TaskBounds(task_inertia_bound(jb.dM, Jinv), dCx, aJinvT @ jb.dG)


def composed_task_bound(
    jb: JointBounds | ModelTerms,
    Jinv: np.ndarray,
    Jdot: np.ndarray,
    xd_eq: np.ndarray,
    xdd_eq: np.ndarray,
    extra_a: np.ndarray | None = None,
    extra_v: np.ndarray | None = None,
) -> np.ndarray:
    """Eq 18's δT = δM(x) |ẍ_eq| + δC(x) |ẋ_eq| + δG(x) with the matrices of eq 8
    (:func:`task_bounds`), evaluated right to left with matrix-vector products only:
    ``|J⁻ᵀ| (δM (|J⁻¹| |ẍ_eq| + |J⁻¹ J̇ J⁻¹| |ẋ_eq| + a') + δC (|J⁻¹| |ẋ_eq| + v') + δG)``,
    shape (m,) [N].

    Args:
        jb: δM, δC, δG at the tick's state (:class:`JointBounds` or :class:`ModelTerms`).
        Jinv: J⁻¹ or a right inverse, shape (n, m); Jdot: J̇, shape (m, n).
        xd_eq, xdd_eq: ẋ_eq, ẍ_eq of eq 18, shape (m,).
        extra_a, extra_v: a', v' (n,): the parts of |q̈_r|, |q̇_r| that J⁻¹ ẍ_eq and J⁻¹ ẋ_eq
            do not see (a redundant arm's null-space motion, docs/derivations.md D5); None
            for a square J.
    """
    aJp = abs(Jinv)
    axd = abs(xd_eq)
    qa = aJp.dot(abs(xdd_eq)) + abs(Jinv.dot(Jdot.dot(Jinv))).dot(axd)
    qv = aJp.dot(axd)
    if extra_a is not None:
        qa += extra_a
    if extra_v is not None:
        qv += extra_v
    return aJp.T.dot(jb.dM.dot(qa) + jb.dC.dot(qv) + jb.dG)
