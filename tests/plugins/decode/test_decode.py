"""Tests of the lenslet decode (plugins/lfgraph_plugins/decode): kernels on synthetic lenslet
images with known views, and decodes of the real raw sets (plenoptomos letters, napari-LF
microscopy, Lytro F01 JPEGs) checked for sharpness and parallax.

Set LFGRAPH_KEEP_ARTIFACTS=/some/folder to keep the contact sheets for a person to look at.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path

import cv2
import numpy as np
import pytest
import xarray as xr

from lfgraph import StageContext
from lfgraph.model import view_offsets
from lfgraph.testing import shared_data
from lfgraph_plugins.decode import contact_sheet, decode_lenslet
from lfgraph_plugins.decode.dehex import dehex, output_width
from lfgraph_plugins.decode.demosaic import PATTERNS, demosaic, mosaic_rgb, normalise_pattern
from lfgraph_plugins.decode.devignette import devignette, normalise_levels, white_weight
from lfgraph_plugins.decode.models import DecodeOptions, LensletGeometry, RawLevels
from lfgraph_plugins.decode.resample import resample_lenslets, view_steps
from lfgraph_plugins.decode.slice import aperture_mask, slice_lenslets
from lfgraph_plugins.decode.synthetic import render_lenslet_image
from lfgraph_plugins.lenslet.grid_model import GridModel
from lfgraph_plugins.quality.metrics import tenengrad

SQRT3_2 = math.sqrt(3) / 2


# ----------------------------------------------------------------------------- helpers


def keep_artifact(tmp_path: Path, name: str) -> list[Path]:
    """Paths to write an artifact to: tmp_path, and $LFGRAPH_KEEP_ARTIFACTS/decode when set."""
    paths = [tmp_path / name]
    keep = os.environ.get("LFGRAPH_KEEP_ARTIFACTS")
    if keep:
        paths.append(Path(keep) / "decode" / name)
    return paths


def sheet(lf, tmp_path, name):
    for p in keep_artifact(tmp_path, name):
        contact_sheet(lf, p)
        assert p.stat().st_size > 0


def hex_grid(pitch=14.29, *, rotation=0.004, n_rows=14, n_cols=16, offset=(11.3, 12.7), shift=0.5) -> GridModel:
    return GridModel(kind="hex", pitch_x=pitch, pitch_y=pitch * SQRT3_2, rotation=rotation, offset_x=offset[1],
                     offset_y=offset[0], hex_shift=shift, n_rows=n_rows, n_cols=n_cols)


def square_grid(pitch=12.6, *, rotation=-0.006, n_rows=12, n_cols=14, offset=(9.4, 10.1)) -> GridModel:
    return GridModel(kind="square", pitch_x=pitch, pitch_y=pitch, rotation=rotation, offset_x=offset[1],
                     offset_y=offset[0], hex_shift=0.0, n_rows=n_rows, n_cols=n_cols)


def raw_shape(grid: GridModel) -> tuple[int, int]:
    c = grid.centres()
    return int(c[..., 0].max() + grid.pitch_y) // 2 * 2 + 2, int(c[..., 1].max() + grid.pitch_x) // 2 * 2 + 2


def inner_views(n, radius):
    o = view_offsets(n)
    return (o[:, None] ** 2 + o[None, :] ** 2) <= radius**2


def weighted_mean_image(lf, w):
    return (lf * w[..., None]).sum((0, 1)) / np.maximum(w.sum((0, 1)), 1e-6)[..., None]


def shift_sum(lf, w, alpha):
    """Simple bilinear shift-and-add refocus: view (u, v) sampled at (y + α·u, x + α·v)."""
    nu, nv, ny, nx, nc = lf.shape
    ou, ov = view_offsets(nu), view_offsets(nv)
    yy, xx = np.mgrid[0:ny, 0:nx].astype(np.float32)
    acc = np.zeros((ny, nx, nc), np.float64)
    wacc = np.zeros((ny, nx), np.float64)
    for i, u in enumerate(ou):
        for j, v in enumerate(ov):
            if not w[i, j].any():
                continue
            mx, my = (xx + alpha * v).astype(np.float32), (yy + alpha * u).astype(np.float32)
            im = cv2.remap(lf[i, j], mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE).reshape(ny, nx, nc)
            ww = cv2.remap(w[i, j], mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
            acc += im * ww[..., None]
            wacc += ww
    return (acc / np.maximum(wacc, 1e-6)[..., None]).astype(np.float32)


def sharpness(img):
    img = np.asarray(img, np.float32)
    return tenengrad(img / max(float(img.mean()), 1e-9))


def alpha_search(lf, w, rois, alphas):
    """Tenengrad-best α per ROI (name → (α, curve)); each ROI is refocused on a crop around it."""
    ny, nx = lf.shape[2:4]
    margin = int(math.ceil(np.abs(alphas).max() * (lf.shape[0] - 1) / 2)) + 2
    out = {}
    for name, (sy, sx) in rois.items():
        y0, y1, _ = sy.indices(ny)
        x0, x1, _ = sx.indices(nx)
        cy = slice(max(0, y0 - margin), min(ny, y1 + margin))
        cx = slice(max(0, x0 - margin), min(nx, x1 + margin))
        inner = (slice(y0 - cy.start, y1 - cy.start), slice(x0 - cx.start, x1 - cx.start))
        sub, wsub = lf[:, :, cy, cx], w[:, :, cy, cx]
        curve = np.array([sharpness(shift_sum(sub, wsub, a)[inner]) for a in alphas])
        out[name] = (float(alphas[int(np.argmax(curve))]), curve)
    return out


def local_square_grid(white, *, pitch) -> GridModel:
    """A simple local grid estimate (fallback when lfgraph_plugins.lenslet.estimate fails):
    smoothed local maxima, centroid refinement, affine lattice fit grown from the centre."""
    s = cv2.GaussianBlur(np.asarray(white, np.float32), (0, 0), pitch / 4)
    s = s / np.maximum(cv2.GaussianBlur(s, (0, 0), 2 * pitch), 1e-6 * s.max())
    k = int(pitch * 0.7) | 1
    ys, xs = np.nonzero((s == cv2.dilate(s, np.ones((k, k), np.uint8))) & (s > 0.5 * np.percentile(s, 99)))
    h = max(2, int(pitch / 4))
    ok = (ys >= h) & (xs >= h) & (ys < s.shape[0] - h) & (xs < s.shape[1] - h)
    gy, gx = np.mgrid[-h : h + 1, -h : h + 1]
    pts = []
    for y, x in zip(ys[ok], xs[ok]):
        win = s[y - h : y + h + 1, x - h : x + h + 1].astype(np.float64)
        win = win - win.min()
        pts.append((y + (win * gy).sum() / win.sum(), x + (win * gx).sum() / win.sum()))
    pts = np.asarray(pts)
    o = pts[np.argmin(np.hypot(*(pts - np.asarray(s.shape) / 2).T))]
    basis = np.array([[0.0, pitch], [pitch, 0.0]])  # rows: col step (dy, dx), row step (dy, dx)
    for radius in (3, 6, 12, 24, 48, 1e9):
        sel = pts[np.hypot(*(pts - o).T) < radius * pitch]
        ij = np.round(np.linalg.solve(basis.T, (sel - o).T).T)
        coef, *_ = np.linalg.lstsq(np.column_stack([np.ones(len(sel)), ij]), sel, rcond=None)
        o, basis = coef[0], coef[1:]
    ij = np.round(np.linalg.solve(basis.T, (pts - o).T).T).astype(int)
    rot = math.atan2(basis[0, 0], basis[0, 1])
    origin = o + ij[:, 0].min() * basis[0] + ij[:, 1].min() * basis[1]
    return GridModel(kind="square", pitch_x=float(np.hypot(*basis[0])), pitch_y=float(np.hypot(*basis[1])), rotation=rot,
                     offset_x=float(origin[1]), offset_y=float(origin[0]), hex_shift=0.0,
                     n_rows=int(np.ptp(ij[:, 1]) + 1), n_cols=int(np.ptp(ij[:, 0]) + 1))


def square_grid_of(white, *, pitch) -> GridModel:
    """The grid engineer's estimator when it works on this image, else the local estimate."""
    try:
        from lfgraph_plugins.lenslet.estimate import estimate_grid

        model = estimate_grid(white, kind="square", approx_pitch=pitch).model
        if abs(model.pitch_x / pitch - 1) < 0.1:
            return model
    except Exception:  # noqa: BLE001 - the estimator is developed concurrently
        pass
    return local_square_grid(white, pitch=pitch)


def read(path):
    image = cv2.imread(str(path), cv2.IMREAD_UNCHANGED)
    assert image is not None, path
    return image


# ----------------------------------------------------------------------------- demosaic


@pytest.mark.parametrize("pattern", PATTERNS)
@pytest.mark.parametrize("integer", [True, False])
def test_demosaic_phase_recovers_linear_rgb(pattern, integer):
    yy, xx = np.mgrid[0:32, 0:40].astype(np.float64)
    rgb = np.stack([0.2 + 0.010 * xx, 0.5 + 0.008 * yy, 0.8 - 0.006 * xx - 0.004 * yy], axis=-1)
    mosaic = mosaic_rgb(rgb, pattern=pattern)
    if integer:
        mosaic = np.round(mosaic * 65535).astype(np.uint16)
    out = demosaic(mosaic, pattern=pattern)
    assert out.shape == (32, 40, 3) and out.dtype == np.float32
    err = np.abs(out - rgb)[2:-2, 2:-2]
    assert err.max() < 2e-4, f"{pattern}: per-channel max error {err.max(axis=(0, 1))}"
    # a wrong phase swaps colours: the constant-colour means must match per channel
    assert np.allclose(out[2:-2, 2:-2].mean((0, 1)), rgb[2:-2, 2:-2].mean((0, 1)), atol=1e-3)


def test_demosaic_edge_aware_and_names():
    rgb = np.broadcast_to(np.array([0.1, 0.6, 0.3]), (16, 16, 3))
    out = demosaic(mosaic_rgb(rgb, pattern="GRBG"), pattern="grbg", edge_aware=True)
    assert np.allclose(out[2:-2, 2:-2], [0.1, 0.6, 0.3], atol=1e-3)
    assert normalise_pattern("gr") == "GRBG" and normalise_pattern("b") == "BGGR"
    assert normalise_pattern("mono") is None and normalise_pattern(None) is None
    with pytest.raises(ValueError, match="unknown Bayer pattern 'RGBW'"):
        normalise_pattern("RGBW")
    with pytest.raises(ValueError, match="even dimensions"):
        demosaic(np.zeros((5, 6), np.uint16), pattern="RGGB")


# ----------------------------------------------------------------------------- devignette


def test_normalise_levels_dark_and_per_site_black():
    raw = np.full((4, 6), 100, np.uint16)
    raw[0::2, 1::2] = 164  # one site has a higher black level
    out = normalise_levels(raw, black_level=[[100, 164], [100, 100]], white_level=1123)
    assert np.allclose(out, 0.0)
    dark = np.full((4, 6), 40, np.uint16)
    out = normalise_levels(raw, dark=dark, black_level=0, white_level=1064)
    assert np.isclose(out[1, 0], 60 / 1064) and np.isclose(out[0, 1], 124 / 1064)
    with pytest.raises(ValueError, match="dark frame shape"):
        normalise_levels(raw, dark=np.zeros((2, 2)))
    with pytest.raises(ValueError, match="must exceed the black level"):
        normalise_levels(raw, black_level=900, white_level=800)


def test_devignette_divides_out_the_white_image():
    rng = np.random.default_rng(1)
    white = rng.uniform(0.2, 0.9, (30, 40)).astype(np.float32)
    scene = rng.uniform(0, 1, (30, 40)).astype(np.float32)
    out = devignette(scene * white, white=white, floor=0.05)
    assert np.allclose(out, scene, atol=1e-6)
    w = white_weight(white, bayer=False)
    assert 0 <= w.min() and w.max() == pytest.approx(1.0) and w.dtype == np.float32


# ----------------------------------------------------------------------------- resample / slice / dehex


def test_resample_puts_gaussian_spot_centres_on_integer_cells():
    grid = hex_grid(rotation=0.013)
    n = 15
    steps = view_steps(grid, n_views=n)
    sigma = 2.2  # raw px
    white = render_lenslet_image(grid, shape=raw_shape(grid), steps=steps,
                                 fn=lambda u, v, lx, ly: np.exp(-((u * steps[0]) ** 2 + (v * steps[1]) ** 2) / (2 * sigma**2)))
    mosaic = resample_lenslets(white, grid=grid, n_views=n)
    assert mosaic.shape == (grid.n_rows * n, grid.n_cols * n)
    cells = mosaic.reshape(grid.n_rows, n, grid.n_cols, n)[1:-1, :, 1:-1, :]
    h = (n - 1) / 2
    flat = cells.transpose(0, 2, 1, 3).reshape(-1, n * n)
    peak = np.stack(np.unravel_index(flat.argmax(axis=1), (n, n)), axis=1)
    assert np.all(peak == h), "every lenslet's brightest sample is the cell centre"
    g = np.arange(n) - h
    tot = cells.sum(axis=(1, 3))
    cy = (cells * g[None, :, None, None]).sum(axis=(1, 3)) / tot
    cx = (cells * g[None, None, None, :]).sum(axis=(1, 3)) / tot
    assert np.abs(cy).max() < 0.03 and np.abs(cx).max() < 0.03, (np.abs(cy).max(), np.abs(cx).max())


def test_slice_view_order_and_aperture_mask():
    n = 5
    mosaic = np.zeros((2 * n, 3 * n), np.float32)
    for r in range(2):
        for c in range(3):
            for i in range(n):
                for j in range(n):
                    mosaic[r * n + i, c * n + j] = 1000 * i + 100 * j + 10 * r + c
    views = slice_lenslets(mosaic, n_views=n)
    assert views.shape == (n, n, 2, 3, 1)
    assert views[3, 1, 1, 2, 0] == 3000 + 100 + 10 + 2  # u = micro-image row, v = column
    assert aperture_mask(15).sum() == 225 - 32
    assert aperture_mask(15, radius=np.inf).all()
    with pytest.raises(ValueError, match="not a grid of 5×5 cells"):
        slice_lenslets(np.zeros((11, 10)), n_views=5)


def test_dehex_aligns_shifted_rows_and_squares_pixels():
    ny, nx = 6, 10
    pos = np.arange(nx, dtype=np.float32)[None, :] + np.where(np.arange(ny) % 2 == 1, 0.5, 0.0)[:, None]
    views = np.broadcast_to((2.0 + 0.3 * pos)[None, None, :, :, None], (2, 3, ny, nx, 1))
    x_scale = 2 / math.sqrt(3)
    out = dehex(views, hex_shift=0.5, x_scale=x_scale)
    n_out = output_width(nx, x_scale=x_scale)
    assert out.shape == (2, 3, ny, n_out, 1) and n_out == 12
    expect = 2.0 + 0.3 * np.arange(n_out) / x_scale
    inner = slice(1, n_out - 2)  # the outer columns replicate the border
    assert np.allclose(out[..., inner, 0], expect[inner], atol=2e-3)
    # first_row=1 flips which rows are shifted
    out1 = dehex(views[:, :, 1:], hex_shift=0.5, x_scale=x_scale, first_row=1)
    assert np.allclose(out1, out[:, :, 1:])


def test_resample_views_equals_sliced_lenslet_mosaic():
    grid = hex_grid(n_rows=6, n_cols=7, rotation=0.02)
    rng = np.random.default_rng(3)
    image = rng.random(raw_shape(grid) + (3,)).astype(np.float32)
    n = 9
    from lfgraph_plugins.decode.resample import resample_views

    ref = slice_lenslets(resample_lenslets(image, grid=grid, n_views=n, band_rows=4), n_views=n)
    cells = np.array([(0, 0), (4, 4), (8, 2), (3, 7)])
    got = resample_views(image, grid=grid, n_views=n, views=cells, rows=(2, 5))
    for k, (i, j) in enumerate(cells):
        assert np.array_equal(got[k], ref[i, j, 2:5])
    with pytest.raises(ValueError, match=r"view indices must lie in \[0, 9\)"):
        resample_views(image, grid=grid, n_views=n, views=[(9, 0)])
    with pytest.raises(ValueError, match="outside the grid's 6 rows"):
        resample_lenslets(image, grid=grid, n_views=n, rows=(4, 8))


@pytest.mark.parametrize("kind", ["hex", "hex-", "square"])
def test_decode_returns_known_views(kind):
    grid = {"hex": hex_grid(), "hex-": hex_grid(shift=-0.5, rotation=-0.01), "square": square_grid()}[kind]
    n = 15
    steps = view_steps(grid, n_views=n)
    view = lambda u, v: 0.5 + 0.02 * u - 0.015 * v  # noqa: E731
    spatial = lambda lx, ly: 0.6 + 0.002 * lx + 0.0015 * ly  # noqa: E731
    raw = render_lenslet_image(grid, shape=raw_shape(grid), steps=steps, radius=grid.pitch_x * 0.6,
                               fn=lambda u, v, lx, ly: view(u, v) * spatial(lx, ly))
    lf, w, info = decode_lenslet(raw, geometry=LensletGeometry(grid, n_views=n), levels=RawLevels(white_level=1.0))
    hexagonal = grid.kind == "hex"
    out_pitch = grid.pitch_y if hexagonal else grid.pitch_x
    assert lf.shape[:3] == (n, n, grid.n_rows) and lf.shape[4] == 1
    assert lf.shape[3] == (output_width(grid.n_cols, x_scale=1 / SQRT3_2) if hexagonal else grid.n_cols)
    assert info["steps"][-1] == ("dehex" if hexagonal else "slice")
    o = view_offsets(n)
    yy, xx = np.arange(lf.shape[2]), np.arange(lf.shape[3])
    expect = view(o[:, None, None, None], o[None, :, None, None]) * spatial(
        xx[None, None, None, :] * out_pitch, yy[None, None, :, None] * grid.pitch_y)
    sel = inner_views(n, 5)
    err = np.abs(lf[..., 0] - expect)[sel][:, 1:-1, 1:-2]  # outer columns replicate the border
    assert err.max() < 2e-3, err.max()
    mask = aperture_mask(n)
    assert np.all(lf[mask == 0] == 0) and np.all(w[mask == 0] == 0)
    assert np.all(w[sel][:, 1:-1, 1:-1] > 0.99)  # inside the image, no white image → 1
    json.dumps(info)  # the record is JSON-ready


def test_decode_rejects_bad_inputs():
    grid = square_grid(n_rows=3, n_cols=3)
    raw = np.zeros(raw_shape(grid), np.uint16)
    with pytest.raises(ValueError, match=r"white image shape \(4, 4\) does not match the raw"):
        decode_lenslet(raw, geometry=LensletGeometry(grid), white=np.zeros((4, 4)))
    with pytest.raises(ValueError, match="already RGB"):
        decode_lenslet(np.zeros(raw.shape + (3,)), geometry=LensletGeometry(grid), levels=RawLevels(bayer="GRBG"))
    with pytest.raises(ValueError, match="n_views must be ≥ 1"):
        LensletGeometry(grid, n_views=0)
    # an odd-sized Bayer raw is cropped to keep the 2×2 phase, not rejected
    lf, _, _ = decode_lenslet(np.zeros((raw.shape[0] + 1, raw.shape[1] + 1), np.uint16), geometry=LensletGeometry(grid, n_views=5),
                              levels=RawLevels(bayer="RGGB"))
    assert lf.shape == (5, 5, 3, 3, 3)


def test_decode_old_flat_keywords_still_work_with_a_warning():
    grid = hex_grid(n_rows=6, n_cols=8)
    raw = np.random.default_rng(1).integers(0, 1024, raw_shape(grid), dtype=np.uint16)
    raw = raw[: raw.shape[0] // 2 * 2, : raw.shape[1] // 2 * 2]
    with pytest.warns(DeprecationWarning, match=r"decode_lenslet\(\) with the flat keywords band_rows, bayer, gain, grid, n_views, white_level is deprecated"):
        old = decode_lenslet(raw, grid=grid, n_views=5, bayer="GRBG", white_level=1023, gain=2.0, band_rows=2)
    new = decode_lenslet(raw, geometry=LensletGeometry(grid, n_views=5),
                         levels=RawLevels(bayer="GRBG", white_level=1023), options=DecodeOptions(gain=2.0, band_rows=2))
    assert np.array_equal(old[0], new[0]) and np.array_equal(old[1], new[1]) and old[2]["gain"] == 2.0
    with pytest.raises(TypeError, match="not both"):
        decode_lenslet(raw, geometry=LensletGeometry(grid), n_views=5)
    with pytest.raises(TypeError, match="unexpected keyword argument.*n_view\\b"):
        decode_lenslet(raw, grid=grid, n_view=5)
    with pytest.raises(TypeError, match="needs geometry"):
        decode_lenslet(raw)


def test_decode_bayer_known_colour_views():
    grid = hex_grid(n_rows=10, n_cols=12)
    n = 15
    steps = view_steps(grid, n_views=n)
    base = np.array([0.3, 0.6, 0.45])
    slopes = np.array([0.01, -0.012, 0.008])

    def channel(k):
        return lambda u, v, lx, ly: base[k] + slopes[k] * u - 0.5 * slopes[k] * v + 0.0 * lx

    rgb = np.stack([render_lenslet_image(grid, shape=raw_shape(grid), steps=steps, fn=channel(k), radius=grid.pitch_x * 0.6)
                    for k in range(3)], axis=-1)
    raw = np.round(mosaic_rgb(rgb, pattern="GRBG") * 1023).astype(np.uint16)
    lf, w, info = decode_lenslet(raw, geometry=LensletGeometry(grid, n_views=n), levels=RawLevels(bayer="GRBG", white_level=1023))
    assert lf.shape[-1] == 3 and info["bayer"] == "GRBG" and "demosaic" in info["steps"]
    o = view_offsets(n)
    expect = base + slopes * (o[:, None, None] - 0.5 * o[None, :, None])  # (u, v, channel)
    sel = inner_views(n, 4)
    got = lf[:, :, 1:-1, 1:-2, :].mean(axis=(2, 3))
    assert np.abs(got - expect)[sel].max() < 4e-3


def test_synthetic_parallax_gives_the_disparity_as_alpha(tmp_path):
    """A textured plane with disparity d output px per view: the views shift by d·(u, v) and a
    Tenengrad α search over a shift-sum finds α = d (α convention of lfgraph.model)."""
    grid = hex_grid(pitch=10.0, n_rows=60, n_cols=60, rotation=0.002)
    n, d = 9, 0.6
    steps = view_steps(grid, n_views=n)
    p_out = grid.pitch_y

    def texture(y, x):
        return 0.5 + 0.2 * np.sin(2 * np.pi * x / 9.0 + 0.3) * np.cos(2 * np.pi * y / 11.0) + 0.1 * np.sin(2 * np.pi * (x + y) / 7.0)

    raw = render_lenslet_image(grid, shape=raw_shape(grid), steps=steps, radius=grid.pitch_x * 0.6,
                               fn=lambda u, v, lx, ly: texture(ly / p_out - d * u, lx / p_out - d * v))
    lf, w, _ = decode_lenslet(raw, geometry=LensletGeometry(grid, n_views=n), levels=RawLevels(white_level=1.0))
    sheet(lf, tmp_path, "synthetic_parallax.png")
    o = view_offsets(n)
    ny, nx = lf.shape[2:4]
    yy, xx = np.mgrid[0:ny, 0:nx]
    for i, j in [(4, 4), (1, 4), (4, 7), (2, 6)]:
        expect = texture(yy - d * o[i], xx - d * o[j])
        err = np.abs(lf[i, j, ..., 0] - expect)[3:-3, 3:-3]
        assert err.mean() < 0.02, (i, j, err.mean())
    alphas = np.round(np.arange(-1.5, 1.51, 0.1), 2)
    found = alpha_search(lf, w, {"left": (slice(4, -4), slice(4, nx // 2)), "right": (slice(4, -4), slice(nx // 2, -4))}, alphas)
    for name, (a, _) in found.items():
        assert a == pytest.approx(d, abs=0.1), (name, a)


# ----------------------------------------------------------------------------- stage and reader


def _raw_dataset(raw, attrs, **frames):
    data = {"raw": (("row", "col"), raw)}
    data.update({k: (("row", "col"), v) for k, v in frames.items()})
    return xr.Dataset(data, attrs=attrs)


def test_stage_decodes_a_raw_dataset(tmp_path):
    from lfgraph_plugins.decode.stage import LensletDecode

    grid = square_grid(n_rows=8, n_cols=9)
    n = 11
    steps = view_steps(grid, n_views=n)
    raw = render_lenslet_image(grid, shape=raw_shape(grid), steps=steps, fn=lambda u, v, lx, ly: 0.4 + 0.01 * u + 0 * lx)
    white = render_lenslet_image(grid, shape=raw_shape(grid), steps=steps, fn=lambda u, v, lx, ly: 0.8 + 0 * u)
    to16 = lambda a: np.round(a * 1000 + 64).astype(np.uint16)  # noqa: E731
    ds = _raw_dataset(to16(raw), {"bayer_pattern": "mono", "black": [[64, 64], [64, 64]], "white": [[1064] * 2] * 2,
                                  "camera": {"model": "synthetic"}}, white=to16(white))
    gds = xr.Dataset(attrs={"lenslet_grid": {**grid.to_attrs(), "residual_rms": 0.1}})
    stage = LensletDecode()
    ctx = StageContext(capture="synthetic", node="decode", artifact_dir=tmp_path / "art")
    out = stage.run({"raw": ds, "grid": gds}, stage.Params(n_views=n), ctx)
    assert out["lf"].dims == ("u", "v", "y", "x", "channel") and out.sizes["u"] == n
    assert list(out["channel"].values) == ["L"] and "weight" in out
    assert list(out["u"].values) == list(view_offsets(n))
    assert out.attrs["lenslet_grid"]["pitch_x"] == grid.pitch_x
    assert out.attrs["decode"]["devignetted"] and out.attrs["camera"] == {"model": "synthetic"}
    json.dumps(out.attrs)
    assert (tmp_path / "art" / "views.png").stat().st_size > 0
    lf = out["lf"].values[..., 0]
    sel = inner_views(n, 3)
    expect = (0.4 + 0.01 * view_offsets(n))[:, None] / 0.8 * np.ones((1, n))
    assert np.allclose(lf[:, :, 1:-1, 1:-1].mean(axis=(2, 3))[sel], expect[sel], atol=3e-3)
    assert stage.summarize(out, ctx)[0].startswith(f"decoded {n}×{n} views")
    with pytest.raises(ValueError, match="input 'grid': no 'lenslet_grid' attr"):
        stage.run({"raw": ds, "grid": xr.Dataset()}, stage.Params(), ctx)
    with pytest.raises(ValueError, match="malformed 'lenslet_grid'"):
        stage.run({"raw": ds, "grid": xr.Dataset(attrs={"lenslet_grid": {"kind": "hex"}})}, stage.Params(), ctx)
    with pytest.raises(ValueError, match="no variable 'raw'"):
        stage.run({"raw": xr.Dataset(), "grid": gds}, stage.Params(), ctx)


def test_lenslet_camera_reader_letters(tmp_path):
    from lfgraph_plugins.decode.camera import LensletCamera
    from lfgraph_plugins.decode.stage import LensletDecode

    folder = shared_data("raw_plenoptomos_letters_ULF_M1")
    white = read(folder / "letters_ULF_M1_white.png")
    grid = square_grid_of(white, pitch=48.2)
    cam = LensletCamera()
    ctx = StageContext(capture="letters", node="source", catalog_dir=folder, artifact_dir=tmp_path)
    params = cam.Params(path="letters_ULF_M1.png", white="letters_ULF_M1_white.png", dark="letters_ULF_M1_dark.png",
                        grid_kind="square", pitch=48.2, grid=grid.to_attrs())
    ds = cam.run({}, params, ctx)
    assert ds["raw"].dims == ("row", "col") and {"white", "dark"} <= set(ds.data_vars)
    assert ds.attrs["lenslet_hint"] == {"kind": "square", "pitch": 48.2} and ds.attrs["bayer_pattern"] == "mono"
    assert [p.name for p in cam.source_files(params, ctx)] == ["letters_ULF_M1.png", "letters_ULF_M1_white.png", "letters_ULF_M1_dark.png"]
    out = LensletDecode().run({"raw": ds}, LensletDecode.Params(n_views=15, contact_sheet=False), ctx)
    assert out.attrs["decode"]["grid_source"] == "input 'raw' attrs"
    assert out.sizes["y"] == grid.n_rows and out.sizes["x"] == grid.n_cols
    with pytest.raises(ValueError, match="args.grid: malformed"):
        cam.run({}, cam.Params(path="letters_ULF_M1.png", grid={"kind": "square"}), ctx)


def test_synthetic_lytro_capture_end_to_end(tmp_path):
    """The synthetic Illum camera (plugins/lfgraph_plugins/synthetic_camera, a thin-lens forward
    model written independently) → .LFR → lytro reader → lenslet-decode with the true grid:
    views match its ideal light field and the α search finds its ground-truth α per object
    (near object α < 0, far α > 0)."""
    from lfgraph_plugins.synthetic_camera import reader as reader_mod
    from lfgraph_plugins.decode.stage import LensletDecode

    reader = reader_mod.SyntheticLytro()
    ctx = StageContext(capture="synthetic", node="source", artifact_dir=tmp_path / "capture")
    raw = reader.run({}, reader.Params(size=(60, 80)), ctx)
    truth = raw.attrs["ground_truth"]
    grid_ds = xr.Dataset(attrs={"lenslet_grid": truth["optics"]["lenslet_grid"]})
    out = LensletDecode().run({"raw": raw, "grid": grid_ds}, LensletDecode.Params(contact_sheet=False), ctx)
    lf, w = out["lf"].values, out["weight"].values
    sheet(lf, tmp_path, "synthetic_lytro_views.png")
    files = raw.attrs["synthetic_files"]
    ideal, ideal_w = np.load(files["ideal_lf"]), np.load(files["ideal_weight"])
    assert lf.shape == ideal.shape
    ok = (w > 0.5) & (ideal_w > 0.5)
    assert np.abs(lf - ideal)[ok].mean() < 0.03  # sensor noise, demosaicing and interpolation
    assert lf[ok].mean() == pytest.approx(ideal[ok].mean(), rel=0.02)
    alphas = np.round(np.arange(-1.5, 1.51, 0.1), 2)
    rois = {k: (slice(r[0], r[1]), slice(r[2], r[3])) for k, r in raw.attrs["rois"].items()}
    found = alpha_search(lf, w, rois, alphas)
    for name, (a, _) in found.items():
        assert a == pytest.approx(truth["objects"][name]["alpha"], abs=0.12), name


# ----------------------------------------------------------------------------- real data


def naive_lenslet_average(image, grid: GridModel, *, radius):
    """Per-lenslet mean of a (devignetted) raw image within ``radius`` of each centre."""
    c = grid.centres()
    out = np.zeros(c.shape[:2], np.float64)
    r = int(math.ceil(radius))
    gy, gx = np.mgrid[-r : r + 1, -r : r + 1]
    for i in range(c.shape[0]):
        for j in range(c.shape[1]):
            y, x = c[i, j]
            yi, xi = int(round(y)), int(round(x))
            if yi - r < 0 or xi - r < 0 or yi + r >= image.shape[0] or xi + r >= image.shape[1]:
                continue
            m = (gy + yi - y) ** 2 + (gx + xi - x) ** 2 <= radius**2
            out[i, j] = image[yi - r : yi + r + 1, xi - r : xi + r + 1][m].mean()
    return out.astype(np.float32)


def test_real_letters_square_grid_decode(tmp_path):
    folder = shared_data("raw_plenoptomos_letters_ULF_M1")
    raw, white, dark = (read(folder / f"letters_ULF_M1{s}.png") for s in ("", "_white", "_dark"))
    grid = square_grid_of(white, pitch=48.2)
    assert grid.pitch_x == pytest.approx(48.2, rel=0.01)  # plenoptomos' calibration: 48.2 px
    n = 15
    # the left of the page is brighter than the white image: gain "auto" keeps it unclipped
    lf, w, info = decode_lenslet(raw, geometry=LensletGeometry(grid, n_views=n), white=white, dark=dark,
                                 options=DecodeOptions(gain="auto"))
    sheet(lf, tmp_path, "letters_views.png")
    assert info["gain"] < 1 and lf.max() < 1
    assert lf.shape == (n, n, grid.n_rows, grid.n_cols, 1) and info["devignetted"]
    c = n // 2
    assert w[c, c, 2:-2, 2:-2].mean() > 0.9  # the white-image weight is high at the micro-image centres
    # the naive per-lenslet average of the devignetted raw, computed independently of the decode
    flat = raw.astype(np.float32) - dark
    flat = flat / np.maximum(white.astype(np.float32) - dark, 5.0)
    naive = naive_lenslet_average(flat, grid, radius=0.4 * grid.pitch_x)
    crop = (slice(2, -2), slice(2, 18))  # the letters; the right part of the frame is unlit
    avg = weighted_mean_image(lf, w)[..., 0]
    assert np.corrcoef(avg[crop].ravel(), naive[crop].ravel())[0, 1] > 0.99  # every lenslet lands on its pixel
    # The letters lie at the captured focal plane (plenoptomos refocuses them at 0.95·z0; the
    # α search below finds 0): the per-lenslet average is then as sharp as any view, so the
    # central view must be as sharp as it — not blurred by the resampling — but cannot be sharper.
    assert sharpness(lf[c, c, ..., 0][crop]) > 0.97 * sharpness(naive[crop])
    # parallax: the two halves of the letters focus at the same α, inside the search range
    alphas = np.round(np.arange(-1.5, 1.51, 0.1), 2)
    found = alpha_search(lf, w, {"top": (slice(1, 10), slice(2, 19)), "bottom": (slice(10, 19), slice(2, 19))}, alphas)
    (a_top, curve_top), (a_bottom, _) = found["top"], found["bottom"]
    assert abs(a_top - a_bottom) <= 0.1 + 1e-9
    assert alphas[0] < a_top < alphas[-1] and curve_top.max() > 2 * curve_top.min()


@pytest.mark.parametrize("name", ["GUVExperim1", "seaurchin"])
def test_real_microscopy_decode(tmp_path, name):
    folder = shared_data("raw_napari_lf_microscopy", name)
    files = {"GUVExperim1": ("Lightfield_GUVExperim1.tif", "Radiometry_GUVExperim1.tif", "DarkFrame_GUVExperim1.tif"),
             "seaurchin": ("light_field.tif", "radiometry_frame.tif", "dark_frame.tif")}[name]
    raw, white, dark = (read(folder / f) for f in files)
    pitch = {"GUVExperim1": 100 / 6.5, "seaurchin": 17.2}[name]
    grid = square_grid_of(white, pitch=pitch)
    n = 15
    lf, w, info = decode_lenslet(raw, geometry=LensletGeometry(grid, n_views=n), white=white, dark=dark,
                                 options=DecodeOptions(gain="auto"))
    sheet(lf, tmp_path, f"{name}_views.png")
    assert 0 <= lf.min() and lf.max() <= 1 and np.isfinite(lf).all()
    assert np.percentile(lf[n // 2, n // 2], 99.9) < 1.0  # auto gain keeps the bright sample unclipped
    c = n // 2
    avg = weighted_mean_image(lf, w)
    b = 2
    # measured 1.7× (GUV: the vesicle wall spans depth) and 1.09× (sea urchin: the egg is mostly in focus)
    ratio = {"GUVExperim1": 1.3, "seaurchin": 1.04}[name]
    assert sharpness(lf[c, c, b:-b, b:-b]) > ratio * sharpness(avg[b:-b, b:-b])


def _f01_grid() -> GridModel:
    """The F01 hexagonal grid fitted to the authors' integer microlens centre table."""
    from scipy.io import loadmat

    cords = loadmat(shared_data("raw_tao2013_lytroF01_lenslet_jpeg", "image_cords.mat"))["image_cords"].astype(np.float64) - 1
    rows, cols = np.mgrid[0 : cords.shape[0], 0 : cords.shape[1]]
    shift = np.where(rows % 2 == 1, 0.5, 0.0)
    a = np.column_stack([np.ones(rows.size), (cols + shift).ravel(), rows.ravel()])
    coef, *_ = np.linalg.lstsq(a, cords.reshape(-1, 2)[:, ::-1], rcond=None)  # x, y columns
    origin, ex, ey = coef
    rot = math.atan2(ex[1], ex[0])
    grid = GridModel(kind="hex", pitch_x=float(np.hypot(*ex)), pitch_y=float(-math.sin(rot) * ey[0] + math.cos(rot) * ey[1]),
                     rotation=rot, offset_x=float(origin[0]), offset_y=float(origin[1]), hex_shift=0.5,
                     n_rows=cords.shape[0], n_cols=cords.shape[1])
    resid = np.hypot(*(grid.centres() - cords).reshape(-1, 2).T)
    assert resid.mean() < 0.6  # integer-rounded table: ~0.4 px
    return grid


def test_real_f01_hex_decode_sharpness_and_parallax(tmp_path):
    raw = read(shared_data("raw_tao2013_lytroF01_lenslet_jpeg", "IMG_1.jpg"))
    grid = _f01_grid()
    n = 9
    lf, w, info = decode_lenslet(raw, geometry=LensletGeometry(grid, n_views=n), levels=RawLevels(bayer="BGGR"))
    sheet(lf, tmp_path, "f01_IMG_1_views.png")
    assert lf.shape == (n, n, 362, output_width(311, x_scale=grid.pitch_x / grid.pitch_y), 3)
    assert info["steps"] == ["normalise", "demosaic", "resample", "slice", "dehex"]
    c = n // 2
    avg = weighted_mean_image(lf, w)
    crop = (slice(20, -20), slice(20, -20))
    assert sharpness(lf[c, c][crop]) > 1.3 * sharpness(avg[crop])
    # parallax: the background trees (far) focus at a larger α than the foreground lily (near):
    # α > 0 farther than the captured focal plane, α < 0 nearer (micro-images are inverted)
    alphas = np.round(np.arange(-1.5, 1.51, 0.1), 2)
    found = alpha_search(lf, w, {"trees": (slice(5, 120), slice(230, 355)), "lily": (slice(190, 300), slice(90, 250))}, alphas)
    a_far, a_near = found["trees"][0], found["lily"][0]
    assert alphas[0] < a_near < a_far < alphas[-1], (a_near, a_far)
    assert a_far - a_near >= 0.5


def test_needs_squaring_moved_to_the_models_with_a_deprecated_alias():
    from lfgraph_plugins.decode import models, pipeline

    with pytest.warns(DeprecationWarning, match=r"decode\.pipeline\.needs_squaring moved to lfgraph_plugins\.decode\.models"):
        assert pipeline.needs_squaring is models.needs_squaring
