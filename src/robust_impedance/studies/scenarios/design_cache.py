"""A scenario's designed controller (``[controller] design = "auto"``) and the cache of its
designs (the same inputs give the same design without the sizing run).
"""

from __future__ import annotations

import json
import math
from collections import OrderedDict
from typing import Any

import numpy as np

from robust_impedance.analysis.design import Design, DesignConfig
from robust_impedance.arm.bounds import Uncertainty
from robust_impedance.arm.robot import Robot
from robust_impedance.controllers.contact_task import (
    ContactTask,
    impact_prediction,
)
from robust_impedance.controllers.impedance import (
    DesiredImpedance,
)
from robust_impedance.controllers.limits import rate_limit
from robust_impedance.errors import ConfigurationError
from robust_impedance.loop.environments import (
    Environment,
    contact_stiffness,
)
from robust_impedance.loop.mujoco_plant import MujocoContact
from robust_impedance.studies.designed import design_and_controller
from robust_impedance.studies.scenarios.reading import _faults, _given_or
from robust_impedance.studies.scenarios.scenario_arm import _heaviest
from robust_impedance.studies.scenarios.scenario_task import (
    _elastic_stiffness,
    _landing_past_effort,
    allowed_impact,
    expected_surface,
)
from robust_impedance.studies.scenarios.schema import Scenario


def force_path_stiffness(scn: Scenario, env: Environment | None) -> float | None:
    """The contact stiffness the force path sees [N/m]: MuJoCo's contact's when the scenario
    uses it (a spring of its own stiffness, docs/derivations.md D18), else the environment's
    (an elastic wall's k_e, inf for a rigid one, None in free space).
    """
    if scn.get("plant", "contact") == "mujoco" and env is not None:
        try:
            return MujocoContact(**(scn.get("plant", "mujoco_contact") or {})).targets(env, 1.0)[0]
        except TypeError as exc:
            raise scn.error("[plant] mujoco_contact", str(exc)) from None
    return contact_stiffness(env)


def _designed_controller(scn, kind, nominal, imp, unc, compensator, common, env, q0, v0):
    """``design = "auto"``: gains for the loop rate (:func:`~robust_impedance.studies.designed.designed_controller`),
    sized on the scenario's own run on the controller's model. ``compensator``: (A, F1, F2).
    """
    A, F1, F2 = compensator
    common = dict(common)
    period, uncertainty = common.pop("period"), common.pop("uncertainty")
    common.pop("expected_loop_rate_failure", None)  # the design certifies its gains: no failure is expected
    common.setdefault("certify", scn.get("controller", "certify"))
    common["stiffness"] = force_path_stiffness(scn, env)
    ages = common["reading_ages"]  # the scenario's (reading_ages); the design allows for them unless told otherwise
    key = design_key(scn, kind)
    if common.get("task") is not None:  # a slower approach (allowed_impact with the designed B) is another design
        key += f"|approach_speed={common['task'].approach_speed!r}"
    try:
        config = DesignConfig(
            A,
            F1,
            F2,
            period=period,
            delay=_given_or(scn.get("controller", "design_delay"), ages[0]),
            state_delay=_given_or(scn.get("controller", "design_state_delay"), ages[1]),
            stiffness=common.pop("stiffness"),
            certify=common.pop("certify"),
            velocity_noise=float(scn.get("controller", "design_velocity_noise")),
            force_noise=float(scn.get("controller", "design_force_noise")),
            q0=q0,
            v0=v0,
            duration=float(scn.get("", "duration")),
            substeps=int(scn.get("simulation", "substeps")),
            gain_margin=float(scn.get("controller", "design_gain_margin")) or None,
            no_robust=uncertainty is None and kind == "vsmrc_no_robust",
            rate_fit=_rate_fit(scn, nominal, common.get("torque_rate_limit")),
            controller=common,
        )
        ctl, made = design_and_controller(nominal, imp, config, unc, env, known=_DESIGNS.get(key))
    except ConfigurationError as exc:  # a contact task's landing may be the cause: say so
        cause = _landing_cause(scn, common.get("task"), nominal, imp, unc, env, q0)
        raise ConfigurationError(str(exc) + cause) from exc
    _DESIGNS[key] = made
    _DESIGNS.move_to_end(key)
    while len(_DESIGNS) > DESIGN_CACHE_SIZE:
        _DESIGNS.popitem(last=False)
    return ctl, ctl.gains


def _landing_cause(
    scn: Scenario, task: ContactTask | None, robot: Robot, imp: DesiredImpedance, unc: Uncertainty | None,
    env: Environment, q0: np.ndarray,
) -> str:  # fmt: skip
    """What a refused design of a contact task says of its landing: the predicted impact
    with the scenario's impedance and the box's heaviest plant when it is past the allowed
    one (``allowed_impact``, default 3 |F_d|): the approach is too fast for the loop; "" else.
    """
    if task is None or env.surface is None:
        return ""
    i = task.axis
    damping, rendered = float(imp.Bm[i, i]), float(imp.Mm[i, i])
    normal = expected_surface(scn, env).normal
    heavy = _heaviest(robot, unc)
    p = impact_prediction(heavy, q0, normal, task.approach_speed, damping, _elastic_stiffness(env), rendered)
    allowed, _ = allowed_impact(scn, task.force)
    if p.peak == p.peak:
        if p.peak <= allowed:
            return ""
        what = f"a predicted impact of {p.peak:.3g} N (allowed {allowed:g} N)"
    else:
        what = f"an impulse of {p.impulse:.3g} N s on the rigid surface (Λ_n = {p.apparent_inertia:.3g} kg)"
        if p.impulse <= allowed * 0.01:  # what the allowed force gives over the 10 ms of a landing
            return ""
    past = _landing_past_effort(heavy, q0, normal, task, p.peak) if p.peak == p.peak else ""
    return (
        f". The task lands at approach_speed = {task.approach_speed:g} m/s, {what} before the design raises "
        "the damping: a landing that fast is past what the loop holds; approach slower (or give allowed_impact)"
        + (f"; and {past}" if past else "")
    )


def _rate_fit(scn: Scenario, nominal: Robot, rate: Any) -> tuple[np.ndarray, float, np.ndarray, float] | None:
    """``design_rate_sigmas``' fit of the gains to the torque-rate limit: (the limit (n,)
    [N m/s], the [faults]' velocity noise [rad/s] and force noise per task axis (m,), the σ
    count); None without the key, a rate limit or noise. ``design_variation`` (a budget on the
    torque's total variation a second) fits the same way (:data:`VARIATION_SIGMAS`); bounded noise's
    σ is its bound / √3.
    """
    sigmas, variation = scn.get("controller", "design_rate_sigmas"), scn.get("controller", "design_variation")
    limit = rate_limit(nominal, rate)
    if variation is not None:  # the noise's total variation a second: 1.25 σ of its step a tick (E|Δτ| ≈ 0.8 σ)
        limit, sigmas = np.full(nominal.n, float(variation)), VARIATION_SIGMAS
    faults = _faults(scn)
    if sigmas is None or limit is None or faults is None:
        return None
    law = 1.0 / math.sqrt(3.0) if faults.noise == "bounded" else 1.0  # uniform within ±b: σ = b / √3
    sigma_F = law * faults.force_sigmas(nominal.task.translational)
    if not (faults.velocity_noise > 0 or np.any(sigma_F > 0)):
        return None
    return limit, law * float(faults.velocity_noise), sigma_F, float(sigmas)


#: The σ count of the per-tick torque step that ``design_variation`` fits to the budget a tick:
#: the noise's torque total variation a second is E|Δτ| / T ≈ 0.8 σ / T, so 1.25 σ within the
#: budget × T keeps it within the budget (docs/derivations.md D22).
VARIATION_SIGMAS = 1.25


#: How many designs (``design = "auto"``) a process keeps (:func:`design_key`).
DESIGN_CACHE_SIZE = 32


_DESIGNS: OrderedDict[str, Design] = OrderedDict()


def design_key(scn: Scenario, kind: str) -> str:
    """What a ``design = "auto"`` depends on, as a key: the scenario without its plant (but for
    the MuJoCo contact the force path is designed for), its envelope, its simulation options
    and its faults (but for the readings' ages). A build of the same scenario on another plant
    (compare's exact plant, a sweep's samples, the check) then reuses the design and its
    sizing run: the same inputs give the same gains, so the figures are unchanged.
    :func:`clear_design_cache` forgets them.
    """
    data = scn.data
    skip = ("name", "description", "plant", "envelope", "sweep", "faults", "simulation")
    kept: dict[str, Any] = {k: v for k, v in data.items() if k not in skip}
    plant, faults = data.get("plant") or {}, data.get("faults") or {}
    kept["plant"] = {k: plant[k] for k in ("engine", "contact", "mujoco_contact") if k in plant}
    ctl = data.get("controller") or {}
    rate_fit = "design_rate_sigmas" in ctl or "design_variation" in ctl  # the design then reads the noise
    noise = ("force_noise", "moment_noise", "velocity_noise") if rate_fit else ()
    kept["faults"] = {k: faults[k] for k in ("sensing_delay", "force_delay", *noise) if k in faults}
    return json.dumps([kind, str(scn.origin), kept], sort_keys=True, default=repr)


def clear_design_cache() -> None:
    """Forget the designs this process has made (:func:`design_key`)."""
    _DESIGNS.clear()
