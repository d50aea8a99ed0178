"""What a sweep runs: its options (:class:`SweepOptions`), its varied axes (:class:`Axis`,
checked against the scenario schema), one sample's description (:class:`Sample`), its errors.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np

from robust_impedance.errors import ConfigurationError, RobustImpedanceError
from robust_impedance.studies.scenarios.schema import SCHEMA

#: The controllers a sweep runs by default (as :data:`~robust_impedance.studies.scenarios.CONTROLLERS`).
DEFAULT_CONTROLLERS = ("vsmrc", "vsmrc_no_robust", "nominal")


#: The metrics of a row: name -> (what, unit).
METRICS: dict[str, tuple[str, str]] = {
    "e_peak": ("peak |e| on the motion axes (translational)", "m"),
    "force_error": ("largest |F - F_d| on the force axes after settling", "N"),
    "tau_tv": ("largest per-joint torque total variation", "N m/s"),
}


_NUMERIC_KINDS = {"number", "positive", "nonneg", "probability", "numbers", "index", "count", "numbers_or_string"}


#: The kinds whose range the schema states (every value of a varied range is checked against it).
_SCALAR_KINDS = ("number", "positive", "nonneg", "probability", "index", "count")


class SweepError(ConfigurationError):
    """A sweep that cannot start (bad axes, a folder holding another sweep, no scheduler)."""


class SampleTimeout(RobustImpedanceError):
    """A sample ran past its time limit."""


@dataclass(frozen=True)
class Axis:
    """One varied scenario key.

    Attributes:
        key: ``section.key`` of the scenario schema (a numeric key), e.g.
            ``environment.stiffness``.
        lo, hi: The range (lo <= hi).
        n: Grid points (crossed with every plant); None: part of the Sobol design.
        log: Spaced (or sampled) logarithmically (default: when 0 < lo and hi / lo >= 100).
    """

    key: str
    lo: float
    hi: float
    n: int | None = None
    log: bool | None = None

    @classmethod
    def parse(cls, text: str) -> Axis:
        """``section.key=lo:hi[:n]`` (the CLI's ``--vary``)."""
        name, sep, rng = text.partition("=")
        parts = rng.split(":")
        if not sep or len(parts) not in (2, 3):
            raise SweepError(f"--vary {text!r}: write section.key=lo:hi or section.key=lo:hi:n")
        try:
            lo, hi = float(parts[0]), float(parts[1])
            n = int(parts[2]) if len(parts) == 3 else None
        except ValueError:
            raise SweepError(f"--vary {text!r}: lo and hi must be numbers and n an integer") from None
        return cls(name.strip(), lo, hi, n)

    def check(self) -> Axis:
        """The axis, checked against the scenario schema (its own error, before any run)."""
        section, _, key = self.key.partition(".")
        spec = SCHEMA.get(section, {}).get(key) if section else None
        if spec is None:
            numeric = sorted(
                f"{s}.{k}" for s, keys in SCHEMA.items() if s for k, v in keys.items() if v.kind in _NUMERIC_KINDS
            )
            raise SweepError(f"cannot vary {self.key!r}: not a scenario key; numeric keys: {', '.join(numeric)}")
        if spec.kind not in _NUMERIC_KINDS:
            raise SweepError(f"cannot vary {self.key!r}: it is not a number ({spec.doc})")
        if not (math.isfinite(self.lo) and math.isfinite(self.hi)) or self.lo > self.hi:
            raise SweepError(f"--vary {self.key}: the range [{self.lo:g}, {self.hi:g}] is empty or not finite")
        if self.n is not None and self.n < 1:
            raise SweepError(f"--vary {self.key}: n must be >= 1, got {self.n}")
        if self.log and not self.lo > 0:
            raise SweepError(f"--vary {self.key}: a logarithmic axis needs lo > 0")
        if spec.kind in _SCALAR_KINDS:  # every value of the range must be one the key takes
            ends = (math.ceil(self.lo), math.floor(self.hi)) if spec.kind in ("index", "count") else (self.lo, self.hi)
            if ends[0] > ends[1] or not (spec.accepts(ends[0]) and spec.accepts(ends[1])):
                raise SweepError(
                    f"--vary {self.key}={self.lo:g}:{self.hi:g}: {self.key} must be {spec.expected} ({spec.doc})"
                )
        return self

    @property
    def logarithmic(self) -> bool:
        """Whether values are spaced logarithmically."""
        return bool(self.log) if self.log is not None else (self.lo > 0 and self.hi >= 100 * self.lo)

    @property
    def integer(self) -> bool:
        """Whether the key takes integers (a count of ticks, say)."""
        section, _, key = self.key.partition(".")
        return SCHEMA[section][key].kind in ("index", "count")

    def value(self, u: float) -> float:
        """The value at u in [0, 1]."""
        if self.logarithmic:
            v = math.exp(math.log(self.lo) + u * (math.log(self.hi) - math.log(self.lo)))
        else:
            v = self.lo + u * (self.hi - self.lo)
        return float(round(v)) if self.integer else float(f"{v:.12g}")  # 1e4, not 9999.99999999999

    def grid(self) -> list[float]:
        """The grid's values (n of them)."""
        n = self.n or 1
        return [self.value(i / (n - 1) if n > 1 else 0.5) for i in range(n)]


@dataclass(frozen=True)
class Sample:
    """One run of a sweep.

    Attributes:
        id: Its number in the sweep (rows are keyed by it).
        kind: ``"vertex"`` (a corner of the physical box) or ``"interior"`` (Sobol).
        controller: The controller type run.
        plant: Physical parameter -> value (the plant).
        values: Varied key -> value.
        seed: The fault generators' seed of this sample.
        skip: Why it is not run (a corner that is not a physical plant), or None.
    """

    id: int
    kind: str
    controller: str
    plant: dict[str, float]
    values: dict[str, float]
    seed: int
    skip: str | None = None


@dataclass(frozen=True)
class SweepOptions:
    """What a sweep runs (its fingerprint is made of these and the scenario).

    Attributes:
        samples: Interior (Sobol) points; rounded up to a power of two by the design.
        vertices: ``"all"`` physical vertices, or at most this many (a seeded random subset).
        controllers: Controller types (a string is read as the CLI's comma-separated list).
        vary: The varied axes (each key once).
        duration: Run length [s] (None: the scenario's).
        seed: The sweep's seed (the Sobol scrambling, the vertex subset, each sample's seed).
        time_limit: Wall-clock limit per sample [s] (None: none).
        max_vertices: With ``vertices="all"``, the largest count enumerated before a random
            subset of that size is taken.
    """

    samples: int = 16
    vertices: int | str = "all"
    controllers: tuple[str, ...] = DEFAULT_CONTROLLERS
    vary: tuple[Axis, ...] = ()
    duration: float | None = None
    seed: int = 0
    time_limit: float | None = None
    max_vertices: int = 256

    def __post_init__(self) -> None:
        if isinstance(self.controllers, str):  # "vsmrc" is one controller, not five letters
            names = tuple(c.strip() for c in self.controllers.split(",") if c.strip())
            object.__setattr__(self, "controllers", names)
        elif isinstance(self.controllers, (list, tuple)):
            object.__setattr__(self, "controllers", tuple(self.controllers))
        if isinstance(self.vary, (list, tuple)):
            object.__setattr__(self, "vary", tuple(self.vary))

    def check(self) -> SweepOptions:
        """The options, checked (the library's own error, before any run)."""

        def count(name: str, value: Any, least: int) -> None:
            if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < least:
                raise SweepError(f"{name} must be an integer >= {least}, got {value!r}")

        def seconds(name: str, value: Any) -> None:
            ok = isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value) and value > 0
            if value is not None and not ok:
                raise SweepError(f"{name} must be a positive number of seconds, got {value!r}")

        count("samples", self.samples, 0)
        if self.vertices != "all":
            count("vertices ('all' or a count)", self.vertices, 0)
        count("seed", self.seed, 0)
        count("max_vertices", self.max_vertices, 1)
        seconds("duration", self.duration)
        seconds("time_limit", self.time_limit)
        if not isinstance(self.controllers, tuple) or not all(isinstance(c, str) for c in self.controllers):
            raise SweepError(f"controllers must be controller names, got {self.controllers!r}")
        bad = [c for c in self.controllers if c not in DEFAULT_CONTROLLERS and ":" not in str(c)]
        if bad or not self.controllers:
            raise SweepError(
                f"unknown controllers {bad}; use {', '.join(DEFAULT_CONTROLLERS)} or 'package.module:factory'"
            )
        if not all(isinstance(a, Axis) for a in self.vary):
            raise SweepError(f"vary must be Axis values, got {self.vary!r}")
        keys = [a.key for a in self.vary]
        twice = sorted({k for k in keys if keys.count(k) > 1})
        if twice:
            raise SweepError(f"--vary {', '.join(twice)}: each key may be varied once (one range per key)")
        for a in self.vary:
            a.check()
        return self

    def to_dict(self) -> dict[str, Any]:
        """JSON-ready."""
        d = asdict(self)
        d["vary"] = [asdict(a) for a in self.vary]
        d["controllers"] = list(self.controllers)
        return d
