"""The controller contract: one ``compute`` call per control tick, state passed in.

A controller holds its configuration and its own internal state (the VSMRC compensator z)
and nothing of the robot's state: each tick gets the time, q, q̇ and the measured force F and
returns the joint torque. :class:`Controller` is the one contract the simulator, the scenario
builder and a user's own control loop rely on:

- ``period`` [s], ``n`` (joints) and ``m`` (task coordinates), set at construction;
- :meth:`Controller.reset` starts a run at (t, q, q̇, F); a first :meth:`Controller.compute`
  without it resets itself;
- :meth:`Controller.compute` returns τ (n,) [N m], or (τ, :class:`Diagnostics`) with
  ``diagnostics=True``: one record type for every controller, NaN where a controller has no
  such quantity;
- :meth:`Controller.describe` returns a :class:`ControllerInfo` for the run record.

A subclass implements :meth:`Controller.start` (the reset, inputs already checked) and
:meth:`Controller.tick` (the torque, inputs already checked); the base class does the input
checks and the automatic first reset. The kinematic inversion both shipped controllers need,
a right inverse of the task Jacobian with its null-space projector, lives here too.
"""

from __future__ import annotations

import copy
import math
from abc import ABC, abstractmethod
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any, NamedTuple, TypeVar

import numpy as np
import numpy.typing as npt
from scipy.linalg.lapack import dgesv as _dgesv
from scipy.linalg.lapack import dposv as _dposv

from robust_impedance._checks import as_vector, require
from robust_impedance.arm.bounds import Uncertainty
from robust_impedance.arm.robot import Robot
from robust_impedance.controllers import kernel
from robust_impedance.controllers.contact_task import ContactTask, TaskState
from robust_impedance.controllers.impedance import CompensatorGains, DesiredImpedance, ReachingBound
from robust_impedance.controllers.limits import effort_limit, rate_limit
from robust_impedance.errors import ConfigurationError, NonFiniteError, SingularJacobianError, TimingError


class TaskInverse(NamedTuple):
    """J⁺ = Jᵀ (J Jᵀ)⁻¹ (n, m) (J⁻¹ when square), (J Jᵀ)⁻¹ (m, m; None when square),
    N = I - J⁺ J (n, n; None when square), and ``sigma_bound``: a lower bound on σ_min(J),
    1/‖J⁺‖_F (σ_min / √m <= sigma_bound <= σ_min).
    """

    Jp: np.ndarray
    AAinv: np.ndarray | None
    N: np.ndarray | None
    sigma_bound: float


_EYE: dict[int, np.ndarray] = {}
_NDARRAY, _FLOAT = np.ndarray, np.dtype(np.float64)
_NO_LIMIT = np.zeros(0)


def _eye(k: int) -> np.ndarray:
    eye = _EYE.get(k)
    if eye is None:
        eye = _EYE[k] = np.eye(k)
        eye.flags.writeable = False
    return eye


def task_inverse(J: np.ndarray, min_singular_value: float, q=None) -> TaskInverse:
    """Right inverse of a full-row-rank task Jacobian (the inverse when square).

    One LAPACK solve (LU for a square J, Cholesky of J Jᵀ otherwise). The singularity test is
    exact but cheap: σ_min(J)² >= 1 / trace((J Jᵀ)⁻¹) = 1/‖J⁺‖_F², so only when that bound
    falls below ``min_singular_value`` are the singular values computed.

    Raises:
        SingularJacobianError: σ_min(J) < ``min_singular_value`` (near a singularity the
            paper's law, which needs J⁻¹, would blow up; this says so instead).
    """
    m, n = J.shape
    if m == n:
        _, _, Jp, info = _dgesv(J, _eye(m))
        AAinv = N = None
    else:
        _, AAinv, info = _dposv(J.dot(J.T), _eye(m))
        Jp = J.T.dot(AAinv)
        N = None
    frob = float(np.vdot(Jp, Jp)) if info == 0 else float("inf")  # ‖J⁺‖_F² = trace((J Jᵀ)⁻¹)
    if not frob * min_singular_value * min_singular_value <= 1.0:
        smin = float(np.linalg.svd(J, compute_uv=False)[-1]) if np.all(np.isfinite(J)) else float("nan")
        if not smin >= min_singular_value:
            where = "" if q is None else f" at q = {np.round(q, 4).tolist()}"
            raise SingularJacobianError(
                f"task Jacobian is (near) singular{where}: smallest singular value {smin:.3g} < "
                f"min_singular_value = {min_singular_value:g}; keep the arm away from singular "
                f"configurations or lower min_singular_value"
            )
    if m != n:
        N = _eye(n) - Jp.dot(J)
    return TaskInverse(Jp, AAinv, N, 1.0 / math.sqrt(frob) if frob > 0 else math.inf)


class Diagnostics(NamedTuple):
    """What one controller tick computed: the per-tick record of every controller.

    A quantity a controller does not have is NaN (the nominal baseline has no s, z, δT,
    robust term, σ or q̇_r, and no reaching bound). All arrays are fresh.

    Attributes:
        t: Time [s].
        s: Switching function (m,) [m/s] (eq 13).
        z: Compensator state used this tick (m,) [m/s].
        e, edot: Task error (m,) [m, rad] and its rate (m,) [m/s, rad/s].
        ef: Force error F - F_d (m,) [N].
        x_d, F_d: References at t (m,) [m, rad], [N].
        delta_T: Task-space bound δT (m,) [N] of eq 18 (or the lumped one).
        robust: The robust torque -Jᵀ (T_d + ε sat) + null-space part, (n,) [N m].
        sigma: Joint-space sliding variable q̇ - q̇_r (n,) [rad/s].
        qd_r, qdd_r: Reference joint velocity (n,) [rad/s] and acceleration (n,) [rad/s²]
            (eq 27 / docs/derivations.md D6; the nominal baseline's commanded q̈_c).
        sigma_bound: A lower bound on σ_min(J) (:class:`TaskInverse`).
        t_max: Reaching-time bound of eq 19 from the start of the run [s].
        envelope: Bound on ‖s‖ from eq 20 (corrected, :class:`ReachingBound`) at t [m/s].
        interval: Time since the previous tick [s] (NaN at the first): what the compensator
            integrated over (:attr:`Controller.gap_factor` periods or more: a late tick).
        tau_cmd: The torque the law asked for (n,) [N m], before the actuator limits.
        limited: Which joints the limits changed (n,) (1.0 limited, 0.0 not).
        phase: The contact task's phase (an index into
            :data:`~robust_impedance.controllers.contact_task.PHASES`; NaN without a task).
    """

    t: float
    s: np.ndarray
    z: np.ndarray
    e: np.ndarray
    edot: np.ndarray
    ef: np.ndarray
    x_d: np.ndarray
    F_d: np.ndarray
    delta_T: np.ndarray
    robust: np.ndarray
    sigma: np.ndarray
    qd_r: np.ndarray
    qdd_r: np.ndarray
    sigma_bound: float
    t_max: float
    envelope: float
    interval: float = math.nan
    tau_cmd: np.ndarray | None = None
    limited: np.ndarray | None = None
    phase: float = math.nan

    def with_limits(self, tau_cmd: np.ndarray, limited: np.ndarray) -> Diagnostics:
        """This record with ``tau_cmd`` and ``limited`` set (what ``_replace`` gives, without
        its keyword machinery: the actuator stage's per-tick path).
        """
        return _make_diagnostics((*self[:_TAU_CMD], tau_cmd, limited, *self[_TAU_CMD + 2 :]))

    @classmethod
    def blank(cls, t: float, n: int, m: int, **known: Any) -> Diagnostics:
        """A record at time t [s] with every quantity NaN but those given in ``known`` (and the
        actuator stage's ``tau_cmd`` and ``limited``, None: the stage sets them).
        """
        nan_m, nan_n = np.full(m, np.nan), np.full(n, np.nan)
        values: dict[str, Any] = {name: (nan_n if name in _JOINT_FIELDS else nan_m) for name in cls._fields}
        values.update(
            t=float(t), sigma_bound=math.nan, t_max=math.nan, envelope=math.nan, interval=math.nan, phase=math.nan
        )
        values.update(tau_cmd=None, limited=None)  # unknown: the actuator stage sets them
        values.update(known)
        return cls(**values)


_JOINT_FIELDS = frozenset({"robust", "sigma", "qd_r", "qdd_r"})
_TAU_CMD = Diagnostics._fields.index("tau_cmd")
assert Diagnostics._fields[_TAU_CMD + 1] == "limited"  # with_limits sets the two together
_make_diagnostics = Diagnostics._make


@dataclass(frozen=True)
class ControllerInfo:
    """What a run record keeps of its controller.

    Attributes:
        type: The controller's class name.
        period: Control period [s].
        boundary_layer: Δ per task axis (m,) [m/s] (inside it, s counts as reached); None when
            the controller has no switching function.
        reaching: The reaching-phase bound of eqs 19-20 of the current run, or None.
        parameters: Any further description (JSON-serialisable values).
        force_axes: Indices of the task axes under force control (the impedance's).
    """

    type: str
    period: float
    boundary_layer: tuple[float, ...] | None = None
    reaching: ReachingBound | None = None
    parameters: dict[str, Any] = field(default_factory=dict)
    force_axes: tuple[int, ...] = ()


_S = TypeVar("_S", bound="ControllerState")
_C = TypeVar("_C", bound="Controller")


@dataclass
class ControllerState:
    """Everything a controller's :meth:`Controller.compute` changes: its run state, apart from
    its configuration (as Pinocchio's model and data, Drake's system and context). A
    controller holds one (:attr:`Controller.state`); :meth:`Controller.snapshot` copies it,
    :meth:`Controller.restore` puts a copy back, :meth:`Controller.fork` gives a second
    controller of the same configuration with a state of its own. A subclass with state of its
    own extends it (:class:`~robust_impedance.controllers.vsmrc.VSMRCState`).

    Attributes:
        started: Whether a run has started (:meth:`Controller.reset` ran).
        t_last: Time of the previous tick [s] (None before the first of a run).
        interval: Time since the previous tick [s] (NaN at the first of a run).
        tau_applied: The torque the actuator limits let through last tick (n,) [N m] (kept
            only under a rate limit).
        last_in: The previous tick's checked q (n,), q̇ (n,) and F (m,) (a repeated tick
            returns the same torque).
        last_out: The previous tick's (τ, Diagnostics or None).
        task: The contact task's state (:class:`~robust_impedance.controllers.contact_task.TaskState`;
            None without a task).
    """

    started: bool = False
    t_last: float | None = None
    interval: float = math.nan
    tau_applied: np.ndarray | None = None
    last_in: tuple[np.ndarray, np.ndarray, np.ndarray] = (np.zeros(0), np.zeros(0), np.zeros(0))
    last_out: tuple[np.ndarray, Diagnostics | None] = (np.zeros(0), None)
    task: TaskState | None = None

    def copy(self: _S) -> _S:
        """A copy that shares no array of the state's own with this one (its arrays, and those
        in its tuples, are copied; the records a tick made, which nothing changes, are shared).
        """
        out = object.__new__(type(self))  # the fields as they are, then their arrays copied
        own = out.__dict__
        for name, value in self.__dict__.items():
            if isinstance(value, np.ndarray):
                value = value.copy()
            elif type(value) is tuple:
                value = tuple([x.copy() if isinstance(x, np.ndarray) else x for x in value])
            own[name] = value
        return out

    def vector(self) -> np.ndarray:
        """The state's continuous part, as one vector (the integrators a linearisation of the
        loop perturbs; docs/derivations.md D19). The base has none; a controller with an
        integrator extends it (VSMRC: the compensator z).
        """
        return np.zeros(0)

    def with_vector(self: _S, x: np.ndarray) -> _S:
        """A copy with the continuous part set to ``x`` (the inverse of :meth:`vector`)."""
        as_vector(x, 0, "x (the state's continuous part)")
        return self.copy()


@dataclass
class ControllerData:
    """A controller's run-time data, made from its configuration (:meth:`Controller.create_data`):
    its run state and the tick's scratch buffers (name -> array, or a tuple of arrays). A fork
    gets its own; the configuration (gains, model, bounds) is never copied.
    """

    state: ControllerState
    buffers: dict[str, Any]


@dataclass(frozen=True)
class LoopSpec:
    """What the loop-rate analysis needs of a VSMRC controller (docs/derivations.md D15), as
    one typed value: :meth:`Controller.loop_spec` gives it (a VSMRC controller's), the analysis
    (:func:`robust_impedance.analysis.loop_rate.check`) takes it.

    Attributes:
        robot: The controller's model.
        impedance: The desired impedance.
        gains: The compensator gains (eq 16).
        period: Control period T [s].
        D: The diagonal of D (m,) [N s/m].
        eps: ε [N].
        boundary_layer: Δ (m,) [m/s].
        null_damping: D_N [N m s/rad]; null_boundary_layer: Δ_N [rad/s].
        uncertainty: The box (None: no robust term).
        certify_box: The sub-box (lo, hi) to certify, or None (the box without its massless
            corners).
        constrained_axes: Task axes a bilateral wall holds.
        reading_ages: Ages [ticks] of the force reading (>= 1) and of the joint readings (>= 0).
    """

    robot: Robot
    impedance: DesiredImpedance
    gains: CompensatorGains
    period: float
    D: np.ndarray
    eps: float
    boundary_layer: np.ndarray
    null_damping: float
    null_boundary_layer: float
    uncertainty: Uncertainty | None
    certify_box: tuple[np.ndarray, np.ndarray] | None = None
    constrained_axes: tuple[int, ...] = ()
    reading_ages: tuple[int, int] = (1, 0)

    @property
    def n(self) -> int:
        """Joints."""
        return self.robot.n

    @property
    def m(self) -> int:
        """Task coordinates."""
        return self.robot.m


class Controller(ABC):
    """Base class: a torque controller for a :class:`Robot` holding a desired impedance.

    Args:
        robot: The controller's model of the arm (the nominal parameters).
        impedance: The desired impedance (its dimension must be the robot's task dimension).
        period: Control period [s]: one :meth:`compute` call per period.
        min_singular_value: Smallest σ(J) accepted before :class:`SingularJacobianError`.

    Attributes:
        robot, impedance, period, min_singular_value: As given.
        n, m: Joints and task coordinates.
    """

    state: ControllerState  # the run state (run-time data: create_data, bound by attach)
    _zero_m: np.ndarray

    def __init__(
        self,
        robot: Robot,
        impedance: DesiredImpedance,
        period: float = 1e-3,
        min_singular_value: float = 1e-3,
        torque_limit: str | npt.ArrayLike | None = "urdf",
        torque_rate_limit: float | npt.ArrayLike | None = None,
        anti_windup: bool = True,
        task: ContactTask | None = None,
    ):
        require(robot, Robot, "robot", "a robust_impedance Robot (load_robot(...))")
        require(impedance, DesiredImpedance, "impedance", "a DesiredImpedance")
        if impedance.dim != robot.m:
            raise ConfigurationError(
                f"impedance has dimension {impedance.dim} but the robot's task {list(robot.task.axes)} has {robot.m}"
            )
        if not (isinstance(min_singular_value, (int, float)) and min_singular_value > 0):
            raise ConfigurationError(f"min_singular_value must be > 0, got {min_singular_value!r}")
        if not (isinstance(period, (int, float)) and math.isfinite(period) and period > 0):
            raise ConfigurationError(f"period must be a finite number > 0 [s], got {period!r}")
        self.robot = robot
        self.impedance = impedance
        self.period = float(period)
        self.min_singular_value = float(min_singular_value)
        self.n, self.m = robot.n, robot.m
        self._shape_n, self._shape_m = (self.n,), (self.m,)
        self.torque_limit = effort_limit(robot, torque_limit)
        self.torque_rate_limit = rate_limit(robot, torque_rate_limit)
        self.anti_windup = bool(anti_windup)
        #: A tick more than this many periods after the previous one is flagged as late.
        self.gap_factor = 1.5
        if task is not None:
            require(task, ContactTask, "task", "a ContactTask (or None)")
            task.check(impedance)
        #: The contact task that drives the references (None: the impedance's own).
        self.task = task
        self._task_damping = 0.0 if task is None else float(impedance.Bm[task.axis, task.axis])
        # the base's run-time data (a subclass with buffers of its own attaches its create_data())
        Controller.attach(self, ControllerData(self.new_state(), Controller._buffers(self)))

    # ------------------------------------------------------------------ the run state
    def new_state(self) -> ControllerState:
        """A fresh run state (a subclass with state of its own returns its own type)."""
        return ControllerState(
            last_in=(np.zeros(self.n), np.zeros(self.n), np.zeros(self.m)), last_out=(np.zeros(self.n), None)
        )

    def snapshot(self) -> ControllerState:
        """A copy of the run state, to :meth:`restore` later (bit-equal torques from there on)."""
        return self.state.copy()

    def restore(self, state: ControllerState, *, copy: bool = True) -> None:
        """Continue from ``state`` (a :meth:`snapshot` of this controller or of a :meth:`fork`);
        a copy is taken, so the same snapshot can be restored again (``copy=False``: the
        controller takes ``state`` itself, which the caller must then leave alone, as a fresh
        :meth:`ControllerState.with_vector` that is used once).

        Raises:
            ConfigurationError: a state of another controller type.
        """
        if type(state) is not type(self.state):
            raise ConfigurationError(
                f"restore takes a {type(self.state).__name__} (this controller's snapshot()), "
                f"got {type(state).__name__}"
            )
        held = self.state.__dict__
        for name, theirs in state.__dict__.items():  # the arrays' shapes must be this configuration's
            mine = held.get(name)
            pairs = (
                zip(mine, theirs, strict=False) if type(mine) is tuple and type(theirs) is tuple else [(mine, theirs)]
            )
            for a, b in pairs:
                if isinstance(a, np.ndarray) and a.size and isinstance(b, np.ndarray) and a.shape != b.shape:
                    raise ConfigurationError(
                        f"restore: the state's {name} has shape {b.shape}, this controller's {a.shape} "
                        f"(a snapshot of a controller of another arm or task?)"
                    )
        self.state = state.copy() if copy else state

    def fork(self: _C) -> _C:
        """A controller of the same configuration with run-time data of its own (fresh:
        :meth:`create_data`): two loops may run them side by side. The configuration (gains,
        model, bounds) is shared and must not be changed.
        """
        other = copy.copy(self)
        other.attach(other.create_data())
        return other

    def create_data(self) -> ControllerData:
        """Fresh run-time data made from the configuration: a new run state
        (:meth:`new_state`) and the tick's scratch buffers (:meth:`_buffers`).
        """
        return ControllerData(self.new_state(), self._buffers())

    def _buffers(self) -> dict[str, Any]:
        """The tick's scratch buffers, fresh (a subclass with buffers of its own extends them)."""
        return {"zero_m": np.zeros(self.m)}

    def attach(self, data: ControllerData) -> None:
        """Run on ``data`` from now on: its state is the run state, its buffers the tick's
        scratch (bound to the controller for the hot path, as ``_name``).
        """
        self.state = data.state
        for name, value in data.buffers.items():
            setattr(self, "_" + name, value)
        self._buffer_names = tuple(data.buffers)

    @property
    def data(self) -> ControllerData:
        """The run-time data the controller runs on (:meth:`attach`): its state and buffers."""
        names = getattr(self, "_buffer_names", ("zero_m",))
        return ControllerData(self.state, {name: getattr(self, "_" + name) for name in names})

    @property
    def interval(self) -> float:
        """Time since the previous tick [s] (NaN at the first of a run)."""
        return self.state.interval

    def check_inputs(
        self, t: float, q: npt.ArrayLike, v: npt.ArrayLike, F: npt.ArrayLike | None
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Validate one tick's inputs; returns float arrays q (n,), v (n,), F (m,)."""
        if F is None:
            F = self._zero_m
        try:  # a loop's case, float arrays of the right shapes, checked at once
            if (
                type(q) is _NDARRAY
                and type(v) is _NDARRAY
                and type(F) is _NDARRAY
                and q.dtype is _FLOAT
                and v.dtype is _FLOAT
                and F.dtype is _FLOAT
                and q.shape == v.shape == self._shape_n
                and F.shape == self._shape_m
                and math.isfinite(t)
                and kernel.all_finite(q, v, F)
            ):
                return q, v, F
        except TypeError:
            pass
        try:
            finite = math.isfinite(t)
        except TypeError:
            finite = False
        if not finite:
            raise NonFiniteError(f"time must be a finite number of seconds, got {t!r}")
        return (
            as_vector(q, self.n, "q"),
            as_vector(v, self.n, "v"),
            as_vector(F, self.m, "F (measured force)"),
        )

    def reset(self, t: float, q: npt.ArrayLike, v: npt.ArrayLike, F: npt.ArrayLike | None = None) -> None:
        """Start a new run at time t [s] from state q (n,) [rad], q̇ (n,) [rad/s] with
        measured force F (m,) [N] (None: zero).
        """
        qc, vc, Fc = self.check_inputs(t, q, v, F)
        self.start(float(t), qc, vc, Fc)
        st = self.state
        st.task = None if self.task is None else self.task.start(float(t))
        st.started = True
        st.t_last = None
        st.interval = math.nan
        st.tau_applied = None

    def compute(
        self,
        t: float,
        q: npt.ArrayLike,
        v: npt.ArrayLike,
        F: npt.ArrayLike | None = None,
        diagnostics: bool = False,
        check: bool = True,
    ):
        """Joint torque τ (n,) [N m] for this tick; with ``diagnostics``, (τ, :class:`Diagnostics`).

        Args:
            t: Time [s].
            q: Joint positions (n,) [rad].
            v: Joint velocities (n,) [rad/s].
            F: Measured force on the environment, task axes (m,) [N] (None: zero).
            diagnostics: Also return the tick's :class:`Diagnostics`.
            check: Validate the inputs (shapes, finiteness); a loop that already has may skip it.
        """
        if check:
            q, v, F = self.check_inputs(t, q, v, F)
        elif F is None:
            F = self._zero_m
        st = self.state
        if not st.started:
            self.reset(t, q, v, F)
            st = self.state
        t_last = st.t_last
        if t_last is None:
            st.interval = math.nan
        elif t > t_last:
            st.interval = t - t_last
        else:  # a repeated tick returns what it gave; anything else at or before it is refused
            iq, iv, iF = st.last_in
            if t == t_last and np.array_equal(q, iq) and np.array_equal(v, iv) and np.array_equal(F, iF):
                out = st.last_out
            else:
                what = "the same time with other inputs" if t == t_last else "a time before the previous tick"
                raise TimingError(
                    f"compute(t = {t!r} s) is {what} (t = {t_last!r} s): each tick needs a later time, "
                    f"or the same time and the same inputs (then the same torque, z unchanged)"
                )
        if t_last is None or t > t_last:
            task = self.task
            if task is not None:  # the task's events, from this tick's reading, before its references
                assert st.task is not None  # set by reset
                st.task = task.update(st.task, t, F, self._task_damping)  # type: ignore[arg-type]
            out = self._limited(self.tick(t, q, v, F, diagnostics))  # type: ignore[arg-type]
            if task is not None and out[1] is not None:
                out = (out[0], out[1]._replace(phase=float(st.task.phase)))  # type: ignore[union-attr]
            st.t_last = float(t)
            kernel.keep_inputs(q, v, F, *st.last_in)
            st.last_out = out
        if not diagnostics:
            return out[0]
        if out[1] is not None:
            return out
        return out[0], Diagnostics.blank(t, self.n, self.m, interval=st.interval)

    def _limited(self, out: tuple[np.ndarray, Diagnostics | None]) -> tuple[np.ndarray, Diagnostics | None]:
        """The actuator limits, applied last: |τ| <= torque_limit, |Δτ| <= torque_rate_limit ×
        the interval since the previous tick; with ``anti_windup``, a limited tick leaves the
        controller's integrators where they were (:meth:`hold_integrators`; docs/derivations.md D16).
        A tick whose record already says what it commanded and that nothing was limited (VSMRC's:
        ``tau_cmd`` its torque, ``limited`` zeros) is returned as it is when no limit acts.
        """
        tau_cmd, rec = out
        told = rec is None or rec.limited is not None  # nothing to add to the record unless a limit acts
        if told and self.torque_limit is None and self.torque_rate_limit is None:
            return out  # no limits: nothing to do
        st = self.state
        limit, rate, previous = self.torque_limit, self.torque_rate_limit, st.tau_applied
        tau = np.empty(self.n)  # limits.limited_torque, compiled
        none = _NO_LIMIT
        if not kernel.limit_torque(
            tau_cmd, none if limit is None else limit, none if rate is None else rate,
            none if previous is None else previous, st.interval, tau,
        ):  # fmt: skip
            tau = tau_cmd
        if self.torque_rate_limit is not None:
            st.tau_applied = tau
        if tau is not tau_cmd and self.anti_windup:
            self.hold_integrators(tau_cmd - tau)
        if rec is None:
            return tau, None
        if told and tau is tau_cmd:
            return tau, rec
        limited = (tau != tau_cmd).astype(float) if tau is not tau_cmd else np.zeros(self.n)
        return tau, rec.with_limits(tau_cmd, limited)

    def reference_block(self, t: float) -> np.ndarray:
        """[x_d, ẋ_d, ẍ_d, F_d] (4m,) at t [s], fresh: the impedance's references, with the
        contact task's (F_d on its axis, the slide) when there is one.
        """
        block = self.impedance.references.block(t)
        task = self.task
        if task is not None:
            assert self.state.task is not None  # set by reset
            task.adjust(self.state.task, t, block, self._task_damping)
        return block

    def hold_integrators(self, excess: np.ndarray | None = None) -> None:
        """Anti-windup: undo this tick's integration of the controller's own state where it would
        push the limited torque further past its limit (``excess`` = τ_cmd - τ (n,) [N m], None:
        everywhere). The base has none to undo.
        """
        return None

    @abstractmethod
    def start(self, t: float, q: np.ndarray, v: np.ndarray, F: np.ndarray) -> None:
        """Reset the controller's own state for a run starting at (t, q, q̇, F) (checked inputs)."""

    @abstractmethod
    def tick(
        self, t: float, q: np.ndarray, v: np.ndarray, F: np.ndarray, diagnostics: bool
    ) -> tuple[np.ndarray, Diagnostics | None]:
        """τ (n,) [N m] and, when ``diagnostics`` (else None is fine), the tick's record
        (checked inputs; :meth:`start` has run).
        """

    @property
    def boundary_layer(self) -> np.ndarray | None:
        """Δ per task axis (m,) [m/s] of a switching function, or None (the default)."""
        return None

    def integrators(self) -> int:
        """How many pure integrators the design itself puts in the closed loop: modes at 1 of
        its one-tick map that are not the sampling's (docs/derivations.md D19). The base counts
        the task axes whose K_m is zero (the impedance holds no position there: a free or a
        force axis out of contact); a subclass with integrators of its own adds them. The
        certificate exempts at most this many real modes at 1 per operating point.
        """
        return int(np.count_nonzero(np.diag(self.impedance.Km) == 0.0))

    # ------------------------------------------------------------------ what generic code asks
    def loop_spec(self) -> LoopSpec | None:
        """What the loop-rate analysis needs of this controller (:class:`LoopSpec`), or None
        for a controller it has no conditions for (the one-tick certificate still certifies it).
        """
        return None

    @contextmanager
    def in_layer(self) -> Iterator[None]:
        """Within the block, a controller with switching terms acts as if inside their
        boundary layers (the certificate's linearisation, docs/derivations.md D19); nothing for
        one without.
        """
        yield

    @property
    def scalable(self) -> bool:
        """Whether :meth:`scaled` scales the controller's designable gains (the certificate's
        gain-scale search, docs/derivations.md D19); not here.
        """
        return False

    def scaled(self: _C, c: float) -> _C:
        """A fork with the designable gains scaled by c (> 0), for a controller that is
        :attr:`scalable`.

        Raises:
            ConfigurationError: this controller does not say how its gains scale.
        """
        raise ConfigurationError(
            f"{type(self).__name__}'s gains do not scale (it is not scalable): the gain-scale search needs a "
            "controller whose scaled(c) scales its gains, such as a VSMRCController"
        )

    @property
    def sign_axes(self) -> tuple[int, ...]:
        """Task axes of a switching with no linear region (a zero layer), which no linearisation certifies: none."""
        return ()

    def describe(self) -> ControllerInfo:
        """What the run record keeps of this controller: its class, period, boundary layer and
        force axes (a subclass adds its reaching bound and parameters).
        """
        return self._info()

    def run_extra(self) -> dict[str, Any]:
        """What the record keeps of the run beyond :meth:`describe` (``info.extra``, JSON): none here."""
        return {}

    def _info(self, reaching: ReachingBound | None = None, **parameters: Any) -> ControllerInfo:
        layer = self.boundary_layer
        if self.task is not None:
            parameters = {**parameters, "task": self.task.describe()}
        frame = self.robot.task.frame
        if frame is not None:  # the task's axes in world axes (columns; docs/derivations.md D24)
            parameters = {**parameters, "task_frame": frame.tolist()}
        widths = None if layer is None else tuple(float(x) for x in layer)
        return ControllerInfo(
            type(self).__name__, self.period, widths, reaching, parameters, tuple(self.impedance.force_axes or ())
        )
