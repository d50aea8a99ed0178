"""A VSMRC controller's run state (:class:`VSMRCState`), where the tick's quantities sit in
its stacked vectors, and the seam through which the analysis layer registers the loop-rate
check a controller runs at its first start (:func:`register_start_check`).
"""

from __future__ import annotations

import importlib
import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from robust_impedance._checks import as_vector
from robust_impedance.controllers.base import (
    ControllerState,
    LoopSpec,
)
from robust_impedance.controllers.impedance import (
    ReachingBound,
)


class _Slices(NamedTuple):
    """Where each quantity sits in the tick's stacked vectors (:meth:`VSMRCController._tick_map`)."""

    # input w = [e, ẋ, F, z, x_d, ẋ_d, ẍ_d, F_d]
    e: slice
    xdot: slice
    F: slice
    z: slice
    ref: slice
    # output y = [s, s/Δ, ẋ_eq, ẍ_eq, F - D s, z⁺, u]
    s: slice
    s_scaled: slice
    xd_eq: slice
    xdd_eq: slice
    force_term: slice
    z_next: slice
    u: slice


def _slices(m: int) -> _Slices:
    def blk(i: int, count: int = 1) -> slice:
        return slice(i * m, (i + count) * m)

    return _Slices(
        e=blk(0),
        xdot=blk(1),
        F=blk(2),
        z=blk(3),
        ref=blk(4, 4),
        s=blk(0),
        s_scaled=blk(1),
        xd_eq=blk(2),
        xdd_eq=blk(3),
        force_term=blk(4),
        z_next=blk(5),
        u=blk(6),
    )


@dataclass
class VSMRCState(ControllerState):
    """A VSMRC controller's run state (:class:`~robust_impedance.controllers.base.ControllerState`
    plus its own).

    Attributes:
        z: The compensator state for the next tick (m,) [m/s].
        z_prev, u_prev: The z this tick used and the compensator input u it computed (m,):
            what a tick after another interval than the period integrates from (D8).
        t0: Start time of the run [s].
        q_posture: The null-space posture q_p of the run (n,) [rad].
        reaching: The reaching-phase bound of eqs 19-20 of the run (None before a start).
        edot_axis: The contact task's normal ė the previous tick [m/s] (NaN: none yet), to
            see an impact stop the motion within a tick.
        s_last: s the previous tick (m,) [m/s] (empty: none yet), which an impact's bumpless
            landing keeps (docs/derivations.md D20).
    """

    z: np.ndarray = field(default_factory=lambda: np.zeros(0))
    z_prev: np.ndarray = field(default_factory=lambda: np.zeros(0))
    u_prev: np.ndarray = field(default_factory=lambda: np.zeros(0))
    t0: float = 0.0
    q_posture: np.ndarray = field(default_factory=lambda: np.zeros(0))
    reaching: ReachingBound | None = None
    edot_axis: float = math.nan
    s_last: np.ndarray = field(default_factory=lambda: np.zeros(0))

    def vector(self) -> np.ndarray:
        """The compensator state z (m,) [m/s]."""
        return self.z.copy()

    def with_vector(self, x: np.ndarray) -> VSMRCState:
        """A copy with z = ``x``."""
        out = self.copy()
        out.z = as_vector(x, self.z.size, "x (the compensator state z)").copy()
        return out


#: The loop-rate check run once at a controller's first start (or at construction, given q0):
#: ``check(spec, q, delta_T, mode) -> report``: mode True (raise), False (warn) or ``"note"``
#: (only return the report); the report has ``ok`` and ``summary()`` (a CheckReport). The
#: analysis layer, above the controllers, installs it
#: (:func:`robust_impedance.analysis.loop_rate.start_check`).
StartCheck = Callable[[LoopSpec, np.ndarray, np.ndarray, bool | str], Any]


#: The registered start check (:func:`register_start_check`), one slot, and whether anything
#: registered (None registered removes the check).
_START_CHECK: list[StartCheck | None] = [None]
_REGISTERED = [False]

#: The module that registers the library's own start check when it is imported.
_ANALYSIS = "robust_impedance.analysis.conditions"


def register_start_check(check: StartCheck | None) -> None:
    """Register the loop-rate check a VSMRC controller runs once, at its first start: the seam
    through which the analysis layer, above the controllers, provides it
    (:func:`robust_impedance.analysis.loop_rate.start_check`); None removes it.
    """
    _START_CHECK[0] = check
    _REGISTERED[0] = True


def registered_start_check() -> StartCheck | None:
    """The registered start check; when nothing registered one yet (a program that imported
    only the controllers' modules), the analysis layer's, loaded by name to register itself.
    """
    if not _REGISTERED[0]:
        importlib.import_module(_ANALYSIS)
    return _START_CHECK[0]
