"""The arm of a scenario: the robot, the start state, the uncertainty box and the true plant
(``[robot]``, ``[initial]``, ``[uncertainty]``, ``[plant]``).
"""

from __future__ import annotations

import os

import numpy as np

from robust_impedance.arm.bounds import PayloadUncertainty, Uncertainty
from robust_impedance.arm.inertia import Payload, perturbed
from robust_impedance.arm.robot import Robot, load_robot
from robust_impedance.errors import RobustImpedanceError
from robust_impedance.studies.scenarios.reading import _floats, _path
from robust_impedance.studies.scenarios.schema import Scenario


def scenario_robot(scn: Scenario) -> Robot:
    """The scenario's arm as loaded (``[robot]``): the reference relative intervals refer to."""
    source = scn.get("robot", "source")
    if source.endswith((".urdf", ".xml")) or "/" in source or os.sep in source:
        source = _path(scn, source)  # a file, not a robot's name
    dirs = scn.get("robot", "package_dirs")
    if dirs is not None:
        if isinstance(dirs, str) or not isinstance(dirs, list) or not all(isinstance(d, str) for d in dirs):
            raise scn.error("[robot] package_dirs", f"must be a list of folders, got {dirs!r}")
        dirs = [_path(scn, d) for d in dirs]
    try:
        robot = load_robot(
            source,
            frame=scn.get("robot", "frame"),
            task=scn.get("robot", "task"),
            locked_joints=scn.get("robot", "locked_joints"),
            package_dirs=dirs,
            gravity=scn.get("robot", "gravity"),
        )
    except RobustImpedanceError as exc:
        raise scn.error("[robot]", str(exc)) from exc
    if scn.get("robot", "armature") is not None:  # a URDF has none: the motors' reflected inertia, stated
        armature = _floats(scn, "robot", "armature", robot.n)
        if np.any(armature < 0):
            raise scn.error("[robot] armature", f"must be >= 0 [kg m^2], got {armature.tolist()}")
        robot.model.armature[:] = armature
    return robot


def _initial_state(scn: Scenario, robot: Robot) -> tuple[np.ndarray, np.ndarray]:
    ini = scn.section("initial")
    if "q" in ini:
        q0 = _floats(scn, "initial", "q", robot.n)
    elif "position" in ini:
        if robot.n != 2 or robot.name != "planar_two_link":
            raise scn.error("[initial] position", "is for the planar two-link arm; give [initial] q for other arms")
        q0 = two_link_ik(robot, _floats(scn, "initial", "position", 2), scn.get("initial", "elbow"))
    else:
        q0 = robot.neutral()
    v0 = _floats(scn, "initial", "v", robot.n)
    return q0, v0


def two_link_ik(robot: Robot, tip: np.ndarray, elbow: str = "down") -> np.ndarray:
    """Closed-form inverse kinematics of the planar two-link arm (link lengths read from the
    model): q with the tip at (x, y); ``elbow="down"`` takes q2 > 0.
    """
    if elbow not in ("down", "up"):
        raise RobustImpedanceError(f"elbow must be 'down' or 'up', got {elbow!r}")
    L1 = float(robot.model.jointPlacements[2].translation[0])
    L2 = float(robot.frame_placement(robot.frame, np.zeros(2)).translation[0]) - L1
    x, y = tip
    c2 = (x * x + y * y - L1 * L1 - L2 * L2) / (2 * L1 * L2)
    if abs(c2) > 1:
        raise RobustImpedanceError(f"tip position {tip.tolist()} is out of reach (L1={L1}, L2={L2})")
    q2 = np.arccos(c2) * (1 if elbow == "down" else -1)
    q1 = np.arctan2(y, x) - np.arctan2(L2 * np.sin(q2), L1 + L2 * np.cos(q2))
    return np.array([q1, q2])


def scenario_uncertainty(scn: Scenario, robot: Robot) -> Uncertainty | None:
    """The scenario's ``[uncertainty]`` box about ``robot`` (None when it states none)."""
    u = scn.section("uncertainty")
    if not (u.get("bodies") or u.get("payloads") or u.get("disturbance") is not None):
        return None  # settings alone ([uncertainty] parameterization, narrow): no interval, no box
    payloads = []
    for i, p in enumerate(scn.get("uncertainty", "payloads") or []):
        try:
            payloads.append(PayloadUncertainty(p["frame"], p.get("mass", (0.0, 0.0)), p.get("com"), p.get("inertia")))
        except (KeyError, TypeError) as exc:
            raise scn.error(f"[uncertainty] payloads[{i}]", f"needs frame and mass intervals ({exc})") from None
    try:
        return Uncertainty(
            robot,
            bodies=scn.get("uncertainty", "bodies"),
            payloads=payloads,
            disturbance=scn.get("uncertainty", "disturbance"),
            nominal=scn.get("uncertainty", "nominal"),
            parameterization=scn.get("uncertainty", "parameterization"),
        )
    except RobustImpedanceError as exc:
        raise scn.error("[uncertainty]", str(exc)) from exc


def _plant(scn: Scenario, reference: Robot, unc: Uncertainty | None, q0: np.ndarray) -> Robot:
    at = scn.get("plant", "at")
    corner = scn.get("plant", "corner")
    point = scn.get("plant", "physical")
    if point is not None:
        return _plant_at_point(scn, unc, point, q0)
    if corner is not None and at != "vertex":
        raise scn.error("[plant] corner", "goes with at = 'vertex'")
    if at == "vertex":
        if unc is None:
            raise scn.error("[plant] at", "'vertex' needs an [uncertainty] section")
        try:  # a corner of the physical box (every parameter at its upper end unless named)
            base = unc.robot_at_physical(unc.corner(corner or "upper"))
        except RobustImpedanceError as exc:
            raise scn.error(
                "[plant] corner" if corner else "[plant] at", f"that corner is not a physical plant: {exc}"
            ) from None
        M = base.terms(q0, np.zeros(base.n)).M
        eig = np.linalg.eigvalsh(M)
        if not eig[0] > 1e-9 * max(1.0, eig[-1]):
            raise scn.error(
                "[plant] at",
                f"that corner's mass matrix is singular at the start (eigenvalues "
                f"{np.round(eig, 9).tolist()}): it is not a plant that can be simulated",
            )
    elif at == "reference":
        base = reference
    else:
        raise scn.error("[plant] at", f"must be 'reference' or 'vertex', got {at!r}")
    payloads = []
    for i, pl in enumerate(scn.get("plant", "payload") or []):
        try:
            payloads.append(Payload(pl["frame"], pl["mass"], pl.get("com", (0.0, 0.0, 0.0)), pl.get("inertia")))
        except (KeyError, TypeError) as exc:
            raise scn.error(f"[plant] payload[{i}]", f"needs frame and mass ({exc})") from None
    try:
        return perturbed(base, set=scn.get("plant", "set"), scale=scn.get("plant", "scale"), payload=payloads)
    except RobustImpedanceError as exc:
        raise scn.error("[plant]", str(exc)) from exc


def _plant_at_point(scn: Scenario, unc: Uncertainty | None, point: dict, q0: np.ndarray) -> Robot:
    """``[plant] physical``: the plant at a point of the physical box (every parameter named)."""
    where = "[plant] physical"
    others = [k for k in ("set", "scale", "payload", "corner") if scn.get("plant", k) is not None]
    if others or scn.get("plant", "at") != "reference":
        raise scn.error(where, f"gives the whole plant: not with {', '.join(others) or 'at'}")
    if unc is None:
        raise scn.error(where, "needs an [uncertainty] section (its box)")
    names = unc.physical_names
    missing, unknown = sorted(set(names) - set(point)), sorted(set(point) - set(names))
    if missing or unknown:
        raise scn.error(where, f"must name each of {', '.join(names)} (missing {missing}, unknown {unknown})")
    values = [point[k] for k in names]
    if not all(isinstance(v, (int, float)) and not isinstance(v, bool) and np.isfinite(v) for v in values):
        raise scn.error(where, f"values must be finite numbers, got {values}")
    try:
        robot = unc.robot_at_physical(values)
    except RobustImpedanceError as exc:
        raise scn.error(where, f"not a physical plant: {exc}") from None
    eig = np.linalg.eigvalsh(robot.terms(q0, np.zeros(robot.n)).M)
    if not eig[0] > 1e-9 * max(1.0, eig[-1]):
        raise scn.error(where, f"the mass matrix is singular at the start (eigenvalues {np.round(eig, 9).tolist()})")
    return robot


def _heaviest(robot: Robot, unc: Uncertainty | None) -> Robot:
    """The box's heaviest plant (every parameter at its upper end: the largest apparent inertia
    along any direction, the payload's included), or ``robot`` without a box (or where that
    corner is no plant).
    """
    if unc is None:
        return robot
    try:
        return unc.robot_at(unc.hi)
    except RobustImpedanceError:
        return robot
