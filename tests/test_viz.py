"""Meshcat replays: the HTML export holds the scene and the animation, renders in a real
headless browser with no network, and replays a Run from disk."""

import base64
import json
import shutil
import subprocess
import tempfile
from collections import Counter
from pathlib import Path

import numpy as np
import pytest

umsgpack = pytest.importorskip("umsgpack")

from robust_impedance.loop.simulation import Run  # noqa: E402
from robust_impedance.studies.scenarios import run_scenario  # noqa: E402
from robust_impedance.viz.meshcat import export_html  # noqa: E402


@pytest.fixture(scope="module")
def short_run(tmp_path_factory):
    run = run_scenario("paper_elastic", duration=0.5, progress=False)
    path = run.save(tmp_path_factory.mktemp("runs") / "elastic.npz")
    return path


def _pieces(html: str):
    """A replay's shared blobs and its commands as pieces (the page's two arrays)."""
    text = html[html.index("var robustImpedanceBlobs = [") :]
    text = text[text.index("[") : text.index("\n];") + 2]
    blobs = [base64.b64decode(b) if isinstance(b, str) else b["t"].encode() for b in json.loads(text)]
    text = html[html.index("var robustImpedanceCommands = [") :]
    text = text[text.index("[") : text.index("\n];") + 2]
    return blobs, json.loads(text)


def _commands(html: str):
    """The commands as the page's script joins them (a number a blob's index, a string literal bytes)."""
    blobs, commands = _pieces(html)
    joined = [b"".join(blobs[p] if isinstance(p, int) else base64.b64decode(p) for p in parts) for parts in commands]
    return [umsgpack.unpackb(c) for c in joined]


def test_html_holds_scene_and_animation(short_run, tmp_path):
    run = Run.load(short_run)  # replay from disk, no re-simulation
    html = export_html(run, tmp_path / "replay.html").read_text()
    assert "MeshCat.Viewer" in html and "http://" not in html.split("<script>", 1)[0]
    cmds = _commands(html)
    kinds = [c["type"] for c in cmds]
    assert kinds.count("set_object") >= 5  # robot links, wall, marker, arrow
    paths = [c["path"] for c in cmds if c["type"] == "set_object"]
    assert any("environment/wall" in p for p in paths) and any("run0/force" in p for p in paths)
    anim = [c for c in cmds if c["type"] == "set_animation"]
    assert len(anim) == 1
    clips = anim[0]["animations"]
    tracks = {(a["path"], t["name"]) for a in clips for t in a["clip"]["tracks"]}
    assert any(p.endswith("run0/force") and name == ".scale" for p, name in tracks)
    # true speed: 30 frames per second over the run's 0.5 s
    keys = clips[0]["clip"]["tracks"][0]["keys"]
    assert clips[0]["clip"]["fps"] == 30 and len(keys) == 16
    # the arrow grows with the contact force
    force = next(a for a in clips if a["path"].endswith("run0/force"))
    scale = next(t for t in force["clip"]["tracks"] if t["name"] == ".scale")
    lengths = [k["value"][1] for k in scale["keys"]]
    assert lengths[-1] > 10 * max(lengths[0], 1e-6)


def test_side_by_side_comparison(short_run, tmp_path):
    run = Run.load(short_run)
    other = run_scenario("paper_elastic", "nominal", duration=0.5, progress=False)
    cmds = _commands(export_html(run, tmp_path / "cmp.html", others=[other]).read_text())
    roots = {
        c["path"].split("/")[3] for c in cmds if c["type"] == "set_object" and c["path"].startswith("/meshcat/scene/")
    }
    assert {"run0", "run1"} <= roots
    translucent = [c for c in cmds if c["type"] == "set_object" and "/run1/robot" in c["path"]]
    assert translucent and all(c["object"]["materials"][0].get("transparent") for c in translucent)


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        path = shutil.which(name)
        if path:
            return path
    return None


def _screenshot(browser: str, page: Path, shot: Path) -> np.ndarray:
    """A headless Chromium's picture of a local page, no network (640 x 480, RGB)."""
    from PIL import Image

    args = [
        browser,
        "--headless",
        "--no-sandbox",
        "--disable-gpu",
        "--use-gl=swiftshader",
        "--enable-unsafe-swiftshader",
        "--disable-quic",
        "--no-first-run",
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--proxy-server=127.0.0.1:9",
        f"--user-data-dir={tempfile.mkdtemp()}",
        "--window-size=640,480",
        "--virtual-time-budget=4000",
    ]
    subprocess.run(
        args + [f"--screenshot={shot}", page.resolve().as_uri()], timeout=180, check=True, capture_output=True
    )
    return np.asarray(Image.open(shot).convert("RGB"), dtype=float)


def test_renders_in_headless_chromium(short_run, tmp_path):
    """A real browser loads the HTML from a file, with no network, and draws the scene."""
    browser = _chromium()
    if browser is None:
        pytest.skip("no Chromium on this machine (.ci/run installs Debian's chromium)")
    html = export_html(Run.load(short_run), tmp_path / "replay.html")
    img = _screenshot(browser, html, tmp_path / "shot.png")
    assert img.shape[:2] == (480, 640)
    assert img.std() > 10.0  # not blank
    # the robot (dark links, orange link 2) is drawn: many distinct colours, not only a gradient
    colours = {tuple(c) for c in (img[::4, ::4] // 16).reshape(-1, 3).astype(int)}
    assert len(colours) > 20
    # and a blank page renders as blank with the same browser call (the check can fail)
    blank = tmp_path / "blank.html"
    blank.write_text("<html><body style='background:#fff'></body></html>")
    assert _screenshot(browser, blank, tmp_path / "blank.png").std() < 1.0


def test_a_comparison_of_mesh_arms_renders_from_its_shared_meshes(tmp_path):
    """The page's script joins each command from its pieces and the shared mesh files: two
    Panda arms are drawn (a page whose meshes did not load shows the floor and the wall only)."""
    browser = _chromium()
    if browser is None:
        pytest.skip("no Chromium on this machine (.ci/run installs Debian's chromium)")
    run = run_scenario("panda_wall", duration=0.03, progress=False)
    both = _screenshot(browser, export_html(run, tmp_path / "two.html", others=[run]), tmp_path / "two.png")
    page = (tmp_path / "two.html").read_text()
    broken = tmp_path / "broken.html"  # the same page with its mesh files emptied
    start = page.index("var robustImpedanceBlobs = [")
    end = page.index("var robustImpedanceCommands = [")
    broken.write_text(page[:start] + "var robustImpedanceBlobs = [];\n" + page[end:])
    bare = _screenshot(browser, broken, tmp_path / "broken.png")
    assert np.abs(both - bare).mean() > 1.0  # the arms' meshes are what differs


def test_mesh_arm_replay_holds_its_meshes(tmp_path):
    """A mesh-based arm from example-robot-data (the Panda) replays with its meshes inline."""
    run = run_scenario("panda_wall", duration=0.03, progress=False)
    html = export_html(run, tmp_path / "panda.html").read_text()
    cmds = _commands(html)
    objects = [c for c in cmds if c["type"] == "set_object"]
    meshes = [c["object"]["object"] for c in objects if c["object"]["object"].get("type") == "_meshfile_object"]
    assert len(meshes) >= 8  # the links' visual meshes (.dae), their data embedded
    assert all(len(m.get("data", "")) > 1000 and m.get("format") for m in meshes)
    assert "package://" not in html
    assert any(c["type"] == "set_animation" for c in cmds)


def test_without_meshcat_the_view_says_which_extra(monkeypatch, short_run, tmp_path, capsys):
    import sys

    from robust_impedance import MissingExtraError
    from robust_impedance.cli import main

    monkeypatch.setitem(sys.modules, "meshcat", None)  # as if not installed
    with pytest.raises(MissingExtraError, match=r"robust_impedance\[viz\]"):
        export_html(Run.load(short_run), tmp_path / "x.html")
    assert main(["view", str(short_run), "--no-browser"]) == 2
    assert "robust_impedance[viz]" in capsys.readouterr().err
    # everything else still works
    assert run_scenario("paper_elastic", duration=0.01, progress=False).status == "completed"


def test_scene_upright_and_camera_framed(short_run, tmp_path):
    """The paper's arm has gravity along -y: the replay turns its world so gravity points down
    in meshcat, and aims the camera at the run across the arm's plane."""
    from robust_impedance.viz.meshcat import scene_rotation

    R = scene_rotation([0.0, -9.81, 0.0])[:3, :3]
    np.testing.assert_allclose(R @ [0.0, -1.0, 0.0], [0.0, 0.0, -1.0], atol=1e-12)
    np.testing.assert_allclose(R @ R.T, np.eye(3), atol=1e-12)
    np.testing.assert_allclose(scene_rotation([0.0, 0.0, -9.81]), np.eye(4))
    for g in ([0.0, 0.0, 9.81], [3.0, -1.0, 2.0]):
        Rg = scene_rotation(g)[:3, :3]
        np.testing.assert_allclose(Rg @ (np.array(g) / np.linalg.norm(g)), [0.0, 0.0, -1.0], atol=1e-12)
    cmds = _commands(export_html(Run.load(short_run), tmp_path / "r.html").read_text())
    scene = next(c for c in cmds if c["type"] == "set_transform" and c["path"] == "/meshcat/scene")
    np.testing.assert_allclose(np.array(scene["matrix"]).reshape(4, 4).T[:3, :3], R, atol=1e-12)
    cam = next(c for c in cmds if c["type"] == "set_property" and c["path"] == "/Cameras/default/rotated/<object>")
    x, y_up, z = cam["value"]
    assert z > 1.0 and abs(x) < 1e-9 and 0 < y_up < z  # in front of the arm's plane, a little above


def test_the_comparison_pairs_colour_with_controller_and_line_style_with_plant(tmp_path):
    """One colour per controller, one line style per plant, the legend outside the data."""
    import matplotlib

    matplotlib.use("Agg")
    import importlib

    import robust_impedance as ri

    figs = importlib.import_module("robust_impedance.viz.figures")  # the module (ri.viz.figures is the function)

    runs = {k: v for k, v in ri.scenarios.compare_runs("paper_elastic", duration=0.05) if k.startswith("vsmrc/")}
    seen = {}
    real_save = figs._save

    def keep(fig, path):
        seen["fig"] = fig
        return real_save(fig, path)

    figs._save = keep
    try:
        figs.comparison_figure(runs, tmp_path)
    finally:
        figs._save = real_save
    lines = seen["fig"].axes[0].get_lines()
    by = {(line.get_color(), line.get_linestyle()) for line in lines}
    assert len(by) == 2 and len({c for c, _ in by}) == 1 and {s for _, s in by} == {"-", "--"}
    legend = seen["fig"].axes[0].get_legend()
    assert legend is not None and legend.get_bbox_to_anchor().x0 > seen["fig"].axes[0].bbox.x1 - 1


def test_a_comparison_replay_stores_each_mesh_once(tmp_path):
    """Two Panda arms side by side: every mesh file is one blob, the page's commands join back
    to meshcat's own, byte for byte, and the page is not much bigger than one arm's."""
    import meshcat

    from robust_impedance.viz.meshcat import _RecordingWindow, replay_scene, shared_payloads

    run = run_scenario("panda_wall", duration=0.03, progress=False)
    one = export_html(run, tmp_path / "one.html").stat().st_size
    page = export_html(run, tmp_path / "two.html", others=[run]).read_text()
    blobs, commands = _pieces(page)
    assert len(blobs) >= 8 and len(set(blobs)) == len(blobs)
    uses = [p for parts in commands for p in parts if isinstance(p, int)]
    counts = Counter(uses)  # each mesh in both arms (the fingers share one)
    assert sorted(counts) == list(range(len(blobs))) and all(n % 2 == 0 for n in counts.values())
    window = _RecordingWindow()
    replay_scene(meshcat.Visualizer(window=window), run, [run])
    shared, pieces = shared_payloads(window.commands)
    assert [b"".join(shared[p] if isinstance(p, int) else p for p in parts) for parts in pieces] == window.commands
    assert len(page) < 1.25 * one


def test_the_narrowing_figure_draws_the_intervals_that_narrowed(tmp_path):
    from robust_impedance.studies.narrowing import NarrowingHistory
    from robust_impedance.viz.figures import narrowing_figure

    t = np.array([0.0, 0.1, 0.2])
    lo = np.array([[0.0, -1.0], [0.5, -1.0], [0.9, -1.0]])
    hi = np.array([[2.0, 1.0], [1.5, 1.0], [1.1, 1.0]])
    history = NarrowingHistory(("m", "c"), t, lo, hi, (), np.array([0, 2, 4]))
    path = narrowing_figure(history, tmp_path / "narrowing.png", truth=np.array([1.0, 0.0]))
    assert path.is_file() and path.stat().st_size > 5000
    lo_m, hi_m = history.interval("m")
    assert lo_m[-1] == 0.9 and hi_m[-1] == 1.1
    with pytest.raises(Exception, match="no coordinate"):
        history.interval("I")
