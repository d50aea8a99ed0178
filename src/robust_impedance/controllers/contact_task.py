"""A contact task from approach to lift-off: guarded approach, soft landing, press, slide,
release and retract, as phases entered on events (docs/derivations.md D20).

The task acts through the force reference of one force axis (the surface normal) and the
motion reference of the other axes; the desired impedance along the normal is the force
law M ë + B ė = -(F - F_d) (K_m = 0 there, B > 0), the same in free flight and in contact:

- **approach**: F_d = σ B v_a (σ the sign of the pressing force). In free flight (F = 0) the
  normal axis settles at the speed ė = σ v_a with the time constant M / B: a damped descent,
  never an acceleration toward a surface that is not there yet;
- **press**: on contact (σ F >= ``contact_threshold`` for ``contact_hold``), F_d ramps
  (minimum jerk) from the contact force to ``force`` over ``ramp_time``;
- **slide**: once |F - F_d| <= ``settle_tolerance`` for ``settle_hold`` after the ramp, the
  motion axes follow ``slide`` (minimum jerk over ``slide_duration``);
- **release**: F_d ramps to zero over ``release_time``;
- **retract**: F_d = -σ B v_r, the tool leaves at ``retract_speed`` for ``retract_height``;
  then F_d = 0 (**done**, the tool at rest).

A contact lost while pressing or sliding (σ F below half the threshold for ``contact_hold``)
sends the task back to approach (the slide paused where it was), and the landing starts
again at the approach speed: a re-approach, never a free-flight acceleration.

Every phase has a time limit: an approach longer than ``approach_distance / approach_speed``
retracts (outcome "no contact", or "contact lost" for a re-approach), a press that has not
settled ``settle_limit`` after its ramp releases and retracts ("not settled"); the others end
by construction. A force past ``side_force_limit`` on the other axes (an obstacle) releases
and retracts ("side force"). :meth:`ContactTask.outcome` says how the task ended, and a run whose task
did not end "done" is not "completed" (its status is ``"unfinished"``). The task's
state is part of the controller's (:class:`TaskState` in ``ControllerState.task``), so a
snapshot, a restore and a fork carry it.

The landing's physics (D20): on an elastic surface of stiffness k the peak force is about
B v_a + v_a sqrt(k Λ_n) (the approach force and the arm's momentum against the spring, Λ_n
its apparent inertia along the normal), on a rigid one the impact is an inelastic velocity
jump of impulse Λ_n v_a (:func:`impact_prediction`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, NamedTuple

import numpy as np
import numpy.typing as npt
import pinocchio as pin

from robust_impedance._checks import number
from robust_impedance._config import setting
from robust_impedance.arm.robot import Robot, as_6xn
from robust_impedance.controllers.impedance import DesiredImpedance
from robust_impedance.controllers.references import MinimumJerkLaw
from robust_impedance.errors import ConfigurationError

#: The phases, in order (the run's ``phase`` series holds their index).
PHASES = ("approach", "press", "slide", "release", "retract", "done")
APPROACH, PRESS, SLIDE, RELEASE, RETRACT, DONE = range(6)


@dataclass(frozen=True)
class TaskState:
    """Where a contact task is (immutable: each tick that changes it makes a new one).

    Attributes:
        phase: Index into :data:`PHASES`.
        since: Time the phase was entered [s].
        pending: Time the condition of the next event began to hold [s] (None: it does not).
        losing: Time the contact began to look lost, pressing or sliding [s] (None: it does not).
        f_start: F_d at the start of the press ramp [N]: the force the arm lands with (the
            measured one, at most the approach force B v_a, at least the threshold).
        slid: Slide time done before the current slide phase [s].
        first_contact: Time of the first contact [s] (None before it).
        losses: Contacts lost while pressing or sliding.
        f_event, t_event: The low-passed pressing force the events read [N] and its time [s]
            (NaN: none yet; only with a ``force_filter``).
        outcome: Why a guard ended the task early (``"no contact"``, ``"contact lost"``,
            ``"not settled"``, ``"side force"``), or "" (:meth:`ContactTask.outcome`).
        stopped: When a side force stopped the task [s] (NaN: none did): the slide backs off
            from where it was to its start over the release and the retract.
    """

    phase: int = APPROACH
    since: float = 0.0
    pending: float | None = None
    losing: float | None = None
    f_start: float = 0.0
    slid: float = 0.0
    first_contact: float | None = None
    losses: int = 0
    f_event: float = math.nan
    t_event: float = math.nan
    outcome: str = ""
    stopped: float = math.nan


class ImpactPrediction(NamedTuple):
    """The landing the physics allows (docs/derivations.md D20).

    Attributes:
        apparent_inertia: Λ_n, the arm's apparent inertia along the normal [kg].
        speed: The approach speed v_a [m/s].
        peak: Predicted peak force on an elastic surface [N] (NaN on a rigid one).
        impulse: Λ_n v_a, the impulse of an inelastic impact on a rigid one [N s].
        quarter_period: π/2 sqrt(Λ_n / k), when the elastic peak comes [s] (NaN on a rigid one).
    """

    apparent_inertia: float
    speed: float
    peak: float
    impulse: float
    quarter_period: float = math.nan


@dataclass(frozen=True)
class ContactTask:
    """A contact task on one force axis (see the module docstring).

    Attributes:
        axis: The task axis of the surface normal (one of the impedance's force axes).
        force: The pressing force F_d on it [N] (its sign says which way pushes).
        approach_speed: v_a [m/s] (> 0); :func:`approach_speed_for` gives it from an allowed
            impact on an elastic surface.
        contact_threshold: |F| that counts as contact [N].
        contact_hold: How long contact (or its loss) must hold [s].
        ramp_time: The press ramp's duration [s].
        settle_tolerance: |F - F_d| that counts as settled [N].
        settle_hold: How long it must hold after the ramp before the slide [s].
        force_filter: Time constant [s] of a first-order low-pass of the pressing force that
            the events read (contact, its loss, settling); 0: the reading itself. With a noisy
            force sensor the settle test needs one (0.5 N of noise never stays within a 0.5 N
            tolerance for 50 ms); the force law itself reads the unfiltered force.
        slide: The motion reference's offset at the end of the slide, per task axis (m,)
            [m, rad] (zero on ``axis``; empty: no slide, the phase is a dwell).
        slide_duration: The slide's duration [s].
        release_time: The release ramp's duration [s].
        retract_speed: v_r [m/s] (> 0).
        retract_height: How far the tool retracts [m] (> 0).
        approach_distance: How far an approach may go [m] before the task gives up: past
            ``approach_distance / approach_speed`` seconds in approach (the first, or a
            re-approach after a lost contact) the tool retracts, outcome ``"no contact"`` (or
            ``"contact lost"``); None: no limit (a scenario's default: twice the start gap
            along the normal and 1 cm, as the approach starts from rest).
        settle_limit: How long the press may take to settle after its ramp [s]; past it the
            task releases and retracts, outcome ``"not settled"``.
        side_force_limit: The largest |F| on the ``side_axes`` [N] (an obstacle beside the
            slide): past it the task releases and retracts (from an approach: retracts),
            outcome ``"side force"``; None: no limit (a scenario's default: 3 |force|).
        side_axes: The task axes it watches (empty: every axis but ``axis``).
        predicted: The landing predicted at build (:func:`impact_prediction`), for the record.
    """

    axis: int = setting(doc="the task axis of the surface normal (a force axis)", range="0 to m - 1")
    force: float = setting(doc="the pressing force F_d (its sign says which way pushes)", unit="N", range="nonzero")
    approach_speed: float = setting(doc="the approach speed v_a", unit="m/s", range="> 0")
    contact_threshold: float = setting(
        1.0, doc="force that counts as contact", unit="N", range="> 0", key="task.contact_threshold"
    )
    contact_hold: float = setting(
        0.002, doc="how long contact must hold", unit="s", range="> 0", key="task.contact_hold"
    )
    ramp_time: float = setting(0.2, doc="the press ramp", unit="s", range="> 0", key="task.ramp_time")
    settle_tolerance: float = setting(0.5, doc="|F - F_d| settled", unit="N", range="> 0", key="task.settle_tolerance")
    settle_hold: float = setting(
        0.05, doc="how long settled before the slide", unit="s", range="> 0", key="task.settle_hold"
    )
    force_filter: float = setting(
        0.0, doc="low-pass time constant of the force the events read", unit="s", range=">= 0", key="task.force_filter"
    )
    slide: tuple[float, ...] = setting(
        (),
        doc="the slide's offset of the motion reference per task axis (m,) (0 on the normal; empty: none)",
        unit="m, rad",
    )
    slide_duration: float = setting(1.0, doc="the slide", unit="s", range="> 0", key="task.slide_duration")
    release_time: float = setting(0.2, doc="the release ramp", unit="s", range="> 0", key="task.release_time")
    retract_speed: float = setting(0.02, doc="retract speed", unit="m/s", range="> 0", key="task.retract_speed")
    retract_height: float = setting(
        0.02, doc="how far the tool retracts", unit="m", range="> 0", key="task.retract_height"
    )
    approach_distance: float | None = setting(
        None,
        doc=(
            "how far an approach may go (approach_distance / approach_speed seconds) before the tool retracts, "
            "outcome 'no contact' (default: twice the start gap to the surface along its normal, and 1 cm)"
        ),
        unit="m",
        range="> 0",
        key="task.approach_distance",
    )
    settle_limit: float = setting(
        2.0, doc="how long the press may take to settle after its ramp", unit="s", range="> 0", key="task.settle_limit"
    )
    side_force_limit: float | None = setting(
        None,
        doc=(
            "largest |F| on the other translational axes (an obstacle): past it the task releases and retracts, "
            "outcome 'side force' (default: 3 |force|)"
        ),
        unit="N",
        range="> 0",
        key="task.side_force_limit",
    )
    side_axes: tuple[int, ...] = setting((), doc="The task axes it watches (empty: every axis but ``axis``)")
    predicted: ImpactPrediction | None = setting(
        None, doc="The landing predicted at build (:func:`impact_prediction`), for the record", compare=False
    )
    _slide: np.ndarray = field(init=False, repr=False, compare=False)
    _side: tuple[int, ...] = field(init=False, repr=False, compare=False, default=())

    def __post_init__(self) -> None:
        if isinstance(self.axis, bool) or not isinstance(self.axis, (int, np.integer)) or self.axis < 0:
            raise ConfigurationError(f"contact task: axis must be a task axis index >= 0, got {self.axis!r}")
        force = number(self.force, "contact task: force", "N")
        if force == 0:
            raise ConfigurationError("contact task: force must not be 0 [N] (its sign says which way presses)")
        number(self.approach_speed, "contact task: approach_speed", "m/s", positive=True)
        for name in ("contact_threshold", "contact_hold", "ramp_time", "settle_tolerance"):
            number(getattr(self, name), f"contact task: {name}", positive=True)
        for name in ("settle_hold", "slide_duration", "release_time", "retract_speed", "retract_height"):
            number(getattr(self, name), f"contact task: {name}", positive=True)
        number(self.force_filter, "contact task: force_filter", "s", nonneg=True)
        number(self.settle_limit, "contact task: settle_limit", "s", positive=True)
        if self.approach_distance is not None:
            number(self.approach_distance, "contact task: approach_distance", "m", positive=True)
        if self.side_force_limit is not None:
            number(self.side_force_limit, "contact task: side_force_limit", "N", positive=True)
        try:
            side = tuple(int(i) for i in self.side_axes)
        except (TypeError, ValueError):
            raise ConfigurationError(
                f"contact task: side_axes must be task axis indices, got {self.side_axes!r}"
            ) from None
        if any(i < 0 or i == self.axis for i in side):
            raise ConfigurationError(f"contact task: side_axes must be other task axes than {self.axis}, got {side}")
        object.__setattr__(self, "side_axes", side)
        object.__setattr__(self, "_side", side)  # the tick's axes, made once (empty: every other axis, at first use)
        if self.contact_threshold >= abs(force):
            raise ConfigurationError(
                f"contact task: contact_threshold {self.contact_threshold} N must be below |force| {abs(force)} N"
            )
        try:
            slide = tuple(float(x) for x in self.slide)
        except (TypeError, ValueError):
            raise ConfigurationError(f"contact task: slide must be numbers [m, rad], got {self.slide!r}") from None
        if not all(math.isfinite(x) for x in slide):
            raise ConfigurationError(f"contact task: slide must be finite, got {slide}")
        object.__setattr__(self, "slide", slide)
        object.__setattr__(self, "_slide", np.array(slide))  # the tick's copy, made once
        object.__setattr__(self, "force", force)
        object.__setattr__(self, "axis", int(self.axis))

    # ------------------------------------------------------------------ the controller's use
    def check(self, impedance: DesiredImpedance) -> None:
        """Refuse an impedance the task cannot drive: ``axis`` a force axis with K_m = 0 and
        B > 0 on it (the force law of the module docstring), ``slide`` of the task's size and
        zero on ``axis``.

        Raises:
            ConfigurationError: naming what is wrong.
        """
        m, i = impedance.dim, self.axis
        if i >= m or i not in (impedance.force_axes or ()):
            raise ConfigurationError(
                f"contact task: axis {i} must be a force axis of the impedance (force axes {impedance.force_axes})"
            )
        if impedance.Km[i, i] != 0 or not impedance.Bm[i, i] > 0 or not impedance.Kf[i, i] > 0:
            raise ConfigurationError(
                f"contact task: the impedance along axis {i} must be M ë + B ė = -(F - F_d): K_m = 0 and B_m > 0 "
                f"(damped free flight), got K_m = {impedance.Km[i, i]:g}, B_m = {impedance.Bm[i, i]:g}"
            )
        approach = float(impedance.Bm[i, i]) * self.approach_speed
        if approach <= self.contact_threshold:
            raise ConfigurationError(
                f"contact task: the approach force B v_a = {impedance.Bm[i, i]:g} x {self.approach_speed:g} = "
                f"{approach:.3g} N, the force the tool lands with, must exceed the contact threshold "
                f"{self.contact_threshold:g} N (a faster approach, more damping along the normal, or a lower threshold)"
            )
        if self.slide and (len(self.slide) != m or self.slide[i] != 0):
            raise ConfigurationError(
                f"contact task: slide must have {m} values (one per task axis), 0 on the normal axis {i}, "
                f"got {list(self.slide)}"
            )

    def start(self, t: float) -> TaskState:
        """The state at the start of a run at t [s]: approaching."""
        return TaskState(APPROACH, float(t))

    def update(self, st: TaskState, t: float, F: np.ndarray, damping: float) -> TaskState:
        """The state at tick t [s] given the measured force F (m,) [N] (the events of the
        module docstring); ``damping``: B_m along the axis [N s/m].
        """
        damping_force = damping * self.approach_speed
        F_axis = float(F[self.axis])
        f = F_axis if self.force > 0 else -F_axis  # the pressing force
        tc = self.force_filter
        if tc > 0:  # backward Euler of tc ḟ = f_read - f over the time since the last tick
            if st.t_event == st.t_event and t > st.t_event:
                f = st.f_event + (t - st.t_event) / (tc + t - st.t_event) * (f - st.f_event)
            st = replace(st, f_event=f, t_event=t)
        phase = st.phase
        if self.side_force_limit is not None and phase in (APPROACH, PRESS, SLIDE) and self._side_force(F):
            after = RETRACT if phase == APPROACH else RELEASE
            slid = st.slid + (t - st.since) if phase == SLIDE else st.slid  # where the slide was stopped
            return replace(
                st, phase=after, since=t, pending=None, losing=None, slid=slid, outcome="side force", stopped=t
            )
        if phase == APPROACH:
            st, fired = _timer(st, "pending", t, f >= self.contact_threshold, self.contact_hold)
            if not fired:
                limit = self.approach_distance
                if limit is not None and st.pending is None and t - st.since >= limit / self.approach_speed:
                    why = "no contact" if st.first_contact is None else "contact lost"
                    return replace(st, phase=RETRACT, since=t, pending=None, losing=None, outcome=why)
                return st
            first = st.first_contact if st.first_contact is not None else st.pending
            # the ramp starts from the force the arm lands with (the approach force, or the
            # threshold), not from the impact's transient; a low-passed force lags the contact,
            # so with a filter the ramp starts where the approach's F_d is (no step down)
            landed = damping_force if tc > 0 else min(f, damping_force)
            f0 = math.copysign(max(landed, self.contact_threshold), self.force)
            return replace(st, phase=PRESS, since=t, pending=None, losing=None, f_start=f0, first_contact=first)
        if phase in (PRESS, SLIDE):
            st, lost = _timer(st, "losing", t, f < 0.5 * self.contact_threshold, self.contact_hold)
            if lost:  # re-approach; the slide paused where it was
                slid = st.slid + (t - st.since) if phase == SLIDE else st.slid
                return replace(st, phase=APPROACH, since=t, pending=None, losing=None, slid=slid, losses=st.losses + 1)
            if phase == PRESS:
                settled = t - st.since >= self.ramp_time and abs(f - abs(self.force)) <= self.settle_tolerance
                st, fired = _timer(st, "pending", t, settled, self.settle_hold)
                if fired:
                    return replace(st, phase=SLIDE, since=t, pending=None, losing=None)
                if st.pending is None and t - st.since >= self.ramp_time + self.settle_limit:
                    return replace(st, phase=RELEASE, since=t, pending=None, losing=None, outcome="not settled")
                return st
            if st.slid + (t - st.since) >= self.slide_duration:
                return replace(st, phase=RELEASE, since=t, pending=None, losing=None, slid=self.slide_duration)
            return st
        if phase == RELEASE and t - st.since >= self.release_time:
            return replace(st, phase=RETRACT, since=t)
        if phase == RETRACT and t - st.since >= self.retract_height / self.retract_speed:
            return replace(st, phase=DONE, since=t)
        return st

    def _side_force(self, F: np.ndarray) -> bool:
        """Whether |F| on the side axes is past :attr:`side_force_limit`."""
        limit = self.side_force_limit
        assert limit is not None
        if not self._side:  # every axis but the normal, for this task size (set once)
            object.__setattr__(self, "_side", tuple(i for i in range(F.size) if i != self.axis))
        return any(abs(float(F[i])) > limit for i in self._side)

    def outcome(self, st: TaskState) -> str:
        """The task's outcome in words: ``"done"``; a guard's (``"no contact"``, ``"contact
        lost"``, ``"not settled"``); ``"contact lost: not regained by the end of the run"`` (a
        re-approach the run's end cut short); or ``"unfinished: <phase> at the end of the run"``.
        """
        if st.outcome:
            return st.outcome
        if st.phase == DONE:
            return "done"
        if st.phase == APPROACH and st.losses:
            return "contact lost: not regained by the end of the run"
        return f"unfinished: {PHASES[st.phase]} at the end of the run"

    def force_reference(self, st: TaskState, t: float, damping: float) -> float:
        """F_d on the task's axis at t [s] [N] (``damping``: B_m along the axis)."""
        sign = 1.0 if self.force > 0 else -1.0
        phase = st.phase
        if phase == APPROACH:
            return sign * damping * self.approach_speed
        if phase == PRESS:
            phi = MinimumJerkLaw(st.since, self.ramp_time)(t)[0]
            return st.f_start + (self.force - st.f_start) * phi
        if phase == SLIDE:
            return self.force
        if phase == RELEASE:
            return self.force * (1.0 - MinimumJerkLaw(st.since, self.release_time)(t)[0])
        if phase == RETRACT:
            return -sign * damping * self.retract_speed
        return 0.0

    def slide_offset(self, st: TaskState, t: float) -> tuple[float, float, float]:
        """The slide's progress φ (0 to 1) and its first two rates [1/s, 1/s²] at t [s] (after a
        side force, backing off from where the slide was stopped to its start).
        """
        T = self.slide_duration
        if st.phase == SLIDE:
            done = st.slid + (t - st.since)
            return MinimumJerkLaw(0.0, T)(done)
        value = MinimumJerkLaw(0.0, T)(min(st.slid, T))[0]
        if st.stopped == st.stopped:  # an obstacle stopped it: back off to the slide's start, away from it
            back = MinimumJerkLaw(st.stopped, self.release_time)(t)
            return value * (1.0 - back[0]), -value * back[1], -value * back[2]
        return value, 0.0, 0.0

    def adjust(self, st: TaskState, t: float, block: np.ndarray, damping: float) -> None:
        """Set the task's references in a reference block [x_d, ẋ_d, ẍ_d, F_d] (4m,) at t [s],
        in place: F_d on the axis (ẋ_d = ẍ_d = 0 there), the slide added on the motion axes
        (``damping``: B_m along the axis [N s/m]).
        """
        m, i = block.size // 4, self.axis
        block[m + i] = block[2 * m + i] = 0.0
        block[3 * m + i] = self.force_reference(st, t, damping)
        if self.slide:
            phi, dphi, ddphi = self.slide_offset(st, t)
            s = self._slide
            block[:m] += phi * s
            block[m : 2 * m] += dphi * s
            block[2 * m : 3 * m] += ddphi * s

    def describe(self) -> dict[str, Any]:
        """What the run record keeps of the task (JSON-ready)."""
        out: dict[str, Any] = {
            "axis": self.axis,
            "force": self.force,
            "approach_speed": self.approach_speed,
            "contact_threshold": self.contact_threshold,
            "retract_height": self.retract_height,
            "retract_speed": self.retract_speed,
            "approach_distance": self.approach_distance,
            "settle_limit": self.settle_limit,
            "side_force_limit": self.side_force_limit,
            "phases": list(PHASES),
        }
        if self.predicted is not None:
            out["predicted"] = self.predicted._asdict()
        return out


def _timer(st: TaskState, name: str, t: float, condition: bool, hold: float) -> tuple[TaskState, bool]:
    """The state with timer ``name`` running while ``condition`` holds (reset when it does
    not), and whether it has held for ``hold`` [s].
    """
    began = st.pending if name == "pending" else st.losing
    if not condition:
        if began is None:
            return st, False
        return (replace(st, pending=None) if name == "pending" else replace(st, losing=None)), False
    if began is None:
        began = t
        st = replace(st, pending=t) if name == "pending" else replace(st, losing=t)
    return st, t - began >= hold - 1e-12


def surface_frame(direction: npt.ArrayLike, normal: npt.ArrayLike) -> np.ndarray:
    """The task frame R_s (3, 3) of a contact task on a tilted surface (docs/derivations.md
    D24): the smallest rotation that turns ``direction`` (the world direction the task axis
    pushes in: σ e_axis) onto ``normal`` (the direction the arm pushes the surface in), about
    their common perpendicular. It keeps the surface's level direction (perpendicular to both)
    a task axis, and turns the others into the surface's plane: on a table tilted about x, x
    stays level and y runs up the slope. The identity when they agree.

    Raises:
        ConfigurationError: a zero or non-finite vector, or ``normal`` not within 90° of
            ``direction`` (the push would be away from the surface).
    """
    a = np.asarray(direction, dtype=float).reshape(3)
    b = np.asarray(normal, dtype=float).reshape(3)
    for name, u in (("direction", a), ("normal", b)):
        if not (np.all(np.isfinite(u)) and np.linalg.norm(u) > 0):
            raise ConfigurationError(f"surface frame: {name} must be a finite non-zero vector, got {u.tolist()}")
    a, b = a / np.linalg.norm(a), b / np.linalg.norm(b)
    cos = float(np.clip(a.dot(b), -1.0, 1.0))
    if cos <= 0.0:
        raise ConfigurationError(
            f"surface frame: the task axis pushes along {np.round(a, 4).tolist()}, {math.degrees(math.acos(cos)):.1f} "
            f"deg from the surface's normal {np.round(b, 4).tolist()}: the push would be away from the surface"
        )
    axis = np.cross(a, b)
    sin = float(np.linalg.norm(axis))
    if sin < 1e-12:
        return np.eye(3)
    return np.asarray(pin.exp3(axis / sin * math.atan2(sin, cos)))


def _along(robot: Robot, q: npt.ArrayLike, normal: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(q checked, Jᵀ n (n_joints,)): the joint-space image of the world direction ``normal``
    through the frame's translational Jacobian J at q (``robot.data`` holds q's kinematics).
    """
    q = robot.check_state(q)[0]
    n = np.asarray(normal, dtype=float)
    n = n / np.linalg.norm(n)
    model, data = robot.model, robot.data
    pin.computeJointJacobians(model, data, q)
    pin.updateFramePlacements(model, data)
    J = as_6xn(pin.getFrameJacobian(model, data, robot.frame_id, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED))[:3]
    return q, J.T.dot(n)


def apparent_inertia(robot: Robot, q: npt.ArrayLike, normal: npt.ArrayLike) -> float:
    """Λ_n = 1 / (nᵀ J M⁻¹ Jᵀ n) [kg]: the inertia the arm's frame presents along the world
    direction ``normal`` at q (J the frame's translational Jacobian).
    """
    q, g = _along(robot, q, normal)
    M = pin.crba(robot.model, robot.data, q)
    M = np.triu(M) + np.triu(M, 1).T
    return float(1.0 / g.dot(np.linalg.solve(M, g)))


def landing_terms(robot: Robot, q: npt.ArrayLike, normal: npt.ArrayLike) -> tuple[np.ndarray, np.ndarray]:
    """(G(q), Jᵀ n), each (n,): the torque that holds the arm's weight at q [N m] and the
    torque per newton of force on the surface along the world direction ``normal`` [N m/N].
    """
    q, g = _along(robot, q, normal)
    return np.asarray(pin.computeGeneralizedGravity(robot.model, robot.data, q)).copy(), g


def landing_torque(robot: Robot, q: npt.ArrayLike, normal: npt.ArrayLike, force: float) -> np.ndarray:
    """The joint torques (n,) [N m] that hold the arm's weight and a force ``force`` [N] on
    the surface along the world direction ``normal`` at q: G(q) + Jᵀ n f (J the frame's
    translational Jacobian, :func:`landing_terms`), what the landing's peak asks of the joints.
    """
    G, g = landing_terms(robot, q, normal)
    return G + g * float(force)


def impact_prediction(
    robot: Robot,
    q: npt.ArrayLike,
    normal: npt.ArrayLike,
    speed: float,
    damping: float,
    stiffness: float | None,
    rendered: float = 0.0,
) -> ImpactPrediction:
    """The landing at approach speed ``speed`` [m/s] (docs/derivations.md D20): on an elastic
    surface of ``stiffness`` k [N/m] the peak force ≈ B v + v sqrt(k max(Λ_n, M_m))
    (``damping`` B the impedance's along the normal: the approach force; ``rendered`` M_m the
    inertia the impedance renders along it [kg], which the loop holds within its bandwidth: a
    design that raised M_m past the arm's Λ_n lands as the heavier), on a rigid one
    (``stiffness`` None or inf) the impulse Λ_n v [N s] of the inelastic impact (the arm's own
    inertia: no loop acts within an impact).
    """
    lam = apparent_inertia(robot, q, normal)
    v = float(speed)
    peak = quarter = math.nan
    if stiffness is not None and math.isfinite(stiffness):
        heavier = max(lam, float(rendered))
        peak = damping * v + v * math.sqrt(stiffness * heavier)
        quarter = 0.5 * math.pi * math.sqrt(heavier / stiffness)
    return ImpactPrediction(lam, v, peak, lam * v, quarter)


def approach_speed_for(
    allowed: float,
    robot: Robot,
    q: npt.ArrayLike,
    normal: npt.ArrayLike,
    damping: float,
    stiffness: float,
    rendered: float = 0.0,
) -> float:
    """The approach speed [m/s] whose predicted peak on an elastic surface of ``stiffness``
    [N/m] is ``allowed`` [N]: v = allowed / (B + sqrt(k max(Λ_n, M_m))) (``rendered`` M_m as in
    :func:`impact_prediction`).

    Raises:
        ConfigurationError: a rigid surface (its impact is an impulse: give the speed).
    """
    allowed = number(allowed, "allowed_impact", "N", positive=True)
    if not (stiffness is not None and math.isfinite(stiffness)):
        raise ConfigurationError(
            "allowed_impact sets the approach speed on an elastic surface; on a rigid one the impact is an "
            "impulse Λ_n v: give approach_speed [m/s]"
        )
    lam = max(apparent_inertia(robot, q, normal), float(rendered))
    return allowed / (damping + math.sqrt(stiffness * lam))


__all__ = [
    "PHASES",
    "ContactTask",
    "ImpactPrediction",
    "TaskState",
    "apparent_inertia",
    "approach_speed_for",
    "impact_prediction",
    "landing_terms",
    "landing_torque",
    "surface_frame",
]
