"""The ray-traced validation scenes: their α truth against formulas written here (not the
renderer's own :func:`alpha_of_depth`), and their views against that truth (photo-consistency)."""

from __future__ import annotations

import numpy as np
import pytest

from lfgraph_plugins.synthetic_scene.raytrace import (
    ArrayCamera,
    Material,
    Quad,
    RayScene,
    Sphere,
    centre_alpha,
    centre_material,
    render_light_field,
)
from lfgraph_plugins.synthetic_scene.validation import SCENE_NAMES, validation_scene

CAM = ArrayCamera(f=40.0, baseline=0.1, focus_depth=4.0, size=(32, 32), views=3)  # f·b = 4


def _scene(quads, spheres=(), **kw):
    mats = {"m": Material((0.6, 0.5, 0.4), 0.4, (0.2, 0.8))}
    return RayScene("t", tuple(quads), tuple(spheres), mats, camera=kw.pop("camera", CAM), **kw)


WALL = Quad((-50.0, -50.0, 8.0), (100.0, 0.0, 0.0), (0.0, 100.0, 0.0), "m")


def test_fronto_parallel_planes_have_the_disparity_of_their_depth():
    card = Quad((-0.5, -0.5, 2.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), "m")  # x, y ∈ ±0.5·40/2 = ±10 px
    alpha = centre_alpha(_scene([WALL, card]))
    # α = f·b·(1/Z0 − 1/Z): wall 4·(1/4 − 1/8) = 0.5, card 4·(1/4 − 1/2) = −1
    assert np.allclose(alpha[0, 0], 0.5) and np.allclose(alpha[16, 16], -1.0)
    ys, xs = np.nonzero(np.isclose(alpha, -1.0))
    # the card spans centre-view columns/rows with |x − 15.5| ≤ 10 (pixel centres)
    assert xs.min() == 6 and xs.max() == 25 and ys.min() == 6 and ys.max() == 25


def test_centre_material_masks_the_surface_each_pixel_sees():
    card = Quad((-0.5, -0.5, 2.0), (1.0, 0.0, 0.0), (0.0, 1.0, 0.0), "card")
    mats = {"wall": Material((0.6, 0.5, 0.4)), "card": Material((0.2, 0.3, 0.4))}
    wall = Quad(WALL.p0, WALL.e1, WALL.e2, "wall")
    scene = RayScene("t", (wall, card), (), mats, camera=CAM)
    got = centre_material(scene)
    # the card covers the pixel centres with |x − 15.5|, |y − 15.5| ≤ 10 (as above); index 1 = "card"
    want = np.zeros((32, 32), np.int64)
    want[6:26, 6:26] = list(mats).index("card")
    np.testing.assert_array_equal(got, want)
    np.testing.assert_array_equal(centre_material(scene, crop=(4, 12, 0, 32)), want[4:12])


def test_sphere_and_slanted_floor_depths():
    ball = Sphere((0.0, 0.0, 3.0), 0.5, "m")
    floor = Quad((-50.0, 1.0, 0.5), (100.0, 0.0, 0.0), (0.0, 0.0, 50.0), "m")  # Y = 1 (below the camera)
    alpha = centre_alpha(_scene([WALL, floor], [ball]))
    cy = 15.5
    # the pixel centre nearest the optical axis: ray (0.5/40, 0.5/40, 1) meets the sphere at
    # depth t with |t·d − c|² = r², written out here
    d = np.array([0.5 / 40, 0.5 / 40, 1.0])
    t = (d @ [0, 0, 3] - np.sqrt((d @ [0, 0, 3]) ** 2 - (d @ d) * (9 - 0.25))) / (d @ d)
    assert np.isclose(alpha[16, 16], 4 * (1 / 4 - 1 / t), atol=1e-9)
    # floor rows (below the wall's bottom edge, where Z < 8): Z = f·h / (y − cy)
    y = 31
    assert np.isclose(alpha[y, 2], 4 * (1 / 4 - (y - cy) / (40 * 1.0)), atol=1e-9)


def test_views_agree_at_the_true_disparity():
    # a wall at Z = 4 with Z0 = 2: α = 4·(1/2 − 1/4) = 1 exactly
    cam = ArrayCamera(f=40.0, baseline=0.1, focus_depth=2.0, size=(32, 32), views=3)
    wall = Quad((-50.0, -50.0, 4.0), (100.0, 0.0, 0.0), (0.0, 100.0, 0.0), "m")
    lf, gt, u, v = render_light_field(_scene([wall], camera=cam), ss=2, noise=0.0)
    assert np.allclose(gt, 1.0)
    # lfgraph's α: view (u, v) at (y + α·u, x + α·v) shows centre pixel (y, x); α = 1 → whole pixels
    centre = lf[1, 1]
    for i, du in enumerate(u):
        for j, dv in enumerate(v):
            sy, sx = int(du), int(dv)
            shown = lf[i, j][2 + sy : 30 + sy, 2 + sx : 30 + sx]
            assert np.abs(shown - centre[2:30, 2:30]).max() <= 1.5 / 255, (du, dv)
    assert centre.std() > 0.02  # textured, so the check can fail
    # and a wrong α (0) does not line the views up
    assert np.abs(lf[0, 0][2:30, 2:30] - centre[2:30, 2:30]).max() > 0.05


def test_glossy_floor_breaks_photo_consistency():
    # the same scene, the wall glossy: the views no longer agree at the wall's own disparity
    cam = ArrayCamera(f=40.0, baseline=0.1, focus_depth=2.0, size=(32, 32), views=3)
    wall = Quad((-50.0, -50.0, 4.0), (100.0, 0.0, 0.0), (0.0, 100.0, 0.0), "m")
    mirror = Quad((-50.0, -50.0, -1.0), (100.0, 0.0, 0.0), (0.0, 100.0, 0.0), "k")  # behind the camera
    mats = {"m": Material((0.6, 0.5, 0.4), 0.4, (0.2, 0.8), reflect=0.5),
            "k": Material((0.5, 0.5, 0.5), 0.6, (0.05, 0.3))}
    lf, *_ = render_light_field(RayScene("g", (wall, mirror), (), mats, camera=cam), ss=1, noise=0.0)
    assert np.abs(lf[0, 0][1:31, 1:31] - lf[1, 1][0:30, 0:30]).max() > 0.05


def test_validation_scenes_cover_their_alpha_range():
    for name in SCENE_NAMES:
        alpha = centre_alpha(validation_scene(name, size=32))
        # floor's nearest visible row to the wall (f·b = 18.76, Z0 = 5, wall at Z = 11)
        assert np.isclose(alpha.max(), 18.76 * (1 / 5 - 1 / 11), atol=1e-3), name
        assert alpha.min() < -1.5, name


def test_bad_scene_input_is_an_error():
    with pytest.raises(ValueError, match=r"unknown validation scene 'nope'"):
        validation_scene("nope")
    skew = Quad((0.0, 0.0, 3.0), (1.0, 0.0, 0.0), (1.0, 1.0, 0.0), "m")
    with pytest.raises(ValueError, match=r"quad 0 has non-perpendicular edges"):
        centre_alpha(_scene([skew]))
    with pytest.raises(ValueError, match=r"pixels see no surface"):
        centre_alpha(_scene([Quad((-0.1, -0.1, 3.0), (0.2, 0.0, 0.0), (0.0, 0.2, 0.0), "m")]))
