"""Where a certificate linearises the loop (docs/derivations.md D19): the operating points of a
run on the controller's model, by event (the start, each change of mode or phase, the settled
state, the end), and a plant's own.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from robust_impedance.controllers.contact_task import PHASES
from robust_impedance.errors import RobustImpedanceError
from robust_impedance.loop.tick_map import SETTLED_EVENTS, LoopPoint, TickMap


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
