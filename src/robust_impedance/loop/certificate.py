"""The loop-rate certificate: the closed loop's own one-tick map, linearised (docs/derivations.md
D19).

One tick of the sampled loop (read the sensors, compute the torque, hold it over the period,
integrate the plant) maps the loop's whole state to the next one, x_(k+1) = Φ(x_k). Its state
here is

    x = [q (n), q̇ (n), the force reading (m), the controller's own state (its
         :meth:`~robust_impedance.controllers.base.ControllerState.vector`: VSMRC's z),
         the joint readings in flight (d_q ticks × 2n), the force readings in flight (d_F × m)]

(on a constraint the force reading depends on the torque held over the last step, so it is
state). The certificate builds ∂Φ/∂x by finite differences of the real tick, the
controller's ``compute`` and the plant's ``step``, with every switching term inside its
boundary layer (:meth:`~robust_impedance.controllers.vsmrc.VSMRCController.in_layer`), at the
operating points of a run on the controller's own model (the start, points along the path,
the end), for the plant at every vertex of the certified box. Its eigenvalues carry every
coupling the per-loop conditions of D15 leave out: the task and the null-space loops through
M⁻¹, the force path through the contact, the compensator, friction, the readings' delays.

The eigenvalues that sampling moves (the over-gain modes, towards -1 and beyond) must lie
inside the circle of radius :data:`FAST_LIMIT`. A slow mode past the unit circle by more than
its finite-difference bound fails too (:func:`mode_verdict`): anywhere when it oscillates
at the settled points whatever it is, and at a moment of a transient (drift or oscillation)
when the loop's run after it does not absorb it (followed for :data:`TRANSIENT_WINDOW` by the
Jacobians along the run, :meth:`TickMap.growth`; a point the run cannot be followed from fails
an oscillation faster than :data:`OSCILLATION` and reports a slower drift); the design's own
integrators (A or K_m zero on an axis) are exempt. That is the verdict.

It needs of a plant :meth:`~robust_impedance.loop.plants.Plant.snapshot` and ``restore``, and
of a controller only the :class:`~robust_impedance.controllers.base.Controller` contract: the
nominal baseline and a user's controller are certified the same way.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence
from contextlib import nullcontext
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np

from robust_impedance._checks import as_vector, callable_or_none, number, require, whole
from robust_impedance.arm.bounds import Uncertainty, certified_box
from robust_impedance.arm.robot import Robot
from robust_impedance.compat import deprecated
from robust_impedance.controllers.base import Controller, ControllerState
from robust_impedance.controllers.contact_task import PHASES
from robust_impedance.errors import ConfigurationError, RobustImpedanceError
from robust_impedance.loop.environments import Environment, FreeSpace, contact_stiffness
from robust_impedance.loop.plants import PinocchioPlant, Plant, PlantSnapshot

#: Eigenvalues with |log μ| at most this are the continuous loop's slow modes (slower than
#: 0.2 rad a tick, 200 rad/s at 1 kHz: the compensator, integrators, the impedance, a stiff
#: contact's own resonance); the others are the loop's sampled, fast modes, which the period
#: limits (the over-gain modes near -1 have |log μ| near π).
SLOW = 0.2
#: The former tolerance of slow modes past the unit circle (kept for code that reads it; the
#: verdict now uses each mode's finite-difference bound and :data:`INTEGRATOR_TOLERANCE`).
SLOW_TOLERANCE = 1e-3
#: The sampled modes must lie inside this circle (the unit circle with a margin: at 0.99 a
#: mode decays by half in 69 ticks; on paper_elastic's light corner the hold's torque
#: variation passes 100 N m/s where ρ passes about 0.99-1.0). The force path with a reading
#: three ticks old on the rigid wall has a mode at 0.984 set by M_m, not by the scaled gains.
FAST_LIMIT = 0.99
#: The second finite-difference step, as a multiple of the first: the two Jacobians' matched
#: eigenvalues differ by about (1 - 1/4) of the second's error, three times the first's, which
#: bounds the first's (forward differences: an error of order h).
SECOND_STEP = 4.0
#: A real mode within this rate of 1 (|μ - 1| <= rate × T, beyond its finite-difference bound)
#: is one of the design's own integrators, when the controller says it has that many
#: (:meth:`Controller.integrators`) [1/s]: the box's mismatch moves an integrator off 1 (on
#: paper_elastic's light corner the force axis's, K_m = 0, sits at 1 + 7e-5 at 1 kHz with the
#: designed gains and moves out to 1 + 7e-4 as they shrink); a drift slower than 1/s is the
#: integrator's, not the loop rate's.
INTEGRATOR_TOLERANCE = 1.0
#: A slow mode past the unit circle that turns faster than this [Hz] is an oscillation of the
#: loop (it fails: the TIAGo push's force mode, 26 Hz, |μ| 1.0057 with a 4-tick-old force);
#: slower, the pace of the desired impedance itself (sqrt(K_m/M_m) = 2.4 Hz on the shipped
#: arms), a drift at a frozen point of the path (reported: panda_touch_franka's tool-less corner
#: shows 1.66 Hz at 1.00135 in its rotational compensators 3 ticks after losing contact).
OSCILLATION = 5.0
#: Largest number of box vertices linearised (beyond: a Sobol sample of the box's corners).
VERTEX_LIMIT = 256
#: How the report names the modes of :attr:`Linearisation.mode`.
MODE_NAMES = {"contact": "in-contact", "free": "free-flight"}
#: Most readings in flight a linearisation takes [ticks] (each adds a block of the state).
MAX_IN_FLIGHT = 1000


@dataclass(frozen=True)
class LoopPoint:
    """The loop's whole state just before a tick at time ``t`` [s]: the plant's, the
    controller's, and the readings in flight (oldest first).
    """

    t: float
    plant: PlantSnapshot
    controller: ControllerState
    joints_in_flight: tuple[tuple[np.ndarray, np.ndarray], ...] = ()
    forces_in_flight: tuple[np.ndarray, ...] = ()


class TickMap:
    """One tick of the ideal sampled loop with readings ``delays = (d_F, d_q)`` ticks in flight
    (beyond the plant's own reading: on a constraint that one is already a tick old), as a map
    of the loop's state vector (see the module docstring).

    Args:
        plant: A plant with ``snapshot``/``restore``.
        controller: The controller (its run state is overwritten: give it a fork).
        delays: (force readings, joint readings) in flight [ticks], each >= 0.
    """

    def __init__(self, plant: Plant, controller: Controller, delays: tuple[int, int] = (0, 0)):
        require(plant, Plant, "plant", "a Plant (PinocchioPlant(robot, environment), MujocoPlant, ...)")
        require(controller, Controller, "controller", "a robust_impedance Controller")
        if controller.n != plant.n or controller.m != plant.m:
            raise ConfigurationError(
                f"the controller is for {controller.n} joints and {controller.m} task axes, the plant has "
                f"{plant.n} and {plant.m}"
            )
        if not isinstance(delays, (tuple, list)) or len(delays) != 2:
            raise ConfigurationError(
                f"delays must be (force readings, joint readings) in flight [ticks], got {delays!r}"
            )
        self.plant, self.controller = plant, controller
        self.dF, self.dq = (whole(d, "delays", 0, MAX_IN_FLIGHT, "ticks") for d in delays)
        self.period = controller.period
        self._joints: list[tuple[np.ndarray, np.ndarray]] = []
        self._forces: list[np.ndarray] = []

    # ------------------------------------------------------------------ running
    def start(self, q0: np.ndarray, v0: np.ndarray | None, t0: float = 0.0) -> float:
        """Reset the loop at t0 (readings in flight: the first reading repeated); returns t0."""
        n = self.plant.n
        q0 = as_vector(q0, n, "q0")
        v0 = None if v0 is None else as_vector(v0, n, "v0")
        t0 = number(t0, "t0", "s")
        self.plant.reset(q0, v0, t0)
        meas = self.plant.sense()
        self.controller.reset(t0, meas.q, meas.v, meas.F)
        self._joints = [(meas.q.copy(), meas.v.copy())] * self.dq
        self._forces = [meas.F.copy()] * self.dF
        return t0

    def tick(self, t: float) -> np.ndarray:
        """Read, compute and hold the torque over one period from time t [s]; returns τ."""
        meas = self.plant.sense()
        q, v, F = meas.q.copy(), meas.v.copy(), meas.F.copy()
        if self.dq:
            self._joints.append((q, v))
            q, v = self._joints.pop(0)
        if self.dF:
            self._forces.append(F)
            F = self._forces.pop(0)
        tau = self.controller.compute(t, q, v, F)
        self.plant.step(tau, self.period)
        return tau

    def point(self, t: float) -> LoopPoint:
        """The loop's state now, before the tick at t."""
        return LoopPoint(
            t,
            self.plant.snapshot(),
            self.controller.snapshot(),
            tuple((a.copy(), b.copy()) for a, b in self._joints),
            tuple(f.copy() for f in self._forces),
        )

    def restore(self, point: LoopPoint) -> None:
        """Put the loop back at ``point``."""
        require(point, LoopPoint, "point", "a LoopPoint (TickMap.point)")
        self.plant.restore(point.plant)
        self.controller.restore(point.controller)
        self._joints = [(a.copy(), b.copy()) for a, b in point.joints_in_flight]
        self._forces = [f.copy() for f in point.forces_in_flight]

    # ------------------------------------------------------------------ the state vector
    def vector(self, point: LoopPoint) -> np.ndarray:
        """The state vector of ``point``."""
        parts = _layout(point.plant, point.controller.vector(), point.joints_in_flight, point.forces_in_flight)
        return np.concatenate([np.asarray(x, dtype=float).ravel() for x in parts])

    def _pieces(self, point: LoopPoint, x: np.ndarray, c: int):
        """``x`` cut as :meth:`vector` lays it out (views): q, q̇, F, the controller's ``c``
        coordinates, the joint readings in flight (pairs) and the force readings in flight.
        """
        n, m = self.plant.n, self.plant.m
        at = 2 * n + m
        ctl = x[at : at + c]
        at += c
        joints, forces = [], []
        for _ in point.joints_in_flight:
            joints.append((x[at : at + n], x[at + n : at + 2 * n]))
            at += 2 * n
        for _ in point.forces_in_flight:
            forces.append(x[at : at + m])
            at += m
        return x[:n], x[n : 2 * n], x[2 * n : 2 * n + m], ctl, joints, forces

    def with_vector(self, point: LoopPoint, x: np.ndarray) -> LoopPoint:
        """``point`` with its continuous state set to ``x``."""
        c = point.controller.vector().size
        x = as_vector(x, self.vector(point).size, "x (the loop's state vector)")
        q, v, F, ctl, joints, forces = self._pieces(point, x, c)
        return LoopPoint(
            point.t,
            point.plant._replace(q=q.copy(), v=v.copy(), F=F.copy()),
            point.controller.with_vector(ctl.copy()),
            tuple((a.copy(), b.copy()) for a, b in joints),
            tuple(f.copy() for f in forces),
        )

    def labels(self, point: LoopPoint) -> list[str]:
        """A name per state coordinate (for the report)."""
        n, m = self.plant.n, self.plant.m
        c = point.controller.vector().size
        out = [f"q{i}" for i in range(n)] + [f"v{i}" for i in range(n)] + [f"F{i}" for i in range(m)]
        out += [f"x_ctl{i}" for i in range(c)]
        for k in range(len(point.joints_in_flight)):
            out += [f"q{i}[-{k + 1}]" for i in range(n)] + [f"v{i}[-{k + 1}]" for i in range(n)]
        for k in range(len(point.forces_in_flight)):
            out += [f"F{i}[-{k + 1}]" for i in range(m)]
        return out

    def image(self, point: LoopPoint) -> np.ndarray:
        """Φ(point): the state vector after one tick from ``point``."""
        self.restore(point)
        self.tick(point.t)
        return self.vector(self.point(point.t + self.period))

    def jacobian(self, point: LoopPoint, rel_step: float = 1e-6, central: bool = False) -> np.ndarray:
        """∂Φ/∂x at ``point`` by finite differences, with the switching terms inside their
        layers and the contact held in its mode (``Environment.frozen``): forward (N + 1
        ticks for N state coordinates; exact up to rounding where the map is linear, an error
        of order ``rel_step`` elsewhere) or ``central`` (2 N ticks).
        """
        rel_step = number(rel_step, "rel_step", positive=True)
        x0 = self.vector(point)
        N = x0.size
        A = np.empty((N, N))
        layer = self.controller.in_layer()
        env = self.plant.environment
        self.restore(point)  # (checks the point's states against this loop's, once)
        mode = env.frozen(self.plant.state().position, point.plant.mode) if env is not None else nullcontext()
        up, down = np.empty(N), np.empty(N)
        with layer, mode:
            if not central:
                self._image_into(point, x0, down)
            for j in range(N):
                h = rel_step * max(1.0, abs(x0[j]))
                xp = x0.copy()
                xp[j] += h
                self._image_into(point, xp, up)
                if central:
                    xm = x0.copy()
                    xm[j] -= h
                    self._image_into(point, xm, down)
                    A[:, j] = (up - down) / (2 * h)
                else:
                    A[:, j] = (up - down) / h
        self.restore(point)
        return A

    def growth(
        self,
        point: LoopPoint,
        direction: np.ndarray,
        ticks: int,
        rel_step: float = 1e-6,
        absorbed: float = 0.0,
        escaped: float = math.inf,
    ) -> float:
        """How much a perturbation along ``direction`` (a state vector's shape) grows over
        ``ticks`` ticks of the loop's real run from ``point``: the product of the one-tick
        Jacobians along that run applied to it (the time-varying linearisation through a
        transient, docs/derivations.md D19), each Jacobian-vector product by one forward
        difference of the tick with its own step's switching terms in their layers and its
        contact held in its mode (as :meth:`jacobian`), the run itself real. The norm weighs
        each coordinate by 1 / max(1, |x_j|) at the start (the finite differences' scale).
        Returns ‖δ_N‖ / ‖δ_0‖, or the growth at the first tick where it falls below
        ``absorbed`` (the perturbation is absorbed: the run need not be followed further) or
        rises past ``escaped`` (it has left any linear range: the verdict is made).
        """
        x = self.vector(point)
        scale = np.maximum(1.0, np.abs(x))
        d = np.asarray(direction, dtype=float).ravel() / scale
        size = float(np.linalg.norm(d))
        if not size > 0:
            return 1.0
        d /= size
        log_growth = 0.0
        log_absorbed = math.log(absorbed) if absorbed > 0 else -math.inf
        log_escaped = math.log(escaped)
        here = point
        base, moved = np.empty(x.size), np.empty(x.size)
        layer = self.controller.in_layer
        env = self.plant.environment
        for _ in range(int(ticks)):
            xk = self.vector(here)
            self.restore(here)
            mode = env.frozen(self.plant.state().position, here.plant.mode) if env is not None else nullcontext()
            with layer(), mode:
                self._image_into(here, xk, base)
                self._image_into(here, xk + rel_step * d * scale, moved)
            d = (moved - base) / (rel_step * scale)
            size = float(np.linalg.norm(d))
            if not (size > 0 and math.isfinite(size)):
                return math.inf if not math.isfinite(size) else 0.0
            log_growth += math.log(size)
            d /= size
            if not log_absorbed <= log_growth <= log_escaped:
                break
            self.restore(here)  # the run itself, real: its own switching and contact
            self.tick(here.t)
            here = self.point(here.t + self.period)
        self.restore(point)
        return math.exp(log_growth)

    def _image_into(self, point: LoopPoint, x: np.ndarray, out: np.ndarray) -> None:
        """Φ of ``point`` with its continuous state ``x`` (as :meth:`image` of
        :meth:`with_vector`, bit for bit), written into ``out``: the finite differences' inner
        step, without the snapshots' copies and checks (the point's were checked once).
        """
        n, m = self.plant.n, self.plant.m
        c = x.size - 2 * n - m - 2 * n * len(point.joints_in_flight) - m * len(point.forces_in_flight)
        q, v, F, ctl, joints, forces = self._pieces(point, x, c)
        self.plant.restore(point.plant._replace(q=q, v=v, F=F))  # (it copies them)
        self.controller.restore(point.controller.with_vector(ctl), copy=False)
        self._joints = [(a.copy(), b.copy()) for a, b in joints]
        self._forces = [f.copy() for f in forces]
        self.tick(point.t)
        parts = _layout(self.plant.snapshot(), self.controller.state.vector(), self._joints, self._forces)
        np.concatenate(parts, out=out)


def _layout(plant: PlantSnapshot, controller: np.ndarray, joints, forces) -> list[np.ndarray]:
    """The loop's state vector's pieces in order: q, q̇, F, the controller's vector, each
    joint reading in flight (q, q̇) and each force reading in flight.
    """
    return [plant.q, plant.v, plant.F, controller, *(x for pair in joints for x in pair), *forces]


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
        through: The growth of a perturbation along the farthest drift over the run after the
            point (:meth:`TickMap.growth`; NaN: no drift, or not followed).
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

    @property
    def holds(self) -> bool:
        """The fast (sampled) modes inside the circle of radius :data:`FAST_LIMIT`, and no slow
        mode past the unit circle by more than its bound (an integrator of the design exempt).
        """
        return self.fast < FAST_LIMIT and not self.outside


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
        """The largest fast |μ| over every plant and operating point."""
        return max((e.fast for e in self.entries), default=0.0)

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
        return max(self.entries, key=lambda e: (not e.holds, e.fast), default=None)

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
            per = {mo: max(e.fast for e in self.entries if e.mode == mo) for mo in sorted(modes)}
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
            "modes": {mo: max(e.fast for e in self.entries if e.mode == mo) for mo in modes},
            "mode_radii": {
                mo: {
                    "fast": max(e.fast for e in self.entries if e.mode == mo),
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


def split_modes(mu: np.ndarray) -> tuple[float, float]:
    """(largest fast |μ|, largest slow |μ|) of the eigenvalues μ (:data:`SLOW`: slow when
    |log μ| <= SLOW, a continuous-time rate below SLOW / T).
    """
    try:
        mu = np.asarray(mu, dtype=complex).ravel()
    except (TypeError, ValueError):
        raise ConfigurationError(f"split_modes takes eigenvalues (numbers), got {mu!r:.80}") from None
    if not mu.size or not np.all(np.isfinite(mu)):
        raise ConfigurationError(f"split_modes takes one or more finite eigenvalues, got {mu}")
    with np.errstate(divide="ignore"):
        slow = np.abs(np.log(mu)) <= SLOW
    fast_r = float(np.max(np.abs(mu[~slow]))) if np.any(~slow) else 0.0
    slow_r = float(np.max(np.abs(mu[slow]))) if np.any(slow) else 0.0
    return fast_r, slow_r


class ModeVerdict(NamedTuple):
    """What one Jacobian's eigenvalues say (:func:`mode_verdict`)."""

    fast: float
    slow: float
    bound: float
    outside: tuple[complex, ...]
    exempt: int
    drift: tuple[float, ...] = ()


def mode_verdict(
    mu: np.ndarray,
    nu: np.ndarray | None = None,
    integrators: int = 0,
    period: float = 1e-3,
    settled: bool = False,
    followed: bool = False,
) -> ModeVerdict:
    """The verdict on the eigenvalues ``mu`` of a one-tick map (docs/derivations.md D19):
    the largest fast and slow |μ|; each mode's finite-difference error bound from ``nu``, the
    eigenvalues of the Jacobian at :data:`SECOND_STEP` × the step (matched one to one; None: no
    bound); up to ``integrators`` real modes within :data:`INTEGRATOR_TOLERANCE` of 1 exempt
    (the design's own integrators); and the slow modes left whose |μ| minus their bound exceeds 1.
    Those fail (``outside``) where the loop has ``settled``; at a moment of a transient an
    oscillation faster than :data:`OSCILLATION` fails and a slower one is a drift, or, when the
    caller follows them through the run after the point (``followed``: :func:`_linearise`),
    every one is a drift, its verdict the run's.
    """
    mu = np.asarray(mu, dtype=complex).ravel()
    fast, slow = split_modes(mu)
    if nu is None:
        err = np.zeros(mu.size)
    else:
        nu = np.asarray(nu, dtype=complex).ravel()
        if nu.shape != mu.shape:
            raise ConfigurationError(f"mode_verdict: {mu.size} eigenvalues against {nu.size} at the second step")
        from scipy.optimize import linear_sum_assignment  # (scipy.optimize costs 0.1 s at import: when used)

        cost = np.abs(mu[:, None] - nu[None, :])
        rows, cols = linear_sum_assignment(cost)
        err = np.empty(mu.size)
        err[rows] = cost[rows, cols]
    with np.errstate(divide="ignore"):
        is_slow = np.abs(np.log(mu)) <= SLOW
    near_one = [
        i
        for i in np.flatnonzero(is_slow)
        if abs(mu[i].imag) <= err[i] + 1e-9 and abs(mu[i] - 1.0) <= INTEGRATOR_TOLERANCE * period + err[i]
    ]
    near_one.sort(key=lambda i: abs(mu[i] - 1.0))
    exempt = set(near_one[: max(int(integrators), 0)])
    past = [i for i in np.flatnonzero(is_slow) if i not in exempt and np.abs(mu[i]) - err[i] > 1.0]
    turn = 2.0 * math.pi * OSCILLATION * period  # [rad a tick]
    # where the loop has settled every mode past the circle fails; at a moment of a transient
    # the run after it decides (followed), or else only an oscillation does
    out = [i for i in past if settled or (not followed and abs(np.angle(mu[i])) > turn + err[i])]
    drift = sorted((float(abs(mu[i])) for i in past if i not in out), reverse=True)
    r = np.abs(mu)
    deciding = (np.abs(r - 1.0) <= 0.01) | (np.abs(r - FAST_LIMIT) <= 0.01)
    deciding[out] = True
    bound = float(err[deciding].max(initial=0.0))
    out.sort(key=lambda i: -np.abs(mu[i]))
    return ModeVerdict(fast, slow, bound, tuple(complex(mu[i]) for i in out), len(exempt), tuple(drift))


def name_mode(A: np.ndarray, mu: complex, labels: Sequence[str], period: float) -> str:
    """What the mode μ of the one-tick map A is: its growth per tick, its frequency [Hz] (0:
    real) and the state coordinates its eigenvector lives in most (the report's name for it).
    """
    w, V = np.linalg.eig(A)
    i = int(np.argmin(np.abs(w - mu)))
    v = np.abs(V[:, i])
    v = v / max(float(v.max()), 1e-300)
    top = [labels[j] for j in np.argsort(-v)[:4] if v[j] > 0.1]
    freq = abs(np.angle(mu)) / (2.0 * math.pi * period)
    kind = f"an oscillation at {freq:.3g} Hz" if freq > 0.0 else "a real mode"
    return f"|μ| = {abs(mu):.6g}, {kind}, in {', '.join(top)}"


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


def operating_points(
    loop: TickMap, q0: np.ndarray, v0: np.ndarray | None, duration: float, count: int = 2
) -> tuple[list[LoopPoint], str | None]:
    """The loop's state at the start (after its first tick), at ``count - 1`` points along a
    run of ``duration`` [s], and at its end; and why the run stopped early (it diverged, or a
    library error stopped it), or None.
    """
    T = loop.period
    ticks = max(int(round(duration / T)), 1)
    at = sorted({1, *(int(round(f * ticks)) for f in np.linspace(0.0, 1.0, count + 1)[1:])} - {0})
    t = loop.start(np.asarray(q0, dtype=float), None if v0 is None else np.asarray(v0, dtype=float))
    points = []
    for k in range(ticks + 1):
        if k in at:
            points.append(loop.point(t))
        if k == ticks:
            break
        try:
            loop.tick(t)
        except RobustImpedanceError as exc:
            return points, f"the run on the model stopped at t = {t:.4f} s: {exc}"
        t += T
    return points, None


#: Most phase or mode changes a run's event points are taken at (a bouncing contact makes many).
EVENT_LIMIT = 8
#: Ticks after a change of phase or mode at which "the first ticks" in it are linearised.
EVENT_SETTLE_TICKS = 3
#: States that are a one-sided contact being left (a contact task releasing or retracting while
#: the surface still touches): the contact frozen there would be a spring that pulls, which the
#: surface is not, so no point is taken in them (the free flight after them is certified).
LEAVING = ("contact/release", "contact/retract", "contact/done")


@dataclass(frozen=True)
class EventPoints:
    """A run's operating points by event (:func:`event_points`).

    Attributes:
        points: The loop's state at each, in time order.
        events: What each point is (``"start"``, ``"entering contact/press"``, ``"before
            leaving free/approach"``, ``"settled"``, ``"end"``, ...).
        sequence: The run's (mode[/phase], first tick) in order: the phases and modes it entered.
        stopped: Why the run stopped early, or None.
    """

    points: tuple[LoopPoint, ...]
    events: tuple[str, ...]
    sequence: tuple[tuple[str, int], ...]
    stopped: str | None = None


def _loop_state(loop: TickMap, point: LoopPoint) -> str:
    """The loop's mode (contact or free) and its contact task's phase at ``point`` (current)."""
    env = loop.plant.environment
    touching = env is not None and env.in_contact_at(loop.plant.state().position, point.plant.mode)
    mode = "contact" if touching else "free"
    task = point.controller.task
    return mode if task is None else f"{mode}/{PHASES[task.phase]}"


def event_points(
    loop: TickMap,
    q0: np.ndarray,
    v0: np.ndarray | None,
    duration: float,
    settle_time: float | None = None,
    limit: int = EVENT_LIMIT,
) -> EventPoints:
    """The operating points of a run of ``duration`` [s] by event, not by clock: the start
    (after the first tick); at each change of the contact's mode or of a contact task's phase
    (the first ``limit`` of them) the last tick before it, the first tick after it and
    :data:`EVENT_SETTLE_TICKS` ticks into it; the settled state (``settle_time`` [s], else the
    middle of the run); and the end (docs/derivations.md D19). No point is taken in a
    :data:`LEAVING` state.
    """
    T = loop.period
    ticks = max(int(round(duration / T)), 1)
    settle = int(round(settle_time / T)) if settle_time is not None and math.isfinite(settle_time) else ticks // 2
    marks: dict[int, str] = {1: "start", ticks: "end"}
    if 1 < settle < ticks:
        marks[settle] = "settled" if settle_time is not None else "middle"
    t = loop.start(np.asarray(q0, dtype=float), None if v0 is None else np.asarray(v0, dtype=float))
    chosen: dict[int, tuple[str, LoopPoint]] = {}
    sequence: list[tuple[str, int]] = []
    previous: LoopPoint | None = None
    changes = 0
    stopped = None
    for k in range(ticks + 1):
        point = loop.point(t)
        state = _loop_state(loop, point)
        if not sequence:
            sequence.append((state, k))
        elif state != sequence[-1][0]:
            left = sequence[-1][0]
            sequence.append((state, k))
            if changes < limit:
                changes += 1
                if previous is not None and k - 1 >= 1 and left not in LEAVING:
                    chosen.setdefault(k - 1, (f"before leaving {left}", previous))
                if state not in LEAVING:
                    chosen[k] = (f"entering {state}", point)
                    if k + EVENT_SETTLE_TICKS < ticks:
                        marks.setdefault(k + EVENT_SETTLE_TICKS, f"{EVENT_SETTLE_TICKS} ticks into {state}")
        if k in marks and k not in chosen and state not in LEAVING:
            chosen[k] = (marks[k], point)
        if k == ticks:
            break
        previous = point
        try:
            loop.tick(t)
        except RobustImpedanceError as exc:
            stopped = f"the run on the model stopped at t = {t:.4f} s: {exc}"
            break
        t += T
    order = sorted(chosen)
    return EventPoints(tuple(chosen[k][1] for k in order), tuple(chosen[k][0] for k in order), tuple(sequence), stopped)


#: What a point of a plant's own run adds to its event's name.
OWN_SUFFIX = " (its own run)"


def _own_points(own: EventPoints, sequence: Sequence[tuple[str, int]]) -> list[tuple[str, LoopPoint]]:
    """A vertex plant's own event points to linearise besides the model's: none when its run
    entered the same modes and phases within 2 ticks of the model's; else those at its changes
    of contact mode (its own impact and lift-off: the states the model's run does not visit),
    and at every change when its sequence of modes and phases itself differs.
    """
    if not _differs(own.sequence, sequence):
        return []
    same_states = [s for s, _ in own.sequence] == [s for s, _ in sequence]
    out = []
    for ev, pt in zip(own.events, own.points, strict=True):
        if ev == "start" or ev in SETTLED_EVENTS:
            continue
        if same_states and not _mode_change(ev, own.sequence):
            continue
        out.append((f"{ev}{OWN_SUFFIX}", pt))
    return out


def _mode_change(event: str, sequence: Sequence[tuple[str, int]]) -> bool:
    """Whether ``event`` (an :func:`event_points` label) is at a change of contact mode."""
    states = [s for s, _ in sequence]
    for a, b in zip(states, states[1:], strict=False):
        if a.split("/")[0] != b.split("/")[0] and (event.endswith(f" {a}") or event.endswith(f" {b}")):
            return True
    return False


def _differs(a: Sequence[tuple[str, int]], b: Sequence[tuple[str, int]], ticks: int = 2) -> bool:
    """Whether two runs' phase and mode sequences differ (a state, or an entry more than
    ``ticks`` apart).
    """
    return len(a) != len(b) or any(x[0] != y[0] or abs(x[1] - y[1]) > ticks for x, y in zip(a, b, strict=True))


#: The operating points where the loop has settled (near an equilibrium): every slow mode past
#: the unit circle fails there (:func:`mode_verdict`).
SETTLED_EVENTS = ("settled", "middle", "end")
#: A mode within this of the unit circle, or of :data:`FAST_LIMIT`, gets the second
#: finite-difference step (its bound); farther, the forward differences' error (about 1e-6
#: relative, D19) cannot move it across.
UNDECIDED = 1e-4


def _undecided(mu: np.ndarray, verdict: ModeVerdict) -> bool:
    """Whether a mode of ``mu`` is near enough a boundary (the unit circle beyond the exempt
    integrators, or :data:`FAST_LIMIT` for the fast ones) for the bound to decide it.
    """
    if verdict.outside or verdict.drift or abs(verdict.fast - FAST_LIMIT) <= UNDECIDED:
        return True
    r = np.abs(mu)
    return int(np.count_nonzero(r > 1.0 - UNDECIDED)) > verdict.exempt


#: How long a drift at a moment of a transient is followed through the loop's own run [s]
#: (:meth:`TickMap.growth`, to the run's end at most): it fails when a perturbation along it
#: has grown by then by more than an integrator may, exp(:data:`INTEGRATOR_TOLERANCE` × this).
#: A frozen linearisation away from an equilibrium is no stability test, and the run after a
#: transient can amplify a perturbation for a while before it absorbs it (panda_touch_franka's
#: heavy corner at its release: x1.4-2.3 after 0.2 s, x0.05 after 0.5 s, x0.01 after 1 s).
TRANSIENT_WINDOW = 1.0
#: A followed perturbation that has shrunk to this fraction of its start is absorbed: the run
#: is followed no further (it passes).
ABSORBED = 0.5
#: A followed perturbation amplified this much has escaped: it fails whatever follows (the
#: loop's state would have left the range where its linearisation says anything).
ESCAPED = 1e3


def _window(duration: float, t: float, period: float) -> int:
    """How many ticks a mode at time t [s] is followed (:data:`TRANSIENT_WINDOW`, to the run's
    end at most).
    """
    return int(max(0.0, min(TRANSIENT_WINDOW, duration - t)) / period + 1e-9)


def _through(loop: TickMap, A: np.ndarray, point: LoopPoint, drifting: Sequence[complex], ticks: int) -> float:
    """The growth over ``ticks`` ticks of the loop's run from ``point`` of a perturbation
    along the drifting mode of A farthest out (its eigenvector's real and imaginary parts:
    the larger), or until it is absorbed (:data:`ABSORBED`).
    """
    w, V = np.linalg.eig(A)
    mu = max(drifting, key=abs)
    v = V[:, int(np.argmin(np.abs(w - mu)))]
    worst = 0.0
    for part in (v.real, v.imag):
        if np.linalg.norm(part) > 1e-12 * np.linalg.norm(v):
            worst = max(worst, loop.growth(point, part, ticks, absorbed=ABSORBED, escaped=ESCAPED))
    return worst


def _linearise(
    loop: TickMap,
    label: str,
    point: LoopPoint,
    light: bool,
    own: bool,
    event: str,
    integrators: int,
    window: int = 0,
) -> Linearisation:
    """The one-tick map's verdict at ``point``: its eigenvalues at the step and at
    :data:`SECOND_STEP` × it (the bound), the design's integrators exempt, the worst mode
    outside the disc named. At a moment of a transient a slow mode past the circle (a drift
    or an oscillation) is followed through the next ``window`` ticks of the loop's own run
    (:meth:`TickMap.growth`): it fails when the run has not absorbed it by then (grown by more
    than exp(:data:`INTEGRATOR_TOLERANCE` × the window's time)); 0 ticks: not followed (an
    oscillation faster than :data:`OSCILLATION` fails, a slower drift is reported).
    """
    A = loop.jacobian(point)
    mu = np.linalg.eigvals(A)
    settled, followed = event in SETTLED_EVENTS, window > 0
    verdict = mode_verdict(mu, None, integrators, loop.period, settled, followed)
    if _undecided(mu, verdict):  # the second step only where the bound could change the verdict
        nu = np.linalg.eigvals(loop.jacobian(point, rel_step=SECOND_STEP * 1e-6))
        verdict = mode_verdict(mu, nu, integrators, loop.period, settled, followed)
    outside, drift, named, growth = verdict.outside, verdict.drift, "", math.nan
    if drift and window > 0 and not outside and verdict.fast < FAST_LIMIT:  # (else the point fails anyway)
        drifting = [complex(x) for x in mu if any(abs(abs(x) - d) <= 1e-12 for d in drift)]
        growth = _through(loop, A, point, drifting, window)
        allowed = math.exp(INTEGRATOR_TOLERANCE * window * loop.period)
        if growth > allowed:  # not absorbed: it fails, and is no drift
            worst = max(drifting, key=abs)
            outside, drift = (worst,), ()
            named = (
                f"{name_mode(A, worst, loop.labels(point), loop.period)}, which the run after it does not "
                f"absorb: x{growth:.3g} after {window * loop.period:.3g} s (an integrator may grow x{allowed:.3g})"
            )
    if outside and not named:
        named = name_mode(A, outside[0], loop.labels(point), loop.period)
    loop.restore(point)
    penv = loop.plant.environment
    touching = penv is not None and penv.in_contact_at(loop.plant.state().position, point.plant.mode)
    return Linearisation(
        label, point.t, verdict.fast, verdict.slow, mu, light, own, point, "contact" if touching else "free",
        verdict.bound, tuple(outside), verdict.exempt, named, event, drift, growth,
    )  # fmt: skip


def _missing_states(
    controller: Controller, environment: Environment, sequence: Sequence[tuple[str, int]]
) -> tuple[str, ...]:
    """The modes and phases the task expects that the run (``sequence``) never entered: a
    contact task's phases (its slide only when it has one), and contact on a surface with a
    force to hold.
    """
    seen = {state for state, _ in sequence}
    modes = {state.split("/")[0] for state in seen}
    phases = {state.split("/")[1] for state in seen if "/" in state}
    out = []
    task = controller.task
    touches = contact_stiffness(environment) is not None
    if (task is not None or (touches and controller.impedance.force_axes)) and "contact" not in modes:
        out.append("contact")
    if task is not None:
        out += [f"phase {p}" for p in PHASES[:-1] if p not in phases]
    return tuple(out)


@dataclass(frozen=True)
class CertificateCase:
    """What a one-tick certificate is of (docs/derivations.md D19), as one typed value: the
    controller's model and the plants to certify, what the arm touches, and the run on the
    model its operating points come from. Checked when made.

    Attributes:
        model: The controller's own model (its :class:`~robust_impedance.arm.robot.Robot`):
            the operating points are those of a run on it.
        q0: The start configuration (n,) [rad].
        plants: (label, robot, lightest) to certify (:func:`box_plants`; empty: the model).
        environment: What the arm touches (None: free space).
        v0: The start velocity (n,) [rad/s] (None: at rest).
        duration: Length of the run the operating points come from [s] (>= 0).
        delays: (force, joint) readings in flight [ticks] (>= 0), beyond the plant's own.
        substeps: Plant RK4 steps per control period (1 to 10000).
        skipped: Plants of the box that could not be built, for the report.
        settle_time: When the run is settled [s] (an operating point; None: its middle).
    """

    model: Robot
    q0: np.ndarray
    plants: Sequence[tuple[str, Robot, bool]] = ()
    environment: Environment | None = None
    v0: np.ndarray | None = None
    duration: float = field(default=1.0, metadata={"unit": "s", "range": ">= 0"})
    delays: tuple[int, int] = field(default=(0, 0), metadata={"unit": "ticks", "range": ">= 0"})
    substeps: int = field(default=2, metadata={"range": "1 to 10000"})
    skipped: Sequence[str] = ()
    settle_time: float | None = field(default=None, metadata={"unit": "s", "range": ">= 0"})

    def __post_init__(self) -> None:
        model = self.model
        require(model, Robot, "model", "the controller's Robot")
        if self.environment is not None:
            what = "an Environment (FreeSpace, ElasticWall, RigidWall) or None"
            require(self.environment, Environment, "environment", what)
        put = object.__setattr__
        put(self, "q0", as_vector(self.q0, model.n, "q0"))
        put(self, "v0", None if self.v0 is None else as_vector(self.v0, model.n, "v0"))
        put(self, "duration", number(self.duration, "duration", "s", nonneg=True))
        put(self, "substeps", whole(self.substeps, "substeps", 1, 10000))
        if self.settle_time is not None:
            put(self, "settle_time", number(self.settle_time, "settle_time", "s", nonneg=True))
        for entry in self.plants:
            ok = isinstance(entry, tuple) and len(entry) == 3 and isinstance(entry[1], Robot)
            if not ok or entry[1].n != model.n or entry[1].m != model.m:
                raise ConfigurationError(
                    f"plants must be (label, robot, lightest) of the model's arm ({model.n} joints; box_plants), "
                    f"got {entry!r:.80}"
                )
        put(self, "plants", tuple(self.plants))
        put(self, "skipped", tuple(self.skipped))
        delays = self.delays
        if not isinstance(delays, (tuple, list)) or len(delays) != 2:
            raise ConfigurationError(
                f"delays must be (force readings, joint readings) in flight [ticks], got {delays!r}"
            )
        put(self, "delays", tuple(whole(d, "delays", 0, MAX_IN_FLIGHT, "ticks") for d in delays))


#: How many operating points along the run :func:`certify` takes by default (its ``points``).
DEFAULT_POINTS = 2
#: The 0.1 positional and keyword arguments of :func:`certify` after the controller, in order
#: (the deprecated form: ``certify(controller, model, plants, environment, q0, ...)``).
_LEGACY_CERTIFY = (
    "plants",
    "environment",
    "q0",
    "v0",
    "duration",
    "delays",
    "substeps",
    "points",
    "skipped",
    "plant_factory",
    "progress",
    "settle_time",
)  # fmt: skip
_CASE_FIELDS = ("plants", "environment", "q0", "v0", "duration", "delays", "substeps", "skipped", "settle_time")


def _case_of(what: str, case: Any, legacy: tuple, keywords: dict, names: Sequence[str]) -> tuple[CertificateCase, dict]:
    """The :class:`CertificateCase` of a call, and what else its 0.1 form gave by position
    or keyword (``names``: that form's arguments after the model, in order; empty for the
    new form). The 0.1 form ``what(controller, model, plants, environment, q0, ...)`` warns
    that it is deprecated.

    Raises:
        ConfigurationError: a case that is neither a CertificateCase nor 0.1's model; more
            arguments than the form has, a keyword it does not, or q0 missing.
    """
    if isinstance(case, CertificateCase):
        if legacy or keywords:
            raise ConfigurationError(
                f"{what}(controller, case, ...) takes its other arguments by keyword, got {len(legacy)} more "
                f"positional and {sorted(keywords)}"
            )
        return case, {}
    if not isinstance(case, Robot) and not legacy:
        raise ConfigurationError(f"case must be a CertificateCase, got {type(case).__name__} {case!r:.80}")
    deprecated(f"{what}(controller, model, plants, environment, q0, ...)", stacklevel=4)
    if len(legacy) > len(names):
        raise ConfigurationError(
            f"{what} takes at most {len(names) + 2} arguments in its 0.1 form, got {len(legacy) + 2}"
        )
    given = dict(zip(names, legacy, strict=False))
    for key, value in keywords.items():
        if key not in names or key in given:
            raise ConfigurationError(
                f"{what}: unexpected or repeated argument {key!r} (the 0.1 form takes {list(names)})"
            )
        given[key] = value
    if "q0" not in given:
        raise ConfigurationError(f"{what} needs q0, the start configuration [rad]")
    return CertificateCase(case, **{k: given.pop(k) for k in _CASE_FIELDS if k in given}), given


def certify(
    controller: Controller,
    case: CertificateCase | Robot | None = None,
    *legacy: Any,
    points: int | Sequence[LoopPoint] | Certificate = DEFAULT_POINTS,
    plant_factory: Callable[[Robot], Plant] | None = None,
    progress: Callable[[int, int], None] | None = None,
    **legacy_keywords: Any,
) -> Certificate:
    """The one-tick certificate of ``controller`` over ``case`` (docs/derivations.md D19).

    ``certify(controller, model, plants, environment, q0, ...)``, 0.1's form, still works
    (deprecated: the case's fields after the model, then points, skipped, plant_factory,
    progress and settle_time, as before).

    Args:
        controller: Any controller (its state is not touched: forks are used).
        case: What to certify (:class:`CertificateCase`: the model, the plants, the
            environment, the start and the run the points come from).
        points: A count: 0 for the start alone, else the run's points by event
            (:func:`event_points`: the start, each change of mode or phase, the settled state,
            the end; and each plant's own where its phases differ); or the points themselves;
            or a certificate, whose points (its plants' own too) are linearised again (the
            same loop with other gains).
        skipped: Plants of the box that could not be built, for the report.
        plant_factory: Makes the plant of a robot (default: the library's plant against
            ``environment``).
        progress: Called as ``progress(done, total)`` after each linearisation.
    """
    start = time.perf_counter()
    require(controller, Controller, "controller", "a robust_impedance Controller")
    case, rest = _case_of("certify", case, legacy, legacy_keywords, _LEGACY_CERTIFY)
    points = rest.get("points", points)
    plant_factory, progress = rest.get("plant_factory", plant_factory), rest.get("progress", progress)
    model, plants, environment, q0, v0 = case.model, case.plants, case.environment, case.q0, case.v0
    duration, delays, substeps, skipped, settle_time = (
        case.duration, case.delays, case.substeps, case.skipped, case.settle_time
    )  # fmt: skip
    if isinstance(points, Certificate):
        pass
    elif not isinstance(points, (int, np.integer)) or isinstance(points, bool):
        if not isinstance(points, Sequence) or not all(isinstance(p, LoopPoint) for p in points):
            raise ConfigurationError(
                f"points must be a count >= 0, a certificate's LoopPoints or a Certificate, got {points!r:.80}"
            )
    else:
        points = whole(points, "points", 0, 10000)
    callable_or_none(plant_factory, "plant_factory", "plant_factory(robot) -> Plant")
    callable_or_none(progress, "progress", "progress(done, total)")
    env = environment or FreeSpace()
    make = plant_factory or (lambda robot: PinocchioPlant(robot, env, max_step=controller.period / substeps))
    # a vertex's own run only finds the states where its mode changes (any state is an operating
    # point; each is linearised on ``make``'s plant): one RK4 step a period suffices for that
    coarse = plant_factory or (lambda robot: PinocchioPlant(robot, env, max_step=controller.period))
    stopped = None
    given: dict[str, tuple[tuple[str, LoopPoint], ...]] = {}
    if isinstance(points, Certificate):
        pts, events = list(points.points), list(points.events) or [""] * len(points.points)
        given = dict(points.plant_points)
        sequence: tuple[tuple[str, int], ...] = points.sequence
    elif isinstance(points, int):
        if points == 0:
            pts, stopped = operating_points(TickMap(make(model), controller.fork(), delays), q0, v0, duration, 0)
            events, sequence = ["start"] * len(pts), ()
        else:
            run = event_points(TickMap(make(model), controller.fork(), delays), q0, v0, duration, settle_time)
            pts, events, sequence, stopped = list(run.points), list(run.events), run.sequence, run.stopped
    else:
        pts, events, sequence = list(points), [""] * len(points), ()
    missing = _missing_states(controller, env, sequence) if sequence else ()
    todo = list(plants) or [("the model", model, True)]
    by_events = len(sequence) > 1 or controller.task is not None
    entries = []
    plant_points: list[tuple[str, tuple[tuple[str, LoopPoint], ...]]] = []
    integrators = controller.integrators()
    total, done = len(todo) * (len(pts) + 1), 0
    for label, robot, light in todo:
        loop = TickMap(make(robot), controller.fork(), delays)
        if label in given:
            extra = list(given[label])
        elif by_events and isinstance(points, int):
            own_run = event_points(TickMap(coarse(robot), controller.fork(), delays), q0, v0, duration, settle_time)
            extra = _own_points(own_run, sequence)
        else:
            extra = []
        plant_points.append((label, tuple(extra)))
        own, _ = operating_points(loop, q0, v0, 0.0, 0)  # the plant's own state after its first tick
        todo_points = [*(("its own start", p) for p in own[:1]), *zip(events, pts, strict=True), *extra]
        total += len(extra) + len(own[:1]) - 1
        for k, (event, pt) in enumerate(todo_points):
            window = _window(duration, pt.t, controller.period)
            entries.append(_linearise(loop, label, pt, light, k == 0 and bool(own), event, integrators, window))
            done += 1
            if progress is not None:
                progress(done, max(total, done))
    sign_axes = controller.sign_axes
    return Certificate(
        tuple(entries),
        tuple(label for label, _, _ in todo),
        controller.period,
        (int(delays[0]), int(delays[1])),
        time.perf_counter() - start,
        tuple(skipped),
        sign_axes,
        tuple(pts),
        stopped,
        tuple(events),
        tuple(sequence),
        tuple(plant_points),
        missing,
    )


def _own_run(e: Linearisation) -> bool:
    """Whether an entry's point comes from its plant's own run (not the model's)."""
    return e.own or e.event.endswith(OWN_SUFFIX)


#: The 0.1 arguments of :func:`certified_scale` after the controller and the model, in order.
_LEGACY_SCALE = (
    "plants", "environment", "q0", "v0", "duration", "delays", "substeps", "margin", "points", "skipped", "settle_time",
)  # fmt: skip


def certified_scale(
    controller: Controller,
    case: CertificateCase | Robot | None = None,
    *legacy: Any,
    margin: float = 1.25,
    points: int = DEFAULT_POINTS,
    **legacy_keywords: Any,
) -> tuple[float, Certificate]:
    """The largest scale c <= 1 of the controller's designable gains (:meth:`VSMRCController.scaled`)
    such that the loop still holds with the gains ``margin`` × c (a gain margin): the
    certificate of the design (docs/derivations.md D19). Returns c and the certificate of the
    gains at ``margin`` × c over every plant.

    The scale is found on the (plant, point) pairs that fail first, then checked on all of them
    (and the search goes on with a pair that fails there), so a design costs about two
    certificates.

    ``certified_scale(controller, model, plants, environment, q0, ...)``, 0.1's form, still
    works (deprecated).

    Raises:
        ConfigurationError: no scale down to 1/256 holds (the box needs a shorter period).
    """
    case, rest = _case_of("certified_scale", case, legacy, legacy_keywords, _LEGACY_SCALE)
    margin, points = rest.get("margin", margin), rest.get("points", points)
    model, plants, environment, q0, v0 = case.model, case.plants, case.environment, case.q0, case.v0
    duration, delays, substeps = case.duration, case.delays, case.substeps
    require(controller, Controller, "controller", "a Controller")
    if not controller.scalable:
        raise ConfigurationError(
            f"controller must be one whose gains scale (a VSMRCController: the gains it scales are VSMRC's), got "
            f"{type(controller).__name__}"
        )
    margin = number(margin, "margin", positive=True)

    def full(c: float, pts: int | Certificate) -> Certificate:
        return certify(controller.scaled(margin * c), case, points=pts)

    cert = full(1.0, points)
    if cert.ok:
        return 1.0, cert
    if not cert.points:
        raise ConfigurationError(f"no operating point to certify: {cert.stopped}")
    if cert.sign_axes:
        raise ConfigurationError(
            f"task axes {list(cert.sign_axes)} have no boundary layer: no gain scale certifies them"
        )
    env = environment or FreeSpace()
    robots = {label: robot for label, robot, _ in plants} or {"the model": model}
    # the search starts on the model's run: a plant's own points at these gains may be those of a run
    # they drive off (its states are not the loop's at a lower scale, where its own run is made again)
    pairs = sorted(cert.entries, key=lambda e: (_own_run(e), not e.outside, -e.fast))[:3]

    def own_point(ctl: Controller, e: Linearisation) -> LoopPoint | None:
        """The point of ``e``'s event on its plant's own run with ``ctl`` (a run the scale
        changes: the state of the first gains' run is not the loop's at another), or None
        when that run does not reach it.
        """
        coarse = PinocchioPlant(robots[e.plant], env, max_step=controller.period)
        run = event_points(TickMap(coarse, ctl.fork(), delays), q0, v0, duration, case.settle_time)
        event = e.event[: -len(OWN_SUFFIX)]
        return next((pt for ev, pt in zip(run.events, run.points, strict=True) if ev == event), None)

    def holds_on(c: float, chosen: Sequence[Linearisation]) -> bool:
        ctl = controller.scaled(margin * c)
        for e in chosen:
            plant = PinocchioPlant(robots[e.plant], env, max_step=controller.period / substeps)
            loop = TickMap(plant, ctl.fork(), delays)
            point: LoopPoint | None = e.point
            if e.own:  # the plant's own state after its first tick
                point = operating_points(loop, q0, v0, 0.0, 0)[0][0]
            elif _own_run(e):
                point = own_point(ctl, e)
                if point is None:  # not reached at this scale: the full check below judges the run
                    continue
            assert point is not None
            window = _window(duration, point.t, ctl.period)
            lin = _linearise(loop, e.plant, point, e.light, e.own, e.event, ctl.integrators(), window)
            if not lin.holds:
                return False
        return True

    hi = 1.0
    for _ in range(4):  # at most a few rounds: each adds the pair that failed the full check
        lo = hi
        while not holds_on(lo, pairs):
            hi, lo = lo, lo / 2.0
            if lo < 1.0 / 256:
                what = _limiting(cert.worst)
                raise ConfigurationError(
                    f"no scale of the designed gains down to 1/256 holds the loop with a {margin:g} gain margin at "
                    f"T = {controller.period:g} s{what}: certify a smaller box, shorten the period, or make the "
                    "readings fresher (less delay)"
                )
        for _ in range(7):  # to 1 % of the bracket's ratio
            mid = math.sqrt(lo * hi)
            lo, hi = (mid, hi) if holds_on(mid, pairs) else (lo, mid)
        cert = full(lo, points)  # the points made again: the runs (the plants' own too) at this scale
        if cert.ok:
            return lo, cert
        worst = cert.worst
        assert worst is not None
        pairs = [*pairs, worst]
        hi = lo
    raise ConfigurationError(
        f"the certified gain scale did not settle at T = {controller.period:g} s (each scale that held on the "
        f"pairs searched failed elsewhere: {len(pairs)} pairs, down to {lo:.3g}){_limiting(cert.worst)}"
    )


def _limiting(worst: Linearisation | None) -> str:
    """What a refused design's last certificate limits on, as the end of its message."""
    if worst is None:
        return ""
    mode = worst.named or f"the sampled modes at ρ = {worst.fast:.3g}"
    where = worst.event or MODE_NAMES[worst.mode]
    return f"; the limiting mode: {mode} at plant {worst.plant}, t = {worst.t:.3f} s ({where})"


__all__ = [
    "FAST_LIMIT",
    "DEFAULT_POINTS",
    "SLOW",
    "SLOW_TOLERANCE",
    "VERTEX_LIMIT",
    "EVENT_LIMIT",
    "TRANSIENT_WINDOW",
    "ABSORBED",
    "ESCAPED",
    "INTEGRATOR_TOLERANCE",
    "UNDECIDED",
    "OSCILLATION",
    "SECOND_STEP",
    "Certificate",
    "CertificateCase",
    "EventPoints",
    "Linearisation",
    "ModeVerdict",
    "LoopPoint",
    "TickMap",
    "DEGENERATE_FRACTION",
    "box_description",
    "box_plants",
    "certified_scale",
    "outside_box",
    "certify",
    "event_points",
    "mode_verdict",
    "name_mode",
    "operating_points",
    "split_modes",
]
