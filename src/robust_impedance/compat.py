"""The legacy forms of 0.1, in one place, each with its deprecation warning and the release
that removes it (CHANGELOG.md, "Deprecated"): :data:`DEPRECATED` lists them, and each place
that still takes one calls :func:`deprecated` with its key, so the text and the release are
written once. This module sits just above the errors and the input checks (it imports nothing
else statically), so any layer may call it.

**Module paths** (removed in 0.3). The next release, 0.2 (CHANGELOG.md, "Unreleased: 0.2.0";
the package says 0.1.0 until it is made), groups the modules into layers
(docs/architecture.md): ``robust_impedance.robot`` is now ``robust_impedance.arm.robot``,
``robust_impedance.simulation`` is ``robust_impedance.loop.simulation``, and so on
(:data:`MOVED`); ``robust_impedance.sampled`` was split between the loop-rate analysis, the
box, the run record and the studies (:data:`SPLIT`). Importing an old path still works: it
gives a module that forwards every name to its new home, with a
:class:`~robust_impedance.errors.RobustImpedanceDeprecationWarning` naming it. What the
package exports (``import robust_impedance as ri; ri.simulate``) is unchanged.

The old paths are served by a finder on ``sys.meta_path`` that this module installs when the
package is imported; nothing else in the package imports through them.
"""

from __future__ import annotations

import functools
import importlib
import importlib.abc
import importlib.machinery
import importlib.util
import sys
import types
import warnings
from collections.abc import Callable, Sequence
from typing import Any

from robust_impedance._checks import warn
from robust_impedance.errors import ConfigurationError, RobustImpedanceDeprecationWarning

#: The release that removes the old module paths.
REMOVED_IN = "0.3"

#: Every legacy form still taken: key -> (what to use instead, the release that removes it).
DEPRECATED: dict[str, tuple[str, str]] = {
    "module paths": ("the layered paths (docs/architecture.md) or the names of robust_impedance itself", "0.3"),
    "simulate(sensor_noise, sensor_bias, seed)": ("faults=Faults(force_noise=..., force_bias=..., seed=...)", "0.3"),
    "constrained_axes(environment, impedance)": ("constrained_axes(environment, impedance.force_axes)", "0.3"),
    "Run(series, metadata)": ("Run(series, info=RunInfo(...)) (the metadata dict is mapped onto it)", "0.3"),
    "environment_from_dict": ("build the environment with its class", "0.3"),
    "certify(controller, model, plants, environment, q0, ...)": (
        "certify(controller, CertificateCase(model, q0, plants, environment, ...), points=...)",
        "0.3",
    ),
    "certified_scale(controller, model, plants, environment, q0, ...)": (
        "certified_scale(controller, CertificateCase(model, q0, plants, environment, ...), margin=...)",
        "0.3",
    ),
    "MujocoContact(solimp=...)": ("MujocoContact(impedance=d): the impedance is constant", "0.3"),
    "MujocoContact.resolved": ("MujocoContact.solver()", "0.3"),
    "design(model, impedance, comp_A, comp_F1, comp_F2, ...)": (
        "design(model, impedance, DesignConfig(A, F1, F2, period, ...), DesignPath(configurations, delta_T_max, "
        "beta_max), uncertainty)",
        "0.3",
    ),
    "designed_controller(model, impedance, A, q0, ...)": (
        "designed_controller(model, impedance, DesignConfig(A, q0=q0, ...), uncertainty, environment)",
        "0.3",
    ),
    "simulate(plant, controller, environment, duration, q0, ...)": (
        "simulate(plant, controller, RunOptions(duration=..., q0=..., ...), environment=..., "
        "integration=Integration(...))",
        "0.3",
    ),
    "conditions(irange, impedance, comp, gains, period, delta_T_max, ...)": (
        "conditions(irange, impedance, comp, gains, LoopSetting(period, delta_T_max, beta_max, ...))",
        "0.3",
    ),
    "hybrid_impedance(dim, ..., Mm1, Bm1, Km1, Mm2, Bm2, Km2)": (
        "hybrid_impedance(dim, ..., (Mm1, Bm1, Km1), (Mm2, Bm2, Km2))",
        "0.3",
    ),
    "Recorder.record(t, q, v, tau, F_meas, ...)": (
        "Recorder.record(plant.state(), tau, F_meas, diagnostics, F=..., e=..., readings=(q, v))",
        "0.3",
    ),
    "VSMRCController.tick_reference": ("tick (the numpy tick is the tests' oracle, tests/oracles.py)", "0.3"),
    "ElasticWall.force_reference": ("force (its Python form is the tests' oracle)", "0.3"),
    "RigidWall.constrained_reference": (
        "the compiled constrained dynamics (its numpy form is the tests' oracle)",
        "0.3",
    ),
    "VSMRCController(robot, impedance, gains, D, eps, ...)": (
        "VSMRCController(robot, impedance, VSMRCConfig(gains, D, eps, ...), uncertainty, q0)",
        "0.3",
    ),
}


def deprecated(key: str) -> None:
    """Warn (:class:`~robust_impedance.errors.RobustImpedanceDeprecationWarning`) that the
    legacy form ``key`` of :data:`DEPRECATED` was used: what to use instead and when it goes,
    pointing at the user's line (:func:`robust_impedance._checks.warn`).
    """
    instead, release = DEPRECATED[key]
    warn(
        f"{key} is deprecated (removed in robust_impedance {release}): use {instead}", RobustImpedanceDeprecationWarning
    )


#: Old module path -> its new one (one to one).
MOVED: dict[str, str] = {
    "robust_impedance.robot": "robust_impedance.arm.robot",
    "robust_impedance.inertia": "robust_impedance.arm.inertia",
    "robust_impedance.bounds": "robust_impedance.arm.bounds",
    "robust_impedance.impedance": "robust_impedance.controllers.impedance",
    "robust_impedance.references": "robust_impedance.controllers.references",
    "robust_impedance.environments": "robust_impedance.loop.environments",
    "robust_impedance.plants": "robust_impedance.loop.plants",
    "robust_impedance.mujoco_plant": "robust_impedance.loop.mujoco_plant",
    "robust_impedance.faults": "robust_impedance.loop.faults",
    "robust_impedance.record": "robust_impedance.loop.record",
    "robust_impedance.simulation": "robust_impedance.loop.simulation",
    "robust_impedance.scenarios": "robust_impedance.studies.scenarios",
    "robust_impedance.scenarios.build": "robust_impedance.studies.scenarios.build",
    "robust_impedance.scenarios.schema": "robust_impedance.studies.scenarios.schema",
    "robust_impedance.sweeps": "robust_impedance.studies.sweeps",
    "robust_impedance.sweep_report": "robust_impedance.studies.sweep_report",
}

#: Old module path -> the new modules its names now live in (searched in order).
SPLIT: dict[str, tuple[str, ...]] = {
    "robust_impedance.sampled": (
        "robust_impedance.analysis.loop_rate",
        "robust_impedance.arm.bounds",
        "robust_impedance.loop.environments",
        "robust_impedance.loop.run_check",
        "robust_impedance.studies.designed",
        "robust_impedance.studies.scenario_check",
    ),
}

_PACKAGES = frozenset({"robust_impedance.scenarios"})


class _Forwarding(types.ModuleType):
    """An old module path: every name is looked up in the new modules."""

    def __init__(self, name: str, targets: Sequence[str]):
        super().__init__(name, f"Deprecated alias of {', '.join(targets)} (removed in {REMOVED_IN}).")
        object.__setattr__(self, "_targets", tuple(targets))

    def __getattr__(self, attr: str) -> Any:
        if attr.startswith("__"):
            raise AttributeError(attr)
        for target in self._targets:
            module = importlib.import_module(target)
            if hasattr(module, attr):
                return getattr(module, attr)
        raise AttributeError(f"module {self.__name__!r} (now {', '.join(self._targets)}) has no attribute {attr!r}")

    def __setattr__(self, attr: str, value: Any) -> None:
        # the import system sets a child alias (scenarios.build) on its parent: the parent's
        # own name (the function build) must win, as it did in 0.1
        if isinstance(value, types.ModuleType) and not attr.startswith("__"):
            return
        super().__setattr__(attr, value)

    def __dir__(self) -> list[str]:
        names: set[str] = set()
        for target in self._targets:
            names.update(dir(importlib.import_module(target)))
        return sorted(names)


class _OldPaths(importlib.abc.MetaPathFinder, importlib.abc.Loader):
    """Serves the old module paths (:data:`MOVED`, :data:`SPLIT`) as forwarding modules."""

    def find_spec(self, fullname: str, path: Any = None, target: Any = None) -> importlib.machinery.ModuleSpec | None:
        if fullname not in MOVED and fullname not in SPLIT:
            return None
        return importlib.util.spec_from_loader(fullname, self, is_package=fullname in _PACKAGES)

    def create_module(self, spec: importlib.machinery.ModuleSpec) -> types.ModuleType:
        name = spec.name
        targets = SPLIT.get(name) or (MOVED[name],)
        shown = ", ".join(targets)
        warnings.warn(
            f"{name} is now {shown}; the old path goes in robust_impedance {REMOVED_IN} "
            "(or import the names from robust_impedance itself)",
            RobustImpedanceDeprecationWarning,
            stacklevel=2,
        )
        module = _Forwarding(name, targets)
        if name in _PACKAGES:
            module.__path__ = []
        return module

    def exec_module(self, module: types.ModuleType) -> None:
        return None


def old_attribute(name: str) -> types.ModuleType:
    """0.1's submodules as attributes of the package (``ri.bounds``, ``ri.sampled``, ...), through
    their old paths (with the deprecation warning).

    Raises:
        AttributeError: not one of them.
    """
    full = f"robust_impedance.{name}"
    if full in MOVED or full in SPLIT:
        return importlib.import_module(full)
    raise AttributeError(f"module 'robust_impedance' has no attribute {name!r}")


def install() -> None:
    """Put the old-path finder first on ``sys.meta_path`` (once)."""
    if not any(isinstance(f, _OldPaths) for f in sys.meta_path):
        sys.meta_path.insert(0, _OldPaths())


__all__ = ["DEPRECATED", "MOVED", "REMOVED_IN", "SPLIT", "deprecated", "install", "old_attribute"]


#: The keyword forms of 0.1-0.2 that a typed configuration value replaced, and how each
#: maps onto the new call: see :func:`keyword_form`.
Translate = Callable[[tuple, dict], tuple[tuple, dict]]


def keyword_form(key: str, is_new: Callable[[tuple, dict], bool], translate: Translate) -> Callable:
    """Decorate a function whose configuration is now one typed value so that its old keyword
    form still works, with the deprecation warning of :data:`DEPRECATED` ``key``.

    ``is_new(args, kwargs)`` says whether a call is in the new form (then it goes straight
    through, at the cost of that test); otherwise ``translate(args, kwargs)`` gives the new
    call's arguments (it checks the old names against the configuration's fields, so a
    misspelt keyword is named, never dropped).
    """

    def wrap(f: Callable) -> Callable:
        @functools.wraps(f)
        def call(*args: Any, **kwargs: Any) -> Any:
            if is_new(args, kwargs):
                return f(*args, **kwargs)
            new_args, new_kwargs = translate(args, kwargs)  # a call neither form takes is refused, unwarned
            deprecated(key)
            return f(*new_args, **new_kwargs)

        return call

    return wrap


def legacy_arguments(what: str, names: Sequence[str], args: Sequence[Any], kwargs: dict[str, Any]) -> dict[str, Any]:
    """The old form's arguments by name: ``args`` in the order of ``names``, then ``kwargs``.

    Raises:
        ConfigurationError: more arguments than ``names``, a keyword not among them, or one
            given twice.
    """
    if len(args) > len(names):
        raise ConfigurationError(f"{what} takes at most {len(names)} arguments in its old form, got {len(args)}")
    given = dict(zip(names, args, strict=False))
    for name, value in kwargs.items():
        if name not in names or name in given:
            raise ConfigurationError(
                f"{what}: unexpected or repeated argument {name!r} (its old form takes {list(names)})"
            )
        given[name] = value
    return given
