"""Lenslet grid estimation: sub-pixel centres, grid kind, pitch, rotation and the fitted model.

Measured figures are printed (``pytest -s``) so they can be quoted. Ground truths:

* PlenoptiCam's synthetic spot patterns (exact centroids);
* Tao et al.'s integer MLA centre table for their Lytro F01 (``image_cords.mat``);
* a synthetic Illum-like white image rendered here from the real Illum metadata's geometry;
* real square-grid white images (plenoptomos ULF, napari-LF microscopes): kind / pitch / residual.
"""

from __future__ import annotations

import json

import cv2
import numpy as np
import pytest
import xarray as xr
from scipy.spatial import cKDTree

from lfgraph import StageContext
from lfgraph.model import ATTR_GRID
from lfgraph.testing import shared_data
from lfgraph_plugins.lenslet.estimate import estimate_grid
from lfgraph_plugins.lenslet.filters import has_mosaic
from lfgraph_plugins.lenslet.grid_model import GridModel
from lfgraph_plugins.lenslet.lytro_mla import crop_model, grid_from_lytro_metadata
from lfgraph_plugins.lenslet.overlay import render_overlay
from lfgraph_plugins.lenslet.stage import LensletGrid, LensletGridParams
from lfgraph_plugins.lenslet.white_render import render_white

SPOTS = "raw_synthetic_plenopticam_synth_spots"
F01 = "raw_tao2013_lytroF01_lenslet_jpeg"
ILLUM = "lytro_illum_whiteimage_metadata_imageio"


def _read(path, flags=cv2.IMREAD_UNCHANGED) -> np.ndarray:
    img = cv2.imread(str(path), flags)
    assert img is not None, f"cannot read {path}"
    return img


def _border_room(points: np.ndarray, shape) -> np.ndarray:
    return np.minimum.reduce([points[:, 0], shape[0] - 1 - points[:, 0], points[:, 1], shape[1] - 1 - points[:, 1]])


# -- PlenoptiCam synthetic spots: exact centroids ---------------------------------------------

# kind and the GT median nearest-neighbour distance (SOURCES.md §5)
SPOT_CASES = {"a": ("square", 142.857), "b": ("hex", 66.667), "c": ("hex", 21.164), "d": ("square", 7.656)}


@pytest.mark.parametrize("name", sorted(SPOT_CASES))
def test_synthetic_spots_centroids(name):
    img = _read(shared_data(SPOTS, f"{name}.png"), cv2.IMREAD_GRAYSCALE)
    gt = np.loadtxt(shared_data(SPOTS, f"{name}.txt"))  # "row col": column 0 is y
    est = estimate_grid(img)
    kind, pitch = SPOT_CASES[name]
    dist, nearest = cKDTree(gt).query(est.centres)
    err = est.centres - gt[nearest]
    p = est.model.pitch_x
    interior = _border_room(est.centres, img.shape) >= p
    rms_all = float(np.sqrt(np.mean(dist**2)))
    rms_in = float(np.sqrt(np.mean(dist[interior] ** 2)))
    offset = err[interior].mean(axis=0)
    rms_in_centred = float(np.sqrt(np.mean(np.sum((err[interior] - offset) ** 2, axis=1))))
    expected = gt[_border_room(gt, img.shape) >= 0.5 * p]
    recall = float(np.mean(cKDTree(est.centres).query(expected)[0] < 0.3 * p))
    print(
        f"\n[synth {name}] kind={est.kind} pitch={est.pitch_x:.3f}/{est.pitch_y:.3f} (GT {pitch}) "
        f"rot={est.rotation:+.5f} detected={len(est.centres)} recall={recall:.4f} of {len(expected)} | "
        f"RMS vs GT: all {rms_all:.3f} px, interior(≥1 pitch from border, n={interior.sum()}) "
        f"{rms_in:.3f} px, interior mean offset ({offset[0]:+.3f}, {offset[1]:+.3f}), "
        f"offset-removed {rms_in_centred:.3f} px | model fit RMS {est.residual_rms:.3f} px"
    )
    assert est.kind == kind
    assert recall == 1.0
    assert abs(est.pitch_x / pitch - 1) < 0.01
    if name == "a":
        # Fixture inconsistency (see the report): a.png's spots sit ≈ +0.3 px (both axes) from
        # a.txt, and its top/left border spots a further ≈ +1 px (the image's first rows and
        # columns are darkened). The spacing is right: offset-removed RMS ≤ 0.1 px.
        assert 0.2 < offset[0] < 0.5 and 0.2 < offset[1] < 0.5
        assert rms_in_centred <= 0.1
    else:
        assert abs(offset).max() < 0.01
        assert rms_in <= 0.1


def test_distorted_pattern_is_flagged():
    """Pattern d is not a regular grid (GT pitch 7.1–8.2 px across the frame): a note says so."""
    est = estimate_grid(_read(shared_data(SPOTS, "d.png"), cv2.IMREAD_GRAYSCALE))
    assert est.residual_rms > 0.1 * est.pitch_x
    assert any("distorted" in n for n in est.notes)


# -- Real Lytro F01 raw JPEGs vs Tao's integer centre table -----------------------------------

CROP = (1140, 1140, 1000)  # y0, x0, side: the central 1000×1000 window of 3280×3280


@pytest.fixture(scope="module")
def tao_table():
    import scipy.io

    mat = scipy.io.loadmat(shared_data(F01, "image_cords.mat"))
    return mat["image_cords"].astype(np.float64)  # (362, 311, 2): row, col, 1-based


@pytest.mark.parametrize("n", [1, 2, 3, 4, 5])
def test_f01_raw_vs_tao_table(n, tao_table):
    y0, x0, side = CROP
    raw = _read(shared_data(F01, f"IMG_{n}.jpg"), cv2.IMREAD_GRAYSCALE)
    assert raw.shape == (3280, 3280)
    img = raw[y0 : y0 + side, x0 : x0 + side]
    est = estimate_grid(img)
    model = est.model
    table = tao_table.reshape(-1, 2)
    tree = cKDTree(table - 1.0 - [y0, x0])  # MATLAB 1-based → 0-based, crop frame
    fitted = model.centres().reshape(-1, 2)
    fitted = fitted[(_border_room(fitted, img.shape) >= 0)]
    d_fit, _ = tree.query(fitted, distance_upper_bound=3.0)
    d_det, _ = tree.query(est.centres, distance_upper_bound=3.0)
    d_in, _ = tree.query(est.centres[est.inlier], distance_upper_bound=3.0)
    ok_fit, ok_det = np.isfinite(d_fit), np.isfinite(d_det)
    rms_fit = float(np.sqrt(np.mean(d_fit[ok_fit] ** 2)))
    rms_det = float(np.sqrt(np.mean(d_det[ok_det] ** 2)))
    rms_in = float(np.sqrt(np.mean(d_in[np.isfinite(d_in)] ** 2)))
    # convention check: with the "−1" the mean offset vanishes, without it it is ≈ 1 px per axis
    idx = model.nearest_index(table - 1.0 - [y0, x0])
    inside = (idx[:, 0] >= 0) & (idx[:, 0] < model.n_rows) & (idx[:, 1] >= 0) & (idx[:, 1] < model.n_cols)
    pred = model.centre_at(idx[inside, 0], idx[inside, 1])
    mean_0based = (table[inside] - 1.0 - [y0, x0] - pred).mean(axis=0)
    mean_1based = (table[inside] - [y0, x0] - pred).mean(axis=0)
    print(
        f"\n[F01 IMG_{n} crop {side}²@({y0},{x0})] kind={est.kind} pitch={model.pitch_x:.4f}/"
        f"{model.pitch_y:.4f} px rot={model.rotation:+.5f} rad | fitted centres vs table: "
        f"RMS {rms_fit:.3f} px over {ok_fit.sum()}/{len(fitted)} matched (cap 3 px) | detected "
        f"{len(est.centres)}: RMS {rms_det:.3f} px ({ok_det.sum()} matched), inliers {rms_in:.3f} px | "
        f"table−model mean with −1: ({mean_0based[0]:+.3f}, {mean_0based[1]:+.3f}), without: "
        f"({mean_1based[0]:+.3f}, {mean_1based[1]:+.3f}) | fit RMS {est.residual_rms:.3f} px"
    )
    assert est.kind == "hex"
    assert abs(model.pitch_x - 9.93) < 0.03 and abs(model.pitch_y - 8.60) < 0.03
    assert ok_fit.mean() > 0.99
    assert rms_fit <= 0.75
    assert np.abs(mean_0based).max() < 0.25 and np.abs(mean_1based).min() > 0.75


def test_f01_table_is_a_cropped_grid(tao_table):
    """Tao's table is a regular block of the lattice, offset by whole lenslets from the image's.

    Every table entry maps to model index = table index + a constant (row, col) shift per table
    row parity (the table leaves out ~10 lenslets on each side). The two parities' column shifts
    differ by 1 when the table shifts its odd rows the other way (+½) from the model (``hex_shift``).
    """
    y0, x0, side = CROP
    img = _read(shared_data(F01, "IMG_2.jpg"), cv2.IMREAD_GRAYSCALE)[y0 : y0 + side, x0 : x0 + side]
    model = estimate_grid(img).model
    ty, tx = np.meshgrid(np.arange(tao_table.shape[0]), np.arange(tao_table.shape[1]), indexing="ij")
    pts = tao_table.reshape(-1, 2) - 1.0 - [y0, x0]
    keep = _border_room(pts, img.shape) >= 0
    idx = model.nearest_index(pts[keep])
    shift = idx - np.column_stack([ty.ravel()[keep], tx.ravel()[keep]])
    parity = ty.ravel()[keep] % 2
    per = [np.unique(shift[parity == k], axis=0) for k in (0, 1)]
    print(
        f"\n[F01 table origin, crop {y0},{x0}] crop-model (row, col) = table (row, col) + "
        f"{per[0].tolist()} (even table rows), + {per[1].tolist()} (odd); model hex_shift {model.hex_shift}"
    )
    assert len(per[0]) == 1 and len(per[1]) == 1
    assert per[0][0][0] == per[1][0][0] and abs(per[0][0][1] - per[1][0][1]) <= 1


# -- Synthetic Illum-like white image from the real Illum metadata ----------------------------


@pytest.fixture(scope="module")
def illum_grid() -> GridModel:
    meta = json.loads(shared_data(ILLUM, "lenslet_whiteimage.TXT").read_text())
    mla = meta["master"]["picture"]["frameArray"][0]["frame"]["metadata"]["devices"]["mla"]
    assert mla["tiling"] == "hexUniformRowMajor"
    grid = grid_from_lytro_metadata(meta)
    expected = 2.0e-5 / 1.4e-6
    assert abs(grid.pitch_x - expected * mla["scaleFactor"]["x"]) < 1e-3
    assert abs(grid.pitch_y - expected * np.sqrt(3) / 2 * mla["scaleFactor"]["y"]) < 1e-3
    assert grid.rotation == pytest.approx(-5.5236e-4, abs=1e-7)
    return grid


@pytest.mark.parametrize("origin", [(2384, 3464), (300, 400)])
def test_illum_synthetic_white(illum_grid, origin):
    shape = (600, 800)
    truth = crop_model(illum_grid, y0=origin[0], x0=origin[1], shape=shape)
    # 10-bit GRBG mosaic, soft discs of radius 0.42 pitch, −60 % radial vignetting at the sensor
    # corners, shot + read noise (lenslet/white_render.py)
    img = render_white(truth, shape, origin=origin, sensor=(5368, 7728))
    assert has_mosaic(img)
    est = estimate_grid(img)
    m = est.model
    fitted = m.centres().reshape(-1, 2)
    fitted = fitted[_border_room(fitted, shape) >= 0]
    d_fit = cKDTree(truth.centres().reshape(-1, 2)).query(fitted)[0]
    d_det = cKDTree(truth.centres().reshape(-1, 2)).query(est.centres)[0]
    print(
        f"\n[Illum synth {shape[0]}×{shape[1]}@{origin}] kind={m.kind} pitch err "
        f"{m.pitch_x - truth.pitch_x:+.5f}/{m.pitch_y - truth.pitch_y:+.5f} px (truth "
        f"{truth.pitch_x:.4f}/{truth.pitch_y:.4f}) rot err {m.rotation - truth.rotation:+.2e} rad | "
        f"fitted centres RMS {np.sqrt(np.mean(d_fit**2)):.4f} px | detected {len(est.centres)} RMS "
        f"{np.sqrt(np.mean(d_det**2)):.4f} px (max {d_det.max():.3f}) | numbering "
        f"{(m.n_rows, m.n_cols, m.hex_shift)} vs truth {(truth.n_rows, truth.n_cols, truth.hex_shift)}"
    )
    assert m.kind == "hex"
    assert abs(m.pitch_x - truth.pitch_x) <= 0.01 and abs(m.pitch_y - truth.pitch_y) <= 0.01
    assert abs(m.rotation - truth.rotation) <= 1e-4
    assert np.sqrt(np.mean(d_fit**2)) <= 0.1 and np.sqrt(np.mean(d_det**2)) <= 0.1
    # the estimate numbers rows / columns exactly as the true model does
    assert (m.n_rows, m.n_cols, m.hex_shift) == (truth.n_rows, truth.n_cols, truth.hex_shift)
    np.testing.assert_allclose(m.centres(), truth.centres(), atol=0.05)


# -- Real square grids -------------------------------------------------------------------------

SQUARE_CASES = {
    # name: (white, dark, pitch range): ULF 300 µm / 6.45 µm = 46.5 px at the MLA, ×418.6/400
    # projected to the sensor ≈ 48.7; GUV 100 µm / 6.5 µm = 15.4; sea urchin 125 µm / 7.4 µm = 16.9
    "ulf": ("raw_plenoptomos_letters_ULF_M1", "letters_ULF_M1_white.png", "letters_ULF_M1_dark.png", (46, 50)),
    "guv": (
        "raw_napari_lf_microscopy/GUVExperim1", "Radiometry_GUVExperim1.tif", "DarkFrame_GUVExperim1.tif", (15, 15.8)
    ),
    "seaurchin": ("raw_napari_lf_microscopy/seaurchin", "radiometry_frame.tif", "dark_frame.tif", (16.5, 17.6)),
}


@pytest.mark.parametrize("name", sorted(SQUARE_CASES))
def test_square_grids(name):
    folder, white, dark, (lo, hi) = SQUARE_CASES[name]
    parts = folder.split("/")
    img = _read(shared_data(*parts, white)).astype(np.float64)
    img -= _read(shared_data(*parts, dark)).astype(np.float64)
    est = estimate_grid(img)
    m = est.model
    frac = est.inlier.mean()
    print(
        f"\n[square {name} {img.shape[0]}×{img.shape[1]}] kind={m.kind} pitch={m.pitch_x:.3f}/{m.pitch_y:.3f} "
        f"px rot={m.rotation:+.5f} rad grid {m.n_rows}×{m.n_cols} detected={len(est.centres)} "
        f"inliers={frac:.3f} fit RMS {est.residual_rms:.3f} px ({est.residual_rms / m.pitch_x:.4f} pitch)"
    )
    assert m.kind == "square"
    assert lo < m.pitch_x < hi and lo < m.pitch_y < hi
    assert est.residual_rms < 0.03 * m.pitch_x
    assert frac > 0.98


def test_square_grid_from_raw_without_white():
    """The sea-urchin light field itself (no white image) gives the white image's grid."""
    folder = ("raw_napari_lf_microscopy", "seaurchin")
    raw = estimate_grid(_read(shared_data(*folder, "light_field.tif"))).model
    white = estimate_grid(_read(shared_data(*folder, "radiometry_frame.tif"))).model
    print(
        f"\n[seaurchin raw vs white] pitch {raw.pitch_x:.3f} vs {white.pitch_x:.3f}, "
        f"rot {raw.rotation:+.5f} vs {white.rotation:+.5f}"
    )
    assert raw.kind == "square"
    assert abs(raw.pitch_x - white.pitch_x) < 0.05 and abs(raw.rotation - white.rotation) < 1e-3


# -- Bad input -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "image, match",
    [
        (np.zeros((300, 400), np.uint16), "no lenslet grid could be found: the image is constant"),
        (np.full((300, 400), 7.0), "no lenslet grid could be found: the image is constant"),
        (np.random.default_rng(0).normal(size=(400, 400)), "no lenslet grid could be found: the image has no periodic"),
        (np.zeros((8, 8)), "too small"),
        (np.full((64, 64), np.nan), "non-finite"),
    ],
)
def test_bad_input(image, match):
    with pytest.raises(ValueError, match=match):
        estimate_grid(image, what="white.png")


def test_bad_input_names_the_image_and_kind_mismatch():
    with pytest.raises(ValueError, match=r"^white\.png: no lenslet grid could be found"):
        estimate_grid(np.zeros((100, 100)), what="white.png")
    img = _read(shared_data(SPOTS, "c.png"), cv2.IMREAD_GRAYSCALE)
    with pytest.raises(ValueError, match="grid kind 'square' was requested but the lattice is hexagonal"):
        estimate_grid(img, kind="square")
    assert estimate_grid(img, kind="hex", approx_pitch=21.0).kind == "hex"


# -- Stage and overlay ---------------------------------------------------------------------------


def test_stage_lenslet_grid(tmp_path, illum_grid):
    shape = (300, 400)
    truth = crop_model(illum_grid, y0=2400, x0=3600, shape=shape)
    white = render_white(truth, shape, origin=(2400, 3600), sensor=(5368, 7728)).astype(np.float32)
    dark = np.full(shape, 64.0, np.float32)
    raw = np.random.default_rng(3).uniform(0, 1023, shape).astype(np.float32)  # ignored: white wins
    rc = ("row", "col")
    ds = xr.Dataset({"raw": (rc, raw), "white": (rc, white), "dark": (rc, dark)})
    ctx = StageContext(capture="synthetic", node="grid", artifact_dir=tmp_path / "art")
    params = LensletGridParams(overlay_crop=(0, 120, 0, 160))
    out = LensletGrid().run({"raw": ds}, params, ctx)
    attrs = out.attrs[ATTR_GRID]
    model = GridModel.from_attrs(attrs)
    assert json.loads(json.dumps(attrs)) == attrs
    assert attrs["source"] == "white" and attrs["dark_subtracted"] is True
    assert out["centres"].dims == ("lens_row", "lens_col", "yx")
    assert out["centres"].shape == (model.n_rows, model.n_cols, 2)
    assert out["detected"].dims == ("n", "yx") and out["detected_index"].dims == ("n", "rc")
    np.testing.assert_allclose(out["centres"].values, model.centres())
    idx = out["detected_index"].values
    pred = model.centre_at(idx[:, 0], idx[:, 1])
    rms = np.sqrt(np.mean(np.sum((out["detected"].values - pred) ** 2, axis=1)))
    assert rms == pytest.approx(attrs["residual_rms"])
    assert abs(model.pitch_x - truth.pitch_x) < 0.01 and attrs["residual_rms"] < 0.1
    png = cv2.imread(str(tmp_path / "art" / "grid_overlay.png"))
    assert png is not None and png.shape[0] > 120 and png.shape[1] >= 160
    # without a white image the raw image is used
    only_raw = xr.Dataset({"raw": (("row", "col"), white)})
    out2 = LensletGrid().run({"raw": only_raw}, LensletGridParams(), ctx)
    assert out2.attrs[ATTR_GRID]["source"] == "raw"


def test_stage_rejects_bad_dataset(tmp_path):
    ctx = StageContext(capture="x", node="grid", artifact_dir=tmp_path)
    with pytest.raises(ValueError, match="no variable 'white' or 'raw'"):
        LensletGrid().run({"raw": xr.Dataset({"lf": (("y", "x"), np.zeros((4, 4)))})}, LensletGridParams(), ctx)
    with pytest.raises(ValueError, match="expected \\('row', 'col'\\)"):
        LensletGrid().run({"raw": xr.Dataset({"raw": (("y", "x"), np.zeros((40, 40)))})}, LensletGridParams(), ctx)
    with pytest.raises(ValueError, match="input 'raw'.raw: no lenslet grid could be found"):
        LensletGrid().run({"raw": xr.Dataset({"raw": (("row", "col"), np.zeros((40, 40)))})}, LensletGridParams(), ctx)


def test_stage_is_registered():
    from lfgraph.plugins.loading import load_plugins

    assert load_plugins().registry.stage("lenslet-grid") is LensletGrid


def test_overlay_crop_outside_image():
    img = _read(shared_data(SPOTS, "c.png"), cv2.IMREAD_GRAYSCALE)
    est = estimate_grid(img)
    assert render_overlay(img, est, crop=(0, 100, 0, 100)).ndim == 3
    with pytest.raises(ValueError, match="overlay crop"):
        render_overlay(img, est, crop=(0, 900, 0, 100))
