"""Quality metrics (seed paper §2.3): BIQA kernels, Diff % (eq. 13), PSNR / SSIM and their stages."""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import xarray as xr

from lfgraph import StageContext
from lfgraph_plugins.quality.friqa import psnr, ssim
from lfgraph_plugins.quality.metrics import (
    BIQA_METRICS,
    diff_percent,
    mean_gradient_magnitude,
    mean_intensity,
    tenengrad,
    variance_of_laplacian,
)
from lfgraph_plugins.quality.stage import Biqa, BiqaDiff, FrIqa

RNG = np.random.default_rng(7)


def ctx(tmp_path=None, **metadata):
    return StageContext(capture="cap", node="node", metadata=metadata, artifact_dir=tmp_path or ".")


def refocused_ds(images, names, rois=None):
    ds = xr.Dataset(
        {"refocused": (("roi", "y", "x", "channel"), np.asarray(images, np.float32))},
        coords={"roi": list(names), "channel": ["R", "G", "B"][: np.shape(images)[-1]]},
    )
    if rois is not None:
        ds.attrs["rois"] = rois
    return ds


# --- BIQA kernels against independent formulas ------------------------------------------------


def test_lov_of_checkerboard_matches_closed_form():
    n = 16
    board = (np.add.outer(np.arange(n), np.arange(n)) % 2).astype(np.float32)
    # 4-neighbour Laplacian with replicated borders: ±4 inside, ±3 on edges, ±2 at corners; mean 0.
    expected = ((n - 2) ** 2 * 16 + 4 * (n - 2) * 9 + 4 * 4) / n**2
    assert variance_of_laplacian(board) == pytest.approx(expected, rel=1e-6)


def test_lov_matches_hand_stencil_on_random_image():
    img = RNG.random((40, 50)).astype(np.float32)
    p = np.pad(img.astype(np.float64), 1, mode="edge")
    lap = p[:-2, 1:-1] + p[2:, 1:-1] + p[1:-1, :-2] + p[1:-1, 2:] - 4 * p[1:-1, 1:-1]
    assert variance_of_laplacian(img) == pytest.approx(np.var(lap), rel=1e-5)


def test_gradient_of_ramp_matches_closed_form():
    n, a = 32, 0.01
    ramp = np.tile(a * np.arange(n, dtype=np.float32), (n, 1))
    # Sobel gx = 8a inside, 4a in the two replicated border columns; gy = 0.
    expected = a * (8 * (n - 2) + 4 * 2) / n
    assert mean_gradient_magnitude(ramp) == pytest.approx(expected, rel=1e-5)
    assert tenengrad(ramp) == pytest.approx(a**2 * (64 * (n - 2) + 16 * 2) / n, rel=1e-5)


def test_tenengrad_bounds_gradient_squared():
    img = RNG.random((30, 30, 3)).astype(np.float32)
    assert tenengrad(img) >= mean_gradient_magnitude(img) ** 2


def test_intensity_is_rec601_luma_mean():
    img = np.empty((8, 9, 3), np.float32)
    img[...] = (0.2, 0.5, 0.8)
    assert mean_intensity(img) == pytest.approx(0.299 * 0.2 + 0.587 * 0.5 + 0.114 * 0.8, rel=1e-6)
    assert list(BIQA_METRICS) == ["tenengrad", "lov", "gradient", "intensity"]


def test_diff_percent_value_sign_and_undefined():
    np.testing.assert_allclose(diff_percent([110.0, 90.0], [100.0, 100.0]), [10.0, -10.0])
    assert np.isnan(diff_percent([1.0], [0.0])[0])
    with pytest.raises(ValueError, match="shape"):
        diff_percent([1.0, 2.0], [1.0])


def test_diff_sign_blur_degrades_sharpness_and_gain_raises_intensity():
    img = RNG.random((48, 48, 3)).astype(np.float32) * 0.5
    blurred = cv2.GaussianBlur(img, (0, 0), 1.5)
    orig = np.array([fn(img) for fn in BIQA_METRICS.values()])
    blur = np.array([fn(blurred) for fn in BIQA_METRICS.values()])
    d = diff_percent(blur, orig)
    assert np.all(d[:3] < 0)
    assert abs(d[3]) < 1.0  # blurring keeps the mean
    assert diff_percent([mean_intensity(img * 1.2)], [mean_intensity(img)])[0] == pytest.approx(20.0, rel=1e-4)


# --- FR-IQA kernels ---------------------------------------------------------------------------


def test_psnr_matches_hand_formula_for_both_ranges():
    ref = RNG.random((40, 40, 3))
    test = np.clip(ref + RNG.normal(0, 0.02, ref.shape), 0, 1)
    mse = np.mean((ref - test) ** 2)
    assert psnr(ref, test, data_range=1.0) == pytest.approx(10 * np.log10(1.0 / mse), rel=1e-9)
    assert psnr(ref * 255, test * 255, data_range=255.0) == pytest.approx(10 * np.log10(1.0 / mse), rel=1e-9)
    assert psnr(ref, ref, data_range=1.0) == float("inf")


def test_ssim_identical_is_one_and_constant_images_match_formula():
    img = RNG.random((32, 32, 3))
    assert ssim(img, img, data_range=1.0) == pytest.approx(1.0)
    assert ssim(img[..., 0], img[..., 0], data_range=1.0) == pytest.approx(1.0)
    a, b, c1 = 0.3, 0.6, (0.01 * 1.0) ** 2
    got = ssim(np.full((20, 20), a), np.full((20, 20), b), data_range=1.0)
    assert got == pytest.approx((2 * a * b + c1) / (a * a + b * b + c1), rel=1e-6)
    noisy = np.clip(img + RNG.normal(0, 0.1, img.shape), 0, 1)
    assert 0 < ssim(img, noisy, data_range=1.0) < 1


def test_friqa_bad_inputs():
    with pytest.raises(ValueError, match=r"reference has shape \(10, 10\) but test has shape \(10, 11\)"):
        psnr(np.zeros((10, 10)), np.zeros((10, 11)), data_range=1.0)
    with pytest.raises(ValueError, match="at least 11×11"):
        ssim(np.zeros((8, 8)), np.zeros((8, 8)), data_range=1.0)
    with pytest.raises(ValueError, match="data_range"):
        psnr(np.zeros((4, 4)), np.ones((4, 4)), data_range=0.0)


# --- stages -----------------------------------------------------------------------------------


def test_biqa_stage_scores_each_roi_window():
    imgs = RNG.random((2, 40, 50, 3)).astype(np.float32)
    rois = {"lion": [0, 20, 0, 25], "rhino": [10, 40, 20, 50]}
    out = Biqa().run({"images": refocused_ds(imgs, ["lion", "rhino"], rois)}, Biqa.Params(), ctx())
    assert out["metrics"].dims == ("roi", "metric")
    assert list(out["metric"].values) == ["tenengrad", "lov", "gradient", "intensity"]
    win = imgs[1, 10:40, 20:50]
    assert float(out["metrics"].sel(roi="rhino", metric="lov")) == pytest.approx(variance_of_laplacian(win))
    assert float(out["metrics"].sel(roi="lion", metric="tenengrad")) == pytest.approx(tenengrad(imgs[0, :20, :25]))
    json.dumps(out.attrs)


def test_biqa_rois_from_metadata_and_image_variable():
    img = RNG.random((30, 30, 3)).astype(np.float32)
    ds = xr.Dataset({"image": (("y", "x", "channel"), img)})
    out = Biqa().run({"images": ds}, Biqa.Params(), ctx(rois={"a": [0, 10, 0, 10], "b": [5, 30, 5, 30]}))
    assert list(out["roi"].values) == ["a", "b"]
    assert float(out["metrics"].sel(roi="b", metric="intensity")) == pytest.approx(mean_intensity(img[5:, 5:]))
    full = Biqa().run({"images": ds}, Biqa.Params(), ctx())
    assert list(full["roi"].values) == ["full"]


def test_biqa_bad_inputs():
    imgs = RNG.random((1, 20, 20, 3)).astype(np.float32)
    with pytest.raises(ValueError, match="ROI 'ghost' has no window"):
        Biqa().run({"images": refocused_ds(imgs, ["ghost"])}, Biqa.Params(), ctx(rois={"other": [0, 5, 0, 5]}))
    with pytest.raises(ValueError, match=r"ROI 'big' = \[0, 50, 0, 5\] is outside the 20×20 image"):
        Biqa().run({"images": refocused_ds(imgs, ["big"], {"big": [0, 50, 0, 5]})}, Biqa.Params(), ctx())
    with pytest.raises(ValueError, match="no variable 'refocused'"):
        Biqa().run({"images": xr.Dataset({"lf": (("a",), [1.0])})}, Biqa.Params(), ctx())


def test_biqa_diff_stage_aligns_and_checks():
    rois = {"a": [0, 20, 0, 20], "b": [0, 10, 0, 10]}
    imgs = RNG.random((2, 20, 20, 3)).astype(np.float32)
    sharp = Biqa().run({"images": refocused_ds(imgs, ["a", "b"], rois)}, Biqa.Params(), ctx())
    blur = Biqa().run(
        {"images": refocused_ds([cv2.GaussianBlur(i, (0, 0), 1.0) for i in imgs[::-1]], ["b", "a"], rois)},
        Biqa.Params(),
        ctx(),
    )
    out = BiqaDiff().run({"original": sharp, "test": blur}, BiqaDiff.Params(), ctx())
    d = out["diff_percent"].sel(roi="a")
    assert float(d.sel(metric="tenengrad")) < 0
    m_o = float(sharp["metrics"].sel(roi="a", metric="lov"))
    m_t = float(blur["metrics"].sel(roi="a", metric="lov"))
    assert float(d.sel(metric="lov")) == pytest.approx((m_t - m_o) / m_o * 100)
    with pytest.raises(ValueError, match=r"input 'original' has rois \['a', 'b'\] but input 'test' has \['a'\]"):
        BiqaDiff().run({"original": sharp, "test": sharp.sel(roi=["a"])}, BiqaDiff.Params(), ctx())


def test_fr_iqa_stage_windows_full_image_and_shape_error():
    rois = {"a": [0, 20, 0, 30], "b": [10, 40, 10, 40]}
    ref = RNG.random((2, 40, 40, 3)).astype(np.float32)
    test = np.clip(ref + RNG.normal(0, 0.03, ref.shape), 0, 1).astype(np.float32)
    out = FrIqa().run(
        {"reference": refocused_ds(ref, ["a", "b"], rois), "test": refocused_ds(test, ["a", "b"])},
        FrIqa.Params(data_range=1.0),
        ctx(),
    )
    wa, wb = ref[0, :20, :30].astype(np.float64), test[0, :20, :30].astype(np.float64)
    assert float(out["psnr"].sel(roi="a")) == pytest.approx(10 * np.log10(1 / np.mean((wa - wb) ** 2)), rel=1e-6)
    full = 10 * np.log10(1 / np.mean((ref[1].astype(np.float64) - test[1]) ** 2))
    assert float(out["psnr_full"].sel(roi="b")) == pytest.approx(full, rel=1e-6)
    assert 0 < float(out["ssim"].sel(roi="b")) < 1
    same = FrIqa().run(
        {"reference": refocused_ds(ref, ["a", "b"], rois), "test": refocused_ds(ref, ["a", "b"])},
        FrIqa.Params(),
        ctx(),
    )
    np.testing.assert_allclose(same["ssim"].values, 1.0)
    assert np.all(np.isinf(same["psnr"].values))
    image = xr.Dataset({"image": (("y", "x", "channel"), ref[0])})
    bcast = FrIqa().run({"reference": image, "test": refocused_ds(test, ["a", "b"], rois)}, FrIqa.Params(), ctx())
    assert float(bcast["psnr"].sel(roi="a")) == pytest.approx(float(out["psnr"].sel(roi="a")), rel=1e-6)
    small = refocused_ds(test[:, :38], ["a", "b"])
    with pytest.raises(ValueError, match=r"reference 'refocused' has shape \(2, 40, 40, 3\).*test 'refocused' has shape \(2, 38, 40, 3\)"):
        FrIqa().run({"reference": refocused_ds(ref, ["a", "b"], rois), "test": small}, FrIqa.Params(), ctx())
