"""Stage ``vr-viewer`` in real Chromium: the page is built by a pipeline run, opened from disk,
clicked object by object, and what it displays is read back and measured. The truth is the
scene's parameters written here (ROIs, α), never the page's own numbers."""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest
import xarray as xr

from browser import open_offline
from viewer_screen import (XR_DEVICE, XR_FOVY, boxes, click_scene_pixel, client_point, display, iwer_bundle,
                           level_errors, quat_from_minus_z, xr_framebuffer, xr_scene_coordinates)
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
captures:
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
  viewer: {plugin: vr-viewer, inputs: {images: stack, depth: depth, search: search}, params: {quality: 100}}
"""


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


def _stack_levels(root) -> tuple[np.ndarray, list[np.ndarray]]:
    """The focal-stack store's slices (the viewer's input, upstream of it) as display images."""
    stack = xr.open_zarr(root / "work" / "scene" / "stack.zarr")
    return np.asarray(stack["alpha"].values, float), [display(s) for s in stack[FOCAL_STACK_VAR].values]


def test_click_each_object_displays_its_own_depth_image(chromium, viewer_page):
    alphas, levels = _stack_levels(viewer_page.parents[3])
    page = _open(chromium, viewer_page, width=900, height=520)
    b = boxes(page)
    # scaled to the window: the scene fills the stage's height, not its native 110 px
    assert b["canvas"][3] == pytest.approx(b["stage"][3], abs=0.5)
    assert b["canvas"][3] > 2 * SIZE[0]
    assert b["canvas"][2] / b["canvas"][3] == pytest.approx(SIZE[1] / SIZE[0], rel=1e-3)
    for name, alpha, (y0, y1, x0, x1) in OBJECTS:
        click_scene_pixel(page, (x0 + x1) // 2, (y0 + y1) // 2, SIZE)
        status = page.page.inner_text("#status")
        assert status.startswith(f"{name}: α"), status
        err = level_errors(page, levels, SIZE)
        best = int(np.argmin(err))
        own = level_errors(page, levels, SIZE, rect=[y0 + 4, y1 - 4, x0 + 4, x1 - 4])  # where focus differs most
        print(f"{name}: displayed ≈ stack slice α {alphas[best]:+.1f}; |err| whole {np.round(np.sort(err)[:3], 2)},"
              f" on the object {np.round(np.sort(own)[:3], 2)} (best, next, third)")
        # the displayed image is the slice at the object's true α (the scene's parameter), on the
        # whole visible scene and on the object, where it is clearly closer than its neighbours ±0.2
        assert abs(alphas[best] - alpha) < 1e-6, (name, alphas[best], np.round(err, 2))
        assert abs(alphas[int(np.argmin(own))] - alpha) < 1e-6, (name, np.round(own, 2))
        assert own.min() < 0.8 * np.sort(own)[1], np.round(own, 2)
    # off the objects the per-pixel α map decides: the background's α 1.4, its slice displayed
    click_scene_pixel(page, 100, 100, SIZE)
    err = level_errors(page, levels, SIZE)
    assert abs(alphas[int(np.argmin(err))] - BACKGROUND_ALPHA) < 1e-6, np.round(err, 2)
    # +/- step through the depth images: the displayed image follows
    page.page.keyboard.press("-")
    err = level_errors(page, levels, SIZE)
    assert abs(alphas[int(np.argmin(err))] - (BACKGROUND_ALPHA - 0.2)) < 1e-6, np.round(err, 2)
    assert page.problems() == []  # no console error, no request outside file://


def test_the_alpha_map_is_probed_on_textured_regions(chromium, viewer_page, tmp_path):
    """Without object ROIs every click reads the depth-map store's α map: near each object's
    edges (inside and just outside) the α is the scene's, at a scale the page chose and after
    panning to reach the far object."""
    root = viewer_page.parents[3]
    stack = xr.open_zarr(root / "work" / "scene" / "stack.zarr").load()
    depth = xr.open_zarr(root / "work" / "scene" / "depth.zarr").load()
    ctx = StageContext(capture="scene", node="viewer", artifact_dir=tmp_path / "viewer.files")
    VrViewer().run({"images": stack, "depth": depth}, VrViewer.Params(objects_from="none"), ctx)
    page = _open(chromium, tmp_path / "viewer.files" / "index.html", width=420, height=420)
    m = 5  # px inside / outside an edge: textured, clear of the occlusion boundary's blur
    probes = []
    for _, alpha, (y0, y1, x0, x1) in OBJECTS:
        yc, xc = (y0 + y1) // 2, (x0 + x1) // 2
        probes += [(x0 + m, yc, alpha), (x1 - 1 - m, yc, alpha), (xc, y0 + m, alpha), (xc, y1 - 1 - m, alpha),
                   (xc, y0 - m, BACKGROUND_ALPHA), (xc, y1 - 1 + m, BACKGROUND_ALPHA)]
    probes += [(x0 - m, 100, BACKGROUND_ALPHA) for _, _, (_, _, x0, _) in OBJECTS[1:]]
    n = len(probes)
    for _ in range(20):  # pan right until every probe has been clicked
        sl, _, sw, _ = boxes(page)["stage"]
        for x, y, truth in list(probes):
            cx, _ = client_point(page, x + 0.5, y + 0.5, SIZE)
            if sl + 2 <= cx < sl + sw - 2:
                click_scene_pixel(page, x, y, SIZE)
                state = page.page.evaluate("() => lfgraphViewer.state")
                assert state["object"] is None and abs(state["alpha"] - truth) < 0.15, ((x, y), truth, state)
                probes.remove((x, y, truth))
        if not probes:
            break
        page.page.keyboard.press("ArrowRight")
    assert not probes and n == 20
    assert page.problems() == []


def _unique_alpha(size) -> np.ndarray:
    """An α map whose every pixel holds its own value: the lookup must hit the exact pixel."""
    h, w = size
    return (-0.5 + np.arange(h * w).reshape(h, w) / (h * w - 1)).astype(np.float32)


def test_click_after_panning_hits_the_scene_pixel_at_any_scale(chromium, tmp_path):
    size = (48, 160)
    rng = np.random.default_rng(1)
    alphas = [-0.5, -0.25, 0.0, 0.25, 0.5]
    # per-pixel grey noise: the levels tell apart at every pixel (grey: no JPEG chroma subsampling)
    linear = np.repeat(rng.random((len(alphas), *size, 1)), 3, -1).astype(np.float32)
    stack = xr.Dataset({FOCAL_STACK_VAR: (("alpha", "y", "x", "channel"), linear)}, coords={"alpha": alphas})
    amap = _unique_alpha(size)
    depth = xr.Dataset({"alpha_map": (("y", "x"), amap)}, attrs={"lfgraph:stage": "depth-map"})
    ctx = StageContext(capture="pan", node="viewer", artifact_dir=tmp_path / "viewer.files")
    VrViewer().run({"images": stack, "depth": depth}, VrViewer.Params(quality=100), ctx)
    levels = [display(img) for img in linear]
    page = _open(chromium, tmp_path / "viewer.files" / "index.html", width=430, height=330, device_scale_factor=2)
    step = float(amap.max() - amap.min()) / 65534  # the page's uint16 quantisation of the α map

    def probe(points):
        for x, y in points:
            click_scene_pixel(page, x, y, size)
            got = page.page.evaluate("() => lfgraphViewer.state.alpha")
            assert got == pytest.approx(float(amap[y, x]), abs=step), ((x, y), got, float(amap[y, x]))
        # the displayed image is the level nearest the last α (every pixel of it, at this scale)
        err = level_errors(page, levels, size)
        want = int(np.argmin([abs(a - float(amap[y, x])) for a in alphas]))
        assert int(np.argmin(err)) == want and err[want] < 0.3 * np.sort(err)[1], np.round(err, 1)

    def visible_columns():
        b = boxes(page)
        (cl, _, cw, _), (sl, _, sw, _) = b["canvas"], b["stage"]
        k = size[1] / cw
        return max(0, int(np.ceil((sl - cl) * k))), min(size[1], int(np.floor((sl + sw - cl) * k))) - 1

    b0 = boxes(page)
    scale = b0["canvas"][3] / size[0]
    assert b0["canvas"][2] > b0["stage"][2] + 100 and abs(scale - round(scale)) > 0.05, b0  # pans; a fractional scale
    lo, hi = visible_columns()
    probe([(lo, 0), (hi, size[0] - 1), ((lo + hi) // 2, 17)])
    # keys: the canvas moves left on screen; the clicks follow it
    page.page.keyboard.press("ArrowRight")
    page.page.keyboard.press("ArrowRight")
    b1 = boxes(page)
    assert b1["canvas"][0] < b0["canvas"][0] - 20
    lo, hi = visible_columns()
    probe([(lo, 3), (hi, 40), ((lo + hi) // 2, 25)])
    # drag: the scene follows the pointer, the drag itself refocuses nothing
    before = page.page.evaluate("() => lfgraphViewer.state.alpha")
    sl, st, sw, sh = b1["stage"]
    page.page.mouse.move(sl + 30, st + sh / 2)
    page.page.mouse.down()
    page.page.mouse.move(sl + 90, st + sh / 2, steps=5)
    page.page.mouse.up()
    b2 = boxes(page)
    assert b2["canvas"][0] == pytest.approx(b1["canvas"][0] + 60, abs=1.0)  # dragged right: back by 60 px
    assert page.page.evaluate("() => lfgraphViewer.state.alpha") == before
    lo, hi = visible_columns()
    probe([(lo, 10), (hi, 47), ((lo + hi) // 2, 1)])
    page.page.keyboard.press("End")
    lo, hi = visible_columns()
    assert hi == size[1] - 1
    probe([(size[1] - 1, size[0] - 1), (lo, 0)])
    # another window size: another scale, the same exact mapping
    page.page.set_viewport_size({"width": 610, "height": 470})
    page.page.wait_for_function(f"() => document.getElementById('view').getBoundingClientRect().height"
                                f" > 1.2 * {b0['canvas'][3]}")
    lo, hi = visible_columns()
    probe([(lo, 5), (hi, 30)])
    assert page.problems() == []


def test_webxr_select_refocuses_and_the_headset_shows_that_depth_image(chromium, viewer_page):
    alphas, levels = _stack_levels(viewer_page.parents[3])
    page = _open(chromium, viewer_page, width=960, height=640)
    page.page.add_init_script(path=str(iwer_bundle()))
    page.page.add_init_script(XR_DEVICE)
    page.page.reload(wait_until="load")
    page.page.wait_for_selector("body[data-ready='1']", timeout=30_000)
    page.page.wait_for_selector("#enter-vr:not([hidden])", timeout=30_000)
    page.page.click("#enter-vr")
    page.page.wait_for_function("() => lfgraphViewer.state.xr && (lfgraphViewer.state.xrFrames || 0) > 3", timeout=30_000)
    dev = page.page.evaluate("() => ({c: [__xrdevice.position.x, __xrdevice.position.y, __xrdevice.position.z],"
                             " q: [__xrdevice.quaternion.x, __xrdevice.quaternion.y, __xrdevice.quaternion.z,"
                             " __xrdevice.quaternion.w], stereo: __xrdevice.stereoEnabled, fovy: __xrdevice.fovy, ipd: __xrdevice.ipd})")
    assert not dev["stereo"] and dev["fovy"] == pytest.approx(XR_FOVY) and np.allclose(dev["q"], [0, 0, 0, 1])
    # the single capture is a pinhole image: column x is at azimuth atan((x − cx)/f) (30.4° FOV)
    f, cx, cy = (SIZE[1] / 2) / math.tan(math.radians(30.4) / 2), (SIZE[1] - 1) / 2, (SIZE[0] - 1) / 2
    radius = page.page.evaluate("() => lfgraphViewer.radius")
    fb = xr_framebuffer(page)
    mx, my = (a.astype(np.float32) for a in xr_scene_coordinates(fb.shape[:2], eye_x=-dev["ipd"] / 2, fovy=XR_FOVY,
                                                                  f=f, cx=cx, cy=cy, radius=radius))
    seen = (mx > 1) & (mx < SIZE[1] - 2) & (my > 1) & (my < SIZE[0] - 2)
    print(f"framebuffer {fb.shape[1]}×{fb.shape[0]}: the scene covers {seen.sum()} px "
          f"({seen.sum() / (SIZE[0] * SIZE[1]):.1f} per scene pixel)")
    assert seen.sum() > 4 * SIZE[0] * SIZE[1]  # magnified: the texture's resolution shows
    off = (mx < -20) | (mx > SIZE[1] + 20) | (my < -20) | (my > SIZE[0] + 20)
    assert fb[off].max() < 8  # beyond the scene on the cylinder: the clear colour

    def shown(images, rect=None) -> np.ndarray:
        """Mean |framebuffer − image| where the scene is seen, per candidate image (bilinear, as textures are)."""
        fb = xr_framebuffer(page).astype(np.float64)
        mask = seen.copy()
        if rect is not None:
            y0, y1, x0, x1 = rect
            mask &= (my >= y0) & (my < y1) & (mx >= x0) & (mx < x1)
        return np.array([np.abs(cv2.remap(im, mx, my, cv2.INTER_LINEAR).astype(np.float64)[mask] - fb[mask]).mean()
                         for im in images])

    for name, alpha, (y0, y1, x0, x1) in [OBJECTS[2], OBJECTS[0], OBJECTS[1]]:
        x, y = (x0 + x1) / 2, (y0 + y1) / 2
        theta = math.atan((x - cx) / f)
        height = -(y - cy) * math.cos(theta) / f  # per unit radius
        q = quat_from_minus_z([math.sin(theta), height, -math.cos(theta)])
        before = page.page.evaluate("() => lfgraphViewer.state.selects")
        page.page.evaluate(
            "([c, q]) => { const r = __xrdevice.controllers.right; r.position.set(c[0], c[1], c[2]);"
            " r.quaternion.set(q[0], q[1], q[2], q[3]); r.updateButtonValue('trigger', 1); }", [dev["c"], q])
        page.page.wait_for_function(f"() => lfgraphViewer.state.selects > {before}", timeout=10_000)
        page.page.evaluate("() => __xrdevice.controllers.right.updateButtonValue('trigger', 0)")
        frames = page.page.evaluate("() => lfgraphViewer.state.xrFrames")
        page.page.wait_for_function(f"() => lfgraphViewer.state.xrFrames > {frames + 2}", timeout=10_000)
        state = page.page.evaluate("() => lfgraphViewer.state")
        hit = state["lastSelect"]  # continuous scene coordinates: pixel i spans [i, i + 1)
        assert abs(hit[0] - (x + 0.5)) < 0.5 and abs(hit[1] - (y + 0.5)) < 0.5, (name, hit)
        assert state["object"] == name and abs(state["alpha"] - alpha) < 0.05, state
        # what the headset displays: the depth image at the object's true α, at full resolution
        rect = [y0 + 4, y1 - 4, x0 + 4, x1 - 4]
        err, own = shown(levels), shown(levels, rect)
        best = int(np.argmin(err))
        print(f"VR {name}: framebuffer ≈ slice α {alphas[best]:+.1f}; |err| {np.round(np.sort(err)[:3], 2)}, "
              f"on the object {np.round(np.sort(own)[:3], 2)}")
        assert abs(alphas[best] - alpha) < 1e-6 and abs(alphas[int(np.argmin(own))] - alpha) < 1e-6, np.round(err, 2)
        # on the sharp object a texture of half the resolution would be visibly further off
        full = levels[best]
        half = cv2.resize(cv2.resize(full, (SIZE[1] // 2, SIZE[0] // 2), interpolation=cv2.INTER_AREA),
                          (SIZE[1], SIZE[0]), interpolation=cv2.INTER_LINEAR)
        e_full, e_half = shown([full, half], rect)
        print(f"   on the object: |err| full resolution {e_full:.2f}, half {e_half:.2f}")
        assert e_full < 0.75 * e_half, (e_full, e_half)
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


def test_nan_levels_are_an_error_naming_them(tmp_path):
    data = np.full((4, 6, 8, 3), 0.5, np.float32)
    data[2, 1, 1] = np.nan  # one pixel of the level at α +0.5
    data[3, :2] = np.inf  # two rows of the level at α +1.0
    stack = xr.Dataset({FOCAL_STACK_VAR: (("alpha", "y", "x", "channel"), data)}, coords={"alpha": [-0.5, 0.0, 0.5, 1.0]},
                       attrs={"lfgraph:stage": "wide-scene"})
    ctx = StageContext(capture="_groups/g", node="viewer", artifact_dir=tmp_path / "viewer.files")
    with pytest.raises(ValueError, match=r"capture '_groups/g': input 'images' \(the wide-scene store of '_groups/g'\): "
                                         r"depth images hold NaN/inf pixels at α \+0\.500 \(1 px\), α \+1\.000 \(16 px\)"):
        VrViewer().run({"images": stack}, VrViewer.Params(), ctx)
    nan_alpha = stack.assign_coords(alpha=[-0.5, np.nan, 0.5, 1.0])
    nan_alpha[FOCAL_STACK_VAR].values[:] = 0.5
    with pytest.raises(ValueError, match=r"coordinate 'alpha' is NaN/inf at level\(s\) \[1\] of 4"):
        VrViewer().run({"images": nan_alpha}, VrViewer.Params(), ctx)
    assert not (tmp_path / "viewer.files").exists()  # nothing written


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
        click_scene_pixel(page, x, 20, (40, 60))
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


def test_write_viewer_flat_projection_keywords_still_work_with_a_deprecation_warning(tmp_path):
    from lfgraph_plugins.viewer.page import Level, Projection, SceneObject, write_viewer

    ramp = np.tile(np.arange(32, dtype=np.uint8)[None, :, None] * 8, (24, 1, 3))
    levels = [Level(alpha=a, image=ramp, label=f"α {a}") for a in (0.5, -0.5)]
    objects = [SceneObject(name="box", roi=[2, 10, 4, 20], alpha=0.4)]
    kw = dict(levels=levels, objects=objects, alpha_map=None)
    write_viewer(tmp_path / "new", projection=Projection("cylinder", 30.0, (15.5, 11.5)), **kw)
    with pytest.warns(DeprecationWarning, match="projection=Projection"):
        write_viewer(tmp_path / "old", projection="cylinder", focal_px=30, centre=(15.5, 11.5), **kw)
    new, old = ((tmp_path / d / "scene.js").read_text() for d in ("new", "old"))
    assert old == new and '"projection": "cylinder", "focal_px": 30.0, "cx": 15.5' in new
    with pytest.raises(TypeError, match="pass projection=Projection"):
        write_viewer(tmp_path / "bad", projection="pinhole", **kw)
