"""Kernel: cubic B-spline shift-and-sum of a ROI window, for the sub-step α refinement.

Why not bilinear here: bilinear interpolation low-passes a view by an amount that depends on
the fractional part of its shift ``α·u`` (none at integer shifts, most at half-pixel ones), so
Tenengrad of a bilinear refocus ripples with α and its maximum "locks" towards α with integer
shifts. On shifted-copy light fields (true α known) the refined α of the bilinear search is off
by up to 0.15 (5×5 views), 0.10 (7×7) and 0.06 (9×9); with this cubic B-spline refocus the
error is below 0.04. The grid search and the output images keep the bilinear
:func:`lfgraph_plugins.refocus.shift_sum.focal_stack`.

Same sampling as :mod:`lfgraph.model`: view ``(u, v)`` at ``(y + α·u, x + α·v)``, the view edge
replicated outside the image, weighted mean ``Σ shift(w·L) / Σ shift(w)``. Only the luma is
refocused (Tenengrad reduces colour to luma first, and both operations are linear).
"""

from __future__ import annotations

import math

import numba
import numpy as np
import scipy.ndimage as ndi

from lfgraph_plugins.alpha_search.window import sample_reach
from lfgraph_plugins.quality.metrics import tenengrad, to_grey
from lfgraph_plugins.refocus.shift_sum import WEIGHT_EPS

#: Extra pixels around the sample reach: 2 for the 4-tap support, the rest lets the
#: spline prefilter's boundary transient (pole 2 − √3 ≈ 0.27 per pixel) die out.
SPLINE_MARGIN = 12


@numba.njit(cache=True)
def _bspline3(t):
    """The four cubic B-spline weights of taps ``-1, 0, 1, 2`` at fraction ``t``."""
    s = 1.0 - t
    return (s * s * s / 6.0, (3.0 * t**3 - 6.0 * t * t + 4.0) / 6.0,
            (-3.0 * t**3 + 3.0 * t * t + 3.0 * t + 1.0) / 6.0, t * t * t / 6.0)


@numba.njit(cache=True)
def _spline_shift_sum(coef, fy, ty, fx, tx, y0, x0, ny, nx):
    """``Σ_{u,v}`` of spline coefficients ``coef[u, v]`` sampled at ``(y0 + y + fy + ty, x0 + x + fx + tx)``.

    Separable: x-interpolate each view row and sum over ``v``, then y-interpolate per ``u``.
    """
    nu, nv, hy, hx = coef.shape
    out = np.zeros((ny, nx))
    h = np.empty((hy, nx))
    for u in range(nu):
        h[:] = 0.0
        for v in range(nv):
            b0, b1, b2, b3 = _bspline3(tx[v])
            for r in range(hy):
                for x in range(nx):
                    s = x0 + x + fx[v] - 1
                    h[r, x] += (b0 * coef[u, v, r, s] + b1 * coef[u, v, r, s + 1]
                                + b2 * coef[u, v, r, s + 2] + b3 * coef[u, v, r, s + 3])
        b0, b1, b2, b3 = _bspline3(ty[u])
        for y in range(ny):
            r = y0 + y + fy[u] - 1
            for x in range(nx):
                out[y, x] += b0 * h[r, x] + b1 * h[r + 1, x] + b2 * h[r + 2, x] + b3 * h[r + 3, x]
    return out


@numba.njit(cache=True, parallel=True)
def _spline_stack(num, den, fy, ty, fx, tx, pad, ny, nx, eps):
    """:func:`_spline_shift_sum` at every α (row ``k`` of ``fy … tx``), one α per ``prange`` task.

    Returns ``(n_alpha, ny, nx)``: ``Σ num / n`` (``den`` empty) or ``Σ num / Σ den`` where
    ``Σ den ≥ eps`` and 0 elsewhere — the same values as one call per α.
    """
    na = fy.shape[0]
    n_views = num.shape[0] * num.shape[1]
    out = np.empty((na, ny, nx))
    for k in numba.prange(na):
        image = _spline_shift_sum(num, fy[k], ty[k], fx[k], tx[k], pad, pad, ny, nx)
        if den.shape[0] == 0:
            out[k] = image / n_views
        else:
            wsum = _spline_shift_sum(den, fy[k], ty[k], fx[k], tx[k], pad, pad, ny, nx)
            for y in range(ny):
                for x in range(nx):
                    out[k, y, x] = image[y, x] / wsum[y, x] if wsum[y, x] >= eps else 0.0
    return out


def _coefficients(images: np.ndarray) -> np.ndarray:
    """Cubic B-spline coefficients of each ``(u, v)`` image (float64)."""
    coef = np.empty(images.shape, np.float64)
    for i in range(images.shape[0]):
        for j in range(images.shape[1]):
            coef[i, j] = ndi.spline_filter(images[i, j].astype(np.float64), order=3, mode="mirror")
    return coef


def spline_roi_sharpness(lf, *, u, v, roi, alphas, weight=None) -> np.ndarray:
    """Tenengrad of a ROI refocused with cubic B-spline shifts at each α.

    Parameters
    ----------
    lf : numpy.ndarray
        ``(u, v, y, x, channel)`` light field (1 or 3 channels).
    u, v : array_like, keyword-only
        View offsets.
    roi : (slice, slice), keyword-only
        ROI rows and columns (validated, inside the image).
    alphas : array_like, keyword-only
        α values.
    weight : numpy.ndarray, optional
        ``(u, v, y, x)`` sample confidences.

    Returns
    -------
    numpy.ndarray
        ``(n_alpha,)`` float64 Tenengrad values.
    """
    alphas, u, v, reach = sample_reach(alphas, u=u, v=v)
    pad = int(math.ceil(reach)) + SPLINE_MARGIN
    ys, xs = roi
    ny_img, nx_img = lf.shape[2:4]
    # Window = ROI ± pad; the part outside the image replicates the edge (the model's border).
    rows = np.clip(np.arange(ys.start - pad, ys.stop + pad), 0, ny_img - 1)
    cols = np.clip(np.arange(xs.start - pad, xs.stop + pad), 0, nx_img - 1)
    win = lf[:, :, rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
    grey = np.stack([np.stack([to_grey(view) for view in row]) for row in win])
    grey = grey[:, :, rows - rows[0]][:, :, :, cols - cols[0]]
    if weight is None:
        num, den = _coefficients(grey), None
    else:
        w = weight[:, :, rows[0] : rows[-1] + 1, cols[0] : cols[-1] + 1]
        w = w[:, :, rows - rows[0]][:, :, :, cols - cols[0]].astype(np.float64)
        num, den = _coefficients(grey * w), _coefficients(w)
    ny, nx = ys.stop - ys.start, xs.stop - xs.start
    sy, sx = alphas[:, None] * u[None, :], alphas[:, None] * v[None, :]
    fy, fx = np.floor(sy), np.floor(sx)
    images = _spline_stack(num, np.zeros((0, 0, 0, 0)) if den is None else den, fy.astype(np.int64), sy - fy,
                           fx.astype(np.int64), sx - fx, pad, ny, nx, WEIGHT_EPS)
    return np.array([tenengrad(image.astype(np.float32)) for image in images])
