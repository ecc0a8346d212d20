"""Tests of the best-focus α search (kernel and ``alpha-search`` stage), incl. HCI *antinous*."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest
import scipy.ndimage as ndi

from truth import shifted_copies, smooth_texture

from lfgraph import StageContext
from lfgraph.model import make_light_field, view_offsets
from lfgraph.params import AlphaRange, check_roi
from lfgraph_plugins.refocus.grid import PAPER_ALPHA
from lfgraph.testing import shared_data
from lfgraph_plugins.alpha_search.search import nonfinite_and_peak, parabola_peak, roi_sharpness, search_alpha
from lfgraph_plugins.alpha_search.spline import POLE, _window_coefficients
from lfgraph_plugins.alpha_search.stage import AlphaSearch
from lfgraph_plugins.quality.metrics import tenengrad
from lfgraph_plugins.refocus.shift_sum import focal_stack

GRID = AlphaRange(**PAPER_ALPHA).values()


def _shifted_copies(d, *, n=7, shape=(64, 72), seed=0):
    """View (u, v) = texture displaced by d·(u, v) (cubic shift): sharp at α = d by definition."""
    return shifted_copies(smooth_texture(shape, seed), d, n)


@pytest.mark.parametrize("d, grid_best", [(0.70, 0.73), (-1.15, -1.16)])
def test_shifted_copy_is_sharpest_at_its_disparity(d, grid_best):
    lf, off = _shifted_copies(d)
    res = search_alpha(lf, u=off, v=off, rois={"a": [16, 48, 16, 56], "b": [20, 40, 30, 50]}, alphas=GRID)
    np.testing.assert_allclose(res.alpha_best, grid_best, atol=1e-9)
    assert np.all(np.abs(res.alpha_refined - d) <= 0.03), res.alpha_refined
    assert res.sharpness.shape == (2, 20)
    assert np.all(np.argmax(res.sharpness, axis=1) == np.argmin(np.abs(GRID - grid_best)))


def test_cubic_refinement_avoids_bilinear_pixel_locking():
    """At d = −1.15 (7 views) bilinear Tenengrad peaks near α = −1, where every shift is an
    integer (no interpolation blur); the cubic-spline refinement does not lock."""
    lf, off = _shifted_copies(-1.15)
    kw = dict(u=off, v=off, rois={"a": [16, 48, 16, 56]}, alphas=GRID)
    linear = search_alpha(lf, refine_interpolation="linear", **kw).alpha_refined[0]
    cubic = search_alpha(lf, **kw).alpha_refined[0]
    assert abs(cubic + 1.15) < 0.01 < 0.05 < abs(linear + 1.15)
    with pytest.raises(ValueError, match="refine_interpolation must be one of"):
        search_alpha(lf, refine_interpolation="sinc", **kw)


def test_spline_refocus_handles_weights_and_image_borders():
    """Weighted cubic search on a ROI touching the image corner still finds d."""
    lf, off = _shifted_copies(0.9, n=5, shape=(40, 44))
    weight = np.ones(lf.shape[:4], np.float32)
    weight[0, 0] = 0.0  # a dead view
    weight[:, :, 30:] = 0.2
    res = search_alpha(lf, u=off, v=off, rois={"corner": [0, 24, 20, 44]}, alphas=GRID, weight=weight)
    assert abs(res.alpha_refined[0] - 0.9) < 0.03


def test_compiled_spline_prefilter_matches_scipy_on_an_edge_replicated_window():
    """The compiled coefficients of a window (edge rows / columns repeated where it leaves the
    image, weighted or not) against scipy.ndimage.spline_filter(order=3, mode="mirror") of the
    same window built with numpy indexing (measured max |Δ| 2e-15)."""
    rng = np.random.default_rng(3)
    grey = rng.random((2, 3, 30, 25)).astype(np.float32)
    weight = rng.random((2, 3, 30, 25)).astype(np.float32)
    rows, cols = np.clip(np.arange(-4, 34), 0, 29), np.clip(np.arange(-6, 20), 0, 24)
    g = grey[:, :, rows][:, :, :, cols].astype(np.float64)
    w = weight[:, :, rows][:, :, :, cols].astype(np.float64)

    def scipy_coef(images):
        return np.stack([np.stack([ndi.spline_filter(im, order=3, mode="mirror") for im in row]) for row in images])

    num, den = _window_coefficients(grey, weight, rows, cols, POLE)
    np.testing.assert_allclose(num, scipy_coef(g * w), rtol=0, atol=1e-13)
    np.testing.assert_allclose(den, scipy_coef(w), rtol=0, atol=1e-13)
    plain, none = _window_coefficients(grey, np.zeros((0, 0, 0, 0), np.float32), rows, cols, POLE)
    np.testing.assert_allclose(plain, scipy_coef(g), rtol=0, atol=1e-13)
    assert none.size == 0


def test_nonfinite_count_and_peak_against_numpy():
    rng = np.random.default_rng(4)
    lf = rng.normal(size=(3, 2, 7, 5, 3)).astype(np.float32)
    lf[1, 0, 3, 2, 1] = -9.5  # the peak magnitude is negative
    assert nonfinite_and_peak(lf) == (0, 9.5)
    lf[0, 1, 0, 0, 0], lf[2, 1, 6, 4, 2], lf[2, 0, 1, 1, 0] = np.nan, np.inf, -np.inf
    assert nonfinite_and_peak(lf) == (3, 9.5)
    assert nonfinite_and_peak(np.zeros((0, 3, 4, 4, 1), np.float32)) == (0, 0.0)


def test_window_refocus_equals_full_image_refocus():
    lf, off = _shifted_copies(0.4, n=5, shape=(40, 50))
    alphas = np.array([-2.0, -0.37, 0.0, 1.9])
    full, _ = focal_stack(lf, alphas=alphas, u=off, v=off)
    for roi in ([0, 8, 30, 50], [15, 27, 18, 31], [31, 40, 0, 12]):
        sl = check_roi("r", roi, (40, 50))
        got = roi_sharpness(lf, u=off, v=off, roi=sl, alphas=alphas)
        want = [tenengrad(img[sl]) for img in full]
        np.testing.assert_allclose(got, want, rtol=1e-6)


def test_luma_window_refocus_equals_the_colour_refocus_with_weights():
    """The grid search refocuses the luma only: against Tenengrad of the full colour image
    refocused with weights (measured relative difference 3e-8)."""
    grey, off = _shifted_copies(-0.6, n=5, shape=(36, 40), seed=2)
    rng = np.random.default_rng(2)
    lf = (grey * rng.uniform(0.3, 1.0, 3).astype(np.float32)).astype(np.float32)  # colour, not grey
    lf[..., 1] += 0.2 * ndi.shift(grey[..., 0], (0, 0, 3, 1), order=1)
    weight = rng.uniform(0.2, 1.0, lf.shape[:4]).astype(np.float32)
    alphas = np.array([-1.3, -0.6, 0.25])
    full, _ = focal_stack(lf, alphas=alphas, u=off, v=off, weight=weight)
    sl = check_roi("r", [6, 30, 4, 36], (36, 40))
    got = roi_sharpness(lf, u=off, v=off, roi=sl, alphas=alphas, weight=weight)
    np.testing.assert_allclose(got, [tenengrad(img[sl]) for img in full], rtol=1e-6)


def test_parabola_peak_recovers_vertex_and_handles_edges():
    a = np.linspace(-1, 1, 21)
    assert parabola_peak(a, 5 - (a - 0.237) ** 2, halfwidth=0.5) == pytest.approx(0.237, abs=1e-9)
    # Monotone curve: the vertex is clipped to the fitted samples.
    assert -1 <= parabola_peak(a, a, halfwidth=0.3) <= 1
    assert parabola_peak(a[:2], np.array([1.0, 2.0]), halfwidth=1) == a[1]


def _ctx(metadata=None):
    return StageContext(capture="cap", node="search", metadata=metadata or {})


def test_stage_outputs_and_refocused_image():
    lf, off = _shifted_copies(-0.5, n=5, shape=(48, 52))
    ds = make_light_field(lf)
    stage = AlphaSearch()
    rois = {"left": [10, 30, 4, 24], "right": [12, 40, 26, 50]}
    out = stage.run({"lf": ds}, stage.Params(rois=rois), _ctx())
    assert list(out["roi"].values) == ["left", "right"]
    assert out["sharpness"].dims == ("roi", "alpha") and out.sizes["alpha"] == 20
    assert out["refocused"].dims == ("roi", "y", "x", "channel")
    np.testing.assert_array_equal(out["roi_bounds"].sel(roi="right").values, rois["right"])
    assert np.all(np.abs(out["alpha_refined"].values + 0.5) <= 0.03)
    want, _ = focal_stack(lf, alphas=out["alpha_refined"].values, u=off, v=off)
    np.testing.assert_array_equal(out["refocused"].values, want)
    assert out.attrs["rois"] == rois
    # ROIs from the catalog metadata when the params have none; same answer.
    out2 = stage.run({"lf": ds}, stage.Params(), _ctx({"rois": rois}))
    np.testing.assert_array_equal(out2["alpha_refined"].values, out["alpha_refined"].values)
    # ... or from the input's attrs (a reader may carry them).
    out3 = stage.run({"lf": ds.assign_attrs(rois=rois)}, stage.Params(), _ctx())
    np.testing.assert_array_equal(out3["alpha_refined"].values, out["alpha_refined"].values)


def test_stage_errors():
    lf, _ = _shifted_copies(0.3, n=3, shape=(20, 24))
    ds = make_light_field(lf)
    stage = AlphaSearch()
    with pytest.raises(ValueError, match="capture 'cap': no ROIs; give params.rois, the catalog"):
        stage.run({"lf": ds}, stage.Params(), _ctx())
    with pytest.raises(ValueError, match=r"ROI 'far' = \[0, 10, 20, 30\] is outside the 20×24 image"):
        stage.run({"lf": ds}, stage.Params(rois={"far": [0, 10, 20, 30]}), _ctx())
    with pytest.raises(ValueError, match="single-value α grid"):
        stage.run({"lf": ds}, stage.Params(alpha=[0.5], rois={"a": [0, 8, 0, 8]}), _ctx())
    bad = lf.copy()
    bad[0, 1, 2, 3, 0] = np.nan
    with pytest.raises(ValueError, match="capture 'cap', input 'lf': the light field holds 1 NaN/inf"):
        stage.run({"lf": make_light_field(bad)}, stage.Params(rois={"a": [0, 8, 0, 8]}), _ctx())
    with pytest.raises(ValueError):
        stage.Params.model_validate({"rois": {"a": [0, 8, 0]}})


# --- real data: HCI 4D benchmark, scene "antinous" -------------------------------------------


def _read_pfm(path: Path) -> np.ndarray:
    """A PFM ('Pf' grey) as a top-down float32 image (PFM stores rows bottom-up)."""
    with open(path, "rb") as f:
        if f.readline().strip() != b"Pf":
            raise ValueError(f"{path}: not a grey PFM ('Pf') file")
        width, height = (int(t) for t in f.readline().split())
        scale = float(f.readline())
        data = np.frombuffer(f.read(), dtype="<f4" if scale < 0 else ">f4")
    if data.size != width * height:
        raise ValueError(f"{path}: {data.size} samples for {width}×{height}")
    return np.flipud(data.reshape(height, width)).copy()


def _read_hci_views(folder: Path, n: int = 9) -> np.ndarray:
    """``input_CamXXX.png`` (row-major n×n) as a uint8 ``(u, v, y, x, RGB)`` array."""
    views = []
    for k in range(n * n):
        path = folder / f"input_Cam{k:03d}.png"
        img = cv2.imread(str(path), cv2.IMREAD_COLOR)
        if img is None:
            raise ValueError(f"{path}: cannot decode image")
        views.append(img[:, :, ::-1])
    return np.stack(views).reshape((n, n) + views[0].shape)


def _flat_textured_rois(gt, centre, *, size=32, stride=16, max_std=0.05, count=12, alpha_range):
    """The ``count`` most textured size×size windows (Tenengrad of the centre view) whose
    ground-truth disparity has std < max_std and −mean inside ``alpha_range``; no overlaps."""
    cands = []
    for y in range(0, gt.shape[0] - size + 1, stride):
        for x in range(0, gt.shape[1] - size + 1, stride):
            g = gt[y : y + size, x : x + size]
            if g.std() < max_std and alpha_range[0] <= -g.mean() <= alpha_range[1]:
                cands.append((tenengrad(centre[y : y + size, x : x + size]), y, x))
    chosen = []
    for _, y, x in sorted(cands, reverse=True):
        if all(abs(y - cy) >= size or abs(x - cx) >= size for cy, cx in chosen):
            chosen.append((y, x))
        if len(chosen) == count:
            break
    return {f"y{y}x{x}": [y, y + size, x, x + size] for y, x in chosen}


def test_hci_antinous_refined_alpha_matches_ground_truth_disparity():
    folder = shared_data("hci4d_antinous")
    gt = _read_pfm(folder / "gt_disp_lowres.pfm")
    views = _read_hci_views(folder)
    assert views.shape == (9, 9, 512, 512, 3) and gt.shape == (512, 512)
    off = view_offsets(9)
    # The paper's step over the scene's range (parameters.cfg: disp −3.3 … 2.8, so α = −d ∈ [−2.8, 3.3]).
    grid = AlphaRange(start=-2.8, stop=3.3, step=0.21).values()
    rois = _flat_textured_rois(gt, views[4, 4].astype(np.float32) / 255, alpha_range=(-2.7, 3.2))
    assert len(rois) >= 8
    pad = int(np.ceil((abs(grid).max() + 0.21) * off.max())) + 2
    rows = []
    for name, (y0, y1, x0, x1) in rois.items():
        # Crop the views around the ROI (the search refocuses only a window anyway).
        wy0, wx0 = max(0, y0 - pad), max(0, x0 - pad)
        crop = views[:, :, wy0 : y1 + pad, wx0 : x1 + pad].astype(np.float32) / 255
        res = search_alpha(crop, u=off, v=off, rois={name: [y0 - wy0, y1 - wy0, x0 - wx0, x1 - wx0]}, alphas=grid)
        d = gt[y0:y1, x0:x1]
        rows.append((name, float(d.mean()), float(d.std()), float(res.alpha_best[0]), float(res.alpha_refined[0])))
    print("\nHCI antinous, 32×32 ROIs: sharp α should be −(mean GT disparity)")
    print(f"{'roi':>10} {'gt_mean':>8} {'gt_std':>7} {'α_best':>7} {'α_refined':>9} {'error':>7}")
    for name, dm, ds, best, ref in rows:
        print(f"{name:>10} {dm:+8.3f} {ds:7.3f} {best:+7.2f} {ref:+9.3f} {ref + dm:+7.3f}")
    errors = np.array([ref + dm for _, dm, _, _, ref in rows])
    print(f"max |error| {np.abs(errors).max():.3f}, mean |error| {np.abs(errors).mean():.3f}")
    disparities = [dm for _, dm, _, _, _ in rows]
    assert max(disparities) - min(disparities) > 3, "ROIs should cover both depth layers"
    assert np.all(np.abs(errors) <= 0.1)
