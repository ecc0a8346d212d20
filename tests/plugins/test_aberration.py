"""Aberration correction (seed paper §2.2.1, §3.2): radial distortion, border views, dim-view dehazing."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest

from lfgraph import StageContext
from lfgraph.model import make_light_field
from lfgraph.testing import shared_data
from lfgraph_plugins.aberration.dehaze import dehaze, guided_filter
from lfgraph_plugins.aberration.distortion import (
    RadialDistortion,
    distortion_maps,
    measurement_points,
    relative_radial_distortion,
    remap,
)
from lfgraph_plugins.aberration.stage import DistortionCorrection, VignettingCorrection
from lfgraph_plugins.aberration.vignetting import view_means

SHAPE = (240, 320)
K1, K2 = -0.15, 0.05


def ctx(**metadata):
    return StageContext(capture="cap", node="node", metadata=metadata)


def dot_grid(shape=SHAPE, seed=0):
    ny, nx = shape
    ys, xs = np.linspace(24, ny - 25, 7), np.linspace(24, nx - 25, 9)
    pts = np.array([[y, x] for y in ys for x in xs])
    return pts + np.random.default_rng(seed).uniform(-0.5, 0.5, pts.shape)


def render_dots(points, qy, qx, sigma=2.0):
    img = np.zeros(qy.shape)
    for y, x in points:
        img += np.exp(-((qy - y) ** 2 + (qx - x) ** 2) / (2 * sigma**2))
    return img.astype(np.float32)


def centroids(img, points, half=7):
    yy, xx = np.mgrid[0 : img.shape[0], 0 : img.shape[1]]
    out = []
    for y, x in points:
        w = img * ((np.abs(yy - y) <= half) & (np.abs(xx - x) <= half))
        out.append([(w * yy).sum() / w.sum(), (w * xx).sum() / w.sum()])
    return np.array(out)


def rms(a, b):
    return float(np.sqrt(np.mean(np.sum((np.asarray(a) - np.asarray(b)) ** 2, axis=-1))))


# --- radial distortion ------------------------------------------------------------------------


def test_point_inverse_is_exact_and_beats_first_order_eq5():
    model = RadialDistortion.for_image(SHAPE, k1=K1, k2=K2)
    pts = dot_grid()
    dist = model.distort_points(pts)
    assert np.max(np.abs(dist - pts)) > 5  # a real distortion: several pixels at the corners
    assert rms(model.undistort_points(dist), pts) < 1e-9
    # Eq. 5 divides by the factor at the *distorted* radius: first-order only.
    c = np.array(model.centre)
    rho_d2 = np.sum((dist - c) ** 2, axis=1) / model.norm_radius**2
    eq5 = c + (dist - c) / (1 + K1 * rho_d2 + K2 * rho_d2**2)[:, None]
    assert rms(eq5, pts) > 0.1


def test_image_resampling_residual_below_005px_rms():
    """Gaussian dots, exactly distorted, corrected by the stage: centroids back within 0.05 px RMS."""
    model = RadialDistortion.for_image(SHAPE, k1=K1, k2=K2)
    pts = dot_grid()
    my, mx = distortion_maps(model, SHAPE)  # undistorted position of every captured pixel
    captured = render_dots(pts, my, mx)
    lf = np.broadcast_to(captured[None, None, :, :, None], (2, 2) + SHAPE + (1,)).copy()
    stage = DistortionCorrection()
    for interp, limit in (("lanczos", 0.05), ("cubic", 0.05), ("spline", 0.01)):
        out = stage.run({"lf": make_light_field(lf)}, stage.Params(k1=K1, k2=K2, interpolation=interp), ctx())
        corrected = out["lf"].values
        assert np.array_equal(corrected[0, 0], corrected[1, 1])  # one map for every view
        got = rms(centroids(corrected[0, 0, :, :, 0], pts), pts)
        assert got <= limit, (interp, got)
    before = rms(centroids(captured, pts), pts)
    assert before > 2.0


def test_eq23_R_at_the_nine_points_matches_the_model():
    model = RadialDistortion.for_image(SHAPE, k1=K1, k2=K2)
    r, p_u = relative_radial_distortion(model, measurement_points(SHAPE))
    rho2 = np.sum((p_u - np.array(model.centre)) ** 2, axis=1) / model.norm_radius**2
    np.testing.assert_allclose(r, np.abs(K1 * rho2 + K2 * rho2**2) * 100, atol=1e-9)
    assert r[4] == 0.0  # the centre
    assert r[0] == pytest.approx(r[8]) and r[0] > r[1] > 0  # corners distort most
    lf = make_light_field(np.zeros((1, 1) + SHAPE + (1,), np.float32))
    meta = {"calibration": {"distortion": {"k1": K1, "k2": K2}}}
    out = DistortionCorrection().run({"lf": lf}, DistortionCorrection.Params(), ctx(**meta))
    np.testing.assert_allclose(out["R_percent"].values, r)
    assert out.attrs["distortion"]["source"] == "metadata calibration.distortion"
    json.dumps(out.attrs)


def test_non_invertible_coefficients_say_where_they_fold():
    lf = make_light_field(np.zeros((1, 1) + SHAPE + (1,), np.float32))
    with pytest.raises(ValueError, match=r"not invertible over the 240×320 image: .*folds .* at undistorted r = 115\.5 px"):
        DistortionCorrection().run({"lf": lf}, DistortionCorrection.Params(k1=-1.0, k2=0.0), ctx())
    with pytest.raises(ValueError, match="no undistorted preimage"):
        RadialDistortion.for_image(SHAPE, k1=-0.3, k2=0.0).check_invertible(SHAPE)
    with pytest.raises(ValueError, match="no coefficients"):
        DistortionCorrection().run({"lf": lf}, DistortionCorrection.Params(), ctx())


def test_remap_rejects_unknown_interpolation():
    with pytest.raises(ValueError, match="unknown interpolation 'nearest-ish'"):
        remap(np.zeros((4, 4)), np.zeros((4, 4)), np.zeros((4, 4)), interpolation="nearest-ish")


# --- dehaze ------------------------------------------------------------------------------------


def hazy_scene(seed=1):
    rng = np.random.default_rng(seed)
    ny, nx = 160, 200
    clear = np.zeros((ny, nx, 3), np.float32)
    for y0 in range(0, ny, 20):
        for x0 in range(0, nx, 20):
            col = rng.uniform(0.2, 0.9, 3)
            col[rng.integers(3)] = rng.uniform(0, 0.05)  # the dark channel prior holds
            clear[y0 : y0 + 20, x0 : x0 + 20] = col
    clear = np.clip(clear + rng.normal(0, 0.01, clear.shape), 0, 1).astype(np.float32)
    t = np.tile((0.3 + 0.6 * np.arange(nx) / nx).astype(np.float32), (ny, 1))
    t[:24] = 0.03  # distant, nearly opaque haze ("sky")
    airlight = np.array([0.85, 0.88, 0.9], np.float32)
    return clear, clear * t[..., None] + airlight * (1 - t[..., None]), t, airlight


def test_dehaze_recovers_clear_image_better_than_input():
    clear, hazy, t, airlight = hazy_scene()
    j, t_est, a_est = dehaze(hazy, radius=20)
    scene = slice(24, None)
    err_in = float(np.sqrt(np.mean((hazy - clear)[scene] ** 2)))
    err_out = float(np.sqrt(np.mean((j - clear)[scene] ** 2)))
    assert err_out < 0.35 * err_in, (err_in, err_out)
    np.testing.assert_allclose(a_est, airlight, atol=0.05)
    assert float(np.sqrt(np.mean((t_est - t)[scene] ** 2))) < 0.06


def test_guided_filter_preserves_edges_of_the_guide_and_smooths_noise():
    guide = np.zeros((60, 60))
    guide[:, 30:] = 1.0
    noisy = guide + np.random.default_rng(3).normal(0, 0.2, guide.shape)
    q = guided_filter(guide, noisy, radius=4, eps=1e-3)
    assert np.std(q[:, :25]) < 0.25 * np.std(noisy[:, :25])
    assert q[:, 33:].mean() - q[:, :27].mean() > 0.9


# --- vignetting: border views and dim views ---------------------------------------------------


def test_border_crop_and_too_few_views():
    lf = make_light_field(np.ones((15, 15, 8, 8, 1), np.float32))
    out = VignettingCorrection().run({"lf": lf}, VignettingCorrection.Params(), ctx())
    assert out.sizes["u"] == 13 and out.sizes["v"] == 13
    assert list(out["u"].values) == list(range(-6, 7))
    assert len(out.attrs["vignetting"]["dropped_views"]) == 15 * 15 - 13 * 13
    assert not out["dehazed"].values.any()
    small = make_light_field(np.ones((9, 9, 8, 8, 1), np.float32))
    with pytest.raises(ValueError, match=r"too few views for the border crop: the light field has 9 views along u"):
        VignettingCorrection().run({"lf": small}, VignettingCorrection.Params(n_keep=6), ctx())
    even = make_light_field(np.ones((4, 4, 8, 8, 1), np.float32))
    with pytest.raises(ValueError, match=r"keeping \|u\| ≤ 0.2 leaves no view"):
        VignettingCorrection().run({"lf": even}, VignettingCorrection.Params(n_keep=0.2), ctx())


def test_dim_views_are_dehazed_and_gain_matched():
    rng = np.random.default_rng(5)
    base = cv2.GaussianBlur(rng.random((64, 80, 3)).astype(np.float32), (0, 0), 2) * 0.8
    lf = np.broadcast_to(base, (7, 7, 64, 80, 3)).copy()
    for iu, iv in ((0, 0), (0, 6), (6, 0), (6, 6), (1, 1)):
        lf[iu, iv] *= 0.55
    out = VignettingCorrection().run({"lf": make_light_field(lf)}, VignettingCorrection.Params(n_keep=2), ctx())
    # 7×7 → 5×5: the four dim corners are dropped, view (1, 1) → (-2, -2) remains dim.
    assert out["dehazed"].values.sum() == 1 and bool(out["dehazed"].sel(u=-2, v=-2))
    assert out.attrs["vignetting"]["dehazed_views"] == [[-2.0, -2.0]]
    assert float(out["mean_ratio_before"].sel(u=-2, v=-2)) == pytest.approx(0.55, rel=1e-3)
    np.testing.assert_allclose(out["mean_ratio_after"].values, 1.0, atol=1e-4)
    untouched = out["lf"].sel(u=0, v=1).values
    np.testing.assert_array_equal(untouched, base)


def load_epinet():
    folder = shared_data("lytro_illum_decoded_epinet_2067")
    views = np.empty((9, 9, 383, 552, 3), np.float32)
    for r in range(9):
        for c in range(9):
            path = folder / f"2067_{r + 1:02d}_{c + 1:02d}.png"
            img = cv2.imread(str(path), cv2.IMREAD_COLOR)
            assert img is not None, path
            views[r, c] = img[..., ::-1]
    x = views / 255.0
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4).astype(np.float32)  # sRGB → linear


@pytest.fixture(scope="module")
def epinet():
    return load_epinet()


def test_epinet_corner_views_within_10_percent_of_centre(epinet):
    before = view_means(epinet) / view_means(epinet)[4, 4]
    corners = [before[0, 0], before[0, 8], before[8, 0], before[8, 8]]
    print("EPINET 9×9 corner/centre mean (linear) before:", np.round(corners, 4))
    stage = VignettingCorrection()
    out = stage.run({"lf": make_light_field(epinet)}, stage.Params(n_keep=3), ctx())  # 9×9 → 7×7
    after = out["mean_ratio_after"].values
    for iu, iv in ((0, 0), (0, -1), (-1, 0), (-1, -1)):
        assert abs(after[iu, iv] - 1) <= 0.10
    print("7×7 corners before:", np.round(out["mean_ratio_before"].values[[0, 0, -1, -1], [0, -1, 0, -1]], 4),
          "after:", np.round(after[[0, 0, -1, -1], [0, -1, 0, -1]], 4), "dehazed:", int(out["dehazed"].sum()))
    # The same real views with the 7×7 corners darkened to 60 % (a strong vignette): corrected too.
    dark = epinet[1:8, 1:8].copy()
    for iu, iv in ((0, 0), (0, 6), (6, 0), (6, 6)):
        dark[iu, iv] *= 0.6
    out = stage.run({"lf": make_light_field(dark)}, stage.Params(n_keep=None), ctx())
    assert out["dehazed"].values.sum() == 4
    assert set(map(tuple, out.attrs["vignetting"]["dehazed_views"])) == {(-3, -3), (-3, 3), (3, -3), (3, 3)}
    after = out["mean_ratio_after"].values
    for iu, iv in ((0, 0), (0, 6), (6, 0), (6, 6)):
        assert abs(after[iu, iv] - 1) <= 0.10
        assert abs(out["mean_ratio_before"].values[iu, iv] - 1) > 0.35


def test_distortion_weight_is_zero_where_the_source_leaves_the_image():
    ny, nx = 60, 80
    lf = np.random.default_rng(2).random((1, 2, ny, nx, 3)).astype(np.float32)
    ds = make_light_field(lf, weight=np.ones((1, 2, ny, nx), np.float32))
    meta = {"calibration": {"distortion": {"k1": 0.2, "centre": [30.0, 40.0], "norm_radius": 50.0}}}
    out = DistortionCorrection().run({"lf": ds}, DistortionCorrection.Params(), ctx(**meta))
    w = out["weight"].values[0, 0]
    assert w[0, 0] == 0.0 and w[30, 40] == 1.0  # pincushion: the corners sample outside
    assert out.attrs["distortion"]["norm_radius_px"] == 50.0
    model = RadialDistortion(0.2, 0.0, (30.0, 40.0), 50.0)
    src = model.distort_points(np.array([[0.0, 0.0]]))[0]
    assert src[0] < -0.5 and src[1] < -0.5
    np.testing.assert_allclose(out["lf"].values[0, 0, 30, 40], lf[0, 0, 30, 40], atol=1e-6)
