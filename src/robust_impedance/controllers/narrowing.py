"""The box narrows as the arm moves (docs/derivations.md D25, D26): a controller that runs the
one designed for the stated box, feeds the set-membership estimator
(:class:`~robust_impedance.arm.set_membership.SetMembership`) from its own ticks, and switches to
gains designed and certified for the narrowed box.

On the tick's path it only keeps the tick (t, q, q̇, F, τ: a few array copies); every
:attr:`NarrowingConfig.every` seconds it feeds the kept ticks to the estimator (the regressors)
and narrows the box (the linear programmes): work a real loop does beside the tick, which the
record times. A design for the narrowed box (the ``designer``: the scenario's own design and
certificate on that box) is ready :attr:`NarrowingConfig.latency` seconds of *run* time later
(the modelled time a certificate takes, so a simulation stays deterministic); the switch
happens only if the box it was certified for still contains the feasible set. At a switch
the new controller takes the old one's run state (z, the task's phase, the rate limit's last
torque: s and z stay continuous, the impedance and the compensator being the same), and the
torque blends from the old law's to the new one's over :attr:`NarrowingConfig.blend` seconds
(a minimum-jerk gain schedule, within a tick's torque-rate limit of the last torque). An empty
feasible set (the error bound was wrong, or the plant changed) is evidence: the prior
controller at once, the estimator restarted from the prior box, said in the record.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, replace
from typing import Any

import numpy as np
import numpy.typing as npt

from robust_impedance._config import setting
from robust_impedance.arm.bounds import Uncertainty
from robust_impedance.arm.set_membership import ReadingErrors, SetMembership
from robust_impedance.controllers.base import Controller, ControllerInfo
from robust_impedance.errors import ConfigurationError, RobustImpedanceError


@dataclass(frozen=True)
class NarrowingConfig:
    """How the box narrows along a run (``[uncertainty] narrow = true`` and its keys)."""

    epsilon: float | None = setting(
        None, doc="bound on a window's equation error per joint (readings, torque, quadrature); unset: each "
        "window's own from the reading errors (D25's error model)", unit="N m s", range="> 0",
        key="uncertainty.narrow_epsilon",
    )  # fmt: skip
    errors: ReadingErrors | None = setting(
        None, doc="the readings' and the torque's error bounds the error model takes (a scenario's: "
        "narrow_errors, else its [faults]' bounds, or narrow_sigmas of their σ)",
    )  # fmt: skip
    sigmas: float = setting(
        3.0, doc="with Gaussian [faults] and no stated errors: the error model takes this many σ of each reading "
        "(each past it with probability 2 (1 - Φ(k)): 0.27 % at 3)", range="> 0", key="uncertainty.narrow_sigmas",
    )  # fmt: skip
    window: int = setting(20, doc="ticks per window of the momentum equation", range=">= 2",
                          key="uncertainty.narrow_window")  # fmt: skip
    every: float = setting(0.1, doc="time between narrowings", unit="s", range="> 0", key="uncertainty.narrow_every")
    latency: float = setting(
        0.2, doc="modelled time a design and its certificate take (run time: runs stay deterministic)", unit="s",
        range=">= 0", key="uncertainty.narrow_latency",
    )  # fmt: skip
    designs: int = setting(4, doc="most designs for narrowed boxes in a run", range=">= 0",
                           key="uncertainty.narrow_designs")  # fmt: skip
    shrink: float = setting(
        0.5, doc="a new design when a coordinate's interval is this fraction of the active design's or less",
        range="(0, 1)", key="uncertainty.narrow_shrink",
    )  # fmt: skip
    blend: float = setting(0.3, doc="time the torque blends from the old gains' to the new", unit="s",
                           range=">= 0", key="uncertainty.narrow_blend")  # fmt: skip
    variation: float | None = setting(
        70.0, doc="the narrowed designs' gains fit so the readings' noise moves the torque no more than this a "
        "second (D22; None: as the scenario's own design)", unit="N m/s", range="> 0",
        key="uncertainty.narrow_variation",
    )  # fmt: skip
    age: int = setting(0, doc="the joint readings' age [ticks]: the torque a reading goes with", range=">= 0")

    def __post_init__(self) -> None:
        def check(name: str, ok: bool, what: str) -> None:
            if not ok:
                raise ConfigurationError(f"narrowing: {name} must be {what}, got {getattr(self, name)!r}")

        def number(x: Any) -> bool:
            return isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)

        def count(x: Any, low: int) -> bool:
            return isinstance(x, int) and not isinstance(x, bool) and x >= low

        check(
            "epsilon",
            self.epsilon is None or (number(self.epsilon) and self.epsilon > 0),
            "None or a number > 0 [N m s]",
        )
        if self.epsilon is None and not isinstance(self.errors, ReadingErrors):
            raise ConfigurationError(
                "narrowing: give epsilon [N m s] or the reading errors (ReadingErrors) it follows from"
            )
        if self.errors is not None:
            self.errors.checked()
        check("window", count(self.window, 2), "an integer >= 2 [ticks]")
        check("sigmas", number(self.sigmas) and self.sigmas > 0, "a number > 0")
        check("every", number(self.every) and self.every > 0, "a time > 0 [s]")
        check("latency", number(self.latency) and self.latency >= 0, "a time >= 0 [s]")
        check("designs", count(self.designs, 0), "an integer >= 0")
        check("shrink", number(self.shrink) and 0 < self.shrink < 1, "a fraction in (0, 1)")
        check("blend", number(self.blend) and self.blend >= 0, "a time >= 0 [s]")
        check("age", count(self.age, 0), "an integer >= 0 [ticks]")
        check("variation", self.variation is None or (number(self.variation) and self.variation > 0),
              "None or a torque rate > 0 [N m/s]")  # fmt: skip


class _Ticks:
    """The ticks kept for the estimator (t, q, q̇, F, τ), in arrays that double when full."""

    def __init__(self, n: int, m: int, capacity: int = 1024):
        self.count = 0
        self.t = np.empty(capacity)
        self.q, self.v, self.tau = (np.empty((capacity, n)) for _ in range(3))
        self.F = np.empty((capacity, m))

    def add(self, t: float, q: np.ndarray, v: np.ndarray, F: np.ndarray | None, tau: np.ndarray) -> None:
        k = self.count
        if k == self.t.shape[0]:
            for name in ("t", "q", "v", "tau", "F"):
                old = getattr(self, name)
                new = np.empty((2 * old.shape[0], *old.shape[1:]))
                new[:k] = old
                setattr(self, name, new)
        self.t[k] = t
        self.q[k] = q
        self.v[k] = v
        self.tau[k] = tau
        if F is None:
            self.F[k] = 0.0
        else:
            self.F[k] = F
        self.count = k + 1

    def keep_last(self, rows: int) -> None:
        """Forget all but the last ``rows`` ticks (those fed already: a long run keeps little)."""
        drop = self.count - rows
        if drop <= 0:
            return
        for name in ("t", "q", "v", "tau", "F"):
            a = getattr(self, name)
            a[:rows] = a[drop : self.count]
        self.count = rows


class NarrowingController:
    """A controller whose gains follow the narrowed box (module docstring).

    Everything a loop asks of a controller is the active one's (:attr:`active`); this one adds
    what it keeps of the ticks, the narrowing and the switches (:meth:`run_extra`, the run
    record's ``info.extra["narrowing"]``). A :class:`~robust_impedance.controllers.base.Controller`
    (registered as one).

    Args:
        controller: The controller designed for the stated box (the prior).
        uncertainty: The stated box (its coordinates are the estimator's).
        designer: The narrowed box (an :class:`Uncertainty`) -> a controller designed and
            certified for it; raising :class:`~robust_impedance.errors.RobustImpedanceError`
            when no gain set holds it (the prior gains are kept, said).
        config: The estimator's bound and rates (kept as :attr:`narrowing`; ``config`` is the
            active controller's own).
    """

    def __init__(
        self,
        controller: Controller,
        uncertainty: Uncertainty,
        designer: Callable[[Uncertainty], Controller],
        config: NarrowingConfig | None = None,
    ):
        if not isinstance(controller, Controller) or controller.loop_spec() is None:
            raise ConfigurationError(
                f"controller must be a Controller with a loop spec, whose gains a design makes (VSMRC's), got "
                f"{type(controller).__name__}"
            )
        if not isinstance(uncertainty, Uncertainty) or uncertainty.n != controller.n:
            raise ConfigurationError("uncertainty must be an Uncertainty of the controller's arm")
        if not callable(designer):
            raise ConfigurationError("designer must be a function of an Uncertainty returning a Controller")
        self.narrowing = config or NarrowingConfig()
        self.prior, self.uncertainty, self.designer = controller, uncertainty, designer
        self._restart(None)

    # ------------------------------------------------------------------ delegation
    def __getattr__(self, name: str) -> Any:
        if name.startswith("__") or name in ("active", "_old"):
            raise AttributeError(name)
        return getattr(self.active, name)

    @property
    def state(self) -> Any:
        """The active controller's run state."""
        return self.active.state

    def _restart(self, t: float | None) -> None:
        """A run's start: the prior controller, a fresh estimator, nothing kept."""
        c = self.narrowing
        self.active: Controller = self.prior
        self._old: Controller | None = None
        self._box = (self.uncertainty.lo.copy(), self.uncertainty.hi.copy())  # the active design's box
        self._sm = self._estimator()
        self._ticks = _Ticks(self.prior.n, self.prior.m)
        self._fed = 0
        self._t_last = -math.inf
        self._last_tau: np.ndarray | None = None  # the torque of the last tick [N m]
        self._next = math.inf if t is None else t + c.every
        self._pending: tuple[float, Controller, np.ndarray, np.ndarray] | None = None
        self._designs = 0
        self._blend = (0.0, 0.0)
        self.history: dict[str, list] = {"t": [], "lo": [], "hi": [], "slabs": []}
        self.events: list[dict[str, Any]] = []
        self._cost: list[float] = []
        if t is not None:
            self._note(t, self.uncertainty.lo, self.uncertainty.hi, 0)

    def _estimator(self) -> SetMembership:
        """A fresh estimator from the prior box."""
        c = self.narrowing
        return SetMembership(self.uncertainty, c.epsilon, c.window, c.errors)

    # ------------------------------------------------------------------ the loop's calls
    def reset(self, t: float, q: npt.ArrayLike, v: npt.ArrayLike, F: npt.ArrayLike | None = None) -> None:
        """Start a run: the prior controller's reset, and the narrowing from the prior box."""
        self._restart(float(t))
        self.prior.reset(t, q, v, F)

    def compute(
        self,
        t: float,
        q: npt.ArrayLike,
        v: npt.ArrayLike,
        F: npt.ArrayLike | None = None,
        diagnostics: bool = False,
        check: bool = True,
    ) -> Any:
        """The active controller's tick (blended with the previous one's just after a switch);
        the tick kept for the estimator, and at the narrowing's times the work beside the tick.
        """
        if self._old is None:
            out = self.active.compute(t, q, v, F, diagnostics, check)
        else:
            out = self._blended(t, q, v, F, diagnostics, check)
        if t > self._t_last:
            self._t_last = t
            self._last_tau = out[0] if diagnostics else out
            self._ticks.add(t, q, v, F, self._last_tau)  # type: ignore[arg-type]
            if t >= self._next:
                self._beside(t)
        return out

    def _blended(self, t, q, v, F, diagnostics, check) -> Any:
        """The tick during a switch's blend: (1 - α) τ_old + α τ_new, α = the minimum-jerk
        profile from 0 to 1 over ``blend`` seconds (zero slope at both ends: a gain schedule from
        the old gains to the new, which takes s in hand before its torque counts), within a tick's
        torque-rate limit of the last torque when the controller has one.
        """
        old, new = self._old, self.active
        assert old is not None
        out_new = new.compute(t, q, v, F, diagnostics, check)
        out_old = old.compute(t, q, v, F, False, check)
        tau_new = out_new[0] if diagnostics else out_new
        start, length = self._blend
        x = min(1.0, (t - start) / length) if length > 0 else 1.0
        alpha = x * x * x * (10.0 - 15.0 * x + 6.0 * x * x)
        tau = (1.0 - alpha) * out_old + alpha * tau_new
        rate, last = new.torque_rate_limit, self._last_tau
        if rate is not None and last is not None and t > self._t_last:  # within a tick's rate limit of the last
            step = rate * (t - self._t_last)
            tau = np.clip(tau, last - step, last + step)
        if x >= 1.0:
            self._old = None
        for law in (new, old):  # each rate limit goes on from what the arm got
            if law.state.tau_applied is not None:
                law.state.tau_applied = tau.copy()
        return (tau, out_new[1]) if diagnostics else tau

    # ------------------------------------------------------------------ beside the tick
    def _beside(self, t: float) -> None:
        """Feed the kept ticks, narrow, and act on the box: a fallback, a design, a switch."""
        c = self.narrowing
        self._next = t + c.every
        started = time.perf_counter()
        self._feed()
        box = self._sm.update()
        self._cost.append(time.perf_counter() - started)
        if box is None:  # evidence, not a crash: the prior gains, the prior box, a fresh estimator
            self.events.append({"t": t, "event": "empty", "said": "no plant of the box explains the ticks: the "
                                "error bound was wrong or the plant changed; back to the prior box"})  # fmt: skip
            self._sm = self._estimator()
            self._pending = None
            if self.active is not self.prior:
                self._switch(t, self.prior, self.uncertainty.lo.copy(), self.uncertainty.hi.copy(), "prior")
            self._note(t, self.uncertainty.lo, self.uncertainty.hi, 0)
            return
        self._note(t, box.lo, box.hi, box.slabs)
        pending = self._pending
        if pending is not None and t + 1e-12 >= pending[0] and self._old is None:  # not within a blend
            self._pending = None
            _, ctl, lo, hi = pending
            if np.all(lo <= self._sm.lo + 1e-12) and np.all(self._sm.hi <= hi + 1e-12):
                self._switch(t, ctl, lo, hi, "narrowed")
            pending = None
        if pending is None and self._designs < c.designs and self._narrower(box.lo, box.hi):
            self._design(t, box.lo.copy(), box.hi.copy())

    def _feed(self) -> None:
        """The kept ticks to the estimator: the reading of tick j (``age`` ticks old) with the
        torque held from tick j - age, at that tick's time; Jᵀ F from the reading's q.
        """
        k, age, ticks, robot = self._ticks.count, self.narrowing.age, self._ticks, self.prior.robot
        for j in range(max(self._fed, age), k):
            i = j - age
            F = ticks.F[j]
            J = robot.terms(ticks.q[j], ticks.v[j]).J if np.any(F) else None
            self._sm.add(float(ticks.t[i]), ticks.q[j], ticks.v[j], ticks.tau[i], None if J is None else J.T @ F, J)
        ticks.keep_last(age)  # the torques the next readings go with
        self._fed = ticks.count

    def _narrower(self, lo: np.ndarray, hi: np.ndarray) -> bool:
        """Whether some coordinate's interval is ``shrink`` of the active design's or less."""
        width = self._box[1] - self._box[0]
        free = width > 0
        return bool(np.any((hi - lo)[free] <= self.narrowing.shrink * width[free]))

    def _design(self, t: float, lo: np.ndarray, hi: np.ndarray) -> None:
        """A design for the box, ready ``latency`` seconds of run time from now (or why none)."""
        self._designs += 1
        try:
            ctl = self.designer(self.uncertainty.narrowed(lo, hi))
        except RobustImpedanceError as exc:
            self.events.append({"t": t, "event": "refused", "said": f"no design for the narrowed box: {exc}"})
            self._box = (lo, hi)  # not asked again until the box narrows past this one
            return
        if not isinstance(ctl, Controller) or ctl.loop_spec() is None:
            raise ConfigurationError(
                f"the designer must return a Controller with a loop spec, got {type(ctl).__name__}"
            )
        self._pending = (t + self.narrowing.latency, ctl, lo, hi)

    def _switch(self, t: float, ctl: Controller, lo: np.ndarray, hi: np.ndarray, what: str) -> None:
        """To ``ctl`` with the active controller's run state; the torque blends."""
        old = self.active
        a, b = old.loop_spec(), ctl.loop_spec()
        assert a is not None and b is not None  # checked when given
        if not (np.array_equal(a.gains.F1, b.gains.F1) and np.array_equal(a.gains.F2, b.gains.F2)):
            self.events.append({"t": t, "event": "kept", "said": "the design for the narrowed box changes the "
                                "impedance (s would jump): the active gains kept"})  # fmt: skip
            return
        length = float(self.narrowing.blend)
        if self._old is ctl:  # within a blend away from ctl: run it back from where it is (α is symmetric)
            start, length = self._blend
            x = min(1.0, (t - start) / length) if length > 0 else 1.0
            self._blend = (float(t) - (1.0 - x) * length, length)
        else:
            ctl.restore(old.snapshot())
            self._blend = (float(t), length)
        self.active, self._old = ctl, old
        self._box = (lo, hi)
        box = {n: [float(x), float(y)] for n, x, y in zip(self.uncertainty.names, lo, hi, strict=True)}
        self.events.append({"t": t, "event": "switch", "to": what, "box": box})

    def _note(self, t: float, lo: np.ndarray, hi: np.ndarray, slabs: int) -> None:
        h = self.history
        h["t"].append(float(t))
        h["lo"].append([float(x) for x in lo])
        h["hi"].append([float(x) for x in hi])
        h["slabs"].append(int(slabs))

    # ------------------------------------------------------------------ what the record keeps
    def describe(self) -> ControllerInfo:
        """The active controller's description, with the narrowing's settings."""
        info = self.active.describe()
        return replace(info, parameters={**info.parameters, "narrowing": asdict(self.narrowing)})

    def run_extra(self) -> dict[str, Any]:
        """What the run record keeps (``info.extra["narrowing"]``): the narrowed box at each
        update in the box's coordinates (``theta_lo``, ``theta_hi``) and in the physical
        parameters (``box_lo``, ``box_hi``, in the order of ``Uncertainty.physical_names``),
        the events (switches, empty sets, refused designs) and the work's wall time.
        """
        unc, h = self.uncertainty, self.history
        phys = [unc.physical_box(np.array(a), np.array(b)) for a, b in zip(h["lo"], h["hi"], strict=True)]
        cost = np.array(self._cost) if self._cost else np.zeros(1)
        return {
            "narrowing": {
                "names": list(unc.physical_names),
                "theta_names": list(unc.names),
                "t": list(h["t"]),
                "box_lo": [p[0].tolist() for p in phys],
                "box_hi": [p[1].tolist() for p in phys],
                "theta_lo": h["lo"],
                "theta_hi": h["hi"],
                "slabs": h["slabs"],
                "events": list(self.events),
                "designs": self._designs,
                "update_seconds": {"mean": float(cost.mean()), "max": float(cost.max())},
                "config": asdict(self.narrowing),
            }
        }

    # ------------------------------------------------------------------ copies
    def fork(self) -> Controller:
        """A fork of the prior (what generic code forks a controller for, a certificate's or a
        check's runs, certifies the prior: each narrowed box's design is certified when made);
        :meth:`again` is a fresh narrowing controller.
        """
        return self.prior.fork()

    def again(self) -> NarrowingController:
        """A fresh narrowing controller on a fork of the prior (run-time data of its own)."""
        return NarrowingController(self.prior.fork(), self.uncertainty, self.designer, self.narrowing)


Controller.register(NarrowingController)


__all__ = ["NarrowingConfig", "NarrowingController"]
