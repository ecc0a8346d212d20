"""The lenslets of a sensor counted as LFToolbox's ``LFBuildLensletGridModel`` counts them (issue 18 item 2).

Truth: LFToolbox's own steps written out here (its 1-based pixel origin, the projection of a lattice
point onto the rotated grid axes, ``mod`` by the row pitch and by half the column pitch, then
``floor((H − VOffset) / VSpacing) + 1`` rows and ``floor((W − HOffset) / HSpacing) + 1`` columns),
applied to the synthetic camera's lattice of micro-image centres (its parameters, not a stage's
output); the Illum-size sensor gives the paper's 434 × 625 views.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from lfgraph_plugins.lenslet.estimate import estimate_grid
from lfgraph_plugins.synthetic_camera.optics import camera_for_lenslets, optics
from lfgraph_plugins.synthetic_camera.params import CameraParams, SceneParams
from lfgraph_plugins.synthetic_camera.render import render_capture


def lftoolbox_count(point_yx, pitch_x, pitch_y, rotation, shape):
    """LFToolbox's finalisation from any lattice point (0-based y, x): first lenslet (0-based) and UMax, VMax."""
    h, w = shape
    off = np.array([point_yx[1] + 1.0, point_yx[0] + 1.0])  # MATLAB's 1-based (x, y)
    c, s = math.cos(rotation), math.sin(rotation)
    u_axis, v_axis = np.array([c, s]), np.array([-s, c])  # the grid's own axes in image (x, y)
    h_proj, v_proj = off @ u_axis, off @ v_axis
    new_v = v_proj % pitch_y
    if round((v_proj - new_v) / pitch_y) % 2 == 1:  # an odd number of rows up: that row is shifted
        h_proj += pitch_x / 2
    new_h = h_proj % (pitch_x / 2)
    first = new_h * u_axis + new_v * v_axis  # 1-based (x, y)
    u_max = math.floor((w - new_h) / pitch_x) + 1
    v_max = math.floor((h - new_v) / pitch_y) + 1
    return (first[1] - 1, first[0] - 1), v_max, u_max


def test_the_illum_sensor_holds_434_by_541_lenslets_decoded_to_434_by_625():
    cam = CameraParams()
    opt = optics(cam)
    g = opt.grid
    first, v_max, u_max = lftoolbox_count(g.centre_at(7, 11), g.pitch_x, g.pitch_y, g.rotation, (cam.height, cam.width))
    assert (g.n_rows, g.n_cols) == (v_max, u_max) == (434, 541)
    np.testing.assert_allclose([g.offset_y, g.offset_x], first, atol=1e-6)  # lenslet (0, 0) is LFToolbox's first
    assert opt.decoded_shape == (434, math.ceil(541 * g.pitch_x / g.pitch_y)) == (434, 625)
    # the other row parity's first lenslet lies half a pitch to the right of it (LFToolbox's FirstPosShiftRow)
    assert g.centre_at(1, 0)[1] - g.centre_at(0, 0)[1] == pytest.approx(
        (0.5 if g.hex_shift > 0 else -0.5) * g.pitch_x * math.cos(g.rotation) - g.pitch_y * math.sin(g.rotation), abs=1e-6)


@pytest.mark.parametrize("rows, cols", [(40, 60), (61, 90)])
def test_the_grid_estimated_from_a_white_image_is_the_cameras_count(rows, cols):
    """lenslet-grid's estimate on the camera's white image: the same block, lenslet (0, 0) the same lenslet."""
    cam = camera_for_lenslets(rows, cols, CameraParams(supersample=1))
    truth = optics(cam).grid
    _, white, _ = render_capture(cam, SceneParams(objects=[]), seed=1)
    est = estimate_grid(white).model
    first, v_max, u_max = lftoolbox_count(truth.centre_at(3, 4), truth.pitch_x, truth.pitch_y, truth.rotation,
                                          (cam.height, cam.width))
    assert (est.n_rows, est.n_cols) == (truth.n_rows, truth.n_cols) == (v_max, u_max)
    assert abs(est.offset_y - first[0]) < 0.1 and abs(est.offset_x - first[1]) < 0.1
    np.testing.assert_allclose(est.centres(), truth.centres(), atol=0.15)
