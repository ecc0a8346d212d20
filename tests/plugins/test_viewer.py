"""Stage ``vr-viewer`` in real Chromium: the page is built by a pipeline run, opened from disk,
clicked object by object, and what it displays is read back and measured. The truth is the
scene's parameters written here (ROIs, α), never the page's own numbers."""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import cv2
import numpy as np
import pytest
import xarray as xr

from browser import open_offline
from lfgraph.cli import main
from lfgraph.model import FOCAL_STACK_VAR
from lfgraph.plugins.stage import StageContext
from lfgraph_plugins.viewer.stage import VrViewer

OBJECTS = [  # name, true α, rect [y0, y1, x0, x1] in centre-view pixels
    ("near", -1.0, [20, 70, 12, 62]),
    ("middle", 0.0, [30, 80, 76, 126]),
    ("far", 0.8, [20, 70, 140, 190]),
]
BACKGROUND_ALPHA = 1.4
SIZE = (110, 204)
CATALOG = f"""\
sources:
  scene:
    driver: synthetic-scene
    args:
      views: 9
      size: {list(SIZE)}
      nearer: smaller-alpha
      background: {{alpha: {BACKGROUND_ALPHA}}}
      objects: {json.dumps([{"name": n, "alpha": a, "rect": r} for n, a, r in OBJECTS])}
"""
PIPELINE = """\
catalog: catalog.yaml
workdir: work
stages:
  stack: {plugin: focal-stack, inputs: {lf: source}, params: {alpha: {start: -1.6, stop: 1.6, step: 0.2}}}
  search: {plugin: alpha-search, inputs: {lf: source}}
  depth: {plugin: depth-map, inputs: {lf: source, stack: stack}}
  viewer: {plugin: vr-viewer, inputs: {images: stack, depth: depth, search: search}}
"""
IWER_ENV = "LFGRAPH_IWER"
IWER_DEFAULT = Path.home() / ".cache" / "lfgraph-npm" / "node_modules" / "iwer" / "build" / "iwer.js"


@pytest.fixture(scope="module")
def viewer_page(tmp_path_factory):
    root = tmp_path_factory.mktemp("viewer")
    (root / "catalog.yaml").write_text(CATALOG)
    (root / "pipeline.yaml").write_text(PIPELINE)
    assert main(["run", str(root / "pipeline.yaml"), "--no-progress"]) == 0
    page = root / "work" / "scene" / "viewer.files" / "index.html"
    assert page.exists()
    return page


def _open(chromium, page_path, **kw):
    page = open_offline(chromium, page_path, **kw)
    page.page.wait_for_selector("body[data-ready='1']", timeout=30_000)
    return page


def _displayed(page) -> np.ndarray:
    png = page.page.locator("#view").screenshot(type="png")
    bgr = cv2.imdecode(np.frombuffer(png, np.uint8), cv2.IMREAD_COLOR)
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY).astype(np.float64)


def _tenengrad(gray: np.ndarray, rect) -> float:
    y0, y1, x0, x1 = rect
    win = gray[y0 + 4 : y1 - 4, x0 + 4 : x1 - 4]  # inside the object whatever its parallax
    gx = cv2.Sobel(win, cv2.CV_64F, 1, 0, ksize=3)[1:-1, 1:-1]
    gy = cv2.Sobel(win, cv2.CV_64F, 0, 1, ksize=3)[1:-1, 1:-1]
    return float(np.mean(gx**2 + gy**2))


def _click_scene_pixel(page, x: float, y: float) -> None:
    box = page.page.locator("#view").bounding_box()
    pan = page.page.evaluate("() => lfgraphViewer.state.pan")
    page.page.mouse.click(box["x"] + (x - pan) + 0.5, box["y"] + y + 0.5)


def test_click_each_object_makes_it_the_sharpest(chromium, viewer_page):
    page = _open(chromium, viewer_page)
    shown = page.page.locator("#view").bounding_box()
    assert (round(shown["width"]), round(shown["height"])) == (SIZE[1], SIZE[0])  # 1:1 scene pixels
    sharp = np.zeros((len(OBJECTS), len(OBJECTS)))  # [clicked, measured]
    for k, (name, alpha, (y0, y1, x0, x1)) in enumerate(OBJECTS):
        _click_scene_pixel(page, (x0 + x1) / 2, (y0 + y1) / 2)
        status = page.page.inner_text("#status")
        assert status.startswith(f"{name}: α"), status
        state = page.page.evaluate("() => lfgraphViewer.state")
        assert state["object"] == name and abs(state["alpha"] - alpha) < 0.05, state
        gray = _displayed(page)
        sharp[k] = [_tenengrad(gray, rect) for _, _, rect in OBJECTS]
    # each object's sharpness relative to its own mean over the displayed states: the clicked
    # object is the sharpest of all objects in what is displayed after its click
    relative = sharp / sharp.mean(axis=0, keepdims=True)
    print("relative Tenengrad [clicked, object]:\n", np.round(relative, 2))
    assert list(np.argmax(relative, axis=1)) == list(range(len(OBJECTS)))
    assert list(np.argmax(sharp, axis=0)) == list(range(len(OBJECTS)))  # and each object peaks at its own click
    # off the objects: the per-pixel α map decides (background α from the scene parameters)
    _click_scene_pixel(page, 100, 100)
    state = page.page.evaluate("() => lfgraphViewer.state")
    assert state["object"] is None and abs(state["alpha"] - BACKGROUND_ALPHA) < 0.1, state
    level = page.page.evaluate("() => lfgraphViewer.scene.levels[lfgraphViewer.state.level].alpha")
    assert abs(level - BACKGROUND_ALPHA) <= 0.1 + 1e-9
    # +/- step through the depth images
    before = page.page.evaluate("() => lfgraphViewer.state.level")
    page.page.keyboard.press("-")
    assert page.page.evaluate("() => lfgraphViewer.state.level") == before - 1
    page.page.keyboard.press("+")
    page.page.keyboard.press("+")
    assert page.page.evaluate("() => lfgraphViewer.state.level") == before + 1
    assert page.problems() == []  # no console error, no request outside file://


def test_arrow_keys_pan_a_scene_wider_than_the_window(chromium, viewer_page):
    page = _open(chromium, viewer_page, width=150, height=400)
    width = page.page.evaluate("() => document.getElementById('view').width")
    assert width < SIZE[1]
    first = _displayed(page)
    page.page.keyboard.press("ArrowRight")
    pan = page.page.evaluate("() => lfgraphViewer.state.pan")
    assert pan > 0
    moved = _displayed(page)
    # the display moved by `pan` scene pixels: its left part is the old display shifted
    assert np.abs(moved[:, : width - pan] - first[:, pan:]).mean() < 1.0
    assert page.problems() == []


def _iwer_bundle() -> Path:
    path = Path(os.environ.get(IWER_ENV, IWER_DEFAULT))
    if not path.exists():
        msg = f"iwer WebXR emulator not found at {path} (npm install iwer; set {IWER_ENV})"
        if os.environ.get("CI"):
            pytest.fail(msg)
        pytest.skip(msg)
    return path


def _quat_from_minus_z(d):
    """Unit quaternion (x, y, z, w) turning the −z axis onto direction ``d`` (independent formula)."""
    a = np.array([0.0, 0.0, -1.0])
    d = np.asarray(d, float) / np.linalg.norm(d)
    axis = np.cross(a, d)
    s = np.linalg.norm(axis)
    angle = math.atan2(s, float(a @ d))
    axis = axis / s if s > 1e-12 else np.array([0.0, 1.0, 0.0])
    return [*(axis * math.sin(angle / 2)), math.cos(angle / 2)]


def test_webxr_select_at_an_object_refocuses_on_it(chromium, viewer_page):
    page = _open(chromium, viewer_page)
    page.page.add_init_script(path=str(_iwer_bundle()))
    page.page.add_init_script(
        "window.__xrdevice = new IWER.XRDevice(IWER.metaQuest3); window.__xrdevice.installRuntime({forceInstall: true});"
    )
    page.page.reload(wait_until="load")
    page.page.wait_for_selector("body[data-ready='1']", timeout=30_000)
    page.page.wait_for_selector("#enter-vr:not([hidden])", timeout=30_000)
    page.page.click("#enter-vr")
    page.page.wait_for_function("() => lfgraphViewer.state.xr && (lfgraphViewer.state.xrFrames || 0) > 3", timeout=30_000)
    scene = page.page.evaluate("() => ({f: lfgraphViewer.scene.focal_px, cx: lfgraphViewer.scene.cx,"
                               " cy: lfgraphViewer.scene.cy, r: lfgraphViewer.radius,"
                               " c: [__xrdevice.position.x, __xrdevice.position.y, __xrdevice.position.z]})")
    # the controller sits at the headset (device coordinates), on the cylinder's axis.
    # The single capture is a pinhole image: column x is at azimuth atan((x − cx)/f) (30.4° FOV)
    assert scene["f"] == pytest.approx((SIZE[1] / 2) / math.tan(math.radians(30.4) / 2))
    for name, alpha, (y0, y1, x0, x1) in [OBJECTS[2], OBJECTS[0], OBJECTS[1]]:
        x, y = (x0 + x1) / 2, (y0 + y1) / 2
        theta = math.atan((x - scene["cx"]) / scene["f"])
        height = -(y - scene["cy"]) * math.cos(theta) / scene["f"]  # per unit radius
        direction = [math.sin(theta), height, -math.cos(theta)]
        q = _quat_from_minus_z(direction)
        before = page.page.evaluate("() => lfgraphViewer.state.selects")
        page.page.evaluate(
            "([c, q]) => { const r = __xrdevice.controllers.right; r.position.set(c[0], c[1], c[2]);"
            " r.quaternion.set(q[0], q[1], q[2], q[3]); r.updateButtonValue('trigger', 1); }",
            [scene["c"], q],
        )
        page.page.wait_for_function(f"() => lfgraphViewer.state.selects > {before}", timeout=10_000)
        page.page.evaluate("() => __xrdevice.controllers.right.updateButtonValue('trigger', 0)")
        page.page.wait_for_timeout(100)  # let the release frame pass before the next press
        state = page.page.evaluate("() => lfgraphViewer.state")
        hit = state["lastSelect"]
        assert abs(hit[0] - x) < 1.0 and abs(hit[1] - y) < 1.0, (name, hit)
        assert state["object"] == name and abs(state["alpha"] - alpha) < 0.05, state
        assert page.page.evaluate("() => lfgraphViewer.scene.levels[lfgraphViewer.state.level].object") == name
    assert page.problems() == []


def test_viewer_without_depth_images_names_the_store(tmp_path):
    empty = xr.Dataset({"alpha_map": (("y", "x"), np.zeros((4, 4), np.float32))}, attrs={"lfgraph:stage": "depth-map"})
    ctx = StageContext(capture="scene", node="viewer", artifact_dir=tmp_path / "viewer.files")
    with pytest.raises(ValueError, match=r"capture 'scene'.*input 'images' \(the depth-map store of 'scene'\) holds no depth images"):
        VrViewer().run({"images": empty}, VrViewer.Params(), ctx)
    assert not (tmp_path / "viewer.files" / "index.html").exists()


def test_nan_depth_map_is_an_error(tmp_path):
    stack = xr.Dataset({FOCAL_STACK_VAR: (("alpha", "y", "x", "channel"), np.full((2, 4, 4, 3), 0.5, np.float32))},
                       coords={"alpha": [0.0, 0.5]})
    depth = xr.Dataset({"alpha_map": (("y", "x"), np.full((4, 4), np.nan, np.float32))},
                       attrs={"lfgraph:stage": "depth-map"})
    ctx = StageContext(capture="scene", node="viewer", artifact_dir=tmp_path / "viewer.files")
    with pytest.raises(ValueError, match=r"the α map of input 'depth' \(the depth-map store of 'scene'\) holds 16 NaN"):
        VrViewer().run({"images": stack, "depth": depth}, VrViewer.Params(), ctx)
    assert not (tmp_path / "viewer.files" / "index.html").exists()


def test_distance_from_a_depth_calibration_is_shown(chromium, tmp_path):
    rng = np.random.default_rng(0)
    stack = xr.Dataset({FOCAL_STACK_VAR: (("alpha", "y", "x", "channel"), rng.random((3, 40, 60, 3)).astype(np.float32))},
                       coords={"alpha": [-0.5, 0.0, 0.5]})
    a, b, z0 = 2.0, 150.0, 18.8  # α(z) = a − b/(z − z0), z in mm (a depth calibration's model)
    amap = np.full((40, 60), -0.5, np.float32)
    amap[:, 30:] = 0.5
    depth = xr.Dataset({"alpha_map": (("y", "x"), amap)},
                       attrs={"lfgraph:stage": "depth-map", "depth_map": {"distance_model": {"a": a, "b": b, "z0_mm": z0}}})
    ctx = StageContext(capture="cal", node="viewer", artifact_dir=tmp_path / "viewer.files")
    VrViewer().run({"images": stack, "depth": depth}, VrViewer.Params(), ctx)
    page = _open(chromium, tmp_path / "viewer.files" / "index.html")
    for x, alpha in ((10, -0.5), (50, 0.5)):
        _click_scene_pixel(page, x, 20)
        state = page.page.evaluate("() => lfgraphViewer.state")
        assert state["alpha"] == pytest.approx(alpha, abs=1e-4)
        z = z0 + b / (a - alpha)  # the inverse, written here
        assert state["distance_mm"] == pytest.approx(z, abs=0.05)
        assert f"≈ {z / 10:.1f} cm" in page.page.inner_text("#status")
    assert page.problems() == []


def test_viewer_on_a_node_without_depth_images_fails_its_node_only(viewer_page, capsys):
    root = viewer_page.parents[3]  # the module's pipeline folder: its stores are reused
    (root / "bad.yaml").write_text(PIPELINE.replace("viewer: {plugin: vr-viewer, inputs: {images: stack,",
                                                    "badview: {plugin: vr-viewer, inputs: {images: depth,"))
    capsys.readouterr()
    assert main(["run", str(root / "bad.yaml"), "--no-progress"]) == 1
    out = capsys.readouterr()
    text = out.out + out.err
    assert "scene/badview" in text and "holds no depth images" in text and "depth-map store of 'scene'" in text, text
    assert not (root / "work" / "scene" / "badview.zarr").exists()
    assert not (root / "work" / "scene" / "badview.files" / "index.html").exists()
