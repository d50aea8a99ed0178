"""What a real 1 kHz torque loop does to a controller, simulated: sensor noise, bias, filters,
quantisation and delay, dropped samples, late and missed ticks, actuation latency and an arm
that saturates at its own effort limits.

:class:`Faults` states them (from Python, or from a scenario's ``[faults]`` section);
:func:`~robust_impedance.loop.simulation.simulate` applies them between the plant and the
controller. The plant stays true: the run records the true state (q, q̇, x, e, the true
force F) and, beside it, what the controller saw (``q_meas``, ``v_meas``, ``F_meas``,
``e_meas``). docs/derivations.md D17 states the model of each fault.

The readings of one tick pass through, in this order (each stage only when it is on):

1. joint positions: Gaussian noise (σ [rad]), then quantisation to the encoder's count;
2. joint velocities: the plant's q̇ plus Gaussian noise (σ [rad/s]), or (``velocity =
   "difference"``) the difference of the quantised positions over the actual interval,
   low-passed (first order, cut-off [Hz]) and noised;
3. force: bias, then Gaussian noise (σ per axis: forces [N], moments [N m]), then the
   driver's first-order low-pass (cut-off [Hz]);
4. transport: a delay of d ticks (the reading the controller gets at tick k is the one taken
   at tick k - d; the first reading until then); the force may have its own delay;
5. a dropped sample: the controller gets the reading it got at the previous tick.

Every noise is Gaussian (its value a σ), or bounded (``noise = "bounded"``: uniform within ± its
value, never past it). Random faults are drawn from generators seeded by :attr:`Faults.seed`: the
noise from one stream, the events (drops, late and missed ticks) from another, so a run repeats
exactly.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Mapping
from dataclasses import asdict, dataclass, fields
from typing import Any

import numpy as np
import numpy.typing as npt

from robust_impedance._config import setting
from robust_impedance.controllers.limits import limited_torque, urdf_effort
from robust_impedance.errors import ConfigurationError
from robust_impedance.loop.plants import Measurement, Plant


@dataclass(frozen=True)
class Faults:
    """The faults of one simulated loop (all off by default).

    Attributes:
        force_noise: σ of Gaussian noise on the force reading's translational axes [N]; or
            one σ per task axis (m,) in that axis's unit [N or N m] (then ``moment_noise``
            must stay 0).
        moment_noise: σ on the rotational task axes [N m].
        force_bias: Constant bias per task axis (m,) [N, N m].
        force_filter: Cut-off [Hz] of the F/T driver's first-order low-pass (None: off).
        position_noise: σ of Gaussian noise on q [rad] (m for a prismatic joint).
        position_resolution: One encoder count [rad]: q is rounded to a multiple of it
            (an encoder of N counts per revolution: 2π / N; None: off).
        velocity_noise: σ of Gaussian noise on q̇ [rad/s].
        velocity: ``"sensor"`` (the plant's q̇, noised) or ``"difference"`` (estimated from the
            sensed q by differencing over the actual interval, then low-passed).
        velocity_filter: Cut-off [Hz] of the differenced velocity's first-order low-pass
            (None: the raw difference).
        sensing_delay: Ticks between taking the joint readings and the controller using them.
        force_delay: Ticks for the force reading (default ``sensing_delay``).
        actuation_latency: Time [s] from a tick to its torque acting on the arm; the arm runs
            on the previous torque meanwhile (any length: a queue).
        drop_rate: Probability that a tick's readings are lost (the controller gets the
            previous ones).
        late_rate: Probability that a tick runs ``late_by`` late: the plant runs on the held
            torque until then, and the controller is called at the late time.
        late_by: How late a late tick is [s] (less than the period).
        miss_rate: Probability that a tick is missed: no call, the plant runs on the held
            torque for another period (never the first or the last tick).
        saturate: The arm clips the torque it is given at its URDF effort limits (joints with
            a finite, positive effort), whatever the controller asks.
        seed: Seed of the fault generators.
        noise: The law of every noise above: ``"gaussian"`` (each value a σ: unbounded) or
            ``"bounded"`` (each value a bound: uniform within ± it, never past it; what a
            guarantee that assumes bounded reading errors needs).
    """

    force_noise: float | tuple[float, ...] = setting(
        0.0, doc="σ on the force axes, or one σ per task axis", unit="N", range=">= 0", key="faults.force_noise"
    )
    moment_noise: float = setting(0.0, doc="σ on the moment axes", unit="N m", range=">= 0", key="faults.moment_noise")
    force_bias: tuple[float, ...] | None = setting(None, doc="bias per task axis", unit="N", key="faults.force_bias")
    force_filter: float | None = setting(
        None, doc="F/T first-order low-pass cut-off", unit="Hz", range="> 0", key="faults.force_filter"
    )
    position_noise: float = setting(0.0, doc="σ on q", unit="rad", range=">= 0", key="faults.position_noise")
    position_resolution: float | None = setting(
        None,
        doc="one encoder count (2π / counts per revolution)",
        unit="rad",
        range="> 0",
        key="faults.position_resolution",
    )
    velocity_noise: float = setting(0.0, doc="σ on q̇", unit="rad/s", range=">= 0", key="faults.velocity_noise")
    velocity: str = setting("sensor", doc="q̇ from the sensor, or differenced from q", key="faults.velocity")
    velocity_filter: float | None = setting(
        None, doc="differenced q̇ low-pass cut-off", unit="Hz", range="> 0", key="faults.velocity_filter"
    )
    sensing_delay: int = setting(
        0, doc="delay of every reading", unit="ticks", range=">= 0", key="faults.sensing_delay"
    )
    force_delay: int | None = setting(
        None,
        doc="the force reading's delay (default: sensing_delay)",
        unit="ticks",
        range=">= 0",
        key="faults.force_delay",
    )
    actuation_latency: float = setting(
        0.0, doc="tick to torque on the arm", unit="s", range=">= 0", key="faults.actuation_latency"
    )
    drop_rate: float = setting(
        0.0, doc="probability a tick's readings are lost", range="0 to 1", key="faults.drop_rate"
    )
    late_rate: float = setting(0.0, doc="probability a tick is late", range="0 to 1", key="faults.late_rate")
    late_by: float = setting(0.0, doc="how late a late tick is", unit="s", range=">= 0", key="faults.late_by")
    miss_rate: float = setting(0.0, doc="probability a tick is missed", range="0 to 1", key="faults.miss_rate")
    saturate: bool = setting(False, doc="the arm clips τ at its URDF effort", key="faults.saturate")
    seed: int = setting(0, doc="seed of the fault generators", key="faults.seed")
    noise: str = setting(
        "gaussian", doc="the noises' law: gaussian (σ) or bounded (uniform within ± the value)", key="faults.noise"
    )

    def __post_init__(self) -> None:
        def nonneg(name: str, unit: str, upper: float = math.inf) -> None:
            value = getattr(self, name)
            if not (_number(value) and 0.0 <= value <= upper):
                bound = f" and <= {upper:g}" if math.isfinite(upper) else ""
                raise ConfigurationError(f"faults: {name} must be a finite number >= 0{bound} [{unit}], got {value!r}")

        noise = self.force_noise
        if isinstance(noise, (list, tuple, np.ndarray)):
            values = tuple(float(x) if _number(x) else math.nan for x in noise)
            if not values or not all(math.isfinite(x) and x >= 0 for x in values):
                raise ConfigurationError(f"faults: force_noise must be numbers >= 0 [N, N m], got {noise!r}")
            if self.moment_noise:
                raise ConfigurationError("faults: give moment_noise or a per-axis force_noise, not both")
            object.__setattr__(self, "force_noise", values)
        else:
            nonneg("force_noise", "N")
        for name, unit in (("moment_noise", "N m"), ("position_noise", "rad"), ("velocity_noise", "rad/s")):
            nonneg(name, unit)
        nonneg("actuation_latency", "s")
        nonneg("late_by", "s")
        for name in ("drop_rate", "late_rate", "miss_rate"):
            nonneg(name, "probability", 1.0)
        for name, unit in (("force_filter", "Hz"), ("velocity_filter", "Hz"), ("position_resolution", "rad")):
            value = getattr(self, name)
            if value is not None and not (_number(value) and value > 0):
                raise ConfigurationError(f"faults: {name} must be a finite number > 0 [{unit}] or None, got {value!r}")
        for name in ("sensing_delay", "force_delay", "seed"):
            value = getattr(self, name)
            if value is None and name == "force_delay":
                continue
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or (name != "seed" and value < 0):
                raise ConfigurationError(f"faults: {name} must be an integer >= 0, got {value!r}")
        if self.noise not in ("gaussian", "bounded"):
            raise ConfigurationError(f"faults: noise must be 'gaussian' or 'bounded', got {self.noise!r}")
        if self.velocity not in ("sensor", "difference"):
            raise ConfigurationError(f"faults: velocity must be 'sensor' or 'difference', got {self.velocity!r}")
        if self.velocity_filter is not None and self.velocity != "difference":
            raise ConfigurationError(
                "faults: velocity_filter filters a differenced velocity: set velocity = 'difference'"
            )
        if self.late_rate > 0 and not self.late_by > 0:
            raise ConfigurationError("faults: late_rate needs late_by > 0 [s] (how late a late tick is)")
        if self.force_bias is not None:
            try:
                bias = np.asarray(self.force_bias, dtype=float).ravel()
            except (TypeError, ValueError):
                bias = np.array([math.nan])
            if bias.size == 0 or not np.all(np.isfinite(bias)):
                raise ConfigurationError(f"faults: force_bias must be finite numbers [N, N m], got {self.force_bias!r}")
            object.__setattr__(self, "force_bias", tuple(bias.tolist()))
        if not isinstance(self.saturate, bool):
            raise ConfigurationError(f"faults: saturate must be true or false, got {self.saturate!r}")

    # ------------------------------------------------------------------ what is on
    @property
    def senses(self) -> bool:
        """Whether any reading is changed."""
        return bool(
            np.any(self.force_noise)
            or self.moment_noise
            or self.force_bias is not None
            or self.force_filter is not None
            or self.position_noise
            or self.position_resolution is not None
            or self.velocity_noise
            or self.velocity != "sensor"
            or self.sensing_delay
            or self.force_delay
            or self.drop_rate
        )

    @property
    def acts(self) -> bool:
        """Whether the torque's path to the arm is changed (latency, saturation)."""
        return bool(self.actuation_latency or self.saturate)

    @property
    def times(self) -> bool:
        """Whether ticks may be late or missed."""
        return bool(self.late_rate or self.miss_rate)

    @property
    def active(self) -> bool:
        """Whether any fault is on."""
        return self.senses or self.acts or self.times

    def force_sigmas(self, translational: npt.ArrayLike) -> np.ndarray:
        """σ of the force reading per task axis (m,) [N, N m]: ``force_noise`` on the
        translational axes (``translational``: (m,) booleans) and ``moment_noise`` on the
        others, or ``force_noise``'s own per-axis values.
        """
        if isinstance(self.force_noise, tuple):
            return np.asarray(self.force_noise, dtype=float)
        return np.where(np.asarray(translational, dtype=bool), float(self.force_noise), float(self.moment_noise))

    def to_dict(self) -> dict[str, Any]:
        """The faults as plain JSON values (the run's record keeps them)."""
        out = {k: list(v) if isinstance(v, tuple) else v for k, v in asdict(self).items()}
        if out["noise"] == "gaussian":  # the default, as every record before bounded noise had it
            del out["noise"]
        return out

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any]) -> Faults:
        """Faults from a mapping of their names (a scenario's ``[faults]`` section).

        Raises:
            ConfigurationError: an unknown name (the valid ones listed) or a bad value.
        """
        valid = {f.name for f in fields(cls)}
        unknown = sorted(set(values) - valid)
        if unknown:
            raise ConfigurationError(f"faults: unknown {', '.join(unknown)}; valid: {', '.join(sorted(valid))}")
        return cls(**dict(values))

    def check_for(self, plant: Plant, period: float) -> None:
        """Check the faults against a plant (axes) and a control period [s]."""
        m = plant.m
        if isinstance(self.force_noise, tuple) and len(self.force_noise) != m:
            raise ConfigurationError(f"faults: force_noise has {len(self.force_noise)} values, the task has {m} axes")
        if self.force_bias is not None and len(self.force_bias) != m:
            raise ConfigurationError(f"faults: force_bias has {len(self.force_bias)} values, the task has {m} axes")
        if self.late_rate > 0 and not self.late_by < period:
            raise ConfigurationError(
                f"faults: late_by {self.late_by:g} s must be shorter than the period {period:g} s "
                "(a tick later than that is a missed tick: miss_rate)"
            )


def _number(x: Any) -> bool:
    return isinstance(x, (int, float, np.integer, np.floating)) and not isinstance(x, bool) and math.isfinite(x)


def _lowpass(cutoff: float | None, dt: float) -> float:
    """The weight α of a first-order low-pass y += α (x - y) sampled every dt [s]
    (exact for a held input: α = 1 - exp(-2π f_c dt)); 1 when off.
    """
    return 1.0 if cutoff is None else 1.0 - math.exp(-2.0 * math.pi * cutoff * dt)


class Sensing:
    """The readings' path from the plant's sensors to the controller, one tick at a time.

    Args:
        faults: The faults.
        plant: The plant (its task axes tell forces from moments).
    """

    #: The controller does not get the plant's own readings (the record keeps both).
    exact = False

    def __init__(self, faults: Faults, plant: Plant):
        self.faults = f = faults
        n, m = plant.n, plant.m
        sigma = f.force_sigmas(plant.task.translational)
        self._sigma_F = sigma if np.any(sigma) else None
        self._bias = None if f.force_bias is None else np.asarray(f.force_bias, dtype=float)
        self._n, self._m = n, m
        self._bounded = f.noise == "bounded"
        self._dq = max(int(f.sensing_delay), 0)
        self._dF = self._dq if f.force_delay is None else int(f.force_delay)
        self.reset()

    def reset(self) -> None:
        """Forget the past (filters, buffers) and restart the generators from the seed."""
        noise, events = np.random.SeedSequence(self.faults.seed).spawn(2)
        self._noise = np.random.default_rng(noise)
        self.events = np.random.default_rng(events)
        self._joints: deque[tuple[np.ndarray, np.ndarray]] = deque(maxlen=self._dq + 1)
        self._forces: deque[np.ndarray] = deque(maxlen=self._dF + 1)
        self._F_filtered: np.ndarray | None = None
        self._q_prev: np.ndarray | None = None
        self._v_est: np.ndarray | None = None
        self._t_prev = math.nan
        self._last: Measurement | None = None

    def _draw(self, scale: float, size: int) -> np.ndarray:
        """One noise sample (size,): N(0, scale²), or uniform in ± scale for bounded noise."""
        if self._bounded:
            return self._noise.uniform(-scale, scale, size)
        return self._noise.normal(scale=scale, size=size)

    def read(self, truth: Measurement, t: float) -> Measurement:
        """What the controller gets at a tick at time t [s], from the sensors' ``truth``."""
        f = self.faults
        rng = self._noise
        q = truth.q
        if f.position_noise:
            q = q + self._draw(f.position_noise, self._n)
        if f.position_resolution is not None:
            q = np.round(q / f.position_resolution) * f.position_resolution
        dt = t - self._t_prev
        if f.velocity == "difference":
            if self._q_prev is None or not dt > 0:
                v = truth.v.copy() if self._v_est is None else self._v_est
            else:
                raw = (q - self._q_prev) / dt
                a = _lowpass(f.velocity_filter, dt)
                v = raw if self._v_est is None or a == 1.0 else self._v_est + a * (raw - self._v_est)
            self._v_est = v
        else:
            v = truth.v
        self._q_prev = q
        if f.velocity_noise:
            v = v + self._draw(f.velocity_noise, self._n)
        F = truth.F
        if self._bias is not None:
            F = F + self._bias
        if self._sigma_F is not None:
            unit = rng.uniform(-1.0, 1.0, self._m) if self._bounded else rng.normal(size=self._m)
            F = F + unit * self._sigma_F
        if f.force_filter is not None:
            if self._F_filtered is None or not dt > 0:
                F = F.copy() if self._F_filtered is None else self._F_filtered
            else:
                F = self._F_filtered + _lowpass(f.force_filter, dt) * (F - self._F_filtered)
            self._F_filtered = F
        self._t_prev = t
        self._joints.append((q, v))
        self._forces.append(F)
        (q, v), F = self._joints[0], self._forces[0]
        if f.drop_rate and self._last is not None and self.events.random() < f.drop_rate:
            return self._last
        self._last = Measurement(q, v, F)
        return self._last


class Actuation:
    """The torque's path from the controller to the arm: the arm's own saturation, then the
    actuation latency (a queue of pending torques).

    Args:
        faults: The faults.
        plant: The arm (its effort limits saturate the torque when ``faults.saturate``).
    """

    def __init__(self, faults: Faults, plant: Plant):
        self.latency = float(faults.actuation_latency)
        effort = urdf_effort(plant.robot)
        self._limit = effort if faults.saturate and np.isfinite(effort).any() else None
        self.plant = plant
        self.reset()

    def reset(self) -> None:
        """No torque pending; the arm starts with zero torque applied."""
        self.applied = np.zeros(self.plant.n)
        self._pending: deque[tuple[float, np.ndarray]] = deque()

    def send(self, t: float, tau: np.ndarray) -> np.ndarray:
        """Send the torque of a tick at t [s]; returns what the arm will apply (saturated)."""
        tau = limited_torque(tau, self._limit)
        if self.latency == 0.0:
            self.applied = tau
        else:
            self._pending.append((t + self.latency, tau))
        return tau

    def advance(self, until: float) -> None:
        """Run the plant to time ``until`` [s], switching to each pending torque at its time."""
        plant = self.plant
        pending = self._pending
        while pending and pending[0][0] < until:
            at, tau = pending.popleft()
            _step_to(plant, self.applied, at)
            self.applied = tau
        _step_to(plant, self.applied, until)


def _step_to(plant: Plant, tau: np.ndarray, until: float) -> None:
    """Step the plant with τ held to time ``until`` (nothing when it is already there, to
    within rounding).
    """
    duration = until - plant.t
    if duration > 1e-12:
        plant.step(tau, duration)


__all__ = ["Actuation", "Faults", "Sensing"]
