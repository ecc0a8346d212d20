"""Numba kernels of the baselines: filter evaluation on the half spectrum and the FFT glue.

The filter builders run in parallel over the two angular dimensions; the FFT glue kernels are
serial ``nogil`` loops that :mod:`.filt4d` runs on its own thread pool, one piece of the
transform each. All write float32 (or the caller's dtype) outputs in place, so no 4-D
temporary is ever materialised.
"""

from __future__ import annotations

import math

import numba
import numpy as np

GAUSSIAN, BUTTER = 0, 1


@numba.njit(cache=True, inline="always")
def _rolloff(d, kind, k):
    # k = (1, 2, 4, inf, gauss_c, bw, 2·order, 1/√2) in the filter's dtype (LFToolbox precision)
    if kind == GAUSSIAN:
        return math.exp(-d / k[4])
    x = math.sqrt(d) / k[5]
    return math.sqrt(k[0] / (k[0] + x ** k[6]))


@numba.njit(cache=True, inline="always")
def _cone(pu, pv, py, px, direct, k):
    if direct:
        q = pu * px - pv * py
        return q * q * k[2]
    c = k[7]
    q1 = c * pu + c * px
    q2 = c * pv + c * py
    q3 = c * pv - c * py
    q4 = c * pu - c * px
    r = math.sqrt(q1 * q1 + q3 * q3) - math.sqrt(q2 * q2 + q4 * q4)
    return r * r / k[1]


@numba.njit(cache=True, parallel=True)
def cone_half(cu, eu, cv, ev, cy, ey, cx, ex, nyq_u, nyq_v, nyq_y, nyq_x, full_group, direct,
              kind, k, h_uy, h_vx, out):
    """``out[i,j,k,l] = rolloff(min over group and tiles of Dist_cone) · (h_vx[j,l] · h_uy[i,k])``.

    ``c*``/``e*`` are an :class:`~lfgraph_plugins.baselines.freq_grid.Axis`' ``cand``/``extra``
    (shape ``(2, tiles+1, count)``) of the dimensions u, v, y, x. The group element
    g = (r_uy, r_vx) reflects (u, y) and/or (v, x). Away from Nyquist indices and without alias
    tiles the cone distance is invariant under the group, so only the identity is evaluated
    there (``full_group`` forces all four). Arithmetic is in the dtype of the inputs, as
    LFToolbox's ``Precision``.
    """
    nu, nv, ny, nx = out.shape
    tiles_u, tiles_v, tiles_y, tiles_x = cu.shape[1], cv.shape[1], cy.shape[1], cx.shape[1]
    for ij in numba.prange(nu * nv):
        i = ij // nv
        j = ij % nv
        for kk in range(ny):
            for l in range(nx):
                groups = 4 if (full_group or nyq_u[i] or nyq_v[j] or nyq_y[kk] or nyq_x[l]) else 1
                best = k[3]
                for g in range(groups):
                    r_uy = g & 1
                    r_vx = g >> 1
                    for mu in range(tiles_u):
                        pu = cu[r_uy, mu, i]
                        wu = eu[r_uy, mu, i]
                        for mv in range(tiles_v):
                            pv = cv[r_vx, mv, j]
                            wv = wu + ev[r_vx, mv, j]
                            for my in range(tiles_y):
                                py = cy[r_uy, my, kk]
                                wy = wv + ey[r_uy, my, kk]
                                for mx in range(tiles_x):
                                    w = wy + ex[r_vx, mx, l]
                                    if w == k[3]:
                                        continue
                                    d = _cone(pu, pv, py, cx[r_vx, mx, l], direct, k) + w
                                    if d < best:
                                        best = d
                out[i, j, kk, l] = _rolloff(best, kind, k) * (h_vx[j, l] * h_uy[i, kk])


@numba.njit(cache=True, parallel=True)
def plane_half(e_uy, e_vx, kind, k, out):
    """``out[i,j,k,l] = rolloff(e_vx[j,l] + e_uy[i,k])`` (separable planar distance)."""
    nu, nv, ny, nx = out.shape
    for ij in numba.prange(nu * nv):
        i = ij // nv
        j = ij % nv
        for kk in range(ny):
            a = e_uy[i, kk]
            for l in range(nx):
                out[i, j, kk, l] = _rolloff(e_vx[j, l] + a, kind, k)


def rolloff_constants(dtype, *, gauss_c: float, bw: float, order: float) -> np.ndarray:
    """Pack the kernels' constants ``(1, 2, 4, inf, gauss_c, bw, 2·order, 1/√2)`` in ``dtype``."""
    return np.array([1, 2, 4, np.inf, gauss_c, bw, 2 * order, 1 / math.sqrt(2)], dtype=dtype)


@numba.njit(cache=True, nogil=True)
def multiply_inplace(x, h):
    """``x *= h`` for a complex spectrum and a real filter of the same 4-D shape (``h`` any strides)."""
    nu, nv, ny, nx = x.shape
    for i in range(nu):
        for j in range(nv):
            for k in range(ny):
                for l in range(nx):
                    x[i, j, k, l] *= h[i, j, k, l]


@numba.njit(cache=True, nogil=True)
def store_view(filtered, wf, normalize, min_weight, clamp, out, c):
    """Crop a filtered view into channel ``c`` of ``out``, dividing by the filtered weight.

    ``out[y, x, c] = filtered[y, x] / wf[y, x]`` (0 where ``wf ≤ min_weight``) when ``normalize``,
    else ``filtered[y, x]``, for the ``(y, x)`` of ``out`` (``filtered`` may be larger: the padded
    filter size); then clamped to [0, 1] when ``clamp``. Single precision, as LFToolbox.
    """
    ny, nx = out.shape[0], out.shape[1]
    zero = np.float32(0.0)
    lo = np.float32(-np.inf)
    hi = np.float32(np.inf)
    if clamp:
        lo, hi = zero, np.float32(1.0)
    minw = np.float32(min_weight)
    for k in range(ny):
        for l in range(nx):
            val = filtered[k, l]
            if normalize:
                wv = wf[k, l]
                val = val / wv if wv > minw else zero
            out[k, l, c] = min(max(val, lo), hi)


@numba.njit(cache=True, nogil=True)
def finish_weight(wf, normalize, min_weight, clamp):
    """Zero the (flat) filtered weight where ``≤ min_weight`` (when normalising), then clamp, in place."""
    minw = np.float32(min_weight)
    for i in range(wf.shape[0]):
        val = wf[i]
        if normalize and val <= minw:
            val = np.float32(0.0)
        if clamp:
            val = min(max(val, np.float32(0.0)), np.float32(1.0))
        wf[i] = val


@numba.njit(cache=True, nogil=True)
def all_equal(x, value):
    """Whether every entry of the flat array ``x`` equals ``value``."""
    for i in range(x.shape[0]):
        if x[i] != value:
            return False
    return True


def count_nonfinite(arr: np.ndarray) -> int:
    """Number of NaN / ±inf entries; one fast float64 sum first (finite sum ⇒ none)."""
    if np.isfinite(np.sum(arr, dtype=np.float64)):
        return 0
    return int(np.count_nonzero(~np.isfinite(arr)))
