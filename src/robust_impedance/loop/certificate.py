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

import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from robust_impedance._checks import as_vector, callable_or_none, number, require, whole
from robust_impedance._config import setting
from robust_impedance.arm.robot import Robot
from robust_impedance.compat import keyword_form, legacy_arguments
from robust_impedance.controllers.base import Controller
from robust_impedance.controllers.contact_task import PHASES
from robust_impedance.errors import ConfigurationError
from robust_impedance.loop.certificate_box import (  # noqa: F401 (here as before the split)
    DEGENERATE_FRACTION,
    SINGULAR_RATIO,
    _label,
    _nearest_plants,
    _plant_at,
    box_description,
    box_plants,
    outside_box,
)
from robust_impedance.loop.certificate_record import (  # noqa: F401 (here as before the split)
    Certificate,
    Linearisation,
)
from robust_impedance.loop.environments import Environment, FreeSpace, contact_stiffness
from robust_impedance.loop.loop_modes import (  # noqa: F401 (here as before the split)
    ModeVerdict,
    mode_verdict,
    name_mode,
    split_modes,
)
from robust_impedance.loop.operating_points import (  # noqa: F401 (here as before the split)
    EVENT_LIMIT,
    EVENT_SETTLE_TICKS,
    LEAVING,
    OWN_SUFFIX,
    EventPoints,
    _differs,
    _loop_state,
    _mode_change,
    _own_points,
    event_points,
    operating_points,
)
from robust_impedance.loop.plants import PinocchioPlant, Plant
from robust_impedance.loop.tick_map import (  # noqa: F401 (here as before the split)
    FAST_LIMIT,
    INTEGRATOR_TOLERANCE,
    MAX_IN_FLIGHT,
    MODE_NAMES,
    OSCILLATION,
    SECOND_STEP,
    SETTLED_EVENTS,
    SLOW,
    SLOW_TOLERANCE,
    TRANSIENT_WINDOW,
    VERTEX_LIMIT,
    LoopPoint,
    TickMap,
    _layout,
)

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


#: Rounds of the design's scale search (:func:`certified_scale`): each ends in a full certificate
#: and, where a pair fails there, adds it and searches below. A contact task's landing moves with
#: the scale (each scale's own runs land elsewhere), so it may take several (the TIAGo arm on a
#: 1e6 N/m table at 30 mm/s: 5 rounds, 1 to 0.63).
SCALE_ROUNDS = 8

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
    oscillation faster than :data:`OSCILLATION` fails, a slower drift is reported). Where the
    actuator limits act at the point's tick (:meth:`TickMap.limited`: the loop open on a joint)
    a fast mode past :data:`FAST_LIMIT` is followed the same way, and holds only when the run
    absorbs it (below :data:`ABSORBED`; ``Linearisation.absorbed``).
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
    limited, absorbed = False, False
    if verdict.fast >= FAST_LIMIT and window > 0 and not settled and not outside and loop.limited(point):
        # the torque clipped at this tick: the loop is open on a joint, a moment of a transient
        # whose frozen map is no test; the run after it decides (D19)
        limited = True
        fast_modes = [x for x in map(complex, mu) if abs(x) >= FAST_LIMIT and abs(np.log(x)) > SLOW]
        growth = _through(loop, A, point, fast_modes, window)
        absorbed = growth <= ABSORBED
        if not absorbed:
            named = (
                f"{name_mode(A, max(fast_modes, key=abs), loop.labels(point), loop.period)} while the torque is "
                f"limited, which the run after it does not absorb: x{growth:.3g} after {window * loop.period:.3g} s"
            )
    loop.restore(point)
    penv = loop.plant.environment
    touching = penv is not None and penv.in_contact_at(loop.plant.state().position, point.plant.mode)
    return Linearisation(
        label, point.t, verdict.fast, verdict.slow, mu, light, own, point, "contact" if touching else "free",
        verdict.bound, tuple(outside), verdict.exempt, named, event, drift, growth, limited, absorbed,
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

    model: Robot = setting(doc="the controller's own model, whose run gives the operating points")
    q0: np.ndarray = setting(doc="start configuration (n,)", unit="rad")
    plants: Sequence[tuple[str, Robot, bool]] = setting(
        (), doc="(label, robot, lightest) to certify (empty: the model)"
    )
    environment: Environment | None = setting(None, doc="what the arm touches (None: free space)")
    v0: np.ndarray | None = setting(None, doc="start velocity (n,) (None: at rest)", unit="rad/s")
    duration: float = setting(1.0, doc="length of the run the operating points come from", unit="s", range=">= 0")
    delays: tuple[int, int] = setting((0, 0), doc="(force, joint) readings in flight", unit="ticks", range=">= 0")
    substeps: int = setting(2, doc="plant RK4 steps per control period", range="1 to 10000")
    skipped: Sequence[str] = setting((), doc="plants of the box that could not be built, for the report")
    settle_time: float | None = setting(None, doc="when the run is settled (None: its middle)", unit="s", range=">= 0")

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


def _legacy_form(what: str, names: Sequence[str], own: Sequence[str]) -> tuple[Callable, Callable]:
    """``(is_new, translate)`` of :func:`~robust_impedance.compat.keyword_form` for ``what``:
    the typed form ``what(controller, case, *, own...)``, and 0.1's ``what(controller, model,
    names...)`` (the case's fields and ``own`` by position or keyword) translated to it.
    """
    typed = frozenset(("controller", "case", *own))

    def is_new(args: tuple, kwargs: dict) -> bool:
        case = args[1] if len(args) > 1 else kwargs.get("case")
        # the old form's second argument is a Robot: anything else is the typed form's (its check names it)
        return len(args) <= 2 and typed.issuperset(kwargs) and not isinstance(case, Robot)

    def translate(args: tuple, kwargs: dict) -> tuple[tuple, dict]:
        given = legacy_arguments(what, ("controller", "case", *names), args, kwargs)
        case = given.pop("case", None)
        if isinstance(case, CertificateCase):
            raise ConfigurationError(
                f"{what}(controller, case, ...) takes its other arguments by keyword, got {sorted(given)[1:]}"
            )
        if not isinstance(case, Robot):
            raise ConfigurationError(f"case must be a CertificateCase, got {type(case).__name__} {case!r:.80}")
        if "q0" not in given:
            raise ConfigurationError(f"{what} needs q0, the start configuration [rad]")
        made = CertificateCase(case, **{k: given.pop(k) for k in _CASE_FIELDS if k in given})
        return (given.pop("controller", None), made), given

    return is_new, translate


def _plant_makers(
    period: float, env: Environment, substeps: int, plant_factory: Callable[[Robot], Plant] | None
) -> tuple[Callable[[Robot], Plant], Callable[[Robot], Plant]]:
    """The plants a certificate linearises on (``substeps`` RK4 steps a period), and those its
    vertices' own runs take: those runs only find the states where the mode changes (each state
    is then linearised on the first kind), for which one RK4 step a period suffices.
    """
    if plant_factory is not None:
        return plant_factory, plant_factory
    return (
        lambda robot: PinocchioPlant(robot, env, max_step=period / substeps),
        lambda robot: PinocchioPlant(robot, env, max_step=period),
    )


def _checked_points(points: Any) -> int | Sequence[LoopPoint] | Certificate:
    """``certify``'s ``points``, checked: a count, a certificate's points or a certificate."""
    if isinstance(points, Certificate):
        return points
    if not isinstance(points, (int, np.integer)) or isinstance(points, bool):
        if not isinstance(points, Sequence) or not all(isinstance(p, LoopPoint) for p in points):
            raise ConfigurationError(
                f"points must be a count >= 0, a certificate's LoopPoints or a Certificate, got {points!r:.80}"
            )
        return points
    return whole(points, "points", 0, 10000)


def _model_points(
    controller: Controller, case: CertificateCase, points: Any, make: Callable[[Robot], Plant]
) -> tuple[list[LoopPoint], list[str], tuple[tuple[str, int], ...], str | None, dict]:
    """The operating points on the model's run (or those given): the points, their events, the
    run's sequence of modes and phases, why it stopped early (or None), and a certificate's
    plants' own points.
    """
    model, q0, v0, duration, delays = case.model, case.q0, case.v0, case.duration, case.delays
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
            run = event_points(TickMap(make(model), controller.fork(), delays), q0, v0, duration, case.settle_time)
            pts, events, sequence, stopped = list(run.points), list(run.events), run.sequence, run.stopped
    else:
        pts, events, sequence = list(points), [""] * len(points), ()
    return pts, events, sequence, stopped, given


@keyword_form(
    "certify(controller, model, plants, environment, q0, ...)",
    *_legacy_form("certify", _LEGACY_CERTIFY, ("points", "plant_factory", "progress")),
)
def certify(
    controller: Controller,
    case: CertificateCase,
    *,
    points: int | Sequence[LoopPoint] | Certificate = DEFAULT_POINTS,
    plant_factory: Callable[[Robot], Plant] | None = None,
    progress: Callable[[int, int], None] | None = None,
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
    require(case, CertificateCase, "case", "a CertificateCase")
    model, plants, environment, q0, v0 = case.model, case.plants, case.environment, case.q0, case.v0
    duration, delays, substeps, skipped, settle_time = (
        case.duration, case.delays, case.substeps, case.skipped, case.settle_time
    )  # fmt: skip
    points = _checked_points(points)
    callable_or_none(plant_factory, "plant_factory", "plant_factory(robot) -> Plant")
    callable_or_none(progress, "progress", "progress(done, total)")
    env = environment or FreeSpace()
    make, coarse = _plant_makers(controller.period, env, substeps, plant_factory)
    pts, events, sequence, stopped, given = _model_points(controller, case, points, make)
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
        tuple(entries), tuple(label for label, _, _ in todo), controller.period, (int(delays[0]), int(delays[1])),
        time.perf_counter() - start, tuple(skipped), sign_axes, tuple(pts), stopped, tuple(events), tuple(sequence),
        tuple(plant_points), missing,
    )  # fmt: skip


def _own_run(e: Linearisation) -> bool:
    """Whether an entry's point comes from its plant's own run (not the model's)."""
    return e.own or e.event.endswith(OWN_SUFFIX)


#: The 0.1 arguments of :func:`certified_scale` after the controller and the model, in order.
_LEGACY_SCALE = (
    "plants", "environment", "q0", "v0", "duration", "delays", "substeps", "margin", "points", "skipped", "settle_time",
)  # fmt: skip


class _ScaleSearch:
    """What :func:`certified_scale` asks at a trial scale: whether the loop holds on the chosen
    (plant, point) pairs, each point found again on its plant's own run where it came from one.
    """

    def __init__(
        self, controller: Controller, case: CertificateCase, margin: float, robots: dict[str, Robot], env: Environment
    ):
        self.controller, self.case, self.margin, self.robots, self.env = controller, case, margin, robots, env

    def own_point(self, ctl: Controller, e: Linearisation) -> LoopPoint | None:
        """The point of ``e``'s event on its plant's own run with ``ctl`` (a run the scale
        changes: the state of the first gains' run is not the loop's at another), or None
        when that run does not reach it.
        """
        case = self.case
        coarse = PinocchioPlant(self.robots[e.plant], self.env, max_step=self.controller.period)
        run = event_points(TickMap(coarse, ctl.fork(), case.delays), case.q0, case.v0, case.duration, case.settle_time)
        event = e.event[: -len(OWN_SUFFIX)]
        return next((pt for ev, pt in zip(run.events, run.points, strict=True) if ev == event), None)

    def holds_on(self, c: float, chosen: Sequence[Linearisation]) -> bool:
        """Whether the gains × margin × c hold the loop at every chosen pair."""
        controller, case = self.controller, self.case
        ctl = controller.scaled(self.margin * c)
        for e in chosen:
            plant = PinocchioPlant(self.robots[e.plant], self.env, max_step=controller.period / case.substeps)
            loop = TickMap(plant, ctl.fork(), case.delays)
            point: LoopPoint | None = e.point
            if e.own:  # the plant's own state after its first tick
                point = operating_points(loop, case.q0, case.v0, 0.0, 0)[0][0]
            elif _own_run(e):
                point = self.own_point(ctl, e)
                if point is None:  # not reached at this scale: the full check below judges the run
                    continue
            assert point is not None
            window = _window(case.duration, point.t, ctl.period)
            lin = _linearise(loop, e.plant, point, e.light, e.own, e.event, ctl.integrators(), window)
            if not lin.holds:
                return False
        return True


@keyword_form(
    "certified_scale(controller, model, plants, environment, q0, ...)",
    *_legacy_form("certified_scale", _LEGACY_SCALE, ("margin", "points")),
)
def certified_scale(
    controller: Controller,
    case: CertificateCase,
    *,
    margin: float = 1.25,
    points: int = DEFAULT_POINTS,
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
    require(case, CertificateCase, "case", "a CertificateCase")
    model, plants, environment = case.model, case.plants, case.environment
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
    pairs = sorted(cert.entries, key=lambda e: (_own_run(e), not e.outside, -e.rho))[:3]

    search = _ScaleSearch(controller, case, margin, robots, env)
    holds_on = search.holds_on

    hi = 1.0
    for _ in range(SCALE_ROUNDS):  # each adds the pair that failed the full check; the scale only falls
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
