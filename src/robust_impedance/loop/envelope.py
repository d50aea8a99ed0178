"""Where a run must stay (:class:`Envelope`): the task and force errors, the commanded torque,
the joint limits; its per-tick test (compiled in loop/kernel.py) stops a run at the first
breach, status ``"left_envelope"``, the record kept.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from robust_impedance._config import setting
from robust_impedance.arm.robot import Robot
from robust_impedance.controllers.base import Controller
from robust_impedance.controllers.limits import urdf_effort
from robust_impedance.errors import (
    ConfigurationError,
)
from robust_impedance.loop import kernel

_NONE = np.zeros(0)  # no force reading for the envelope's test


@dataclass(frozen=True)
class Envelope:
    """Where a run must stay: the first tick outside stops it (status ``"left_envelope"``, the
    time and the reason in its info; the CLI exits 3). The defaults catch a goal the arm cannot
    reach and flag none of the shipped scenarios.

    Attributes:
        task_error: Largest |e| on a translational task axis [m] (default 0.25; not on a
            contact task's normal, where e is the gap to the surface and the task's approach
            distance is the guard).
        rotation_error: Largest |e| on a rotational task axis [rad] (default 1.0).
        torque_factor: Largest |τ_cmd| as a multiple of each joint's effort limit (default 10;
            joints without one are not checked).
        joint_limits: Stop when a joint leaves its URDF position range (finite limits only)
            or passes ``velocity_factor`` times its URDF velocity limit (default True).
        velocity_factor: The multiple of the velocity limit that stops a run (default 1.5).
        force_error: Largest |F - F_d| of the true contact force on a force axis [N]; None
            (the default): ``force_factor`` times the task's force scale, the largest |F_d|
            of the controller's force reference on the force axes over the run (at least
            1 N). Runs without force axes are not checked.
        force_factor: The multiple of the force scale that stops a run (default 10).
    """

    task_error: float = setting(
        0.25, doc="largest translational task error", unit="m", range="> 0", key="envelope.task_error"
    )
    rotation_error: float = setting(
        1.0, doc="largest rotational task error", unit="rad", range="> 0", key="envelope.rotation_error"
    )
    torque_factor: float = setting(
        10.0, doc="largest commanded |τ| as a multiple of effort", range="> 0", key="envelope.torque_factor"
    )
    joint_limits: bool = setting(True, doc="stop at the URDF joint limits", key="envelope.joint_limits")
    velocity_factor: float = setting(
        1.5, doc="multiple of the velocity limit that stops a run", range="> 0", key="envelope.velocity_factor"
    )
    force_error: float | None = setting(
        None,
        doc="largest |F - F_d| on a force axis (default: force_factor x the largest |F_d|)",
        unit="N",
        range="> 0",
        key="envelope.force_error",
    )
    force_factor: float = setting(
        10.0, doc="multiple of the task's force scale that stops a run", range="> 0", key="envelope.force_factor"
    )

    def __post_init__(self) -> None:
        for name in ("task_error", "rotation_error", "torque_factor", "velocity_factor", "force_factor"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and not isinstance(value, bool) and value > 0):
                raise ConfigurationError(f"envelope: {name} must be a number > 0, got {value!r}")
        f = self.force_error
        if f is not None and not (isinstance(f, (int, float)) and not isinstance(f, bool) and f > 0):
            raise ConfigurationError(f"envelope: force_error must be a number > 0 [N] (or unset), got {f!r}")
        if not isinstance(self.joint_limits, bool):
            raise ConfigurationError(f"envelope: joint_limits must be true or false, got {self.joint_limits!r}")

    def checker(
        self, robot: Robot, controller: Controller, t0: float = 0.0, duration: float = 0.0
    ) -> Callable[..., str | None]:
        """A per-tick test ``(e, τ_cmd, q, q̇, F, F_d) -> reason or None`` for this arm (e the
        true task error, q and q̇ the true joint state, F the true contact force and F_d its
        reference, task components [N]; F and F_d may be omitted). The force scale is the
        largest |F_d| of the force reference over [t0, t0 + duration] [s] (201 samples) and
        of the F_d seen.
        """
        trans = robot.task.translational
        e_max = np.where(trans, self.task_error, self.rotation_error)
        if controller.task is not None:  # a contact task's normal: e is the gap to the surface, its guard the task's
            e_max[controller.task.axis] = np.inf
        model = robot.model
        effort = urdf_effort(robot)
        tau_max = np.where(np.isfinite(effort), self.torque_factor * effort, np.inf)
        lower = np.asarray(model.lowerPositionLimit, dtype=float)
        upper = np.asarray(model.upperPositionLimit, dtype=float)
        bounded = (lower < upper) & (np.abs(lower) < 1e8) & (np.abs(upper) < 1e8)
        lower, upper = np.where(bounded, lower, -np.inf), np.where(bounded, upper, np.inf)
        vel = np.asarray(model.velocityLimit, dtype=float)
        v_max = np.where(np.isfinite(vel) & (vel > 0), self.velocity_factor * vel, np.inf)
        joints = self.joint_limits and (bounded.any() or np.isfinite(v_max).any())
        axes, names = list(robot.task.axes), robot.joint_names
        force_axes = list(controller.impedance.force_axes or ())
        scale = np.ones(1)  # the largest |F_d| on a force axis [N] (the default bound's scale), raised per tick
        if controller.task is not None:  # the task's references: its pressing force
            scale[0] = max(scale[0], abs(controller.task.force))
        if force_axes and self.force_error is None:
            table, m = controller.impedance.references, controller.m  # F_d is a block's last m
            axes_in_block = [3 * m + i for i in force_axes]
            scale[0] = max(scale[0], table.peak(np.linspace(t0, t0 + duration, 201), axes_in_block))

        idx = np.array(force_axes, dtype=np.int64)
        fixed = -1.0 if self.force_error is None else float(self.force_error)
        bounds = np.concatenate((e_max, tau_max, lower, upper, v_max))  # the compiled test's layout

        def check(
            e: np.ndarray,
            tau_cmd: np.ndarray,
            q: np.ndarray,
            v: np.ndarray,
            F: np.ndarray | None = None,
            F_d: np.ndarray | None = None,
        ) -> str | None:
            has_force = F is not None and F_d is not None
            if kernel.within_envelope(
                e, tau_cmd, q, v, F if has_force else _NONE, F_d if has_force else _NONE, bounds, idx, scale, fixed,
                self.force_factor, joints,
            ):  # fmt: skip
                return None  # the common case; the tests below say what was left (the scale is raised)
            if force_axes and F is not None and F_d is not None:
                bound = self.force_error if self.force_error is not None else self.force_factor * scale[0]
                err = abs(F[force_axes] - F_d[force_axes])
                if err.max() > bound:
                    i = force_axes[int(np.argmax(err))]
                    how = "" if self.force_error is not None else f" ({self.force_factor:g}x the force scale)"
                    return f"force error {F[i] - F_d[i]:.4g} N on {axes[i]} is past {bound:.4g} N{how}"
            if (abs(e) > e_max).any():
                i = int(np.argmax(abs(e) / e_max))
                return f"task error {e[i]:.4g} on {axes[i]} is past {e_max[i]:g}"
            if (abs(tau_cmd) > tau_max).any():
                j = int(np.argmax(abs(tau_cmd) / tau_max))
                return (
                    f"commanded torque {tau_cmd[j]:.4g} N m on {names[j]} is past "
                    f"{self.torque_factor:g}x its effort limit {effort[j]:g} N m"
                )
            if joints:
                if (q < lower).any() or (q > upper).any():
                    j = int(np.argmax(np.maximum(lower - q, q - upper)))
                    return f"joint {names[j]} at {q[j]:.4g} left its limits [{lower[j]:g}, {upper[j]:g}]"
                if (abs(v) > v_max).any():
                    j = int(np.argmax(abs(v) / v_max))
                    return (
                        f"joint {names[j]} speed {v[j]:.4g} is past {self.velocity_factor:g}x its velocity "
                        f"limit {vel[j]:g}"
                    )
            return None

        return check
