"""What a certificate finds (docs/derivations.md D19): one linearisation (:class:`Linearisation`)
and the certificate of the whole loop (:class:`Certificate`: its verdict, its text and JSON).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from robust_impedance.loop.tick_map import FAST_LIMIT, MODE_NAMES, OSCILLATION, TRANSIENT_WINDOW, LoopPoint


@dataclass(frozen=True)
class Linearisation:
    """The one-tick map at one operating point for one plant.

    Attributes:
        plant: The plant's label (its box coordinates).
        t: The tick's time [s].
        fast: The largest |μ| of the sampled (fast) modes (|log μ| > :data:`SLOW`).
        slow: The largest |μ| of the slow modes (|log μ| <= :data:`SLOW`; 0 when there is none).
        eigenvalues: All of ∂Φ/∂x's eigenvalues.
        light: Whether the plant is the certified box's lightest corner.
        own: Whether the point is the plant's own state after its first tick (else a point of
            the run on the model).
        point: The operating point.
        mode: The contact's mode there: ``"contact"`` or ``"free"`` (free flight, free space).
        bound: The finite differences' error bound on the modes that decide the verdict (the
            largest over the modes within 1 % of the unit circle or of :data:`FAST_LIMIT`, and
            the outside ones; :data:`SECOND_STEP`); 0 where no mode was within
            :data:`UNDECIDED` of a boundary (then no second Jacobian is made: the first's
            error, about 1e-6 relative, cannot move a mode across).
        outside: The slow modes past the unit circle by more than their bound (not an
            integrator of the design): each fails the loop.
        exempt: How many modes at 1 were taken as the design's own integrators.
        drift: |μ| of the slow modes past 1 beyond the integrators that do not fail: at a
            transient's moment, absorbed by the run after it (or, not followed, slower than
            :data:`OSCILLATION`): reported (:func:`mode_verdict`, :data:`TRANSIENT_WINDOW`).
        through: The growth of a perturbation along the farthest drift (or, at a limited tick,
            the farthest fast mode past :data:`FAST_LIMIT`) over the run after the point
            (:meth:`TickMap.growth`; NaN: none, or not followed).
        limited: Whether the actuator limits acted at the point's tick (a torque or its rate
            clipped: the loop open on that joint) while a fast mode was past the limit there: a
            moment of a transient, the mode followed through the run (docs/derivations.md D19).
        absorbed: Whether the run after a limited tick absorbed that mode (``through`` <= 0.5).
        named: What the worst outside mode is (its frequency and the state it lives in), or "".
        event: What the operating point is (``"start"``, ``"contact"``, ``"release"``, a
            contact task's phase, ``"settled"``, ``"end"``, ...; "" for a point given).
    """

    plant: str
    t: float
    fast: float
    slow: float
    eigenvalues: np.ndarray = field(repr=False)
    light: bool = False
    own: bool = False
    point: LoopPoint | None = field(default=None, repr=False, compare=False)
    mode: str = "free"
    bound: float = 0.0
    outside: tuple[complex, ...] = ()
    exempt: int = 0
    named: str = ""
    event: str = ""
    drift: tuple[float, ...] = ()
    through: float = math.nan
    limited: bool = False
    absorbed: bool = False

    @property
    def holds(self) -> bool:
        """The fast (sampled) modes inside the circle of radius :data:`FAST_LIMIT` (or, at a
        tick the actuator limits act on, absorbed by the run after it), and no slow mode past
        the unit circle by more than its bound (an integrator of the design exempt).
        """
        return (self.fast < FAST_LIMIT or self.absorbed) and not self.outside

    @property
    def rho(self) -> float:
        """The fast radius the verdict takes: :attr:`fast`, or 0 where the modes past the limit
        at a limited tick were absorbed by the run after it (:attr:`absorbed`).
        """
        return 0.0 if self.absorbed else self.fast


@dataclass(frozen=True)
class Certificate:
    """The one-tick certificate of a loop over the certified box (docs/derivations.md D19).

    Attributes:
        entries: One :class:`Linearisation` per (plant, operating point).
        plants: The plants' labels, the box's vertices (or samples) first.
        period: The control period [s].
        delays: Readings in flight (force, joints) [ticks] beyond the plant's own.
        seconds: What it took [s].
        skipped: The box's vertices that are not plants as stated (:func:`box_plants`'s notes):
            a degenerate one with the plant certified in its place, or one left out (not
            physical), with why.
        sign_axes: Task axes with a zero boundary layer (the sign function: no linear region,
            so no certificate: they chatter at the loop rate).
        points: The operating points linearised at (to linearise again, for another gain scale).
        stopped: Why the run on the model that gives the operating points stopped early (it
            diverged: the loop does not hold), or None.
        events: What each of ``points`` is (:func:`event_points`).
        sequence: The modes and phases the run on the model entered, with their first ticks.
        plant_points: Per plant label, the (event, point) pairs of its own run linearised
            besides the model's (where its phases or their entry ticks differ).
        missing: The modes and phases the task expects that the run on the model never reached.
    """

    entries: tuple[Linearisation, ...]
    plants: tuple[str, ...]
    period: float
    delays: tuple[int, int]
    seconds: float
    skipped: tuple[str, ...] = ()
    sign_axes: tuple[int, ...] = ()
    points: tuple[LoopPoint, ...] = field(default=(), repr=False)
    stopped: str | None = None
    events: tuple[str, ...] = ()
    sequence: tuple[tuple[str, int], ...] = ()
    plant_points: tuple[tuple[str, tuple[tuple[str, LoopPoint], ...]], ...] = field(default=(), repr=False)
    missing: tuple[str, ...] = ()

    @property
    def fast(self) -> float:
        """The largest fast |μ| over every plant and operating point (:attr:`Linearisation.rho`:
        a limited tick's mode that the run absorbed is reported apart).
        """
        return max((e.rho for e in self.entries), default=0.0)

    @property
    def slow(self) -> float:
        """The largest slow |μ| (1 for an integrator)."""
        return max((e.slow for e in self.entries), default=0.0)

    @property
    def ok(self) -> bool:
        """Whether the loop holds at every plant and operating point (a mode the task expects
        that the run never reaches is reported in :attr:`missing`, not failed).
        """
        return bool(self.entries) and not self.sign_axes and self.stopped is None and all(e.holds for e in self.entries)

    @property
    def worst(self) -> Linearisation | None:
        """The (plant, point) whose fast modes are nearest to (or past) their limit, a failing
        one first.
        """
        return max(self.entries, key=lambda e: (not e.holds, e.rho), default=None)

    def text(self) -> str:
        """A few lines for the terminal."""
        w = self.worst
        head = "holds" if self.ok else "FAILS"
        lines = [
            f"one-tick certificate: {head} - ρ = {self.fast:.3g} (the sampled modes, must be < {FAST_LIMIT:g}; "
            f"slow modes up to {self.slow:.6g}) over {len(self.plants)} plants x "
            f"{len({e.t for e in self.entries})} operating points ({self.seconds:.1f} s)"
        ]
        bad = [e for e in self.entries if e.outside]
        if bad:
            e = max(bad, key=lambda e: abs(e.outside[0]))
            lines.append(
                f"  FAIL: {sum(len(b.outside) for b in bad)} slow mode(s) past the unit circle at {len(bad)} "
                f"(plant, point) pairs; the worst, {e.named} (finite-difference bound {e.bound:.2g}), at plant "
                f"{e.plant}, t = {e.t:.3f} s ({e.event or MODE_NAMES[e.mode]}): lower the gains, shorten the period, "
                "narrow the box or make the readings fresher"
            )
        drifting = [e for e in self.entries if e.drift]
        if drifting:
            e = max(drifting, key=lambda e: e.drift[0])
            lines.append(
                f"  note: a slow mode at {e.drift[0]:.6g} past the unit circle at plant {e.plant}, t = {e.t:.3f} s "
                f"({e.event or MODE_NAMES[e.mode]}), a frozen point of the path: "
                + (
                    f"the run after it absorbs it (x{e.through:.3g}, followed up to {TRANSIENT_WINDOW:g} s), reported, "
                    "not failed"
                    if e.through == e.through
                    else f"slower than {OSCILLATION:g} Hz, reported, not failed"
                )
            )
        saturated = [e for e in self.entries if e.absorbed]
        if saturated:
            e = max(saturated, key=lambda e: e.fast)
            lines.append(
                f"  note: {len(saturated)} point(s) where the torque is limited (the loop open on a joint) with a "
                f"sampled mode past {FAST_LIMIT:g}; the worst, {e.fast:.4g} at plant {e.plant}, t = {e.t:.3f} s "
                f"({e.event or MODE_NAMES[e.mode]}): the run after it absorbs it (x{e.through:.3g}), reported, "
                "not failed"
            )
        exempt = max((e.exempt for e in self.entries), default=0)
        if exempt:
            lines.append(
                f"  exempt: up to {exempt} mode(s) at 1 per point, the design's own integrators (A or K_m zero)"
            )
        if self.missing:
            lines.append(
                f"  not certified: the task expects {', '.join(self.missing)}; the run on the model never reaches it"
            )
        if self.stopped:
            lines.append(f"  {self.stopped}")
        if self.sign_axes:
            lines.append(f"  task axes {list(self.sign_axes)} have no boundary layer: the sign function chatters")
        modes = {e.mode for e in self.entries}
        if len(modes) > 1:  # both operating modes of the one loop (a contact task's free flight and contact)
            per = {mo: max(e.rho for e in self.entries if e.mode == mo) for mo in sorted(modes)}
            lines.append("  modes: " + ", ".join(f"{MODE_NAMES[mo]} ρ = {r:.3g}" for mo, r in per.items()))
        if w is not None:
            where = f", {MODE_NAMES[w.mode]}" if len(modes) > 1 else ""
            lines.append(
                f"  worst: plant {w.plant} at t = {w.t:.3f} s{where} (ρ = {w.fast:.3g}, slow {w.slow:.6g})"
                + (f"; the {MODE_NAMES[w.mode]} mode limits" if len(modes) > 1 else "")
            )
        for note in self.skipped[:4]:
            lines.append(f"  vertex {note}" if "in its place" in note else f"  not certified (not a plant): {note}")
        if len(self.skipped) > 4:
            lines.append(f"  ... and {len(self.skipped) - 4} more vertices that are not plants as stated")
        return "\n".join(lines)

    def to_dict(self) -> dict[str, Any]:
        """The certificate as JSON-able data."""
        w = self.worst
        modes = sorted({e.mode for e in self.entries})
        return {
            "ok": self.ok,
            "fast": self.fast,
            "slow": self.slow,
            "plants": list(self.plants),
            "points": sorted({e.t for e in self.entries}),
            "worst": None
            if w is None
            else {"plant": w.plant, "t": w.t, "fast": w.fast, "slow": w.slow, "mode": w.mode, "event": w.event},
            "modes": {mo: max(e.rho for e in self.entries if e.mode == mo) for mo in modes},
            "mode_radii": {
                mo: {
                    "fast": max(e.rho for e in self.entries if e.mode == mo),
                    "slow": max(e.slow for e in self.entries if e.mode == mo),
                    "points": sum(e.mode == mo for e in self.entries),
                }
                for mo in modes
            },
            "outside": [
                {
                    "plant": e.plant,
                    "t": e.t,
                    "event": e.event,
                    "mode": e.mode,
                    "bound": e.bound,
                    "modes": [[m.real, m.imag] for m in e.outside],
                    "named": e.named,
                }
                for e in self.entries
                if e.outside
            ],  # fmt: skip
            "bound": max((e.bound for e in self.entries), default=0.0),
            "events": [[t, ev] for t, ev in zip((p.t for p in self.points), self.events, strict=False)],
            "sequence": [list(x) for x in self.sequence],
            "missing": list(self.missing),
            "period": self.period,
            "delays": list(self.delays),
            "seconds": self.seconds,
            "skipped": list(self.skipped),
            "sign_axes": list(self.sign_axes),
            "stopped": self.stopped,
        }
