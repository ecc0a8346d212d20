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

from lfgraph_plugins.alpha_search.window import sample_reach
from lfgraph_plugins.quality.metrics import tenengrad, to_grey
from lfgraph_plugins.refocus.shift_sum import WEIGHT_EPS
from lfgraph_plugins.threads import map_threaded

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

    Separable: per ``u``, x-interpolate only the ``ny + 3`` rows the y-taps read, summed over
    ``v`` row by row (one output row stays in cache), then y-interpolate.
    """
    nu, nv = coef.shape[:2]
    out = np.zeros((ny, nx))
    h = np.empty((ny + 3, nx))
    bx = np.empty((nv, 4))
    for v in range(nv):
        bx[v, 0], bx[v, 1], bx[v, 2], bx[v, 3] = _bspline3(tx[v])
    for u in range(nu):
        r0 = y0 + fy[u] - 1
        for i in range(ny + 3):
            hr = h[i]
            hr[:] = 0.0
            for v in range(nv):
                b0, b1, b2, b3 = bx[v, 0], bx[v, 1], bx[v, 2], bx[v, 3]
                s = x0 + fx[v] - 1
                row = coef[u, v, r0 + i, s:s + nx + 3]
                for x in range(nx):
                    hr[x] += b0 * row[x] + b1 * row[x + 1] + b2 * row[x + 2] + b3 * row[x + 3]
        b0, b1, b2, b3 = _bspline3(ty[u])
        for y in range(ny):
            h0, h1, h2, h3 = h[y], h[y + 1], h[y + 2], h[y + 3]
            o = out[y]
            for x in range(nx):
                o[x] += b0 * h0[x] + b1 * h1[x] + b2 * h2[x] + b3 * h3[x]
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
            for y in range(ny):  # a loop, not ``out[k] = image / n_views``: an array expression
                for x in range(nx):  # assigned to a slice costs ≈ 4 s CPU of compilation
                    out[k, y, x] = image[y, x] / n_views
        else:
            wsum = _spline_shift_sum(den, fy[k], ty[k], fx[k], tx[k], pad, pad, ny, nx)
            for y in range(ny):
                for x in range(nx):
                    out[k, y, x] = image[y, x] / wsum[y, x] if wsum[y, x] >= eps else 0.0
    return out


#: The pole of the cubic B-spline prefilter, √3 − 2.
POLE = math.sqrt(3.0) - 2.0


@numba.njit(cache=True)
def _prefilter_columns(a, z):
    """Cubic B-spline coefficients of every column of a 2-D float64 array, in place, mirror boundary.

    The recursive filter of ``scipy.ndimage.spline_filter1d(order=3, mode="mirror")`` along
    axis 0 (Unser 1999; scipy's ``ni_splines.c``): gain, causal pass from the mirror-symmetric
    initial value, anticausal pass — each step a whole row at once, so it vectorises.
    """
    n, m = a.shape
    if n == 1:
        return
    lam = (1.0 - z) * (1.0 - 1.0 / z)
    for i in range(n):  # explicit loops: array expressions cost seconds of compile time
        for j in range(m):
            a[i, j] *= lam
    z_n_1 = z ** (n - 1)
    c0 = np.empty(m)
    for j in range(m):
        c0[j] = a[0, j] + z_n_1 * a[n - 1, j]
    z_i = z
    for i in range(1, n - 1):
        for j in range(m):
            c0[j] += z_i * (a[i, j] + z_n_1 * a[n - 1 - i, j])
        z_i *= z
    d = 1.0 - z_n_1 * z_n_1
    for j in range(m):
        a[0, j] = c0[j] / d
    for i in range(1, n):
        for j in range(m):
            a[i, j] += z * a[i - 1, j]
    q = z / (z * z - 1.0)
    for j in range(m):
        a[n - 1, j] = (z * a[n - 2, j] + a[n - 1, j]) * q
    for i in range(n - 2, -1, -1):
        for j in range(m):
            a[i, j] = z * (a[i + 1, j] - a[i, j])


@numba.njit(cache=True, nogil=True)
def _view_coefficients(grey, weight, rows, cols, z, num, den):
    """Spline coefficients of one view's window ``grey[rows][:, cols]`` into ``num`` (``weight``
    empty), or of ``grey·weight`` into ``num`` and of ``weight`` into ``den``."""
    hy, hx = rows.size, cols.size
    weighted = weight.shape[0] > 0
    t = np.empty((hx, hy))
    for plane in range(2 if weighted else 1):
        out = num if plane == 0 else den
        for r in range(hy):
            for c in range(hx):
                if not weighted:
                    out[r, c] = grey[rows[r], cols[c]]
                elif plane == 0:
                    out[r, c] = np.float64(grey[rows[r], cols[c]]) * np.float64(weight[rows[r], cols[c]])
                else:
                    out[r, c] = weight[rows[r], cols[c]]
        _prefilter_columns(out, z)
        for r in range(hy):
            for c in range(hx):
                t[c, r] = out[r, c]
        _prefilter_columns(t, z)
        for r in range(hy):
            for c in range(hx):
                out[r, c] = t[c, r]


def _window_coefficients(grey, weight, rows, cols, z):
    """Spline coefficients of ``grey[u, v][rows][:, cols]`` (``weight`` of size 0) or of
    ``grey·weight`` and ``weight`` there: ``(num, den)`` float64, ``den`` of size 0 unweighted.

    ``rows`` / ``cols`` index the window (edge indices repeated where it leaves the image). The
    filter runs along y, then x (on the transpose), as ``scipy.ndimage.spline_filter``; one view
    per thread-pool task (the kernel releases the GIL).
    """
    nu, nv = grey.shape[:2]
    weighted = weight.size > 0
    num = np.empty((nu, nv, rows.size, cols.size))
    den = np.empty(num.shape if weighted else (0, 0, 0, 0))
    empty = np.zeros((0, 0), np.float32)

    def one(ij):
        i, j = ij
        _view_coefficients(grey[i, j], weight[i, j] if weighted else empty, rows, cols, z, num[i, j],
                           den[i, j] if weighted else num[i, j])

    map_threaded(one, [(i, j) for i in range(nu) for j in range(nv)], name="spline-coef")
    return num, den


def spline_roi_sharpness(lf, *, u, v, roi, alphas, weight=None) -> np.ndarray:
    """Tenengrad of a ROI refocused with cubic B-spline shifts at each α.

    The parameters and the result are those of the bilinear
    :func:`lfgraph_plugins.alpha_search.search.roi_sharpness`, which this replaces in the
    refinement: ``lf`` has 1 or 3 channels, ``roi`` is validated and inside the image, and the
    result is ``(n_alpha,)`` float64 Tenengrad values.
    """
    alphas, u, v, reach = sample_reach(alphas, u=u, v=v)
    pad = int(math.ceil(reach)) + SPLINE_MARGIN
    ys, xs = roi
    ny_img, nx_img = lf.shape[2:4]
    # Window = ROI ± pad; the part outside the image replicates the edge (the model's border).
    rows = np.clip(np.arange(ys.start - pad, ys.stop + pad), 0, ny_img - 1)
    cols = np.clip(np.arange(xs.start - pad, xs.stop + pad), 0, nx_img - 1)
    win = (slice(None), slice(None), slice(rows[0], rows[-1] + 1), slice(cols[0], cols[-1] + 1))
    grey = np.stack([np.stack([to_grey(view) for view in row]) for row in lf[win]])
    w = np.zeros((0, 0, 0, 0), np.float32) if weight is None else np.ascontiguousarray(weight[win], np.float32)
    num, den = _window_coefficients(grey, w, rows - rows[0], cols - cols[0], POLE)
    ny, nx = ys.stop - ys.start, xs.stop - xs.start
    sy, sx = alphas[:, None] * u[None, :], alphas[:, None] * v[None, :]
    fy, fx = np.floor(sy), np.floor(sx)
    images = _spline_stack(num, den, fy.astype(np.int64), sy - fy, fx.astype(np.int64), sx - fx, pad, ny, nx,
                           WEIGHT_EPS)
    return np.array([tenengrad(image.astype(np.float32)) for image in images])
