"""The Franka Research 3 behind the robot seam, through libfranka's Python bindings
(``pylibfranka``, the ``[franka]`` extra; docs/franka.md).

What the robot does itself and the link accounts for:

- **Gravity.** In torque control the FR3 adds the weight of its own links and of the load it was
  told of (:meth:`pylibfranka.Robot.set_load`). The controller's torque is the whole torque
  (gravity included, of the model it has), so the link sends τ - g_robot(q): g_robot is the
  gravity of the robot's own model (the URDF the robot is, with the configured load), evaluated
  with the gravity vector the robot reports (``O_ddP_O``). At the start it is compared with
  libfranka's ``Model.gravity`` and refused when they disagree (the URDF is not the robot's).
  franka-sim reports no gravity vector (zeros) and a zero model gravity: the URDF's gravity is then
  used, and the comparison is skipped, said in the link's notes.
- **Time.** Each reading carries the robot's time (``RobotState.time``): a missed cycle is a
  reading two periods after the last, which the controller integrates as a late tick.
- **Force.** The robot's external-wrench estimate ``O_F_ext_hat_K`` (base frame, at the
  stiffness frame K; forces the robot applies to the environment positive: the library's sign),
  in the task's axes (:func:`wrench_in_task`), or a user's sensor (``force=callable``).
- **Safety.** Collision thresholds set before the motion (:class:`CollisionThresholds`); the
  robot's own stops (``ControlException``: reflexes, lost cycles; ``NetworkException``) become
  :class:`~robust_impedance.errors.RobotError` with libfranka's reason, and :meth:`FrankaLink.recover`
  is ``automatic_error_recovery()``.
"""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pinocchio as pin

from robust_impedance.arm.inertia import Payload, perturbed
from robust_impedance.arm.robot import Robot
from robust_impedance.arm.task_space import TaskSpace
from robust_impedance.errors import ConfigurationError, MissingExtraError, RobotError
from robust_impedance.hardware.link import RobotLink, RobotReading
from robust_impedance.loop.record import PlantInfo

#: The FR3's joint torque limits [N m] (its datasheet; the URDF's effort limits).
FR3_EFFORT = (87.0, 87.0, 87.0, 87.0, 12.0, 12.0, 12.0)

#: The FR3's joint torque-rate limit [N m/s] (libfranka's ``kMaxTorqueRate``).
FR3_TORQUE_RATE = 1000.0

#: The share of the torque-rate limit kept as a margin: the controller's limit and the link's
#: step per command are half the FR3's, so that a command the robot applied but did not count
#: (one that came late: its check then sees two steps in one cycle) is still within the limit.
RATE_MARGIN = 0.5

#: The share of the effort limits kept as a margin on the torque sent (gravity removed).
EFFORT_MARGIN = 0.02

#: The FR3's cycle [s].
FR3_PERIOD = 1e-3

#: How far the URDF's gravity may be from the robot's own model before the link refuses [N m].
GRAVITY_TOLERANCE = 1.0


@dataclass(frozen=True)
class CollisionThresholds:
    """The robot's collision reflex thresholds (``set_collision_behavior``): on the estimated
    external joint torques [N m] (7 each) and Cartesian wrench [N, N m] (6 each), the lower ones
    flag a contact, the upper ones stop the motion. Defaults: libfranka's examples' values.
    """

    torque_lower: Sequence[float] = (20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0)
    torque_upper: Sequence[float] = (20.0, 20.0, 18.0, 18.0, 16.0, 14.0, 12.0)
    force_lower: Sequence[float] = (20.0, 20.0, 20.0, 25.0, 25.0, 25.0)
    force_upper: Sequence[float] = (20.0, 20.0, 20.0, 25.0, 25.0, 25.0)

    def __post_init__(self) -> None:
        for name, size in (("torque_lower", 7), ("torque_upper", 7), ("force_lower", 6), ("force_upper", 6)):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (size,) or not np.all(np.isfinite(value)) or np.any(value <= 0):
                raise ConfigurationError(
                    f"collision {name} must be {size} finite numbers > 0, got {getattr(self, name)!r}"
                )
        for kind in ("torque", "force"):
            if np.any(np.asarray(getattr(self, f"{kind}_upper")) < np.asarray(getattr(self, f"{kind}_lower"))):
                raise ConfigurationError(f"collision {kind}_upper must be >= {kind}_lower on every axis")

    def to_dict(self) -> dict[str, list[float]]:
        """The thresholds as lists, for the run record."""
        return {
            name: [float(x) for x in getattr(self, name)]
            for name in ("torque_lower", "torque_upper", "force_lower", "force_upper")
        }


def wrench_in_task(task: TaskSpace, wrench: Sequence[float]) -> np.ndarray:
    """A world (base-frame) wrench (6,) [N, N m], the force and moment the robot exerts on the
    environment, as the task's force reading (m,): its components on the task's axes (the
    task's frame R_s applied to both the force and the moment).
    """
    w = np.asarray(wrench, dtype=float).reshape(6)
    six = np.concatenate([task.vector_to_frame(w[:3]), task.vector_to_frame(w[3:])])
    return six[task.rows].copy()


def robot_error(exc: BaseException) -> RobotError:
    """Libfranka's exception as a :class:`~robust_impedance.errors.RobotError` (its kind from
    the exception's type and libfranka's error names in its message).
    """
    text = str(exc)
    names = re.findall(r'"([a-z_]+)"', text)
    kind = type(exc).__name__
    if kind == "NetworkException":
        return RobotError("network", text)
    if kind == "CommandException":
        return RobotError("command", text)
    if "communication_constraints_violation" in names:
        return RobotError("communication", text)
    return RobotError("reflex", text)


def _pylibfranka() -> Any:
    try:
        import pylibfranka
    except ImportError:
        raise MissingExtraError("pylibfranka", "franka") from None
    return pylibfranka


class FrankaLink(RobotLink):
    """The FR3 at ``host`` (libfranka's ``Robot``), in torque control.

    Args:
        host: The robot's address (its port is libfranka's, 1337 for commands).
        robot: The model of the URDF the robot is (the user's franka_description URDF), its
            task frame the stiffness frame K the force estimate is taken at.
        realtime: ``"enforce"`` (libfranka refuses a host without real-time scheduling) or
            ``"ignore"`` (a host without a real-time kernel, or franka-sim).
        load: The load the robot is told of (``set_load``: mass [kg], COM and inertia in the
            flange frame): its gravity is the robot's to add. None: none.
        collision: The collision reflex thresholds.
        force: ``"estimate"`` (``O_F_ext_hat_K``) or a callable ``force(q) -> wrench (6,)``
            [N, N m] (the robot's force on the environment, base axes) reading a user's sensor.
        connect: What makes libfranka's robot from (host, RealtimeConfig) (tests; default
            ``pylibfranka.Robot``).
    """

    name = "franka"
    period = FR3_PERIOD

    def __init__(
        self,
        host: str,
        robot: Robot,
        *,
        realtime: str = "ignore",
        load: Payload | None = None,
        collision: CollisionThresholds | None = None,
        force: str | Callable[[np.ndarray], Sequence[float]] = "estimate",
        connect: Callable[[str, Any], Any] | None = None,
    ):
        if not isinstance(host, str) or not host:
            raise ConfigurationError(f"host must be the robot's address, got {host!r}")
        if not isinstance(robot, Robot) or robot.n != 7:
            raise ConfigurationError(f"robot must be the FR3's 7-joint model, got {robot!r:.80}")
        if realtime not in ("enforce", "ignore"):
            raise ConfigurationError(f"realtime must be 'enforce' or 'ignore', got {realtime!r}")
        if force != "estimate" and not callable(force):
            raise ConfigurationError(
                f"force must be 'estimate' or a callable force(q) -> wrench (6,), got {force!r:.80}"
            )
        self.host, self.robot, self.realtime_config = host, robot, realtime
        self.load = load
        self.collision = collision or CollisionThresholds()
        self.force_source = force
        self.notes: list[str] = []
        self._gravity_robot = perturbed(robot, payload=load) if load is not None and load.mass > 0 else robot
        self._gmodel = self._gravity_robot.model.copy()
        self._gdata = self._gmodel.createData()
        self._franka = _pylibfranka()
        mode = self._franka.RealtimeConfig.kEnforce if realtime == "enforce" else self._franka.RealtimeConfig.kIgnore
        try:
            self._robot = (connect or self._franka.Robot)(host, mode)
        except Exception as exc:  # noqa: BLE001 - libfranka's, said as the library's
            raise _connection_error(exc, host) from exc
        self._control: Any = None
        self._q = np.zeros(7)
        self._sent = np.zeros(7)  # the command the robot applied last (its tau_J_d): 0 before a motion
        self._last = np.zeros(7)  # the last command the link sent
        self.rate_clamped = 0  # commands the one-cycle rate step or the effort limit held back
        self._effort = (1.0 - EFFORT_MARGIN) * np.array(FR3_EFFORT)
        self._model: Any = None

    # -- readings -----------------------------------------------------------------------------
    def _reading(self, state: Any) -> RobotReading:
        q = np.array(state.q, dtype=float)
        self._q = q
        self._sent = np.array(state.tau_J_d, dtype=float)  # the command the robot applied last: the rate's base
        source = self.force_source
        F = wrench_in_task(self.robot.task, state.O_F_ext_hat_K if isinstance(source, str) else source(q))
        rate = float(state.control_command_success_rate)
        return RobotReading(float(state.time.to_sec()), q, np.array(state.dq, dtype=float), F, rate)

    def state(self) -> RobotReading:
        """The robot's state outside a motion (``read_once``); sets the gravity vector and checks the model."""
        try:
            state = self._robot.read_once()
        except Exception as exc:  # noqa: BLE001
            raise robot_error(exc) from exc
        self._set_gravity(state)
        return self._reading(state)

    def _set_gravity(self, state: Any) -> None:
        """The gravity vector the robot reports (franka-sim: none, then the URDF's), and the
        robot's own model compared with the URDF's gravity (refused when they disagree).
        """
        g = np.array(state.O_ddP_O, dtype=float)
        if np.linalg.norm(g) > 1.0:
            self._gmodel.gravity.linear = g
        elif "no gravity vector" not in " ".join(self.notes):
            self.notes.append("the robot reports no gravity vector (O_ddP_O = 0: franka-sim): the URDF's is used")
        ours = self.robot_gravity(np.array(state.q, dtype=float))
        try:
            if self._model is None:
                self._model = self._robot.load_model()
            theirs = np.array(self._model.gravity(state), dtype=float)
        except Exception as exc:  # noqa: BLE001 - a model the robot cannot give: said
            self.notes.append(f"libfranka's model could not be loaded ({exc}): the URDF's gravity is used unchecked")
            return
        if not np.any(theirs):
            self.notes.append("libfranka's model gravity is zero (franka-sim): the URDF's gravity is used unchecked")
            return
        worst = float(np.max(np.abs(theirs - ours)))
        if worst > GRAVITY_TOLERANCE:
            raise ConfigurationError(
                f"the URDF's gravity differs from the robot's own model by {worst:.3g} N m (> {GRAVITY_TOLERANCE:g}): "
                "the URDF is not the robot's, or the configured load is not the one given; give the robot's URDF"
            )

    def robot_gravity(self, q: np.ndarray) -> np.ndarray:
        """What the robot adds itself at q (7,) [N m]: the gravity of its model with the configured load."""
        return pin.computeGeneralizedGravity(self._gmodel, self._gdata, q)

    # -- the motion ---------------------------------------------------------------------------
    def begin(self) -> RobotReading:
        """Collision thresholds, load, the gravity check, then torque control; the first reading."""
        c = self.collision
        try:
            self._robot.set_collision_behavior(
                list(c.torque_lower), list(c.torque_upper), list(c.force_lower), list(c.force_upper)
            )
            load = self.load
            if load is not None:
                inertia = np.zeros((3, 3)) if load.inertia is None else np.asarray(load.inertia, float)
                self._robot.set_load(
                    float(load.mass), [float(x) for x in load.com], inertia.flatten(order="F").tolist()
                )
            self.state()  # the gravity vector and the model check, before any torque
            self._sent, self._last = np.zeros(7), np.zeros(7)
            self._control = self._robot.start_torque_control()
            state, _ = self._control.readOnce()
        except (RobotError, ConfigurationError):
            raise
        except Exception as exc:  # noqa: BLE001
            raise robot_error(exc) from exc
        return self._reading(state)

    def read(self) -> RobotReading:
        """The next cycle's reading (``readOnce``)."""
        try:
            state, _ = self._control.readOnce()
        except Exception as exc:  # noqa: BLE001
            raise robot_error(exc) from exc
        return self._reading(state)

    def _send(self, tau: np.ndarray, finished: bool) -> None:
        """τ - g_robot(q), within one cycle's rate step of both the command the robot reports it
        applied last (``tau_J_d``: the robot tests each command against the one it applied, and a
        command that came late was not applied) and the link's last (the state read may be a cycle
        old), and within the effort limits less :data:`EFFORT_MARGIN` (the robot tests
        the torque sent).
        """
        sent = tau - self.robot_gravity(self._q)
        step = (1.0 - RATE_MARGIN) * FR3_TORQUE_RATE * FR3_PERIOD
        lo = np.maximum(self._sent, self._last) - step  # within a step of both: the command the robot
        hi = np.minimum(self._sent, self._last) + step  # applied (a state may be a cycle old) and ours
        lo, hi = np.where(lo <= hi, lo, self._sent - step), np.where(lo <= hi, hi, self._sent + step)
        held = np.clip(sent, lo, hi)
        held = np.clip(held, -self._effort, self._effort)  # the robot tests the torque sent, gravity removed
        if not np.array_equal(held, sent):
            self.rate_clamped += 1
        self._last = held
        command = self._franka.Torques(held.tolist())
        if finished:
            command.motion_finished = True
        try:
            self._control.writeOnce(command)
        except Exception as exc:  # noqa: BLE001
            raise robot_error(exc) from exc

    def write(self, tau: np.ndarray) -> None:
        """Send τ - g_robot(q) for this cycle (within the one-cycle rate step)."""
        self._send(tau, False)

    def finish(self, tau: np.ndarray) -> None:
        """Send the last command with ``motion_finished``."""
        self._send(tau, True)
        self._control = None

    def recover(self) -> str:
        """``automatic_error_recovery()``."""
        self._control = None
        try:
            self._robot.automatic_error_recovery()
        except Exception as exc:  # noqa: BLE001
            raise robot_error(exc) from exc
        return "automatic_error_recovery(): the robot's errors cleared, ready for the next motion"

    def applied(self, reading: RobotReading) -> np.ndarray:
        """What the robot applies at the reading: its own gravity compensation and the last command."""
        return self.robot_gravity(reading.q) + self._last

    def limits(self) -> tuple[tuple[float, ...], float | None]:
        """The FR3's effort limits and its torque-rate limit less :data:`RATE_MARGIN` (the robot
        tests the rate of the torque sent, gravity removed, and aborts at the limit itself).
        """
        return FR3_EFFORT, (1.0 - RATE_MARGIN) * FR3_TORQUE_RATE

    def close(self) -> None:
        """Drop the connection."""
        self._control = None
        self._robot = None

    def describe(self) -> PlantInfo:
        """The link's record: force source, collision thresholds, realtime mode, configured load, notes."""
        info = super().describe()
        sensors = {
            "force": "O_F_ext_hat_K" if self.force_source == "estimate" else "user sensor",
            "collision": self.collision.to_dict(),
            "realtime": self.realtime_config,
            "load_mass": 0.0 if self.load is None else float(self.load.mass),
            "notes": list(self.notes),
            "rate_clamped_commands": int(self.rate_clamped),
        }
        return PlantInfo(engine="franka (libfranka)", robot=info.robot, frame=info.frame, environment=info.environment,
                         integrator={"host": self.host}, sensors=sensors)  # fmt: skip


def _connection_error(exc: BaseException, host: str) -> RobotError | ConfigurationError:
    if type(exc).__name__ == "RealtimeException":
        return ConfigurationError(
            f"libfranka refused the host's scheduling ({exc}): on a host without a real-time kernel (or on franka-sim) "
            "use realtime='ignore' (--realtime ignore)"
        )
    error = robot_error(exc)
    return RobotError("network", f"cannot connect to the robot at {host}: {error.reason}")


__all__ = [
    "FR3_EFFORT",
    "FR3_PERIOD",
    "FR3_TORQUE_RATE",
    "CollisionThresholds",
    "FrankaLink",
    "robot_error",
    "wrench_in_task",
]
