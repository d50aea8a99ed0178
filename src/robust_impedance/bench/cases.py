"""The benchmarks' controllers at their states: the paper's two-link, a UR5 pose task and the
Panda wall, each with the lumped and the composed bound, and the bare calls of one tick.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from robust_impedance.arm.bounds import PayloadUncertainty, Rel, Uncertainty
from robust_impedance.arm.robot import load_robot
from robust_impedance.bench.timing import _sequence, bare_kinematics, bare_regressors, bare_terms
from robust_impedance.controllers import Controller, VSMRCConfig, VSMRCController
from robust_impedance.controllers.impedance import DesiredImpedance, compensator_gains
from robust_impedance.controllers.references import Constant
from robust_impedance.studies.scenarios import build, load_scenario


@dataclass
class TickCase:
    """One controller at one state: ``label`` (arm), ``bound``, controller and tick inputs."""

    label: str
    bound: str
    controller: Controller
    q: np.ndarray
    v: np.ndarray
    F: np.ndarray

    @property
    def robot(self):
        """The controller's model."""
        return self.controller.robot


def _scenario_controller(name: str, bound: str):
    scn = load_scenario(name)
    scn = copy.copy(scn)
    scn.data = copy.deepcopy(scn.data)
    controller = scn.data.setdefault("controller", {})
    controller["bound"] = bound
    # a timing fixture: the tick's cost is measured; the hand gains may fail the loop with the other bound
    controller.setdefault("expected_loop_rate_failure", "a timing fixture")
    return build(scn)


def _ur5_controller(bound: str):
    """A UR5 holding a 6-D pose impedance, with uncertain wrist masses and payload."""
    robot = load_robot("ur5", task="pose")
    q0 = np.array([0.3, -1.2, 1.6, -1.9, -1.57, 0.4])
    unc = Uncertainty(
        robot,
        bodies={b: {"mass": Rel(0.2)} for b in ("wrist_1_link", "wrist_2_link", "wrist_3_link")},
        payloads=[PayloadUncertainty(robot.frame, mass=(0.0, 2.0))],
    )
    x0 = robot.terms(q0, np.zeros(6)).x
    imp = DesiredImpedance(
        np.diag([2.0] * 3 + [1.0] * 3),
        np.diag([60.0] * 3 + [30.0] * 3),
        np.diag([450.0] * 3 + [225.0] * 3),
        np.eye(6),
        Constant(x0),
    )
    gains = compensator_gains(imp, -10.0 * np.eye(6))
    config = VSMRCConfig(
        gains, D=np.diag([200.0] * 3 + [2.0] * 3), eps=0.2, boundary_layer=[0.02] * 3 + [0.2] * 3, bound=bound,
        check_loop_rate=False,  # a timing fixture: the tick's cost is measured, not its loop rate
    )  # fmt: skip
    ctl = VSMRCController(unc.nominal_robot(), imp, config, unc)
    return ctl, q0


def tick_cases(arms=("two_link", "ur5", "panda"), bounds=("lumped", "composed"), seed: int = 0) -> list[TickCase]:
    """Controllers of the benchmark: the paper elastic scenario (two-link), a UR5 pose task, and
    the Panda wall scenario (fingers locked), each with the lumped and the composed bound, at a
    moving state near the scenario's start.
    """
    rng = np.random.default_rng(seed)
    out = []
    for arm in arms:
        for bound in bounds:
            if arm == "two_link":
                b = _scenario_controller("paper_elastic", bound)
                ctl, q0 = b.controller, b.q0
            elif arm == "panda":
                b = _scenario_controller("panda_wall", bound)
                ctl, q0 = b.controller, b.q0
            elif arm == "ur5":
                ctl, q0 = _ur5_controller(bound)
            else:
                raise ValueError(f"unknown arm {arm!r}; valid: two_link, ur5, panda")
            n, m = ctl.n, ctl.m
            q = q0 + rng.uniform(-0.05, 0.05, n)
            v = rng.uniform(-0.3, 0.3, n)
            F = rng.uniform(-5.0, 5.0, m)
            ctl.reset(0.0, q, v, F)
            out.append(TickCase(arm, bound, ctl, q, v, F))
    return out


def tick_reference_calls(case: TickCase) -> dict[str, Callable[[], None]]:
    """The bare Pinocchio calls of one tick: ``mcgj`` (M, C, G, J, J̇ only), ``terms`` (those
    plus the bound's regressor calls: the straightforward tick's) and ``own`` (the calls this
    library's tick makes), see the module docstring.
    """
    robot = case.robot
    model, data = robot.model, robot.model.createData()
    n = robot.n
    rot = robot.task.has_rotation
    kin = bare_kinematics(model, data, robot.frame_id, case.q, case.v, rot)
    regs_terms = 3 if case.bound == "lumped" else 3 * n + 1
    mcgj = _sequence(kin, bare_terms(model, data, case.q, case.v))
    terms = _sequence(mcgj, bare_regressors(model, data, case.q, case.v, regs_terms))
    spec = case.controller.loop_spec()  # the controller's own regressor model, made the same way
    rm = spec.uncertainty.model_for(spec.robot) if spec is not None and spec.uncertainty is not None else None
    if case.bound == "composed" and rm is not None and rm.method == "models":
        # M, C, G of the nominal model and of one stepped model per uncertain coordinate
        own = _sequence(kin, *[bare_terms(model, data, case.q, case.v)] * rm.model_count)
    else:
        own = _sequence(kin, bare_regressors(model, data, case.q, case.v, 2 if case.bound == "lumped" else 3 * n + 1))
    return {"mcgj": mcgj, "terms": terms, "own": own}
