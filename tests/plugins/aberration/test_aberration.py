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
from lfgraph_plugins.aberration.vignetting import correct_dim_views, view_means
from lfgraph_plugins.synthetic_scene.stage import SyntheticScene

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
    out = VignettingCorrection().run({"lf": make_light_field(lf)}, VignettingCorrection.Params(n_keep=2, dehaze=True), ctx())
    # 7×7 → 5×5: the four dim corners are dropped, view (1, 1) → (-2, -2) remains dim.
    assert out["dehazed"].values.sum() == 1 and bool(out["dehazed"].sel(u=-2, v=-2))
    assert out.attrs["vignetting"]["dehazed_views"] == [[-2.0, -2.0]]
    assert float(out["mean_ratio_before"].sel(u=-2, v=-2)) == pytest.approx(0.55, rel=1e-3)
    # the truth is the undimmed view `base`: the corrected view is closer to it than the input
    corrected = out["lf"].sel(u=-2, v=-2).values
    assert _rel_error(corrected, base) <= 0.32 < _rel_error(0.55 * base, base)  # measured 0.28; 0.45 before
    untouched = out["lf"].sel(u=0, v=1).values
    np.testing.assert_array_equal(untouched, base)


def test_dim_view_correction_of_a_strided_block_equals_that_of_its_copy_and_leaves_the_input():
    """The stage hands the kernel the kept views as a slice of the input (no copy): same result as
    on a contiguous copy, the input untouched, and the ratios those of numpy's means."""
    rng = np.random.default_rng(8)
    lf = rng.random((7, 7, 24, 30, 3)).astype(np.float32)
    lf[1, 1] *= 0.5
    lf[5, 4] *= 0.7
    before = lf.copy()
    block = lf[1:-1, 1:-1]  # strided view
    off = np.arange(-2.0, 3.0)
    got = correct_dim_views(block, off, off, threshold=0.9)
    want = correct_dim_views(np.ascontiguousarray(block), off, off, threshold=0.9)
    np.testing.assert_array_equal(lf, before)
    for key in ("lf", "dim", "gain", "ratio_before", "ratio_after"):
        np.testing.assert_array_equal(got[key], want[key], err_msg=key)
    assert got["dim"].sum() == 2 and got["dim"][0, 0] and got["dim"][4, 3]
    means = block.astype(np.float64).mean(axis=(2, 3)) @ np.array([0.299, 0.587, 0.114])
    np.testing.assert_allclose(got["ratio_before"], means / means[2, 2], rtol=1e-12)
    np.testing.assert_array_equal(got["lf"][~got["dim"]], block[~got["dim"]])


def _rel_error(a, truth, axes=None):
    """RMS of (a − truth) over RMS of truth (per view when ``axes`` are the pixel axes)."""
    return np.sqrt(((a - truth) ** 2).mean(axis=axes)) / np.sqrt((truth ** 2).mean(axis=axes))


def cos4_falloff(n: int, rho: float) -> np.ndarray:
    """``(n, n)`` gains cos⁴(atan(ρ·r)), r = distance of a view from the centre in view steps."""
    off = np.arange(n) - (n - 1) / 2
    return np.cos(np.arctan(rho * np.hypot(off[:, None], off[None, :]))) ** 4


RHO = 0.15  # 7×7 views: the corners get cos⁴ = 0.51, the views next to the centre 0.96


def _vignetted(truth):
    g = cos4_falloff(truth.shape[0], RHO)
    return truth * g[:, :, None, None, None].astype(np.float32)


@pytest.mark.parametrize("dehaze, worst_after", [(False, 0.01), (True, 0.2)])
def test_known_cos4_falloff_on_a_known_scene_is_undone(dehaze, worst_after):
    """Measured: 40 of 49 views below the 0.9 threshold, relative RMS error vs the un-vignetted
    views 0.32 median (0.49 worst) before; after: gain only 0.0017 median (0.0039 worst), every
    view closer; with the dark-channel dehaze (dehaze: true, the paper's step) 0.178 median (0.181 worst): the
    strongly dimmed views get closer, the ones dimmed by less than ≈ 18 % end further away."""
    scene = SyntheticScene()
    params = scene.Params.model_validate({"views": 7, "size": [64, 96], "seed": 4, "objects": [
        {"name": "a", "alpha": 0.8, "rect": [8, 56, 6, 44]}, {"name": "b", "alpha": -0.5, "rect": [8, 56, 52, 90]}]})
    truth = scene.run({}, params, ctx())["lf"].values
    vig = _vignetted(truth)
    stage = VignettingCorrection()
    out = stage.run({"lf": make_light_field(vig)}, stage.Params(n_keep=None, dehaze=dehaze), ctx())
    dim = cos4_falloff(7, RHO) < 0.9
    np.testing.assert_array_equal(out["mean_ratio_before"].values < 0.9, dim)
    before = _rel_error(vig, truth, axes=(2, 3, 4))
    after = _rel_error(out["lf"].values, truth, axes=(2, 3, 4))
    assert np.median(before[dim]) > 0.3
    assert after[dim].max() <= worst_after, after[dim].max()
    if dehaze:
        assert np.median(after[dim]) < 0.6 * np.median(before[dim])
        assert np.all(after[dim][before[dim] > 0.2] < before[dim][before[dim] > 0.2])
    else:
        assert np.all(after[dim] < before[dim])
    np.testing.assert_array_equal(out["lf"].values[~dim], vig[~dim])  # views above the threshold: untouched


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


def test_epinet_views_with_a_known_cos4_falloff_against_the_views_as_captured(epinet):
    """The real 7×7 central views are the truth; a stated cos⁴ fall-off (ρ = 0.15) dims them.

    Measured: relative RMS error vs the views as captured 0.32 median (0.49 worst) over the 40
    dim views before; gain matching alone (the default) brings them to 0.016 median (0.035 worst). The
    paper's dark-channel dehaze moves them *further* from the truth (0.39 median, 0.42 worst): the
    paper's dehaze step does not restore a real view's content, it changes it.
    """
    print("EPINET 9×9 corner/centre mean (linear):",
          np.round((view_means(epinet) / view_means(epinet)[4, 4])[[0, 0, 8, 8], [0, 8, 0, 8]], 4))
    truth = epinet[1:8, 1:8]
    vig = _vignetted(truth)
    dim = cos4_falloff(7, RHO) < 0.9
    stage = VignettingCorrection()
    before = _rel_error(vig, truth, axes=(2, 3, 4))
    gain_only = stage.run({"lf": make_light_field(vig)}, stage.Params(n_keep=None, dehaze=False), ctx())
    after = _rel_error(gain_only["lf"].values, truth, axes=(2, 3, 4))
    assert np.median(before[dim]) > 0.3 and np.all(after[dim] < before[dim]) and after[dim].max() <= 0.05
    dehazed = stage.run({"lf": make_light_field(vig)}, stage.Params(n_keep=None, dehaze=True), ctx())
    assert int(dehazed["dehazed"].sum()) == int(dim.sum())
    after_dehaze = _rel_error(dehazed["lf"].values, truth, axes=(2, 3, 4))
    print(f"EPINET known fall-off: rel. error before {np.median(before[dim]):.3f}, gain only "
          f"{np.median(after[dim]):.3f}, with dehaze {np.median(after_dehaze[dim]):.3f} (medians over dim views)")
    assert np.median(after_dehaze[dim]) > np.median(after[dim])  # the stated finding: dehaze costs fidelity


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


def test_the_default_correction_brings_the_synthetic_cameras_dim_views_closer_to_the_truth(tmp_path):
    """Decoded without the white image, a synthetic capture's outer views keep the micro-images' fall-off;
    the truth is the camera's ideal (un-vignetted) light field, scaled per channel by the centre view (the
    stage's reference). Measured (40 × 60 lenslets): dim views 0.159 → 0.114 median relative RMS error with the
    default (gain only), 0.193 with the paper's dehaze — further than uncorrected."""
    import xarray as xr

    from lfgraph_plugins.decode.stage import LensletDecode
    from lfgraph_plugins.synthetic_camera.reader import SyntheticLytro

    reader = SyntheticLytro()
    c = StageContext(capture="synthetic", node="source", artifact_dir=tmp_path / "capture")
    raw = reader.run({}, reader.Params(size=(40, 60), seed=3), c)
    grid = xr.Dataset(attrs={"lenslet_grid": raw.attrs["ground_truth"]["optics"]["lenslet_grid"]})
    dec = LensletDecode().run({"raw": raw, "grid": grid}, LensletDecode.Params(contact_sheet=False, devignette=False), c)
    ideal = np.load(raw.attrs["synthetic_files"]["ideal_lf"])[1:14, 1:14]
    stage = VignettingCorrection()
    gain = stage.run({"lf": dec}, stage.Params(), ctx())
    paper = stage.run({"lf": dec}, stage.Params(dehaze=True), ctx())
    lf0, w = gain["lf"].values, dec["weight"].values[1:14, 1:14] > 0
    before = dec["lf"].values[1:14, 1:14]
    scale = before[6, 6][w[6, 6]].mean(axis=0) / ideal[6, 6][w[6, 6]].mean(axis=0)
    truth = ideal * scale.astype(np.float32)

    def err(lf):
        num = (((lf - truth) ** 2) * w[..., None]).sum(axis=(2, 3, 4))
        return np.sqrt(num / np.maximum(((truth ** 2) * w[..., None]).sum(axis=(2, 3, 4)), 1e-12))

    dim = (gain["mean_ratio_before"].values < 0.9) & w.any(axis=(2, 3))
    assert dim.sum() >= 8 and not gain["dehazed"].values.any()
    e_before, e_gain, e_paper = (np.median(err(x)[dim]) for x in (before, lf0, paper["lf"].values))
    print(f"dim views: before {e_before:.3f}, default (gain) {e_gain:.3f}, paper's dehaze {e_paper:.3f}")
    assert e_gain < 0.75 * e_before and e_gain < e_paper
