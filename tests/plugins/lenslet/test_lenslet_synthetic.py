"""Lenslet grid estimation on synthetic white images rendered from a GridModel (any rotation,
small pitches, strong vignetting) and the GridModel helper methods."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.spatial import cKDTree

from lfgraph_plugins.lenslet.estimate import estimate_grid
from lfgraph_plugins.lenslet.fit import build_model
from lfgraph_plugins.lenslet.grid_model import GridModel
from lfgraph_plugins.lenslet.white_render import WhiteRenderParams, render_white


def test_grid_model_helpers_agree_with_centres():
    g = GridModel("hex", 10.0, 8.66, 0.05, 3.0, 4.0, -0.5, 20, 30)
    rr, cc = np.meshgrid(np.arange(20), np.arange(30), indexing="ij")
    np.testing.assert_allclose(g.centre_at(rr, cc), g.centres(), atol=1e-12)
    rng = np.random.default_rng(1)
    pts = rng.uniform(-50, 300, (5000, 2))
    idx = g.nearest_index(pts)
    lattice = g.centre_at(*np.meshgrid(np.arange(-10, 50), np.arange(-10, 50), indexing="ij")).reshape(-1, 2)
    brute = cKDTree(lattice).query(pts)[0]
    np.testing.assert_allclose(np.hypot(*(g.centre_at(idx[:, 0], idx[:, 1]) - pts).T), brute, atol=1e-9)


@pytest.mark.parametrize(
    "kind, rotation, pitch, expect_rotation",
    [
        ("hex", 0.2, 12.0, 0.2),
        ("hex", np.pi / 2, 12.0, np.pi / 6),  # column-major hex = row-major rotated by 30°
        ("hex", -0.45, 8.0, -0.45),
        ("hex", 0.0, 5.0, 0.0),
        ("square", -0.3, 11.0, -0.3),
        ("square", 0.7, 9.0, 0.7),
        ("square", 0.0, 4.5, 0.0),
    ],
)
def test_rotated_and_small_grids(kind, rotation, pitch, expect_rotation):
    """Any rotation and pitches down to 4.5 px; rotation is reported in (−30°, 30°] (hex) or
    (−45°, 45°] (square): the lenslet row is the neighbour direction closest to +x."""
    shape = (400, 500)
    pitch_y = pitch * np.sqrt(3) / 2 if kind == "hex" else pitch
    q = np.array([150.3, 200.7, rotation, pitch, pitch_y])
    truth, _ = build_model(q, 0.5 if kind == "hex" else 0.0, kind, shape)
    est = estimate_grid(render_white(truth, shape, params=WhiteRenderParams(tile=((1.0, 1.0), (1.0, 1.0))), seed=2))
    d_det = cKDTree(truth.centres().reshape(-1, 2)).query(est.centres)[0]
    print(
        f"\n[rotated {kind} p={pitch} rot={rotation:+.3f}] -> {est.kind} rot={est.rotation:+.5f} "
        f"pitch={est.pitch_x:.4f} detected RMS {np.sqrt(np.mean(d_det**2)):.4f} px"
    )
    assert est.kind == kind
    assert est.rotation == pytest.approx(expect_rotation, abs=1e-3)
    assert est.pitch_x == pytest.approx(pitch, abs=0.01)
    assert np.sqrt(np.mean(d_det**2)) < 0.1


def test_strong_vignetting():
    """Corners at 5 % of the centre brightness (Illum geometry, Bayer mosaic): centres still ≤ 0.1 px."""
    shape = (600, 800)
    truth, _ = build_model(np.array([50.3, 60.1, -5.5236e-4, 14.2857, 12.3716]), 0.5, "hex", shape)
    img = render_white(truth, shape, sensor=shape, params=WhiteRenderParams(vignetting=1.9))
    est = estimate_grid(img)
    d_det = cKDTree(truth.centres().reshape(-1, 2)).query(est.centres)[0]
    print(f"\n[vignetting to 5 %] detected {len(est.centres)} RMS {np.sqrt(np.mean(d_det**2)):.4f} px (max {d_det.max():.3f})")
    assert len(est.centres) >= 0.95 * np.sum(_inside(truth.centres().reshape(-1, 2), shape, 7.2))
    assert np.sqrt(np.mean(d_det**2)) <= 0.1
    assert abs(est.pitch_x - truth.pitch_x) <= 0.01


def _inside(points: np.ndarray, shape, margin: float) -> np.ndarray:
    return np.all((points >= margin) & (points <= np.array(shape) - 1 - margin), axis=1)


def test_render_white_old_flat_keywords_still_work_with_a_warning():
    truth = GridModel(kind="hex", pitch_x=14.0, pitch_y=14.0 * math.sqrt(3) / 2, rotation=0.0, offset_x=7.0,
                      offset_y=7.0, hex_shift=0.5, n_rows=4, n_cols=4)
    with pytest.warns(DeprecationWarning, match=r"render_white\(\) with the flat keywords black, radius is deprecated"):
        old = render_white(truth, (50, 60), radius=0.3, black=10, seed=4)
    new = render_white(truth, (50, 60), params=WhiteRenderParams(radius=0.3, black=10), seed=4)
    assert np.array_equal(old, new) and not np.array_equal(new, render_white(truth, (50, 60), seed=4))
