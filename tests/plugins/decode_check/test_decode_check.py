"""Tests of plugins/lfgraph_plugins/decode_check (the naive per-lenslet baseline, the exposure-free
Tenengrad comparison, contact-sheet PNGs) and of the per-camera ``n_views`` hint of the decode.

Synthetic lenslet images with known views (lfgraph_plugins.decode.synthetic): a scene on the
captured focal plane (every micro-image uniform) gives naive average = central view; a scene with
parallax makes the naive average blur while the central view stays sharp.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest
import xarray as xr

from lfgraph import StageContext
from lfgraph.model import view_offsets
from lfgraph_plugins.decode.dehex import output_width
from lfgraph_plugins.decode.resample import view_steps
from lfgraph_plugins.decode.stage import LensletDecode, resolve_n_views
from lfgraph_plugins.decode.synthetic import render_lenslet_image
from lfgraph_plugins.decode_check.compare import compare_sharpness, default_region, relative_tenengrad, views_mean
from lfgraph_plugins.decode_check.naive import lenslet_means, sensor_image
from lfgraph_plugins.decode_check.sheets import grey_world_gains, labelled_panel
from lfgraph_plugins.decode_check.stage import ContactSheet, LensletNaiveCompare
from lfgraph_plugins.lenslet.grid_model import GridModel
from lfgraph_plugins.quality.metrics import tenengrad

SQRT3_2 = math.sqrt(3) / 2
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def square_grid(pitch=12.6, *, n_rows=14, n_cols=16) -> GridModel:
    return GridModel(kind="square", pitch_x=pitch, pitch_y=pitch, rotation=-0.006, offset_x=10.1, offset_y=9.4,
                     hex_shift=0.0, n_rows=n_rows, n_cols=n_cols)


def hex_grid(pitch=14.29, *, n_rows=14, n_cols=16) -> GridModel:
    return GridModel(kind="hex", pitch_x=pitch, pitch_y=pitch * SQRT3_2, rotation=0.004, offset_x=12.7,
                     offset_y=11.3, hex_shift=0.5, n_rows=n_rows, n_cols=n_cols)


def raw_shape(grid: GridModel) -> tuple[int, int]:
    c = grid.centres()
    return int(c[..., 0].max() + grid.pitch_y) // 2 * 2 + 2, int(c[..., 1].max() + grid.pitch_x) // 2 * 2 + 2


def texture(y, x):
    """A sharp pattern in output pixels: a checkerboard of 2-pixel squares, softened a little."""
    return 0.5 + 0.35 * np.tanh(3 * np.sin(np.pi * y / 2) * np.sin(np.pi * x / 2))


def parallax_raw(grid: GridModel, *, n: int, d: float) -> np.ndarray:
    """Raw image of a textured plane with disparity d output pixels per view (d = 0: focal plane)."""
    steps = view_steps(grid, n_views=n)
    p = grid.pitch_y if grid.kind == "hex" else grid.pitch_x
    return render_lenslet_image(grid, shape=raw_shape(grid), steps=steps, radius=grid.pitch_x * 0.55,
                                fn=lambda u, v, lx, ly: texture(ly / grid.pitch_y - d * u, lx / p - d * v))


def raw_dataset(raw: np.ndarray, **frames) -> xr.Dataset:
    data = {"raw": (("row", "col"), np.round(raw * 1000 + 64).astype(np.uint16))}
    data.update({k: (("row", "col"), np.round(v * 1000 + 64).astype(np.uint16)) for k, v in frames.items()})
    return xr.Dataset(data, attrs={"bayer_pattern": "mono", "black": [[64, 64], [64, 64]], "white": [[1064] * 2] * 2})


def decode_and_compare(raw_ds, grid, tmp_path, **params):
    ctx = StageContext(capture="synthetic", node="naive", artifact_dir=tmp_path / "art")
    gds = xr.Dataset(attrs={"lenslet_grid": grid.to_attrs()})
    lf_ds = LensletDecode().run({"raw": raw_ds, "grid": gds}, LensletDecode.Params(contact_sheet=False), ctx)
    stage = LensletNaiveCompare()
    return lf_ds, stage.run({"raw": raw_ds, "lf": lf_ds}, stage.Params(**params), ctx), ctx


# ----------------------------------------------------------------------------- kernels


def test_lenslet_means_are_exact_disk_means():
    grid = square_grid(n_rows=5, n_cols=6)
    c = grid.centres()
    yy, xx = np.mgrid[0 : raw_shape(grid)[0], 0 : raw_shape(grid)[1]].astype(np.float64)
    image = np.stack([yy, 2 * xx + 1], axis=-1)  # linear: a symmetric disk's mean is its centre's value
    means, counts = lenslet_means(image, grid=grid, radius=4.3)
    inner = (slice(1, -1), slice(1, -1))
    # the pixel set is symmetric only about the rounded centre; the mean is within a pixel of it
    assert np.allclose(means[inner][..., 0], c[inner][..., 0], atol=0.5)
    assert np.allclose(means[inner][..., 1], 2 * c[inner][..., 1] + 1, atol=1.0)
    assert counts[inner].min() >= math.floor(math.pi * 3.3**2) and counts[inner].max() <= math.ceil(math.pi * 5.3**2)
    # an exact check: a constant per lenslet (micro-images filled with the lenslet's value)
    steps = view_steps(grid, n_views=9)
    raw = render_lenslet_image(grid, shape=raw_shape(grid), steps=steps, fn=lambda u, v, lx, ly: 0.1 + lx / 1000 + ly / 100)
    means, _ = lenslet_means(raw, grid=grid, radius=0.4 * grid.pitch_x)
    expect = 0.1 + (np.arange(6) * grid.pitch_x)[None, :] / 1000 + (np.arange(5) * grid.pitch_y)[:, None] / 100
    assert np.allclose(means[..., 0], expect, atol=1e-6)
    with pytest.raises(ValueError, match="radius must be positive"):
        lenslet_means(raw, grid=grid, radius=0)


@pytest.mark.parametrize("make", [square_grid, hex_grid], ids=["square", "hex"])
def test_naive_average_equals_central_view_on_the_focal_plane(make, tmp_path):
    grid = make()
    n = 11
    raw = parallax_raw(grid, n=n, d=0.0)
    lf_ds, out, _ = decode_and_compare(raw_dataset(raw), grid, tmp_path)
    lf = lf_ds["lf"].values
    naive = out["images"].sel(kind="naive").values
    assert naive.shape == lf.shape[2:]
    if grid.kind == "hex":  # de-hexed onto the decode's square output pixels
        assert naive.shape[1] == output_width(grid.n_cols, x_scale=grid.pitch_x / grid.pitch_y)
    central = out["images"].sel(kind="central").values
    inner = (slice(1, -1), slice(1, -2))
    assert np.abs(naive - central)[inner].max() < 1e-3  # uniform micro-images: every sample is the mean
    ratio = out.attrs["ratio_central_naive"]
    assert ratio == pytest.approx(1.0, abs=0.05)


@pytest.mark.parametrize("make", [square_grid, hex_grid], ids=["square", "hex"])
def test_parallax_blurs_the_naive_average_not_the_central_view(make, tmp_path):
    grid = make()
    raw = parallax_raw(grid, n=11, d=0.6)
    _, out, ctx = decode_and_compare(raw_dataset(raw), grid, tmp_path, rois={"left": [2, 12, 2, 8]})
    t = {k: float(out["tenengrad"].sel(kind=k)) for k in ("central", "naive", "views_mean")}
    assert t["central"] > 3 * t["naive"] and t["central"] > 3 * t["views_mean"]
    assert out.attrs["ratio_central_naive"] == pytest.approx(t["central"] / t["naive"])
    assert out["tenengrad_roi"].sel(roi="left", kind="central") > 2 * out["tenengrad_roi"].sel(roi="left", kind="naive")
    lines = LensletNaiveCompare().summarize(out, ctx)
    assert lines[0].startswith("Tenengrad central view") and "left: central" in lines[1]


def test_naive_average_divides_out_the_white_image(tmp_path):
    grid = square_grid()
    steps = view_steps(grid, n_views=11)
    shading = lambda u, v, lx, ly: 0.3 + 0.6 * np.exp(-(u * u + v * v) / 40) * (1 - lx / 600)  # noqa: E731
    white = render_lenslet_image(grid, shape=raw_shape(grid), steps=steps, fn=shading, radius=grid.pitch_x * 0.55)
    flat = parallax_raw(grid, n=11, d=0.0)
    lf_ds, out, _ = decode_and_compare(raw_dataset(flat * white, white=white), grid, tmp_path)
    naive = out["images"].sel(kind="naive").values[1:-1, 1:-1, 0]
    truth = lenslet_means(flat, grid=grid, radius=0.4 * grid.pitch_x)[0][1:-1, 1:-1, 0]
    assert np.corrcoef(naive.ravel(), truth.ravel())[0, 1] > 0.99


def test_sensor_image_demosaics_bayer_and_keeps_scale():
    rng = np.random.default_rng(0)
    raw = rng.integers(0, 255, (8, 10), dtype=np.uint8)
    out = sensor_image(raw, bayer="BGGR", white_level=255)
    assert out.shape == (8, 10, 3) and out.dtype == np.float32 and out.min() >= 0
    mono = sensor_image(raw, white_level=255)
    assert mono.shape == (8, 10, 1) and np.allclose(mono[..., 0], raw / 255.0, atol=1e-6)
    odd = sensor_image(raw[:7, :9], bayer="RGGB", white_level=255)
    assert odd.shape == (6, 8, 3)  # the 2×2 phase is kept, as in the decode


def test_relative_tenengrad_is_exposure_free_and_matches_the_formula():
    rng = np.random.default_rng(1)
    img = rng.random((20, 24, 3)).astype(np.float32) + 0.2
    grey = img @ np.array([0.299, 0.587, 0.114], np.float32)
    assert relative_tenengrad(img) == pytest.approx(tenengrad(grey / grey.mean()), rel=1e-5)
    assert relative_tenengrad(3.7 * img) == pytest.approx(relative_tenengrad(img), rel=1e-5)
    assert math.isnan(relative_tenengrad(np.zeros((5, 5))))
    overall, per_roi = compare_sharpness({"a": img, "b": 2 * img}, region=[1, 19, 1, 23], rois={"r": [0, 5, 0, 5]})
    assert overall["a"] == pytest.approx(overall["b"], rel=1e-5) and set(per_roi) == {"r"}
    with pytest.raises(ValueError, match=r"ROI 'r' = \[0, 50, 0, 5\] is outside the 20×24 image"):
        compare_sharpness({"a": img}, region=[1, 19, 1, 23], rois={"r": [0, 50, 0, 5]})
    with pytest.raises(ValueError, match="differ in size"):
        compare_sharpness({"a": img, "b": img[1:]}, region=[1, 5, 1, 5])
    assert default_region((20, 24), border=2) == [2, 18, 2, 22]
    with pytest.raises(ValueError, match="border 10 leaves nothing"):
        default_region((20, 24), border=10)


def test_views_mean_is_the_weighted_mean():
    lf = np.arange(2 * 2 * 3 * 4, dtype=np.float32).reshape(2, 2, 3, 4, 1)
    w = np.zeros((2, 2, 3, 4), np.float32)
    w[0, 1] = 1
    w[1, 0] = 3
    expect = (lf[0, 1] + 3 * lf[1, 0]) / 4
    assert np.allclose(views_mean(lf, weight=w), expect) and np.allclose(views_mean(lf), lf.mean((0, 1)))


def test_grey_world_gains_and_panel(tmp_path):
    img = np.ones((6, 8, 3), np.float32) * np.array([1.0, 2.0, 4.0], np.float32)
    gains = grey_world_gains(img)
    assert np.allclose(img[0, 0] * gains, (img[0, 0] * gains)[0]) and gains.mean() == pytest.approx(1.0)
    assert np.array_equal(grey_world_gains(img[..., :1]), [1.0])
    path = labelled_panel([("one", img), ("two", img[..., :1].repeat(3, axis=2))], tmp_path / "p.png",
                          boxes=[[[1, 3, 1, 4]], []], min_width=40)
    png = cv2.imread(str(path))
    assert path.read_bytes()[:8] == PNG_MAGIC and png.shape == (22 + 6 * 5, 2 * 8 * 5 + 4, 3)
    with pytest.raises(ValueError, match="differ in size"):
        labelled_panel([("a", img), ("b", img[1:])], tmp_path / "q.png")


# ----------------------------------------------------------------------------- stages


def test_contact_sheet_stage_writes_pngs(tmp_path):
    grid = square_grid()
    raw_ds = raw_dataset(parallax_raw(grid, n=11, d=0.4))
    lf_ds, cmp_ds, _ = decode_and_compare(raw_ds, grid, tmp_path)
    search = xr.Dataset({"refocused": (("roi", "y", "x", "channel"), lf_ds["lf"].values[5, 5:7]),
                         "alpha_refined": (("roi",), [0.4, -0.1]),
                         "roi_bounds": (("roi", "bound"), [[1, 5, 1, 5], [2, 8, 3, 9]])},
                        coords={"roi": ["a", "b"]})
    ctx = StageContext(capture="synthetic", node="sheets", artifact_dir=tmp_path / "sheets")
    stage = ContactSheet()
    out = stage.run({"lf": lf_ds, "compare": cmp_ds, "search": search}, stage.Params(), ctx)
    assert list(out["file"].values) == ["views.png", "compare.png", "refocused.png"]
    for name in out["file"].values:
        data = (tmp_path / "sheets" / name).read_bytes()
        assert data[:8] == PNG_MAGIC and cv2.imread(str(tmp_path / "sheets" / name)) is not None
    assert stage.summarize(out, ctx)[0].startswith("wrote views.png, compare.png, refocused.png")
    with pytest.raises(ValueError, match="input 'compare': expected 'images'"):
        stage.run({"lf": lf_ds, "compare": xr.Dataset()}, stage.Params(), ctx)
    rgb = lf_ds.isel(channel=[0, 0, 0]).assign_coords(channel=["R", "G", "B"])
    rgb["lf"] = rgb["lf"] * xr.DataArray([1.0, 2.0, 4.0], dims="channel", coords={"channel": ["R", "G", "B"]})
    before = rgb["lf"].values.copy()
    out = stage.run({"lf": rgb}, stage.Params(white_balance="grey-world"), ctx)
    gains = np.asarray(out.attrs["display_gains"])
    assert np.allclose(gains * [1, 2, 4], (gains * [1, 2, 4])[0], rtol=1e-4) and np.array_equal(rgb["lf"].values, before)


def test_naive_compare_rejects_inputs_that_are_not_a_decode(tmp_path):
    grid = square_grid()
    raw_ds = raw_dataset(parallax_raw(grid, n=11, d=0.0))
    lf_ds, _, ctx = decode_and_compare(raw_ds, grid, tmp_path)
    stage = LensletNaiveCompare()
    bare = lf_ds.copy()
    bare.attrs = {}
    with pytest.raises(ValueError, match="input 'lf': no 'lenslet_grid' attr"):
        stage.run({"raw": raw_ds, "lf": bare}, stage.Params(), ctx)
    with pytest.raises(ValueError, match="input 'raw': no variable 'raw'"):
        stage.run({"raw": xr.Dataset(), "lf": lf_ds}, stage.Params(), ctx)
    with pytest.raises(ValueError, match="capture 'synthetic': ROI 'far' .* is outside"):
        stage.run({"raw": raw_ds, "lf": lf_ds}, stage.Params(rois={"far": [0, 99, 0, 5]}), ctx)


def test_decode_n_views_from_the_lenslet_hint(tmp_path):
    from lfgraph_plugins.decode.camera import LensletCamera

    assert resolve_n_views(None, None) == (15, "default")
    assert resolve_n_views(None, {"kind": "hex", "n_views": 9}) == (9, "lenslet_hint")
    assert resolve_n_views(7, {"n_views": 9}) == (7, "params")
    with pytest.raises(ValueError, match="lenslet_hint' has n_views 2.5"):
        resolve_n_views(None, {"n_views": 2.5})
    grid = square_grid(n_rows=6, n_cols=7)
    raw = parallax_raw(grid, n=9, d=0.0)
    cv2.imwrite(str(tmp_path / "raw.png"), np.round(raw * 255).astype(np.uint8))
    cam = LensletCamera()
    ctx = StageContext(capture="c", node="source", catalog_dir=tmp_path, artifact_dir=tmp_path / "art")
    ds = cam.run({}, cam.Params(path="raw.png", grid_kind="square", pitch=12.6, n_views=9, grid=grid.to_attrs()), ctx)
    assert ds.attrs["lenslet_hint"] == {"kind": "square", "pitch": 12.6, "n_views": 9}
    out = LensletDecode().run({"raw": ds}, LensletDecode.Params(contact_sheet=False), ctx)
    assert out.sizes["u"] == 9 and out.attrs["decode"]["n_views_source"] == "lenslet_hint"
    assert list(out["u"].values) == list(view_offsets(9))
    out = LensletDecode().run({"raw": ds}, LensletDecode.Params(n_views=5, contact_sheet=False), ctx)
    assert out.sizes["u"] == 5 and out.attrs["decode"]["n_views_source"] == "params"
