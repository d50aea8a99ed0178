"""What a run file says about its run beside the series: the plant, the scenario, the
controller, the status and the software (:class:`RunInfo`), as JSON.
"""

from __future__ import annotations

import json
import math
import platform
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, fields, replace
from datetime import UTC, datetime
from typing import Any

import numpy as np

from robust_impedance._jsonable import jsonable as jsonable
from robust_impedance._version import __version__
from robust_impedance.controllers.base import ControllerInfo
from robust_impedance.controllers.impedance import ReachingBound
from robust_impedance.errors import ConfigurationError, RunFileError

#: A run's statuses: how it ended (``running`` while it is recorded).
STATUSES = (
    "completed",
    "interrupted",
    "diverged",
    "failed",
    "left_envelope",
    "running",
    "unfinished",
    "robot_stopped",
)


def software_versions() -> dict[str, str]:
    """Versions of robust_impedance and of the libraries a run's figures depend on."""
    import pinocchio as pin
    import scipy

    return {
        "robust_impedance": __version__,
        "pinocchio": pin.__version__,
        "numpy": np.__version__,
        "scipy": scipy.__version__,
        "python": platform.python_version(),
    }


@dataclass(frozen=True)
class PlantInfo:
    """What a run record keeps of its plant.

    Attributes:
        engine: The physics (``"pinocchio"`` for the library's own RK4 plant, or a real arm's
            driver name).
        robot: How the arm was built (:meth:`~robust_impedance.arm.robot.RobotSource.to_dict`, or
            ``{"name": ...}``): the replay rebuilds the arm from it.
        frame: The contact (end-effector) frame.
        perturbations: The inertial changes from the loaded arm, oldest first.
        environment: The environment's description (``type``, wall point and normal, ...).
        integrator: How the plant integrates (method, largest step [s]).
        sensors: The sensor model (noise σ [N], bias [N], seed).
    """

    engine: str = "pinocchio"
    robot: dict[str, Any] = field(default_factory=dict)
    frame: str = ""
    perturbations: tuple[str, ...] = ()
    environment: dict[str, Any] = field(default_factory=lambda: {"type": "free"})
    integrator: dict[str, Any] = field(default_factory=dict)
    sensors: dict[str, Any] = field(default_factory=dict)


@dataclass(frozen=True)
class ScenarioInfo:
    """The scenario a run came from (None for runs made in Python).

    Attributes:
        name: The scenario's name.
        origin: Its file (or ``<dict>``).
        data: Its content, as parsed.
        controller: The controller type run (``vsmrc``, ``nominal``, or a factory path).
        plant: ``"true"`` (the scenario's plant) or ``"exact"`` (the controller's model).
    """

    name: str
    origin: str = "<dict>"
    data: dict[str, Any] = field(default_factory=dict)
    controller: str = ""
    plant: str = "true"


_CONTROLLER_FIELDS = {f.name for f in fields(ControllerInfo)}


def _controller_to_dict(c: ControllerInfo) -> dict[str, Any]:
    out = {f: getattr(c, f) for f in _CONTROLLER_FIELDS if f != "reaching"}
    out["reaching"] = None if c.reaching is None else {**asdict(c.reaching), "t_max": float(c.reaching.t_max)}
    return out


def _controller_from_dict(d: Mapping[str, Any]) -> ControllerInfo:
    r = d.get("reaching")
    reaching = None if r is None else ReachingBound(**{k: v for k, v in r.items() if k != "t_max"})
    layer = d.get("boundary_layer")
    return ControllerInfo(
        str(d.get("type", "")),
        float(d.get("period", math.nan)),
        None if layer is None else tuple(float(x) for x in layer),
        reaching,
        dict(d.get("parameters", {})),
        tuple(int(i) for i in d.get("force_axes", ())),
    )


@dataclass(frozen=True)
class RunInfo:
    """Everything a run's metrics, figures and replay need besides its series.

    Attributes:
        task_axes: The task coordinates' names (m,).
        controller: The controller's description (its period, boundary layer, force axes and
            reaching bound).
        plant: The plant's description.
        duration: Simulated (or recorded) time asked for [s]; t0: start time [s].
        settle_time: Start of the "after settling" window of the metrics [s] (None: half the
            run).
        scenario: Where the run came from, if from a scenario.
        status: ``"running"``, ``"completed"``, ``"interrupted"``, ``"diverged"`` or
            ``"failed"``.
        error: What stopped a run that did not complete.
        versions: Software versions (:func:`software_versions`).
        created: When the run was recorded (ISO 8601, UTC); host: on which machine.
        extra: Any further user metadata (JSON-serialisable).
        faults: The loop's simulated faults (:meth:`~robust_impedance.loop.faults.Faults.to_dict`;
            empty: none).
    """

    task_axes: tuple[str, ...]
    controller: ControllerInfo
    plant: PlantInfo = field(default_factory=PlantInfo)
    duration: float = math.nan
    t0: float = 0.0
    settle_time: float | None = None
    scenario: ScenarioInfo | None = None
    status: str = "running"
    error: str | None = None
    versions: dict[str, str] = field(default_factory=software_versions)
    created: str = field(default_factory=lambda: datetime.now(UTC).isoformat(timespec="seconds"))
    host: str = field(default_factory=platform.node)
    extra: dict[str, Any] = field(default_factory=dict)
    faults: dict[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ derived
    @property
    def period(self) -> float:
        """Control period [s]."""
        return self.controller.period

    @property
    def force_axes(self) -> tuple[int, ...]:
        """Indices of the force-controlled task axes."""
        return self.controller.force_axes

    @property
    def boundary_layer(self) -> tuple[float, ...] | None:
        """The controller's boundary layer per task axis [m/s], or None."""
        return self.controller.boundary_layer

    def with_status(self, status: str, error: str | None = None) -> RunInfo:
        """A copy with another status (one of :data:`STATUSES`) and error."""
        if status not in STATUSES:
            raise ConfigurationError(f"a run's status is one of {', '.join(STATUSES)}, got {status!r}")
        return replace(self, status=status, error=error)

    # ------------------------------------------------------------------ as a dict
    def to_dict(self) -> dict[str, Any]:
        """A JSON-ready dict (the run file's ``__info__``)."""
        out = {f.name: getattr(self, f.name) for f in fields(self)}
        out["controller"] = _controller_to_dict(self.controller)
        out["plant"] = asdict(self.plant)
        out["scenario"] = None if self.scenario is None else asdict(self.scenario)
        return json.loads(json.dumps(out, default=jsonable))

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> RunInfo:
        """Inverse of :meth:`to_dict`.

        Raises:
            RunFileError: not a run's info (a field of the wrong type or an unknown one).
        """
        if not isinstance(d, Mapping):
            raise RunFileError(f"a run's info is a mapping, got {type(d).__name__}")
        try:
            return cls._from_dict(d)
        except (AttributeError, TypeError, ValueError, KeyError) as exc:
            raise RunFileError(f"not a run's info ({type(exc).__name__}: {exc})") from None

    @classmethod
    def _from_dict(cls, d: Mapping[str, Any]) -> RunInfo:
        kw = dict(d)
        kw["task_axes"] = tuple(kw.get("task_axes", ()))
        kw["controller"] = _controller_from_dict(kw.get("controller") or {})
        p = dict(kw.get("plant") or {})
        p["perturbations"] = tuple(p.get("perturbations", ()))
        kw["plant"] = PlantInfo(**p)
        kw["scenario"] = None if kw.get("scenario") is None else ScenarioInfo(**kw["scenario"])
        return cls(**kw)

    def legacy_mapping(self) -> dict[str, Any]:
        """The flat metadata dict of robust_impedance 0.1 (``Run.metadata``), for old code."""
        c, p, s, f = self.controller, self.plant, self.scenario, self.faults
        noise = f.get("force_noise", p.sensors.get("noise", 0.0))
        out: dict[str, Any] = {
            "plant": p.robot,
            "plant_perturbations": list(p.perturbations),
            "frame": p.frame,
            "task_axes": list(self.task_axes),
            "environment": p.environment,
            "controller": c.type,
            "period": c.period,
            "substeps": p.integrator.get("substeps"),
            "duration": self.duration,
            "t0": self.t0,
            "sensor_noise": float(np.max(noise)) if np.size(noise) else 0.0,
            "sensor_bias": f.get("force_bias", p.sensors.get("bias")),
            "seed": f.get("seed", p.sensors.get("seed")),
            "boundary_layer": None if c.boundary_layer is None else list(c.boundary_layer),
            "force_axes": list(c.force_axes),
            "versions": self.versions,
            "status": self.status,
            "t_max": math.nan if c.reaching is None else float(c.reaching.t_max),
            "reaching": None if c.reaching is None else _controller_to_dict(c)["reaching"],
        }
        if self.settle_time is not None:
            out["settle_time"] = self.settle_time
        if self.error is not None:
            out["error"] = self.error
        if s is not None:
            out.update(
                scenario=s.data,
                scenario_name=s.name,
                scenario_origin=s.origin,
                controller_type=s.controller,
                plant_kind=s.plant,
            )
        out.update(self.extra)
        return out

    @classmethod
    def from_legacy(
        cls, meta: Mapping[str, Any], task_axes: tuple[str, ...] = (), base: RunInfo | None = None
    ) -> RunInfo:
        """A RunInfo from a 0.1-style metadata dict; unknown keys go to ``extra``. With
        ``base``, the dict's keys update that info.
        """
        meta = dict(meta)
        info = base or cls(tuple(meta.get("task_axes", task_axes)), ControllerInfo("", math.nan))
        c, p = info.controller, info.plant
        take = meta.pop
        layer = take("boundary_layer", c.boundary_layer)
        c = replace(
            c,
            type=str(take("controller", c.type)),
            period=float(take("period", c.period)),
            boundary_layer=None if layer is None else tuple(float(x) for x in layer),
            force_axes=tuple(int(i) for i in take("force_axes", c.force_axes)),
        )
        sensors = dict(p.sensors)
        for old, new in (("sensor_noise", "noise"), ("sensor_bias", "bias"), ("seed", "seed")):
            if old in meta:
                sensors[new] = take(old)
        integrator = dict(p.integrator)
        if "substeps" in meta:
            integrator["substeps"] = take("substeps")
        p = replace(
            p,
            robot=dict(take("plant", p.robot)),
            frame=str(take("frame", p.frame)),
            perturbations=tuple(take("plant_perturbations", p.perturbations)),
            environment=dict(take("environment", p.environment)),
            sensors=sensors,
            integrator=integrator,
        )
        scenario = info.scenario
        if "scenario_name" in meta or "scenario" in meta:
            scenario = ScenarioInfo(
                str(take("scenario_name", "")),
                str(take("scenario_origin", "<dict>")),
                dict(take("scenario", {}) or {}),
                str(take("controller_type", "")),
                str(take("plant_kind", "true")),
            )
        take("t_max", None)  # derived from the reaching bound
        reaching = take("reaching", None)
        if isinstance(reaching, Mapping):
            c = replace(c, reaching=ReachingBound(**{k: v for k, v in reaching.items() if k != "t_max"}))
        settle = take("settle_time", info.settle_time)
        return replace(
            info,
            task_axes=tuple(take("task_axes", info.task_axes)),
            controller=c,
            plant=p,
            duration=float(take("duration", info.duration)),
            t0=float(take("t0", info.t0)),
            settle_time=None if settle is None else float(settle),
            scenario=scenario,
            status=str(take("status", info.status)),
            error=take("error", info.error),
            versions=dict(take("versions", info.versions)),
            extra={**info.extra, **meta},
        )
