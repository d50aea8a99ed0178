"""Meshcat replays of runs: robot motion, the wall, the desired tip position and the contact
force, as a meshcat animation (play, pause, scrub in the viewer's Animations panel).

- :func:`export_html` writes a self-contained HTML file (meshcat's viewer script and the
  scene's msgpack commands inlined): it opens in a browser with no server and no network.
- :func:`replay_scene` draws the same into any meshcat ``Visualizer`` (e.g. a live server).
- :class:`LiveViewer` shows a simulation while it runs (the simulator's ``callback``).

The robot is drawn by Pinocchio's ``MeshcatVisualizer`` from the run's URDF (box/cylinder
visuals of the bundled arm, meshes of example-robot-data arms). meshcat is the optional extra
``viz``; without it these functions raise :class:`~robust_impedance.errors.MissingExtraError`.
"""

from __future__ import annotations

import base64
import html as html_lib
import json
import os
import webbrowser
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pinocchio as pin

from robust_impedance._files import write_atomically
from robust_impedance.arm.robot import RobotSource, prepare_urdf
from robust_impedance.errors import MissingExtraError, RobustImpedanceError, RunFileError
from robust_impedance.loop.simulation import Run


def _meshcat():
    try:
        import meshcat
        import meshcat.animation
        import meshcat.geometry
        import umsgpack
        from pinocchio.visualize import MeshcatVisualizer
    except ImportError as exc:
        raise MissingExtraError("meshcat", "viz") from exc
    return meshcat, umsgpack, MeshcatVisualizer


class _RecordingWindow:
    """Stands in for meshcat's server window: keeps every command, msgpack-encoded, in order."""

    def __init__(self):
        _, self._umsgpack, _ = _meshcat()
        self.commands: list[bytes] = []

    def send(self, command):
        self.commands.append(self._umsgpack.packb(command.lower()))


def visual_models(source: RobotSource) -> tuple[pin.Model, pin.GeometryModel]:
    """Kinematic model and visual geometry of a run's robot, joints locked as in the run."""
    # the same model as the run's (continuous joints revolute, clashing locked joints renamed)
    prepared = prepare_urdf(source.urdf, list(source.locked_joints))
    text = prepared.text
    try:
        model = pin.buildModelFromXML(text)
        visual = pin.buildGeomFromUrdfString(
            model, text, pin.GeometryType.VISUAL, package_dirs=list(source.package_dirs)
        )
    except (RuntimeError, ValueError, OSError) as exc:
        raise RobustImpedanceError(f"cannot load the visuals of {source.urdf}: {exc}") from exc
    if source.locked_joints:
        inside = {prepared.joint_names[j]: value for j, value in source.locked_joints.items()}
        ids = [model.getJointId(j) for j in inside]
        q_ref = pin.neutral(model)
        for j, value in inside.items():
            q_ref[model.joints[model.getJointId(j)].idx_q] = value
        model, geoms = pin.buildReducedModel(model, [visual], ids, q_ref)
        visual = geoms[0]
    return model, visual


def _wall_transform(point, normal) -> np.ndarray:
    """Placement of a box whose local x axis is the wall normal, centred on the surface."""
    n = np.asarray(normal, float) / np.linalg.norm(normal)
    helper = np.array([0.0, 0.0, 1.0]) if abs(n[2]) < 0.9 else np.array([1.0, 0.0, 0.0])
    y = np.cross(helper, n)
    y /= np.linalg.norm(y)
    z = np.cross(n, y)
    T = np.eye(4)
    T[:3, :3] = np.column_stack([n, y, z])
    T[:3, 3] = np.asarray(point, float) + 0.005 * n
    return T


def scene_rotation(gravity) -> np.ndarray:
    """Homogeneous transform (4, 4) that turns the model's world so that gravity points down
    in meshcat (-z): the identity for the usual -z gravity, a quarter turn about x for the
    paper's arm (gravity along -y, so its vertical plane x-y is shown upright).
    """
    T = np.eye(4)
    g = np.asarray(gravity, dtype=float)
    norm = np.linalg.norm(g)
    if not norm > 0:
        return T
    a, b = g / norm, np.array([0.0, 0.0, -1.0])
    axis = np.cross(a, b)
    s, c = np.linalg.norm(axis), float(a @ b)
    if s < 1e-12:
        T[:3, :3] = np.eye(3) if c > 0 else np.diag([1.0, -1.0, -1.0])
        return T
    T[:3, :3] = pin.exp3(axis / s * np.arctan2(s, c))
    return T


def _joint_positions(model: pin.Model, qs: np.ndarray, samples: int = 5) -> np.ndarray:
    """World positions (k, 3) of every joint at a few configurations of a run."""
    data = model.createData()
    out: list[np.ndarray] = []
    for q in qs[np.linspace(0, len(qs) - 1, min(samples, len(qs))).astype(int)]:
        pin.forwardKinematics(model, data, q)
        out.extend(M.translation.copy() for M in data.oMi[1:])
    return np.array(out).reshape(-1, 3)


def frame_camera(vis, points: np.ndarray, rotation: np.ndarray, planar: bool) -> None:
    """Aim meshcat's default camera at ``points`` (k, 3) (model world axes): at their centre,
    from far enough to see them all; along the model's z axis for a planar (x, y) task, from
    an oblique direction otherwise.
    """
    R = rotation[:3, :3]
    pts = np.vstack([points, np.zeros((1, 3))]) @ R.T  # with the robot base, in meshcat axes
    lo, hi = pts.min(0), pts.max(0)
    centre = 0.5 * (lo + hi)
    size = max(float(np.max(hi - lo)), 0.5)
    direction = R @ np.array([0.0, 0.0, 1.0]) if planar else np.array([1.0, -1.4, 0.8])
    direction = direction / np.linalg.norm(direction)
    if planar:  # a little from above, so the floor grid does not hide the arm
        direction = direction + np.array([0.0, 0.0, 0.25])
    offset = 2.0 * size * direction
    target = np.eye(4)
    target[:3, 3] = centre
    vis["/Cameras/default"].set_transform(target)
    # the camera's position is given in three.js axes (y up) under the rig's "rotated" node
    vis["/Cameras/default/rotated/<object>"].set_property("position", [offset[0], offset[2], -offset[1]])


def _arrow_transform(origin, force, scale) -> tuple[np.ndarray, float]:
    """Placement of a unit cylinder (meshcat's cylinders run along y) from origin along F,
    and its length |F| * scale [m].
    """
    length = float(np.linalg.norm(force)) * scale
    T = np.eye(4)
    if length < 1e-9:
        T[:3, 3] = origin
        return T, 1e-6
    d = np.asarray(force, float) / np.linalg.norm(force)
    helper = np.array([1.0, 0.0, 0.0]) if abs(d[0]) < 0.9 else np.array([0.0, 0.0, 1.0])
    x = np.cross(d, helper)
    x /= np.linalg.norm(x)
    z = np.cross(x, d)
    T[:3, :3] = np.column_stack([x, d, z])
    T[:3, 3] = np.asarray(origin, float) + 0.5 * length * d
    return T, length


def _task_frame(run: Run) -> np.ndarray | None:
    """The run's task frame R_s (3, 3; its columns the task's axes in world axes), or None
    (the world's axes; docs/derivations.md D24).
    """
    frame = run.info.controller.parameters.get("task_frame")
    return None if frame is None else np.asarray(frame, dtype=float).reshape(3, 3)


def _world_force(run: Run) -> np.ndarray:
    """F (ticks, 3) in world axes from the run's task-axis forces (turned out of its frame)."""
    axes = list(run.info.task_axes)
    F = np.zeros((len(run), 3))
    for i, a in enumerate(axes):
        if a in ("x", "y", "z"):
            F[:, "xyz".index(a)] = run.F[:, i]
    R = _task_frame(run)
    return F if R is None else F @ R.T


def _desired_position(run: Run) -> np.ndarray:
    """The desired contact-point position (ticks, 3), world axes: the actual one with the
    task's translational coordinates (in its frame) replaced by x_d.
    """
    axes = list(run.info.task_axes)
    R = _task_frame(run)
    p = np.array(run.position, copy=True) if R is None else np.asarray(run.position) @ R
    for i, a in enumerate(axes):
        if a in ("x", "y", "z"):
            p[:, "xyz".index(a)] = run.x_d[:, i]
    return p if R is None else p @ R.T


def _replay_models(runs: Sequence[Run]) -> list[tuple[pin.Model, pin.GeometryModel]]:
    """The kinematic and visual model of each run's arm (built once per arm), each checked
    against its run: at least one tick, and q as wide as the arm has joints.

    Raises:
        RobustImpedanceError: a run without a robot source, without ticks, or whose q does
            not fit its arm (the message names the run).
    """
    built: dict[str, tuple[pin.Model, pin.GeometryModel]] = {}
    out = []
    for k, r in enumerate(runs):
        label = "the run" if k == 0 else f"compared run {k}"
        if "urdf" not in r.info.plant.robot:
            raise RobustImpedanceError(f"{label} has no robot source in its info (plant.robot); cannot draw it")
        if len(r) == 0:
            raise RobustImpedanceError(f"{label} has no tick: there is nothing to replay")
        key = json.dumps(r.info.plant.robot, sort_keys=True, default=str)
        if key not in built:
            built[key] = visual_models(RobotSource.from_dict(r.info.plant.robot))
        model = built[key][0]
        if r.q.ndim != 2 or r.q.shape[1] != model.nq:
            raise RobustImpedanceError(
                f"{label} does not fit its arm {r.info.plant.robot.get('name') or r.info.plant.robot['urdf']!r}: "
                f"q has shape {r.q.shape}, the arm has {model.nq} joints"
            )
        out.append(built[key])
    return out


def replay_scene(
    vis, run: Run, others: Sequence[Run] = (), fps: float = 30.0, force_scale: float = 0.005, play: bool = True
) -> None:
    """Draw a run (and others, translucent, beside it) into a meshcat Visualizer, as an
    animation at true speed.

    Args:
        vis: A ``meshcat.Visualizer`` (a live one, or one recording for HTML export).
        run: The run to show.
        others: Runs to overlay (e.g. the nominal controller on the same scenario).
        fps: Animation frame rate [1/s]; frames are sampled from the run at that rate.
        force_scale: Arrow length per newton [m/N].
        play: Start playing when loaded.
    """
    meshcat, _, MeshcatVisualizer = _meshcat()
    g = meshcat.geometry
    runs = [run, *others]
    models = _replay_models(runs)  # each run's own arm (a compared run may be of another)
    source = RobotSource.from_dict(run.info.plant.robot)
    anim = meshcat.animation.Animation(default_framerate=fps)
    up = scene_rotation(source.gravity)
    vis["scene"].set_transform(up)
    planar = set(list(run.info.task_axes)) <= {"x", "y"}
    points = [r.position for r in runs] + [_joint_positions(mv[0], r.q) for r, mv in zip(runs, models, strict=True)]
    frame_camera(vis, np.vstack(points), up, planar)
    # a planar arm's wall is a line in its plane: draw a strip, long in the plane, thin across
    wall_size = [0.01, 2.0, 0.3] if planar else [0.01, 1.2, 1.2]
    palette = [None, [0.9, 0.3, 0.3, 0.35], [0.3, 0.8, 0.3, 0.35], [0.3, 0.3, 0.9, 0.35]]
    t0, t_end = float(run.t[0]), max(float(r.t[-1]) for r in runs)
    frames = int(np.floor((t_end - t0) * fps)) + 1
    env = run.info.plant.environment
    if env.get("type") in ("elastic", "rigid"):
        color = 0x8888AA if env["type"] == "elastic" else 0x555566
        vis["scene/environment/wall"].set_object(
            g.Box(wall_size), g.MeshLambertMaterial(color=color, opacity=0.45, transparent=True)
        )
        vis["scene/environment/wall"].set_transform(_wall_transform(env["point"], env["normal"]))
    for k, (r, (model, visual)) in enumerate(zip(runs, models, strict=True)):
        root = f"scene/run{k}"
        viz = MeshcatVisualizer(model, None, visual)
        viz.initViewer(viewer=vis)
        robot_color = palette[k % len(palette)]
        viz.loadViewerModel(rootNodeName=f"{root}/robot", visual_color=robot_color)
        vis[f"{root}/desired"].set_object(
            g.Sphere(0.015), g.MeshLambertMaterial(color=0x22CC22, opacity=0.8, transparent=True)
        )
        vis[f"{root}/force"].set_object(g.Cylinder(1.0, 0.008), g.MeshLambertMaterial(color=0xDD2222))
        F = _world_force(r)
        p_des = _desired_position(r)
        root_vis = vis
        for i in range(frames):
            t = t0 + i / fps
            idx = min(int(np.searchsorted(r.t, t)), len(r) - 1)
            with anim.at_frame(root_vis, i) as frame:
                viz.viewer = frame
                viz.display(r.q[idx])
                frame[f"{root}/desired"].set_transform(pin.SE3(np.eye(3), p_des[idx]).homogeneous)
                T, length = _arrow_transform(r.position[idx], F[idx], force_scale)
                frame[f"{root}/force"].set_transform(T)
                frame[f"{root}/force"].set_property("scale", "vector3", [1.0, length, 1.0])
        viz.viewer = vis
        viz.display(r.q[0])
    vis.set_animation(anim, play=play, repetitions=1)


def _blob_literal(payload: bytes) -> str:
    """A shared payload as the page stores it: a mesh file's text as a JS object ``{"t": text}``
    (no base64 overhead; ``</`` escaped so that no text ends the script), else its base64.
    """
    try:
        text = payload.decode("utf-8")
    except UnicodeDecodeError:
        return f'"{base64.b64encode(payload).decode()}"'
    return '{"t": ' + json.dumps(text).replace("</", "<\\/") + "}"


#: Payloads at least this long [bytes] (mesh files) are stored once in a replay.
SHARED_PAYLOAD = 4096


def _payloads(obj: Any, out: list[bytes]) -> None:
    """The bytes and text values (a mesh file: an STL's bytes, a DAE's or OBJ's text) of a decoded
    meshcat command at least :data:`SHARED_PAYLOAD` long, as the bytes msgpack stores.
    """
    if isinstance(obj, (bytes, bytearray)):
        if len(obj) >= SHARED_PAYLOAD:
            out.append(bytes(obj))
    elif isinstance(obj, str):
        if len(obj) >= SHARED_PAYLOAD:
            out.append(obj.encode())
    elif isinstance(obj, dict):
        for value in obj.values():
            _payloads(value, out)
    elif isinstance(obj, (list, tuple)):
        for value in obj:
            _payloads(value, out)


def shared_payloads(commands: Sequence[bytes]) -> tuple[list[bytes], list[list[bytes | int]]]:
    """Meshcat's msgpack commands with each long payload (a mesh file) stored once:
    ``(blobs, pieces)``, each command the concatenation of its pieces, a bytes piece itself and
    an int piece ``blobs[i]``. The pieces are cut at the payloads' own bytes, so joining them
    gives the command back exactly.
    """
    import umsgpack  # meshcat's own msgpack (the viz extra)

    index: dict[bytes, int] = {}
    blobs: list[bytes] = []
    out: list[list[bytes | int]] = []
    for raw in commands:
        found: list[bytes] = []
        _payloads(umsgpack.unpackb(raw), found)
        pieces: list[bytes | int] = []
        at = 0
        for payload in sorted(set(found), key=raw.find):
            start = raw.find(payload, at)
            if start < 0:
                continue
            if payload not in index:
                index[payload] = len(blobs)
                blobs.append(payload)
            pieces += [raw[at:start], index[payload]]
            at = start + len(payload)
        pieces.append(raw[at:])
        out.append([p for p in pieces if not (isinstance(p, bytes) and not p)])
    return blobs, out


def export_html(
    run: Run, path: str | os.PathLike, others: Sequence[Run] = (), fps: float = 30.0, force_scale: float = 0.005
) -> Path:
    """Write a self-contained HTML replay of ``run`` (no server, no network needed).

    Returns:
        The path written (atomically).
    """
    meshcat, _, _ = _meshcat()
    window = _RecordingWindow()
    vis = meshcat.Visualizer(window=window)
    replay_scene(vis, run, others, fps=fps, force_scale=force_scale)
    viewer_js = Path(meshcat.__file__).parent / "viewer" / "dist" / "main.min.js"
    if not viewer_js.is_file():  # pragma: no cover - depends on the meshcat install
        raise MissingExtraError("meshcat (with its viewer/dist/main.min.js)", "viz")
    blobs, commands = shared_payloads(window.commands)
    blob_text = ",\n".join(_blob_literal(b) for b in blobs)
    command_text = ",\n".join(
        json.dumps([p if isinstance(p, int) else base64.b64encode(p).decode() for p in parts]) for parts in commands
    )
    title = html_lib.escape(run.info.scenario.name if run.info.scenario else "run")
    info = html_lib.escape(
        f"{title}: {run.info.controller.type}, {len(run)} ticks, "
        f"{float(run.t[-1] - run.t[0]):.2f} s. Animations panel: play, pause, scrub."
    )
    page = f"""<!DOCTYPE html>
<html>
<head><meta charset="utf-8"><title>robust_impedance replay: {title}</title>
<style>body {{ margin: 0; }} #meshcat-pane {{ width: 100vw; height: 100vh; overflow: hidden; }}
#info {{ position: absolute; left: 8px; bottom: 8px; font: 12px sans-serif; color: #eee;
background: rgba(0,0,0,0.45); padding: 4px 8px; border-radius: 4px; }}</style></head>
<body>
<div id="meshcat-pane"></div>
<div id="info">{info}</div>
<script>
{viewer_js.read_text()}
</script>
<script>
var viewer = new MeshCat.Viewer(document.getElementById("meshcat-pane"));
// Each mesh file once (a comparison's arms share them): blobs (base64, or {{t: text}} for a text
// file, its UTF-8 bytes), and the commands as pieces: a string the base64 of literal bytes, a
// number the index of a blob.
var robustImpedanceBlobs = [
{blob_text}
];
var robustImpedanceCommands = [
{command_text}
];
function robustImpedanceBytes(b64) {{
  var raw = atob(b64);
  var bytes = new Uint8Array(raw.length);
  for (var j = 0; j < raw.length; j++) bytes[j] = raw.charCodeAt(j);
  return bytes;
}}
var robustImpedanceText = new TextEncoder();
var robustImpedanceShared = robustImpedanceBlobs.map(function (b) {{
  return typeof b === "string" ? robustImpedanceBytes(b) : robustImpedanceText.encode(b.t);
}});
for (var i = 0; i < robustImpedanceCommands.length; i++) {{
  var parts = robustImpedanceCommands[i].map(function (p) {{
    return typeof p === "number" ? robustImpedanceShared[p] : robustImpedanceBytes(p);
  }});
  var size = parts.reduce(function (n, p) {{ return n + p.length; }}, 0);
  var bytes = new Uint8Array(size);
  var at = 0;
  for (var k = 0; k < parts.length; k++) {{ bytes.set(parts[k], at); at += parts[k].length; }}
  viewer.handle_command_bytearray(bytes);
}}
</script>
</body>
</html>
"""
    path = Path(path)
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RunFileError(f"cannot write the replay {path}: {exc}") from None
    write_atomically(path, lambda fh: fh.write(page.encode()))
    return path


def open_in_browser(path: str | os.PathLike) -> bool:
    """Open a file in the default web browser; False when no browser could be started (a
    headless machine: then the caller says where the file is).
    """
    try:
        return bool(webbrowser.open(Path(path).resolve().as_uri(), new=2))
    except webbrowser.Error:
        return False


class LiveViewer:
    """A simulator callback that shows the plant in a live meshcat server while it runs.

    Updates at most ``rate`` times per wall-clock second, so the simulation is not slowed
    much; without it (no ``--live``) nothing is drawn at all.
    """

    def __init__(self, plant, environment=None, open_browser: bool = True, rate: float = 30.0):
        import time

        meshcat, _, MeshcatVisualizer = _meshcat()
        if plant.source is None:
            raise RobustImpedanceError("the plant has no URDF source to draw")
        model, visual = visual_models(plant.source)
        self.vis = meshcat.Visualizer()
        if open_browser:
            self.vis.open()
        self.viz = MeshcatVisualizer(model, None, visual)
        self.viz.initViewer(viewer=self.vis)
        self.viz.loadViewerModel(rootNodeName="scene/live/robot")
        up = scene_rotation(plant.source.gravity)
        self.vis["scene"].set_transform(up)
        reach = _joint_positions(plant.model, plant.neutral()[None, :])
        frame_camera(self.vis, reach, up, set(plant.task.axes) <= {"x", "y"})
        surface = environment.surface if environment is not None else None
        if surface is not None:
            g = meshcat.geometry
            self.vis["scene/environment/wall"].set_object(
                g.Box([0.01, 1.2, 1.2]), g.MeshLambertMaterial(color=0x8888AA, opacity=0.45, transparent=True)
            )
            self.vis["scene/environment/wall"].set_transform(_wall_transform(surface.point, surface.normal))
        self._clock = time.perf_counter
        self._last = -1.0
        self._period = 1.0 / rate

    def __call__(self, t: float, q: np.ndarray) -> None:
        """Show the arm at q (n,) [rad] at time t [s]."""
        now = self._clock()
        if now - self._last >= self._period:
            self._last = now
            self.viz.display(q)


__all__ = [
    "LiveViewer",
    "export_html",
    "frame_camera",
    "open_in_browser",
    "replay_scene",
    "scene_rotation",
    "visual_models",
]
