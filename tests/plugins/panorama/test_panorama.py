"""Group stage ``wide-scene``: yaw between captures and the merge on a cylinder.

The captures are rendered here from a world texture by an independent pinhole formula (a
camera at yaw ψ sees world direction d at K·R_y(−ψ)·d), so the truth — the yaws, the world
directions of marker dots and where a single cylindrical camera puts them — comes from the
test's own parameters, not from the stage.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
import xarray as xr

from lfgraph.model import FOCAL_STACK_VAR, make_light_field
from lfgraph.plugins.stage import StageContext
from lfgraph_plugins.panorama.stage import WideScene

FX, W, H = 300.0, 160, 120
K = np.array([[FX, 0, (W - 1) / 2], [0, FX, (H - 1) / 2], [0, 0, 1.0]])
HFOV = math.degrees(2 * math.atan(W / 2 / FX))  # 29.9°, like the Illum's 30.4°
E_RES = 1000.0  # world texture: px per radian, finer than the cameras' 300
E_THETA, E_PHI = math.radians(75), math.radians(30)  # half extents
DOTS = [(-28.0, -5.0), (-12.0, 4.0), (-3.0, 0.0), (9.0, -6.0), (16.0, 5.0), (27.0, 2.0)]  # (azimuth, elevation) °


def _world_images(seed=0):
    rng = np.random.default_rng(seed)
    w, h = int(2 * E_THETA * E_RES), int(2 * E_PHI * E_RES)
    tex = cv2.GaussianBlur(rng.random((h, w)).astype(np.float32), (0, 0), 5)
    tex = (tex - tex.min()) / np.ptp(tex)
    dots = np.zeros((h, w), np.float32)
    yy, xx = np.mgrid[0:h, 0:w]
    for az, el in DOTS:
        cx, cy = (math.radians(az) + E_THETA) * E_RES, (math.radians(el) + E_PHI) * E_RES
        dots += np.exp(-((xx - cx) ** 2 + (yy - cy) ** 2) / (2 * 6.0**2)).astype(np.float32)
    return tex, dots


TEX, DOT_IMG = _world_images()


def _render(yaw_deg, world):
    """The pinhole view at yaw ψ: ray K⁻¹x turned by R_y(ψ), looked up by azimuth / elevation."""
    ys, xs = np.mgrid[0:H, 0:W].astype(np.float64)
    r = np.stack([(xs - K[0, 2]) / FX, (ys - K[1, 2]) / FX, np.ones_like(xs)], -1)
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    d = r @ np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]).T
    theta = np.arctan2(d[..., 0], d[..., 2])
    phi = np.arctan2(d[..., 1], np.hypot(d[..., 0], d[..., 2]))
    mx = ((theta + E_THETA) * E_RES).astype(np.float32)
    my = ((phi + E_PHI) * E_RES).astype(np.float32)
    return cv2.remap(world, mx, my, cv2.INTER_LINEAR)


def _inputs(yaws, *, size=(H, W)):
    stacks, views = {}, {}
    for i, yaw in enumerate(yaws):
        tex, dots = _render(yaw, TEX), _render(yaw, DOT_IMG)
        if size != (H, W):
            tex, dots = tex[: size[0], : size[1]], dots[: size[0], : size[1]]
        img = np.stack([tex, dots])[..., None].repeat(3, -1)  # two "depths": texture, marker dots
        name = f"cap{i}"
        stacks[name] = xr.Dataset({FOCAL_STACK_VAR: (("alpha", "y", "x", "channel"), img.astype(np.float32))},
                                  coords={"alpha": [0.0, 0.5], "channel": ["R", "G", "B"]})
        views[name] = make_light_field(tex[None, None, ..., None])
    return {"stack": stacks, "views": views}


def _ctx(n, metadata=None):
    members = tuple(f"cap{i}" for i in range(n))
    meta = metadata or {m: {"calibration": {"camera_matrix": K.tolist()}} for m in members}
    return StageContext(capture="_groups/g", node="wide", group="g", members=members, member_metadata=meta)


def _dot_centroids(img, predicted, half=7):
    out = []
    for x, y in predicted:
        x0, y0 = int(round(x)) - half, int(round(y)) - half
        win = img[y0 : y0 + 2 * half + 1, x0 : x0 + 2 * half + 1]
        win = np.clip(win - 0.05, 0, None)
        yy, xx = np.mgrid[0 : win.shape[0], 0 : win.shape[1]]
        out.append((x0 + (win * xx).sum() / win.sum(), y0 + (win * yy).sum() / win.sum()))
    return np.array(out)


def test_estimated_yaw_and_merged_points_match_one_wide_camera():
    yaws = [-20.0, 0.0, 20.0]  # 33 % overlap between neighbours
    out = WideScene().run(_inputs(yaws), WideScene.Params(), _ctx(3))
    assert out.attrs["yaw_sources"] == ["estimated", "estimated"]
    est = [p["yaw_deg"] for p in out.attrs["yaw_pairs"]]
    print("estimated yaw steps (truth 20°):", est)
    assert all(abs(e - 20.0) < 0.2 for e in est)
    assert np.allclose(out["yaw_deg"].values, yaws, atol=0.2)
    # where a single cylindrical camera (same f, same centre row) puts each dot, from its world direction
    proj = out.attrs["viewer_projection"]
    theta0, f, cy = proj["theta0_rad"], proj["focal_px"], K[1, 2]
    truth = np.array([((math.radians(az) - theta0) * f, cy + f * math.tan(math.radians(el))) for az, el in DOTS])
    found = _dot_centroids(out[FOCAL_STACK_VAR].values[1, ..., 0], truth)
    err = np.hypot(*(found - truth).T)
    print("dot position error in the merged image (px):", np.round(err, 3))
    assert err.max() < 1.0
    # no gap along the centre row where neighbours overlap (beyond the outermost half pixel)
    assert (out["coverage"].values[int(cy), 1:-1] > 0).all()


def test_paper_step_without_overlap_uses_the_stated_yaw_and_keeps_gaps():
    step = 36.67  # the paper's rotation (its diagonal FOV) > the 29.9° horizontal FOV
    meta = {f"cap{i}": {"yaw_deg": (i - 1) * step, "calibration": {"camera_matrix": K.tolist()}} for i in range(3)}
    out = WideScene().run(_inputs([-step, 0.0, step]), WideScene.Params(), _ctx(3, meta))
    assert out.attrs["yaw_sources"] == ["stated", "stated"]
    assert np.allclose(out["yaw_deg"].values, [-step, 0, step])
    gap_cols = np.flatnonzero((out["coverage"].values == 0).all(axis=0))
    runs = np.split(gap_cols, np.flatnonzero(np.diff(gap_cols) > 1) + 1)
    inner = out.sizes["x"] - 1
    widths = [len(r) for r in runs if len(r) and r[0] > 0 and r[-1] < inner]  # not the outer half-pixel columns
    expected = math.radians(step - HFOV) * FX  # 35 px of nothing between neighbours
    assert len(widths) == 2 and all(abs(w - expected) <= 2 for w in widths), (widths, expected)
    assert (out[FOCAL_STACK_VAR].values[:, :, gap_cols] == 0).all()  # gaps shown as gaps


def test_no_overlap_and_no_stated_yaw_is_an_error():
    with pytest.raises(ValueError, match=r"yaw between captures 'cap0' and 'cap1' cannot be estimated .* not stated"):
        WideScene().run(_inputs([-40.0, 0.0, 40.0]), WideScene.Params(), _ctx(3))


def test_inconsistent_captures_are_errors():
    inputs = _inputs([-20.0, 0.0])
    small = _inputs([20.0], size=(H, W - 8))
    inputs["stack"]["cap1"], inputs["views"]["cap1"] = small["stack"]["cap0"], small["views"]["cap0"]
    with pytest.raises(ValueError, match=r"group 'g': captures differ in size: cap0 \(2, 120, 160, 3\), cap1 \(2, 120, 152, 3\)"):
        WideScene().run(inputs, WideScene.Params(), _ctx(2))
    other = K.copy()
    other[0, 0] = other[1, 1] = 310.0
    meta = {"cap0": {"calibration": {"camera_matrix": K.tolist()}}, "cap1": {"calibration": {"camera_matrix": other.tolist()}}}
    with pytest.raises(ValueError, match=r"capture 'cap1' has another camera than 'cap0'"):
        WideScene().run(_inputs([-20.0, 0.0]), WideScene.Params(), _ctx(2, meta))


def test_nan_depth_map_names_the_capture():
    inputs = _inputs([-20.0, 0.0])
    inputs["depth"] = {m: xr.Dataset({"alpha_map": (("y", "x"), np.zeros((H, W), np.float32))}) for m in ("cap0", "cap1")}
    inputs["depth"]["cap1"]["alpha_map"].values[3, 3] = np.nan
    with pytest.raises(ValueError, match=r"capture 'cap1': the α map of input 'depth' is empty or holds NaN"):
        WideScene().run(inputs, WideScene.Params(), _ctx(2))


def _dot_search(yaws):
    """Per capture an alpha-search-like store: a 16-px box around each dot it sees (pinhole formula)."""
    out = {}
    for i, yaw in enumerate(yaws):
        names, bounds, alphas = [], [], []
        for j, (az, el) in enumerate(DOTS):
            rel = math.radians(az - yaw)
            if abs(rel) >= math.radians(HFOV / 2):
                continue
            x = K[0, 2] + FX * math.tan(rel)
            y = K[1, 2] + FX * math.tan(math.radians(el)) / math.cos(rel)
            if 8 <= x < W - 8 and 8 <= y < H - 8:
                names.append(f"dot{j}")
                bounds.append([int(y) - 8, int(y) + 8, int(x) - 8, int(x) + 8])
                alphas.append(0.5)
        out[f"cap{i}"] = xr.Dataset({"roi_bounds": (("roi", "bound"), np.array(bounds, np.int64)),
                                     "alpha_refined": (("roi",), np.array(alphas))},
                                    coords={"roi": names, "bound": ["y0", "y1", "x0", "x1"]})
    return out


def test_wide_scene_in_the_viewer_and_a_vr_select_on_the_cylinder(chromium, tmp_path):
    from viewer_screen import iwer_bundle as _iwer_bundle, quat_from_minus_z as _quat_from_minus_z

    from browser import open_offline
    from lfgraph_plugins.viewer.stage import VrViewer

    yaws = [-20.0, 0.0, 20.0]
    inputs = _inputs(yaws)
    inputs["search"] = _dot_search(yaws)
    wide = WideScene().run(inputs, WideScene.Params(), _ctx(3))
    proj = wide.attrs["viewer_projection"]
    theta0, f = proj["theta0_rad"], proj["focal_px"]
    objects = {o["name"]: o for o in wide.attrs["objects"]}
    assert sorted(objects) == [f"dot{j}" for j in range(len(DOTS))]  # every dot seen by some capture
    for j, (az, el) in enumerate(DOTS):  # ROIs (16-px boxes from int pixel positions) land around the dots
        y0, y1, x0, x1 = objects[f"dot{j}"]["roi"]
        truth = ((math.radians(az) - theta0) * f, K[1, 2] + f * math.tan(math.radians(el)))
        assert abs((x0 + x1) / 2 - truth[0]) < 1.5 and abs((y0 + y1) / 2 - truth[1]) < 1.5, (j, objects[f"dot{j}"])
    ctx = StageContext(capture="_groups/g", node="viewer", artifact_dir=tmp_path / "viewer.files")
    VrViewer().run({"images": wide}, VrViewer.Params(), ctx)
    page = open_offline(chromium, tmp_path / "viewer.files" / "index.html", width=1200)
    page.page.add_init_script(path=str(_iwer_bundle()))
    page.page.add_init_script("window.__xrdevice = new IWER.XRDevice(IWER.metaQuest3);"
                              " window.__xrdevice.installRuntime({forceInstall: true});")
    page.page.reload(wait_until="load")
    page.page.wait_for_selector("#enter-vr:not([hidden])", timeout=30_000)
    page.page.click("#enter-vr")
    page.page.wait_for_function("() => lfgraphViewer.state.xr && (lfgraphViewer.state.xrFrames || 0) > 3", timeout=30_000)
    head = page.page.evaluate("() => [__xrdevice.position.x, __xrdevice.position.y, __xrdevice.position.z]")
    for j in (0, 5, 2):  # far left, far right (±28° azimuth), centre
        az, el = DOTS[j]
        # aim the controller at the dot's world direction; the wide image is a cylinder (x = cx + f·θ)
        direction = [math.sin(math.radians(az)), -math.tan(math.radians(el)), -math.cos(math.radians(az))]  # XR: y up
        before = page.page.evaluate("() => lfgraphViewer.state.selects")
        page.page.evaluate("([c, q]) => { const r = __xrdevice.controllers.right; r.position.set(c[0], c[1], c[2]);"
                           " r.quaternion.set(q[0], q[1], q[2], q[3]); r.updateButtonValue('trigger', 1); }",
                           [head, _quat_from_minus_z(direction)])
        page.page.wait_for_function(f"() => lfgraphViewer.state.selects > {before}", timeout=10_000)
        page.page.evaluate("() => __xrdevice.controllers.right.updateButtonValue('trigger', 0)")
        page.page.wait_for_timeout(100)
        state = page.page.evaluate("() => lfgraphViewer.state")
        truth = ((math.radians(az) - theta0) * f, K[1, 2] + f * math.tan(math.radians(el)))
        assert abs(state["lastSelect"][0] - truth[0]) < 1 and abs(state["lastSelect"][1] - truth[1]) < 1, (j, state)
        assert state["object"] == f"dot{j}", state
    assert page.problems() == []


def test_calibration_and_fov_stores_give_camera_and_yaw_step():
    # the calibration plugin's stores: camera-calibration (camera_matrix) and pixel-size-fov (yaw_step_deg)
    step = 36.67
    calibration = xr.Dataset({"camera_matrix": (("row", "col"), K)})
    fov = xr.Dataset({"yaw_step_deg": ((), step)})
    inputs = {**_inputs([-step, 0.0, step]), "calibration": calibration, "fov": fov}
    ctx = _ctx(3, {f"cap{i}": {} for i in range(3)})  # no metadata: K and the step come from the stores
    out = WideScene().run(inputs, WideScene.Params(), ctx)
    assert out.attrs["yaw_sources"] == ["stated", "stated"]
    assert np.allclose(out["yaw_deg"].values, [-step, 0, step])
    assert np.allclose(out.attrs["camera_matrix"], K)
    with pytest.raises(ValueError, match=r"input 'calibration' has no 'camera_matrix'"):
        WideScene().run({**inputs, "calibration": xr.Dataset()}, WideScene.Params(), ctx)


# ---- the merged α map against the scene's depth ----
# The world is cut into vertical strips by azimuth, each at its own distance, and into an upper
# and a lower part (the upper 0.1 m nearer per metre of range); a light field's α is its
# disparity in px per view step (lfgraph.model): a point at distance z seen by views B apart
# with focal length f px, refocused to the plane at z_f, is sharp at α = f·B·(1/z_f − 1/z)
# (nearer than the focus plane: α < 0).
STRIP_EDGES_DEG = [-45.0, -33.0, -24.0, -13.0, -4.0, 7.0, 15.0, 26.0, 34.0, 45.0]
STRIP_Z_M = [0.22, 0.45, 0.30, 0.60, 0.26, 0.40, 0.20, 0.35, 0.50]
BASELINE_M, FOCUS_M = 0.002, 0.30


def _alpha_of_z(z):
    return FX * BASELINE_M * (1 / FOCUS_M - 1 / np.asarray(z, float))


def _world_alpha(theta, h):
    """α of the world along azimuth θ (rad) at cylinder height h (per unit range)."""
    k = np.clip(np.searchsorted(np.radians(STRIP_EDGES_DEG), theta) - 1, 0, len(STRIP_Z_M) - 1)
    z = np.asarray(STRIP_Z_M)[k] * np.where(h < -0.05, 0.8, 1.0)  # the upper part nearer
    return _alpha_of_z(z)


def _capture_alpha(yaw_deg):
    """The α each pixel of a capture at yaw ψ sees (its ray turned by R_y(ψ), as in _render)."""
    ys, xs = np.mgrid[0:H, 0:W].astype(np.float64)
    r = np.stack([(xs - K[0, 2]) / FX, (ys - K[1, 2]) / FX, np.ones_like(xs)], -1)
    c, s = math.cos(math.radians(yaw_deg)), math.sin(math.radians(yaw_deg))
    d = r @ np.array([[c, 0, s], [0, 1, 0], [-s, 0, c]]).T
    rho = np.hypot(d[..., 0], d[..., 2])
    return _world_alpha(np.arctan2(d[..., 0], d[..., 2]), d[..., 1] / rho).astype(np.float32)


def test_merged_alpha_map_is_the_scene_depth_on_the_cylinder():
    yaws = [-20.0, 0.0, 20.0]
    inputs = _inputs(yaws)
    inputs["depth"] = {f"cap{i}": xr.Dataset({"alpha_map": (("y", "x"), _capture_alpha(yaw))})
                       for i, yaw in enumerate(yaws)}
    out = WideScene().run(inputs, WideScene.Params(), _ctx(3))
    merged = out["alpha_map"].values
    proj = out.attrs["viewer_projection"]
    theta0, f, cy = proj["theta0_rad"], proj["focal_px"], K[1, 2]
    rows, cols = np.mgrid[0 : merged.shape[0], 0 : merged.shape[1]].astype(np.float64)
    theta, h = theta0 + cols / f, (rows - cy) / f  # one cylindrical camera at the common centre
    truth = _world_alpha(theta, h)
    seen = out["coverage"].values > 0
    assert np.isnan(merged[~seen]).all() and np.isfinite(merged[seen]).all()  # gaps are NaN, the rest is α
    # away from the strip and part edges (a pixel's neighbour may lie across), the depth is exact
    edge_cols = [(math.radians(e) - theta0) * f for e in STRIP_EDGES_DEG]
    near_edge = np.min(np.abs(cols[..., None] - np.array(edge_cols)), axis=-1) < 1.5
    near_edge |= np.abs(h + 0.05) * f < 1.5
    check = seen & ~near_edge
    bad = np.abs(merged - truth)[check] > 1e-5
    print(f"merged α map {merged.shape[1]}×{merged.shape[0]}: {check.sum()} px checked, {bad.sum()} off the scene's α")
    assert check.sum() > 0.8 * seen.sum() and bad.sum() == 0
    # every strip the captures see is in the merged map, the outer ones only from the side captures
    for k, z in enumerate(STRIP_Z_M):
        c0, c1 = (math.radians(STRIP_EDGES_DEG[k]) - theta0) * f, (math.radians(STRIP_EDGES_DEG[k + 1]) - theta0) * f
        inside = check & (cols > c0) & (cols < c1) & (h > 0)
        if c1 > 2 and c0 < merged.shape[1] - 2:
            assert inside.sum() > 50 and np.allclose(merged[inside], _alpha_of_z(z), atol=1e-5), (k, z)
