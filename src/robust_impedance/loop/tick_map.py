"""The closed loop's one-tick map (docs/derivations.md D19): the loop's state (q, q̇, the force
reading, the controller's own state, the readings in flight) and one tick of it, its Jacobian
by finite differences, and the certificate's thresholds. :mod:`~robust_impedance.loop.certificate`
linearises it at operating points.
"""

from __future__ import annotations

import math
from contextlib import nullcontext
from dataclasses import dataclass

import numpy as np

from robust_impedance._checks import as_vector, number, require, whole
from robust_impedance.controllers.base import Controller, ControllerState
from robust_impedance.errors import ConfigurationError
from robust_impedance.loop.plants import Plant, PlantSnapshot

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


#: The operating points where the loop has settled (near an equilibrium): every slow mode past
#: the unit circle fails there (:func:`mode_verdict`).
SETTLED_EVENTS = ("settled", "middle", "end")
#: How long a drift at a moment of a transient is followed through the loop's own run [s]
#: (:meth:`TickMap.growth`, to the run's end at most): it fails when a perturbation along it
#: has grown by then by more than an integrator may, exp(:data:`INTEGRATOR_TOLERANCE` × this).
#: A frozen linearisation away from an equilibrium is no stability test, and the run after a
#: transient can amplify a perturbation for a while before it absorbs it (panda_touch_franka's
#: heavy corner at its release: x1.4-2.3 after 0.2 s, x0.05 after 0.5 s, x0.01 after 1 s).
TRANSIENT_WINDOW = 1.0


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
        q, v, F = self._read()
        tau = self.controller.compute(t, q, v, F)
        self.plant.step(tau, self.period)
        return tau

    def _read(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The controller's readings this tick (q, q̇, F), through the readings in flight."""
        meas = self.plant.sense()
        q, v, F = meas.q.copy(), meas.v.copy(), meas.F.copy()
        if self.dq:
            self._joints.append((q, v))
            q, v = self._joints.pop(0)
        if self.dF:
            self._forces.append(F)
            F = self._forces.pop(0)
        return q, v, F

    def limited(self, point: LoopPoint) -> bool:
        """Whether the controller's actuator limits act at the tick from ``point`` (a joint's
        torque or torque rate clipped: the loop is open on that joint, docs/derivations.md D16,
        D19); the loop is put back at ``point``.
        """
        self.restore(point)
        q, v, F = self._read()
        out = self.controller.compute(point.t, q, v, F, diagnostics=True)
        self.restore(point)
        rec = out[1] if isinstance(out, tuple) else None
        return rec is not None and rec.limited is not None and bool(np.any(rec.limited))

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
