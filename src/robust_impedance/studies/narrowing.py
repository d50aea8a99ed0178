"""The box narrowed along a run (docs/derivations.md D25): a run's record fed to the set-membership
estimator (:class:`~robust_impedance.arm.set_membership.SetMembership`) as the loop would feed it,
the narrowed box every ``every`` seconds: what an online estimator would have known, and when;
and the box an online run narrowed (:func:`history_of_run`, D26).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from robust_impedance.arm.bounds import Uncertainty
from robust_impedance.arm.set_membership import SetMembership
from robust_impedance.errors import ConfigurationError
from robust_impedance.loop.record import Run


@dataclass(frozen=True)
class NarrowingHistory:
    """The narrowed box along a run.

    Attributes:
        names: The box's coordinates (``Uncertainty.names``).
        t: Update times (u,) [s], the run's start (the prior box) first.
        lo, hi: The narrowed box at each update (u, k); the prior box again after an empty set.
        empty: Update times at which the feasible set was empty (the bound or the plant was
            wrong: the estimator restarted from the prior box).
        slabs: Slabs used at each update (u,).
        switches: Times at which the gains switched to a design for a narrowed box (or back to
            the prior's) along an online run (:func:`history_of_run`); none offline.
        truth: The simulated plant's coordinates (k,) when the record has them (a scenario's run).
    """

    names: tuple[str, ...]
    t: np.ndarray
    lo: np.ndarray
    hi: np.ndarray
    empty: tuple[float, ...]
    slabs: np.ndarray
    switches: tuple[float, ...] = ()
    truth: np.ndarray | None = None

    def interval(self, name: str) -> tuple[np.ndarray, np.ndarray]:
        """The interval of one coordinate along the run: (lo (u,), hi (u,))."""
        if name not in self.names:
            raise ConfigurationError(f"no coordinate {name!r}; the box has {', '.join(self.names)}")
        i = self.names.index(name)
        return self.lo[:, i], self.hi[:, i]


def narrowing_of_run(
    run: Run,
    uncertainty: Uncertainty,
    epsilon: float | np.ndarray,
    window: int = 20,
    every: float = 0.1,
    readings: bool = True,
) -> NarrowingHistory:
    """Feed ``run``'s ticks to a :class:`SetMembership` of ``uncertainty`` and narrow the box every
    ``every`` seconds.

    Args:
        run: The run (its torque the one the arm applied over each tick, its force on the
            environment in the task's axes).
        uncertainty: The box (its reference arm the run's).
        epsilon: The bound on a window's equation error per joint [N m s] (D25).
        window: Ticks per window.
        every: Time between updates [s].
        readings: Use what the controller read (``q_meas``, ``v_meas``, ``F_meas``: its errors
            must be within ``epsilon``), or the true state (False).
    """
    if not isinstance(run, Run) or len(run) < window + 1:
        raise ConfigurationError(f"run must be a Run of more than {window} ticks")
    if not (isinstance(every, (int, float)) and math.isfinite(every) and every > 0):
        raise ConfigurationError(f"every must be a time > 0 [s], got {every!r}")
    robot = uncertainty.robot
    sm = SetMembership(uncertainty, epsilon, window)
    q, v = (run.q_meas, run.v_meas) if readings else (run.q, run.v)
    F = run.F_meas if readings else run.F
    touches = bool(np.any(F))
    times, los, his, slabs, empty = [float(run.t[0])], [uncertainty.lo.copy()], [uncertainty.hi.copy()], [0], []
    next_update = float(run.t[0]) + every
    for k, t in enumerate(run.t):
        JtF = robot.terms(q[k], v[k]).J.T @ F[k] if touches else None
        sm.add(float(t), q[k], v[k], run.tau[k], JtF)
        if t + 1e-12 >= next_update:
            box = sm.update()
            if box is None:  # evidence, not a crash: the prior box, and a fresh start
                empty.append(float(t))
                sm = SetMembership(uncertainty, epsilon, window)
                lo, hi, used = uncertainty.lo, uncertainty.hi, 0
            else:
                lo, hi, used = box.lo, box.hi, box.slabs
            times.append(float(t))
            los.append(np.array(lo, dtype=float))
            his.append(np.array(hi, dtype=float))
            slabs.append(used)
            next_update += every
    k = len(uncertainty.names)
    return NarrowingHistory(
        tuple(uncertainty.names), np.array(times), np.array(los).reshape(-1, k), np.array(his).reshape(-1, k),
        tuple(empty), np.array(slabs),
    )  # fmt: skip


def history_of_run(run: Run) -> NarrowingHistory:
    """The narrowed box an online run recorded (``[uncertainty] narrow = true``: the run's
    ``info.extra["narrowing"]``, docs/derivations.md D26), in the box's coordinates.

    Raises:
        ConfigurationError: the run did not narrow its box.
    """
    if not isinstance(run, Run):
        raise ConfigurationError(f"run must be a Run, got {type(run).__name__}")
    kept = run.info.extra.get("narrowing")
    if not kept:
        raise ConfigurationError(
            "this run did not narrow its box ([uncertainty] narrow = true does); narrowing_of_run "
            "narrows a box along any run's record afterwards"
        )
    events = kept["events"]
    k = len(kept["theta_names"])
    return NarrowingHistory(
        tuple(kept["theta_names"]), np.array(kept["t"], dtype=float),
        np.array(kept["theta_lo"], dtype=float).reshape(-1, k), np.array(kept["theta_hi"], dtype=float).reshape(-1, k),
        tuple(float(e["t"]) for e in events if e["event"] == "empty"), np.array(kept["slabs"]),
        tuple(float(e["t"]) for e in events if e["event"] == "switch"),
        None if kept.get("theta_true") is None else np.array(kept["theta_true"], dtype=float),
    )  # fmt: skip


__all__ = ["NarrowingHistory", "history_of_run", "narrowing_of_run"]
