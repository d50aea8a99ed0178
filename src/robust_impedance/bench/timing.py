"""How the benchmarks time: medians of loops long enough to measure, the machine's
description, and the bare Pinocchio calls every ratio is taken against.
"""

from __future__ import annotations

import os
import platform
import statistics
import time
from collections.abc import Callable

import numpy as np
import pinocchio as pin

from robust_impedance.loop.simulation import software_versions

LWA = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED


def _loop_count(fn: Callable[[], object], min_sample: float) -> int:
    """Calls of ``fn`` per sample so that a sample lasts at least ``min_sample`` seconds."""
    number = 1
    while True:
        t = time.perf_counter()
        for _ in range(number):
            fn()
        elapsed = time.perf_counter() - t
        if elapsed >= min_sample or number >= 1 << 20:
            return number
        number *= 2 if elapsed <= 0 else max(2, min(10, int(min_sample / elapsed) + 1))


def median_times(fns: dict[str, Callable[[], object]], repeat: int = 31, min_sample: float = 2e-3) -> dict[str, float]:
    """Median time of one call of each function [s], sampled in turn (round robin) so that all
    see the same machine conditions: ``repeat`` samples each, a sample being a loop lasting
    ``min_sample`` seconds. ``repeat=1`` runs each function once (a smoke test, not a
    measurement).
    """
    if repeat <= 1:
        out = {}
        for name, fn in fns.items():
            t = time.perf_counter()
            fn()
            out[name] = time.perf_counter() - t
        return out
    for fn in fns.values():  # warm: a first call may load compiled code (numba's cache) or fill caches
        for _ in range(3):
            fn()
    counts = {name: _loop_count(fn, min_sample) for name, fn in fns.items()}
    samples: dict[str, list[float]] = {name: [] for name in fns}
    for _ in range(repeat):
        for name, fn in fns.items():
            number = counts[name]
            t = time.perf_counter()
            for _ in range(number):
                fn()
            samples[name].append((time.perf_counter() - t) / number)
    return {name: statistics.median(v) for name, v in samples.items()}


def median_time(fn: Callable[[], object], repeat: int = 31, min_sample: float = 2e-3) -> float:
    """Median time of one call of ``fn`` [s] (see :func:`median_times`)."""
    return median_times({"fn": fn}, repeat, min_sample)["fn"]


def machine_description() -> dict:
    """Where the benchmark ran: CPU, cores, OS, Python and library versions."""
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return {
        "cpu": cpu,
        "cores": os.cpu_count(),
        "machine": platform.machine(),
        "system": platform.platform(),
        "versions": software_versions(),
        "date": time.strftime("%Y-%m-%dT%H:%M:%S%z"),
    }


def bare_kinematics(model, data, frame_id: int, q, v, rotation: bool) -> Callable[[], None]:
    """The task kinematics: joint Jacobians and their time variation, frame placement, J, J̇
    (and log3 of the frame rotation for an orientation task).
    """
    if rotation:

        def call():
            pin.computeJointJacobiansTimeVariation(model, data, q, v)
            M = pin.updateFramePlacement(model, data, frame_id)
            pin.getFrameJacobian(model, data, frame_id, LWA)
            pin.getFrameJacobianTimeVariation(model, data, frame_id, LWA)
            pin.log3(M.rotation)
    else:

        def call():
            pin.computeJointJacobiansTimeVariation(model, data, q, v)
            pin.updateFramePlacement(model, data, frame_id)
            pin.getFrameJacobian(model, data, frame_id, LWA)
            pin.getFrameJacobianTimeVariation(model, data, frame_id, LWA)

    return call


def bare_terms(model, data, q, v) -> Callable[[], None]:
    """M, C, G: ``crba``, ``computeCoriolisMatrix``, ``computeGeneralizedGravity``."""

    def call():
        pin.crba(model, data, q)
        pin.computeCoriolisMatrix(model, data, q, v)
        pin.computeGeneralizedGravity(model, data, q)

    return call


def bare_regressors(model, data, q, v, count: int) -> Callable[[], None]:
    """``count`` joint torque regressor calls."""
    a = np.full(model.nv, 0.1)

    def call():
        for _ in range(count):
            pin.computeJointTorqueRegressor(model, data, q, v, a)

    return call


def _sequence(*calls: Callable[[], None]) -> Callable[[], None]:
    def call():
        for c in calls:
            c()

    return call
