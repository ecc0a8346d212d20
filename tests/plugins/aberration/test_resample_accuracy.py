"""The distortion correction's resampling against the truth: the exact inverse of the synthetic
camera's known distortion applied to an analytic texture, and independent per-pixel formulas
(OpenCV's remap, a dense Lanczos sum) for the precomputed sparse weights."""

from __future__ import annotations

import cv2
import numpy as np
import pytest

from lfgraph_plugins.aberration.distortion import RadialDistortion, undistort_views, undistortion_maps
from lfgraph_plugins.aberration.resample import apply_weights, sparse_weights
from lfgraph_plugins.synthetic_camera.optics import camera_for_lenslets, optics
from lfgraph_plugins.synthetic_camera.params import CameraParams, DecodeGrid
from lfgraph_plugins.synthetic_camera.pinhole import central_pinhole


def waves(wavelength: float, seed: int):
    """An analytic texture: the mean of 8 plane waves of wavelengths in [λ, λ/0.7] (amplitude 1)."""
    rng = np.random.default_rng(seed)
    k = rng.uniform(-1, 1, (8, 2))
    k *= rng.uniform(0.7, 1.0, (8, 1)) / (wavelength * np.linalg.norm(k, axis=1, keepdims=True))
    phase = rng.uniform(0, 2 * np.pi, 8)
    return lambda y, x: sum(np.cos(2 * np.pi * (a * y + b * x) + p) for (a, b), p in zip(k, phase)) / 8


@pytest.fixture(scope="module")
def camera_views():
    """The synthetic camera's central pinhole with its known (k1, k2); for every captured pixel the
    undistorted position, from the camera's own inverse (its rays), not from the code under test."""
    cam = camera_for_lenslets(200, 280, CameraParams(noise=False, decode=DecodeGrid(n_views=3), distortion=(-1.5, 2.0)))
    ph = central_pinhole(optics(cam))
    ny, nx = ph.height, ph.width
    yy, xx = np.mgrid[0:ny, 0:nx].astype(np.float64)
    ray = ph.ray(xx.ravel(), yy.ravel())
    uy = (ph.fy * ray[:, 1] / ray[:, 2] + ph.cy).reshape(ny, nx)
    ux = (ph.fx * ray[:, 0] / ray[:, 2] + ph.cx).reshape(ny, nx)
    model = RadialDistortion.from_opencv((ny, nx), k1=ph.k1, k2=ph.k2, fx=ph.fx, cx=ph.cx, cy=ph.cy)
    return model, (uy, ux), (yy, xx)


# Measured here, max |error| of the amplitude-1 texture over the pixels whose 8-tap footprint is
# inside the image, at λ ≥ 16 / 8 / 4 px: lanczos 3.3e-3 / 3.4e-3 / 9.0e-3; catmull-rom 3.9e-4 /
# 4.6e-3 / 6.9e-2; cubic (a = −0.75) 1.3e-2 / 2.5e-2; linear 1.0e-2 / 4.9e-2. (cv2.INTER_LANCZOS4,
# which rounds positions to 1/32 px, gave about twice lanczos' error.) Bounds: measured × ~1.3.
BOUNDS = {
    ("lanczos", 16): 4.5e-3, ("lanczos", 8): 4.5e-3, ("lanczos", 4): 1.2e-2,
    ("catmull-rom", 16): 5e-4, ("catmull-rom", 8): 6e-3, ("catmull-rom", 4): 9e-2,
    ("cubic", 16): 1.7e-2, ("cubic", 8): 3.3e-2, ("linear", 16): 1.3e-2, ("linear", 8): 6.5e-2,
}


@pytest.mark.parametrize("kernel,wavelength", sorted(BOUNDS))
def test_correction_matches_the_exact_undistorted_texture(camera_views, kernel, wavelength):
    model, (uy, ux), (yy, xx) = camera_views
    f = waves(wavelength, seed=wavelength)
    captured = f(uy, ux).astype(np.float32)  # what the distorted camera records at each pixel
    lf = np.stack([captured, 1 - captured], axis=-1)[None, None]
    out, _ = undistort_views(lf, model, interpolation=kernel)
    my, mx = undistortion_maps(model, captured.shape)
    assert np.hypot(my - yy, mx - xx).max() > 5  # the distortion is real: several pixels
    ny, nx = captured.shape
    inside = (my >= 4) & (my <= ny - 5) & (mx >= 4) & (mx <= nx - 5)
    truth = f(yy, xx)
    err = max(np.abs(out[0, 0, ..., 0] - truth)[inside].max(), np.abs(out[0, 0, ..., 1] - (1 - truth))[inside].max())
    assert err <= BOUNDS[kernel, wavelength], err
    assert np.abs(captured - truth)[inside].max() > 0.5  # uncorrected, the texture is far off


def random_map(shape, seed):
    """A smooth map with a few pixels of displacement that leaves the image at the borders."""
    ny, nx = shape
    yy, xx = np.mgrid[0:ny, 0:nx].astype(np.float64)
    rng = np.random.default_rng(seed)
    a = rng.uniform(0, 2 * np.pi, 2)
    cy, cx = (ny - 1) / 2, (nx - 1) / 2
    my = cy + 1.2 * (yy - cy) + 2.0 * np.sin(xx / 7 + a[0])
    mx = cx + 1.2 * (xx - cx) + 2.0 * np.cos(yy / 5 + a[1])
    return my, mx


@pytest.mark.parametrize("kernel,flag", [("linear", cv2.INTER_LINEAR), ("cubic", cv2.INTER_CUBIC)])
def test_sparse_weights_equal_opencv_remap(kernel, flag):
    shape = (37, 53)
    my, mx = random_map(shape, seed=3)
    assert my.min() < -3 and mx.max() > shape[1] + 2  # taps fall outside: borders replicated
    imgs = np.random.default_rng(4).random((5,) + shape + (3,)).astype(np.float32)
    got = apply_weights(imgs, sparse_weights(my, mx, shape, kernel=kernel), band_rows=3)
    want = np.stack([cv2.remap(im, mx.astype(np.float32), my.astype(np.float32), flag,
                               borderMode=cv2.BORDER_REPLICATE) for im in imgs])
    np.testing.assert_allclose(got, want, atol=2e-4)


def test_lanczos_weights_equal_the_dense_formula():
    shape = (23, 31)
    my, mx = random_map(shape, seed=5)
    img = np.random.default_rng(6).random(shape).astype(np.float64)
    got = apply_weights(img[None, :, :, None].astype(np.float32), sparse_weights(my, mx, shape, kernel="lanczos"))

    def lanczos4(d):
        return np.sinc(d) * np.sinc(d / 4)

    want = np.empty(shape)
    for y in range(shape[0]):
        for x in range(shape[1]):
            iy, ix = int(np.floor(my[y, x])), int(np.floor(mx[y, x]))
            rows, cols = np.arange(iy - 3, iy + 5), np.arange(ix - 3, ix + 5)
            wy, wx = lanczos4(my[y, x] - rows), lanczos4(mx[y, x] - cols)
            block = img[np.clip(rows, 0, shape[0] - 1)][:, np.clip(cols, 0, shape[1] - 1)]
            want[y, x] = wy @ block @ wx / (wy.sum() * wx.sum())
    np.testing.assert_allclose(got[0, :, :, 0], want, atol=2e-5)


def test_bad_inputs_say_what_is_wrong():
    w = sparse_weights(np.zeros((4, 5)), np.zeros((4, 5)), (4, 5), kernel="linear")
    shapes = r"images of shape \(2, 4, 6, 1\) do not match the map's source shape \(4, 5\)"
    with pytest.raises(ValueError, match=shapes):
        apply_weights(np.zeros((2, 4, 6, 1), np.float32), w)
    with pytest.raises(ValueError, match="unknown resampling kernel 'sinc'"):
        sparse_weights(np.zeros((4, 5)), np.zeros((4, 5)), (4, 5), kernel="sinc")
    with pytest.raises(ValueError, match="non-finite positions"):
        sparse_weights(np.full((4, 5), np.nan), np.zeros((4, 5)), (4, 5))
    with pytest.raises(ValueError, match="unknown interpolation 'sinc'"):
        undistort_views(np.zeros((1, 1, 4, 5, 1), np.float32), RadialDistortion.for_image((4, 5), k1=0.01, k2=0.0),
                        interpolation="sinc")
