"""The plants a certificate takes from an uncertainty box (docs/derivations.md D19): its
vertices, the nearest regular plant for a degenerate one, and whether a plant lies outside.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from typing import Any

import numpy as np

from robust_impedance._checks import as_vector, require, whole
from robust_impedance.arm.bounds import Uncertainty, certified_box
from robust_impedance.arm.robot import Robot
from robust_impedance.errors import ConfigurationError, RobustImpedanceError
from robust_impedance.loop.tick_map import VERTEX_LIMIT

#: Where a vertex of the box is no plant (its mass matrix is singular: a body whose mass and
#: inertia all reach 0), the plant certified in its place raises those zero coordinates to
#: this fraction of their upper ends (the nearest plant with a loop-rate gain set; a massless
#: body has none: docs/derivations.md D19).
DEGENERATE_FRACTION = 0.05
#: A mass matrix is singular when its smallest eigenvalue is below this fraction of its largest.
SINGULAR_RATIO = 1e-9


def _label(names: Sequence[str], theta: np.ndarray, free: Any) -> str:
    return "{" + ", ".join(f"{names[i]}={theta[i]:.4g}" for i in free) + "}"


def _plant_at(uncertainty: Uncertainty, theta: np.ndarray) -> Robot:
    """The robot at θ, checked: physical and with a positive definite mass matrix.

    Raises:
        ConfigurationError: its mass matrix is singular; or the library's error for a
            non-physical θ.
    """
    robot = uncertainty.robot_at(theta)
    M = robot.terms(robot.neutral(), np.zeros(robot.n)).M
    eig = np.linalg.eigvalsh(0.5 * (M + M.T))
    if not eig[0] > SINGULAR_RATIO * max(eig[-1], 0.0):
        raise ConfigurationError("its mass matrix is singular (a body whose mass and inertia all reach 0)")
    return robot


def _nearest_plants(uncertainty: Uncertainty, theta: np.ndarray, hi: np.ndarray) -> list[tuple[np.ndarray, Robot]]:
    """The plants certified in place of the degenerate vertex θ: the box with that corner cut
    off at :data:`DEGENERATE_FRACTION` of each upper end, whose vertices there are θ with one
    of its zero coordinates raised (each that makes M regular); where no single one does, the
    zero coordinates of one body of the box, then of all, raised together. Empty when none is
    a plant.
    """
    zero = [i for i in range(theta.size) if theta[i] == 0.0 and hi[i] > 0.0]
    groups: list[list[int]] = [[i] for i in zero]
    at = 0
    for item in uncertainty.items:
        idx = [i for i in zero if at <= i < at + len(item.names)]
        at += len(item.names)
        if len(idx) > 1:
            groups.append(idx)
    if len(groups) > 1:
        groups.append(zero)
    out: list[tuple[np.ndarray, Robot]] = []
    for idx in groups:
        if out and len(idx) > 1:
            break  # the single raises cut the corner
        moved = theta.copy()
        moved[idx] = DEGENERATE_FRACTION * hi[idx]
        try:
            out.append((moved, _plant_at(uncertainty, moved)))
        except (RobustImpedanceError, ValueError, RuntimeError):
            continue
        if len(idx) > 1:
            break
    return out


def box_plants(
    uncertainty: Uncertainty | None, box: tuple[np.ndarray, np.ndarray] | None, limit: int = VERTEX_LIMIT
) -> tuple[list[tuple[str, Robot, bool]], list[str]]:
    """The plants to certify: (label, robot, lightest) for each vertex of the certified box
    (``box``, else the whole stated box: a lower end of 0 is a vertex, the arm without its
    tool among them); beyond ``limit`` vertices a Sobol sample of them with the lightest and
    the heaviest corner. And the notes on the vertices that are not plants as stated: a
    degenerate vertex (a body whose mass and inertia all reach 0 makes M singular) is named
    and the nearest plant that can be certified is certified in its place (its label says
    which: ``"{...} in place of {...}"``; :data:`DEGENERATE_FRACTION`); a vertex that is not
    physical at all is left out, with why (docs/derivations.md D19).
    """
    if uncertainty is None:
        return [], []
    require(uncertainty, Uncertainty, "uncertainty", "an Uncertainty (or None)")
    whole(limit, "limit (the most vertices)", 2)
    if box is not None:
        if not isinstance(box, (tuple, list)) or len(box) != 2:
            raise ConfigurationError(f"box must be (lo, hi), each one value per parameter, got {box!r:.80}")
        k = len(uncertainty.names)
        box = (as_vector(box[0], k, "box lo"), as_vector(box[1], k, "box hi"))
        if np.any(box[0] > box[1]):
            bad = [uncertainty.names[i] for i in np.flatnonzero(box[0] > box[1])]
            raise ConfigurationError(f"box: lo > hi for {bad}")
    sub, _ = certified_box(uncertainty, box)
    assert sub is not None
    lo, hi = sub
    free = np.flatnonzero(hi > lo)
    names = uncertainty.names
    if 2 ** len(free) <= limit:
        corners = [np.array(bits) for bits in itertools.product((0, 1), repeat=len(free))]
    else:
        from scipy.stats import qmc  # scipy is a dependency; the sampler is only needed for a big box

        bits = (qmc.Sobol(len(free), seed=0).random(limit - 2) > 0.5).astype(int)
        corners = [np.zeros(len(free), int), np.ones(len(free), int), *bits]
    out, notes = [], []
    for bits in corners:
        theta = uncertainty.center.copy()
        theta[free] = np.where(bits == 1, hi[free], lo[free])
        theta[hi <= lo] = lo[hi <= lo]
        label = _label(names, theta, free)
        try:
            robot = _plant_at(uncertainty, theta)
        except (RobustImpedanceError, ValueError, RuntimeError) as exc:
            near = _nearest_plants(uncertainty, theta, hi) if "singular" in str(exc) else []
            if not near:
                notes.append(f"{label}: {exc}")
                continue
            instead = [_label(names, moved, free) for moved, _ in near]
            notes.append(
                f"{label}: {exc}; certified in its place: {' and '.join(instead)} (the corner cut at "
                f"{DEGENERATE_FRACTION:.0%} of the upper ends)"
            )
            for lab, (_, robot) in zip(instead, near, strict=True):
                out.append((f"{lab} in place of {label}", robot, bool(np.all(bits == 0))))
            continue
        out.append((label, robot, bool(np.all(bits == 0))))
    return out, notes


def outside_box(uncertainty: Uncertainty, box: tuple[np.ndarray, np.ndarray] | None, theta: np.ndarray) -> str | None:
    """Where the box point θ lies outside what a certificate over :func:`box_plants` (``box``,
    else the stated box) covers: past an end of a range, or inside a degenerate vertex's cut
    corner (the simplex the certified plants in its place cut off); None when inside.
    """
    (lo, hi), _ = certified_box(uncertainty, box)  # type: ignore[misc]
    names = uncertainty.names
    bad = [
        f"{names[i]} = {theta[i]:.4g} not in [{lo[i]:.4g}, {hi[i]:.4g}]"
        for i in range(theta.size)
        if not (lo[i] - 1e-9 * max(1.0, abs(lo[i])) <= theta[i] <= hi[i] + 1e-9 * max(1.0, abs(hi[i])))
    ]
    if bad:
        return ", ".join(bad)
    free = np.flatnonzero(hi > lo)
    vertex = np.where(theta - lo <= hi - theta, lo, hi)
    zero = [i for i in free if vertex[i] == 0.0 and hi[i] > 0.0]
    if not zero:
        return None
    reach = sum(theta[i] / (DEGENERATE_FRACTION * hi[i]) for i in zero)
    reach += sum(abs(theta[i] - vertex[i]) / (hi[i] - lo[i]) for i in free if i not in zero)
    if reach >= 1.0:
        return None
    try:
        _plant_at(uncertainty, vertex)
    except (RobustImpedanceError, ValueError, RuntimeError):
        return (
            f"{_label(names, theta, free)} is in the corner cut off at the degenerate vertex "
            f"{_label(names, vertex, free)} (within {DEGENERATE_FRACTION:.0%} of the upper ends)"
        )
    return None


def box_description(
    uncertainty: Uncertainty | None, box: tuple[np.ndarray, np.ndarray] | None
) -> dict[str, tuple[float, float]]:
    """The box :func:`box_plants` takes the vertices of (``box``, else the stated box), as
    parameter name -> (lo, hi): what a certificate over those plants covers.
    """
    return certified_box(uncertainty, box)[1]
