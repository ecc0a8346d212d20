"""Synthetic Lytro-Illum-like camera: geometry, α ground truth, radiometry, files, reader.

Small frames only (≤ 41 × 61 lenslets); the full-frame timing is in
benchmarks/bench_synthetic_camera.py.
"""

from __future__ import annotations

import json
import math

import cv2
import numpy as np
import pytest
from pydantic import ValidationError

from lfgraph.testing import shared_data
from lfgraph_plugins.quality.metrics import tenengrad
from lfgraph_plugins.synthetic_camera.ideal import ideal_light_field, ideal_weight
from lfgraph_plugins.synthetic_camera.optics import camera_for_lenslets, optics
from lfgraph_plugins.synthetic_camera.params import (Background, CameraParams, PlaneObject, SceneParams,
                                                     TextureSpec)
from lfgraph_plugins.synthetic_camera.render import render_capture

BLACK = 64
ILLUM_PIXEL = 1.3999999737279722e-06


def REAL_TXT():  # the real Illum white-image metadata
    return shared_data("lytro_illum_whiteimage_metadata_imageio", "lenslet_whiteimage.TXT")


def keys(d, prefix=""):
    """Every dotted key path of a JSON object."""
    return {prefix + k for k in d} | {x for k, v in d.items() if isinstance(v, dict) for x in keys(v, f"{prefix}{k}.")}


def small(rows=20, cols=26, **kw) -> CameraParams:
    kw.setdefault("noise", False)
    return camera_for_lenslets(rows, cols, CameraParams(**kw))


@pytest.fixture(scope="module", params=[None, 0.046048875898122787], ids=["telecentric", "illum-exit-pupil"])
def white_cam(request):
    # f/2.2: micro-images (radius 6.6 px) stay inside their hexagonal cells, so a per-cell centroid
    # is not contaminated by the neighbours' light (at f/2 they touch); the lattice does not
    # depend on the f-number.
    cam = small(22, 28, supersample=3, f_number=2.2, exit_pupil_distance_m=request.param)
    _, white, _ = render_capture(cam, SceneParams(objects=[], background=None))
    return cam, white


def flat_field(cam: CameraParams, image: np.ndarray) -> np.ndarray:
    """(image − black) divided by each Bayer site's channel response (GRBG)."""
    resp = np.array(cam.channel_response)[np.array([[1, 0], [2, 1]])]
    return (image.astype(np.float64) - BLACK) / np.tile(resp, (image.shape[0] // 2, image.shape[1] // 2))


def spot_centroids(cam: CameraParams, white: np.ndarray):
    """Intensity centroids of the interior lenslets (pixels of each lenslet's hexagonal cell)."""
    gm = optics(cam).grid
    v = flat_field(cam, white)
    yy, xx = np.mgrid[: v.shape[0], : v.shape[1]]
    idx = gm.nearest_index(np.stack([yy, xx], -1).astype(float))
    out, rc = [], []
    for r in range(1, gm.n_rows - 1):
        for c in range(1, gm.n_cols - 1):
            cy, cx = gm.centre_at(r, c)
            y0, x0 = int(cy) - 9, int(cx) - 9
            win = (slice(y0, y0 + 19), slice(x0, x0 + 19))
            mine = (idx[win][..., 0] == r) & (idx[win][..., 1] == c)
            wgt = v[win] * mine
            out.append([(wgt * yy[win]).sum() / wgt.sum(), (wgt * xx[win]).sum() / wgt.sum()])
            rc.append([r, c])
    return np.array(out), np.array(rc)


def test_white_spots_are_the_grid_model_centres(white_cam):
    cam, white = white_cam
    got, rc = spot_centroids(cam, white)
    err = np.hypot(*(got - optics(cam).grid.centre_at(rc[:, 0], rc[:, 1])).T)
    assert err.max() <= 0.1, f"worst centroid error {err.max():.3f} px"
    assert err.mean() < 0.04


def test_white_image_has_the_illum_pitch_and_rotation(white_cam):
    cam, white = white_cam
    dev = json.loads(REAL_TXT().read_text())["master"]["picture"]["frameArray"][0]["frame"]["metadata"]["devices"]
    mla, pix = dev["mla"], dev["sensor"]["pixelPitch"]
    got, rc = spot_centroids(cam, white)
    gm = optics(cam).grid
    lx = rc[:, 1] + np.where(rc[:, 0] % 2 == 1, gm.hex_shift, 0.0)
    design = np.c_[np.ones(len(rc)), lx, rc[:, 0]]
    (_, ax, bx), *_ = np.linalg.lstsq(design, got[:, 1], rcond=None)
    (_, ay, by), *_ = np.linalg.lstsq(design, got[:, 0], rcond=None)
    spread = 1.0 if cam.exit_pupil_distance_m is None else 1 + cam.mla_sensor_distance_m / cam.exit_pupil_distance_m
    assert math.hypot(ax, ay) == pytest.approx(mla["lensPitch"] / pix * spread, abs=0.005)  # 14.2857 px
    assert math.atan2(ay, ax) == pytest.approx(mla["rotation"], abs=3e-5)
    assert math.hypot(bx, by) / math.hypot(ax, ay) == pytest.approx(math.sqrt(3) / 2 * mla["scaleFactor"]["y"], abs=3e-4)


def test_vignetting_dims_the_micro_image_border(white_cam):
    cam, white = white_cam
    opt = optics(cam)
    gm = opt.grid
    v = flat_field(cam, white)
    yy, xx = np.mgrid[: v.shape[0], : v.shape[1]]
    pts = np.stack([yy, xx], -1).astype(float)
    idx = gm.nearest_index(pts)
    r = np.hypot(*(pts - gm.centre_at(idx[..., 0], idx[..., 1])).transpose(2, 0, 1))
    interior = (yy > 20) & (yy < v.shape[0] - 20) & (xx > 20) & (xx < v.shape[1] - 20)
    centre = v[interior & (r < 0.8)].mean()
    inner = interior & (r < opt.mi_radius / opt.pix - 1)
    cos4 = 1 / (1 + (r[inner] * ILLUM_PIXEL / cam.mla_sensor_distance_m) ** 2) ** 2  # natural vignetting
    assert np.abs(v[inner] / centre - cos4).max() < 0.01
    assert v[interior & (r > 5.5) & (r < 5.6)].mean() / centre < 0.94  # the border is dimmer
    assert v[interior & (r > opt.mi_radius / opt.pix + 0.8)].max() < 0.02 * centre  # outside the stop image
    w = ideal_weight(cam)
    assert w[0, 0].max() == 0 and w[7, 7].min() == pytest.approx(1.0, abs=1e-3)  # corner views dark, centre full
    assert 0 < w[7, 0].mean() < w[7, 3].mean() < w[7, 7].mean()


def test_alpha_follows_the_thin_lens_formula():
    opt = optics(CameraParams())
    f, lm, lmla = opt.f, opt.lens_mla, opt.mla_sensor
    assert lm == pytest.approx(f * 0.25 / (0.25 - f))
    for z in (0.2, 0.25, 0.3, 0.45):
        kappa = (lm - f * z / (z - f)) / lmla
        assert opt.kappa(z) == pytest.approx(kappa, rel=1e-9)
        assert opt.alpha(z)[1] == pytest.approx(kappa * opt.grid.pitch_x / 16 / opt.grid.pitch_y, rel=1e-9)
    a = [opt.alpha(z)[1] for z in (0.2, 0.25, 0.3)]
    assert a[0] < 0 < a[2] and a[1] == pytest.approx(0, abs=1e-12)  # nearer than focus: α < 0 (paper)
    assert a[0] == pytest.approx(-0.750, abs=2e-3) and a[2] == pytest.approx(0.483, abs=2e-3)


DOT_PX = 1.5  # radius of the dot's image in a micro-image, sensor pixels


def dot_scene(opt, cam, z):
    """A white dot (DOT_PX image radius on the sensor) on black at distance z, centred in the frame."""
    _, b = opt.coeffs(z)
    r_dot = DOT_PX * opt.pix * abs(b)
    xw, yw = opt.raw_to_world(cam.height / 2, cam.width / 2, z)
    obj = PlaneObject(name="dot", distance_m=z, centre_m=(float(xw), float(yw)), size_m=(6 * r_dot, 6 * r_dot),
                      texture=TextureSpec(kind="dot", feature_m=r_dot, colour=(1, 1, 1)))
    return SceneParams(objects=[obj], background=None)


@pytest.mark.parametrize("exit_pupil", [None, 0.046048875898122787])
@pytest.mark.parametrize("z", [0.2, 0.45])
def test_rendered_dot_parallax_matches_the_alpha_formula(z, exit_pupil):
    cam = small(24, 30, supersample=3, exit_pupil_distance_m=exit_pupil)
    opt = optics(cam)
    gm = opt.grid
    raw, white, truth = render_capture(cam, dot_scene(opt, cam, z))
    v = (raw - BLACK) / np.maximum(white.astype(float) - BLACK, 1.0)
    v[white < BLACK + 50] = 0
    ys, xs = np.nonzero(v > 0.05)
    w = v[ys, xs]
    pts = np.stack([ys, xs], -1).astype(float)
    idx = gm.nearest_index(pts)
    cen = gm.centre_at(idx[:, 0], idx[:, 1])
    key = idx[:, 0] * 100000 + idx[:, 1]
    sel = [key == k for k in np.unique(key)]  # per lenslet: where in its micro-image the dot appears
    m = np.array([cen[s][0] for s in sel])
    d = np.array([((pts[s] - cen[s]) * w[s, None]).sum(0) / w[s].sum() for s in sel])
    tot = np.array([w[s].sum() for s in sel])
    # lenslets that see the whole dot, well inside their micro-image (none of it clipped)
    whole = (tot > 0.95 * np.median(tot[tot > 0.5 * tot.max()])) & (np.hypot(*d.T) < opt.mi_radius / opt.pix - DOT_PX - 2.5)
    assert whole.sum() >= 12
    kappa = [1 / np.polyfit(m[whole, a], d[whole, a], 1)[0] for a in (0, 1)]
    alpha_measured = np.mean(kappa) * opt.steps[1] / opt.spacing
    assert alpha_measured == pytest.approx(truth["objects"]["dot"]["alpha"], rel=0.01, abs=0.005)
    assert kappa[0] == pytest.approx(kappa[1], rel=0.01)


@pytest.mark.parametrize("z", [0.2, 0.3, 0.45])
def test_ideal_light_field_parallax_is_alpha(z):
    cam = small(24, 30)
    opt = optics(cam)
    lf = ideal_light_field(cam, dot_scene(opt, cam, z))[..., 1]
    off = np.arange(-5, 6)
    yy, xx = np.mgrid[: lf.shape[2], : lf.shape[3]]
    cy = [(lf[u + 7, 7] * yy).sum() / lf[u + 7, 7].sum() for u in off]
    cx = [(lf[7, v + 7] * xx).sum() / lf[7, v + 7].sum() for v in off]
    au, av = opt.alpha(z)
    assert np.polyfit(off, cy, 1)[0] == pytest.approx(au, abs=0.005)
    assert np.polyfit(off, cx, 1)[0] == pytest.approx(av, abs=0.005)


def shift_sum(lf: np.ndarray, weight: np.ndarray, alpha: float) -> np.ndarray:
    """Bilinear shift-sum: the weighted mean of view (u, v) sampled at (y + α·u, x + α·v)."""
    n, _, ny, nx, _ = lf.shape
    off = np.arange(n) - (n - 1) / 2
    yy, xx = np.mgrid[:ny, :nx].astype(np.float32)
    acc, wsum = np.zeros(lf.shape[2:], np.float32), 0.0
    for (i, u), (j, v) in ((a, b) for a in enumerate(off) for b in enumerate(off)):
        wv = float(weight[i, j].mean())
        if wv > 0:
            acc += wv * cv2.remap(lf[i, j], xx + np.float32(alpha * v), yy + np.float32(alpha * u),
                                  cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            wsum += wv
    return acc / wsum


def test_refocus_is_sharpest_at_each_objects_alpha():
    cam, scene = small(41, 61), SceneParams()
    truth = render_capture(cam, scene, rows=(0, 2))[2]
    lf, w = ideal_light_field(cam, scene), ideal_weight(cam)
    assert set(truth["rois"]) == {"lion", "rhino", "bear"}
    coarse = np.arange(-1.5, 1.51, 0.05)
    stack = {a: shift_sum(lf, w, a) for a in coarse}
    for name, obj in truth["objects"].items():
        y0, y1, x0, x1 = obj["roi"]
        best = max(coarse, key=lambda a: tenengrad(stack[a][y0:y1, x0:x1]))
        fine = best + np.arange(-0.06, 0.061, 0.01)
        best = max(fine, key=lambda a: tenengrad(shift_sum(lf, w, a)[y0:y1, x0:x1]))
        assert best == pytest.approx(obj["alpha"], abs=0.1), name


def test_bayer_phase_is_grbg():
    cam = small(8, 10, supersample=1)
    red = SceneParams(objects=[], background=Background(texture=TextureSpec(kind="uniform", colour=(1, 0, 0))))
    raw, white, _ = render_capture(cam, red)
    lit = white > BLACK + 200
    sites = np.zeros(raw.shape, int)
    sites[0::2, 1::2], sites[1::2, 0::2] = 1, 2  # 0 G, 1 R, 2 B
    assert (raw[lit & (sites == 1)] > BLACK + 200).all()       # R at (even row, odd col)
    assert (raw[lit & (sites != 1)] == BLACK).all()           # G and B see nothing of a red scene
    wf = white.astype(float) - BLACK
    g, r, b = wf[0::2, 0::2].sum() + wf[1::2, 1::2].sum(), wf[0::2, 1::2].sum(), wf[1::2, 0::2].sum()
    assert 2 * r / g == pytest.approx(cam.channel_response[0], rel=0.02)
    assert 2 * b / g == pytest.approx(cam.channel_response[2], rel=0.02)


def test_raw_is_ten_bit_with_illum_levels():
    cam = small(8, 10, noise=True, exposure=1.0, white_exposure=1.0)
    bright = SceneParams(objects=[], background=Background(texture=TextureSpec(kind="uniform", colour=(1, 1, 1))))
    raw, white, _ = render_capture(cam, bright, seed=3)
    assert raw.dtype == np.uint16 and white.dtype == np.uint16
    assert raw.max() == 1023 and white.max() == 1023  # saturates at the white level, never beyond
    dark = white < BLACK + 1
    assert abs(np.median(raw[dark]) - BLACK) <= 1 and raw.min() < BLACK  # read noise around black 64
    assert np.median(white[dark]) == BLACK


def test_deterministic_for_a_seed_and_rows_are_a_crop():
    cam = small(10, 12, noise=True)
    a, b, c = (render_capture(cam, SceneParams(), seed=s) for s in (7, 7, 8))
    part = render_capture(cam, SceneParams(), seed=7, rows=(31, 77))
    one_band = render_capture(cam.model_copy(update={"band_rows": 4096, "threads": 1}), SceneParams(), seed=7)
    thin = render_capture(cam.model_copy(update={"band_rows": 2}), SceneParams(), seed=7)  # culls objects per band
    assert np.array_equal(one_band[0], a[0]) and np.array_equal(thin[0], a[0])
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
    assert not np.array_equal(a[0], c[0])
    assert np.array_equal(part[0], a[0][31:77]) and np.array_equal(part[1], a[1][31:77])
    assert json.dumps(a[2], sort_keys=True) == json.dumps(b[2], sort_keys=True)


#: sha256 (first 16 hex digits) of frames rendered by the numpy implementation this project
#: shipped before the compiled kernels (commit 04c4ba8): the kernels must reproduce it bit for bit.
NUMPY_RENDER_SHA256 = {
    "checker": ("1d152302bb7dd660", "0f1c7d0556392de7"),
    "ss3rows": ("42b2b8d3ce851fb1", "a752174c59c3eb9e"),
    # the ideal light field is laid on the camera's counted lenslet grid: re-recorded when the grid took
    # LFToolbox's count (the raw frames above still match the numpy implementation's bit for bit)
    "ideal": ("07e3e2b55fe9e23a", "499dccaa8cc6e4a8"),
}


def _sha(a: np.ndarray) -> str:
    import hashlib

    return hashlib.sha256(np.ascontiguousarray(a).tobytes()).hexdigest()[:16]


def test_compiled_render_is_bit_identical_to_the_numpy_render():
    # non-telecentric (exit pupil 46 mm: g ≠ 1), checker / dot / text textures, 3×3 sub-samples,
    # a rows crop with noise: every branch of the kernels against the recorded numpy frames
    # the 432 × 254 sensor camera_for_lenslets(20, 30) gave when the hashes were recorded (the raw frame does
    # not depend on how the lenslets are counted; the ideal light field, laid on the counted grid, does)
    cam = CameraParams(width=432, height=254, exit_pupil_distance_m=0.046)
    scene = SceneParams(objects=[
        PlaneObject(name="a", distance_m=0.22, size_m=(0.01, 0.008), texture=TextureSpec(kind="checker")),
        PlaneObject(name="b", distance_m=0.3, centre_m=(0.002, 0.001), texture=TextureSpec(kind="dot", feature_m=0.001))],
        background=Background(texture=TextureSpec(kind="text")))
    raw, white, _ = render_capture(cam, scene, seed=3)
    assert (_sha(raw), _sha(white)) == NUMPY_RENDER_SHA256["checker"]
    raw, white, _ = render_capture(cam.model_copy(update={"supersample": 3}), SceneParams(), seed=1, rows=(41, 200))
    assert (_sha(raw), _sha(white)) == NUMPY_RENDER_SHA256["ss3rows"]
    assert (_sha(ideal_light_field(cam, scene)), _sha(ideal_weight(cam))) == NUMPY_RENDER_SHA256["ideal"]


@pytest.mark.parametrize("kwargs, match", [
    ({"focus_distance_m": 0.015}, "must exceed the focal length"),
    ({"width": 1001}, "must be even"),
    ({"black_level": 1023}, "black < white"),
    ({"white_level": 2000}, "black < white"),
    ({"exit_pupil_distance_m": 0.01}, "lens–MLA distance"),
    ({"lens_pitch_m": 4e-6}, "at least 4 pixels"),
    ({"width": 30, "height": 30}, "too small"),
    ({"bayer": "RGGB"}, "GRBG"),
    ({"zoom": 3}, "Extra inputs are not permitted"),
])
def test_bad_camera_params_are_rejected(kwargs, match):
    with pytest.raises(ValidationError, match=match):
        CameraParams(**kwargs)


def test_bad_scenes_are_rejected():
    obj = dict(name="a", distance_m=0.2)
    with pytest.raises(ValidationError, match="unique"):
        SceneParams(objects=[PlaneObject(**obj), PlaneObject(**obj)])
    with pytest.raises(ValidationError, match="not in front of the background"):
        SceneParams(objects=[PlaneObject(name="a", distance_m=0.5)])
    with pytest.raises(ValidationError, match="reserved"):
        SceneParams(objects=[PlaneObject(name="background", distance_m=0.2)])
    with pytest.raises(ValidationError, match="in \\[0, 1\\]"):
        TextureSpec(colour=(1.5, 0, 0))
    cam = small(8, 10)
    with pytest.raises(ValueError, match="focal length"):
        render_capture(cam, SceneParams(objects=[PlaneObject(name="a", distance_m=0.018)]))
    with pytest.raises(ValueError, match="rows \\[0, 9999\\) outside"):
        render_capture(cam, SceneParams(), rows=(0, 9999))
    with pytest.raises(ValueError, match="seed must be ≥ 0"):
        render_capture(cam, SceneParams(), seed=-1)
    with pytest.raises(ValueError, match="at least 3×3 lenslets"):
        camera_for_lenslets(2, 10)


def test_written_files_round_trip_through_the_lytro_readers(tmp_path):
    from lfgraph_plugins.lytro.capture import load_lfr
    from lfgraph_plugins.synthetic_camera.files import write_synthetic_capture

    cam = small(12, 16, noise=True)
    paths = write_synthetic_capture(tmp_path / "cap", cam, SceneParams(), seed=5)
    raw, white, truth = render_capture(cam, SceneParams(), seed=5)
    ds = load_lfr(paths["lfr"], white_images=paths["white_images"])
    assert np.array_equal(ds["raw"].values, raw) and np.array_equal(ds["white"].values, white)
    assert ds.attrs["bayer_pattern"] == "GRBG" and ds.attrs["bit_depth"] == 10
    assert ds.attrs["black"] == [[64.0, 64.0], [64.0, 64.0]] and ds.attrs["white"] == [[1023.0] * 2] * 2
    txt = json.loads(paths["white_txt"].read_text())
    assert keys(txt) == keys(json.loads(REAL_TXT().read_text()))  # the real white image's shape
    frame = txt["master"]["picture"]["frameArray"][0]["frame"]
    real = json.loads(REAL_TXT().read_text())["master"]["picture"]["frameArray"][0]["frame"]["metadata"]["devices"]
    mla, lens = frame["metadata"]["devices"]["mla"], frame["metadata"]["devices"]["lens"]
    assert (mla["lensPitch"], mla["rotation"]) == (real["mla"]["lensPitch"], real["mla"]["rotation"])
    assert frame["metadata"]["devices"]["sensor"]["pixelPitch"] == real["sensor"]["pixelPitch"]
    assert frame["privateMetadata"]["camera"]["serialNumber"] == cam.serial
    assert (lens["zoomStep"], lens["focusStep"]) == (cam.zoom_step, cam.focus_step)
    assert ds.attrs["lens"]["zoomStep"] == cam.zoom_step and ds.attrs["camera"]["serial"] == cam.serial
    gt = json.loads(paths["ground_truth"].read_text())
    assert gt["objects"] == json.loads(json.dumps(truth["objects"])) and gt["seed"] == 5
    lf = np.load(paths["ideal_lf"])
    assert lf.shape == tuple(gt["light_field_shape"]) and lf.dtype == np.float32
    assert np.array_equal(lf, ideal_light_field(cam, SceneParams()))
    assert np.load(paths["ideal_weight"]).shape == lf.shape[:4]


def test_reader_returns_raw_white_and_ground_truth(tmp_path):
    from lfgraph.plugins.loading import load_plugins
    from lfgraph.plugins.stage import StageContext

    reader = load_plugins().registry.reader("synthetic-lytro")
    params = reader.Params.model_validate({"size": [20, 28], "seed": 2, "ideal_lf": False,
                                           "camera": {"noise": False}})
    ds = reader().run({}, params, StageContext(capture="c", node="source", artifact_dir=tmp_path))
    assert ds["raw"].dims == ("row", "col") and ds["raw"].dtype == np.uint16 and ds["white"].shape == ds["raw"].shape
    gt = ds.attrs["ground_truth"]
    assert {n: round(o["distance_m"], 3) for n, o in gt["objects"].items()} == {"lion": 0.2, "rhino": 0.25, "bear": 0.3}
    assert gt["objects"]["lion"]["alpha"] < 0 < gt["objects"]["bear"]["alpha"]
    assert ds.attrs["rois"] == gt["rois"] and set(ds.attrs["rois"]) == {"lion", "rhino", "bear"}
    assert (tmp_path / "capture.LFR").is_file() and (tmp_path / "whiteimages" / "MOD_0000.TXT").is_file()
    assert not (tmp_path / "ideal_lf.npy").exists() and "lenslet_grid" not in ds.attrs
    params = params.model_copy(update={"true_grid": True})
    ds = reader().run({}, params, StageContext(capture="c", node="source", artifact_dir=tmp_path / "g"))
    assert ds.attrs["lenslet_grid"] == gt["optics"]["lenslet_grid"]
    with pytest.raises(ValidationError, match="Extra inputs"):
        reader.Params.model_validate({"size": [10, 14], "colour": 1})


def test_source_stage_moves_the_progress_display_once_per_band(tmp_path):
    import io
    import re

    from lfgraph.core import progress
    from lfgraph.plugins.loading import load_plugins
    from lfgraph.plugins.stage import StageContext
    from lfgraph_plugins.synthetic_camera.ideal import IDEAL_BAND_ROWS
    from lfgraph_plugins.synthetic_camera.render import RENDER_BAND_ROWS

    reader = load_plugins().registry.reader("synthetic-lytro")
    params = reader.Params.model_validate({"size": [12, 16], "camera": {"noise": False}})
    out = io.StringIO()
    with progress.Progress(1, out=out, terminal=False, interval=0.0):
        with progress.task("cap", "source"):
            ds = reader().run({}, params, StageContext(capture="cap", node="source", artifact_dir=tmp_path))
    steps = [(int(d), int(t)) for d, t in re.findall(r"^lfgraph: source cap: \d+% band (\d+)/(\d+)$", out.getvalue(), re.M)]
    # one step per band of sensor rows of the raw, then per band of the ideal light field's view rows
    nu, nv, ny = np.load(tmp_path / "ideal_lf.npy", mmap_mode="r").shape[:3]
    total = math.ceil(ds["raw"].shape[0] / RENDER_BAND_ROWS) + math.ceil(nu * nv * ny / IDEAL_BAND_ROWS)
    assert total >= 10 and steps == [(k, total) for k in range(1, total + 1)], out.getvalue()


def test_render_does_not_depend_on_the_bands_or_threads(monkeypatch):
    from lfgraph_plugins.synthetic_camera import ideal, render

    cam = small(14, 18, noise=True)
    scene = SceneParams(objects=[PlaneObject(name="a", distance_m=0.22, size_m=(0.01, 0.008),
                                             rotation_deg=(0.0, 20.0, 0.0))])  # posed: the general kernels
    a = render_capture(cam, SceneParams(), seed=5)
    ga = ideal_light_field(cam, scene)
    monkeypatch.setattr(render, "RENDER_BAND_ROWS", 5)
    monkeypatch.setattr(ideal, "IDEAL_BAND_ROWS", 7)
    for threads in (1, 2):
        b = render_capture(cam.model_copy(update={"threads": threads}), SceneParams(), seed=5)
        assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])
        assert np.array_equal(ga, ideal_light_field(cam.model_copy(update={"threads": threads}), scene))


def test_a_failing_band_stops_the_render_with_its_error():
    from lfgraph_plugins.synthetic_camera.bands import run_bands

    ran = []

    def kernel(start, stop):
        if start == 20:
            raise ValueError(f"band [{start}, {stop}) failed")
        ran.append(start)

    with pytest.raises(ValueError, match=r"band \[20, 30\) failed"):
        run_bands(kernel, 1000, band=10, threads=2)
    assert len(ran) < 99  # the bands after it were dropped
    with pytest.raises(ValueError, match="band must be ≥ 1"):
        run_bands(kernel, 10, band=0, threads=1)


@pytest.mark.parametrize("grid_source", ["true", "estimated"])
def test_lfgraph_decode_of_the_raw_reproduces_the_ideal_light_field(grid_source):
    from lfgraph_plugins.decode import dehex, models, pipeline, resample
    from lfgraph_plugins.lenslet import estimate

    cam = small(41, 61)
    raw, white, _ = render_capture(cam, SceneParams())
    opt = optics(cam)
    grid = opt.grid
    assert resample.view_steps(grid, n_views=15) == pytest.approx(opt.steps, rel=1e-12)  # same samples
    assert (grid.n_rows, dehex.output_width(grid.n_cols, x_scale=grid.pitch_x / grid.pitch_y)) == opt.decoded_shape
    if grid_source == "estimated":  # a decoder's own grid may start at another lenslet
        grid = estimate.estimate_grid(white, kind="hex").model
    lf, _, _ = pipeline.decode_lenslet(raw, geometry=models.LensletGeometry(grid, n_views=15), white=white,
                                       levels=models.RawLevels(bayer="GRBG", black_level=BLACK, white_level=1023))
    ideal = ideal_light_field(cam, SceneParams(), grid=grid)
    assert lf.shape == ideal.shape
    inner = (slice(3, -3), slice(3, -3))
    for u, v in [(0, 0), (-4, 0), (0, 4), (3, -3)]:
        got, want = lf[u + 7, v + 7][inner], ideal[u + 7, v + 7][inner]
        flipped = ideal[7 - u, 7 - v][inner]
        assert np.abs(got - want).mean() < 0.02, (u, v)
        if (u, v) != (0, 0):  # the match tells the view orientation apart
            assert np.abs(got - flipped).mean() > 2 * np.abs(got - want).mean(), (u, v)


def test_ground_truth_on_another_grid_is_the_same_scene_shifted():
    from dataclasses import replace

    from lfgraph_plugins.synthetic_camera.ideal import decoded_rois

    cam = small(41, 61)
    gm = optics(cam).grid
    oy, ox = gm.centre_at(2, 0)  # a grid starting two lenslet rows lower
    other = replace(gm, offset_y=float(oy), offset_x=float(ox), n_rows=gm.n_rows - 2)
    truth = render_capture(cam, SceneParams(), rows=(0, 2))[2]
    assert decoded_rois(cam, SceneParams(), other) == {
        n: [y0 - 2, y1 - 2, x0, x1] for n, (y0, y1, x0, x1) in truth["rois"].items()}
    a, b = ideal_light_field(cam, SceneParams()), ideal_light_field(cam, SceneParams(), grid=other)
    assert np.allclose(b, a[:, :, 2:], atol=1e-6)
    assert np.allclose(ideal_weight(cam, grid=other), ideal_weight(cam)[:, :, 2:])


def test_lfgraph_grid_estimation_finds_the_true_grid(white_cam):
    from lfgraph_plugins.lenslet import estimate

    cam, white = white_cam
    true = optics(cam).grid
    model = estimate.estimate_grid(white, kind="hex").model
    yy, xx = np.mgrid[20: cam.height - 20: 37, 20: cam.width - 20: 41]
    pts = np.stack([yy, xx], -1).reshape(-1, 2).astype(float)
    a = model.centre_at(*model.nearest_index(pts).T)
    b = true.centre_at(*true.nearest_index(pts).T)
    assert np.abs(a - b).max() < 0.1
