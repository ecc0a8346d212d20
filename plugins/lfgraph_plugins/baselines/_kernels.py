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
def _cone(pt, ps, pv, pu, direct, k):
    if direct:
        q = pt * pu - ps * pv
        return q * q * k[2]
    c = k[7]
    q1 = c * pt + c * pu
    q2 = c * ps + c * pv
    q3 = c * ps - c * pv
    q4 = c * pt - c * pu
    r = math.sqrt(q1 * q1 + q3 * q3) - math.sqrt(q2 * q2 + q4 * q4)
    return r * r / k[1]


@numba.njit(cache=True, parallel=True)
def cone_half(ct, et, cs, es, cv, ev, cu, eu, nyq_t, nyq_s, nyq_v, nyq_u, full_group, direct,
              kind, k, htv, hsu, out):
    """``out[i,j,k,l] = rolloff(min over group and tiles of Dist_cone) · (hsu[j,l] · htv[i,k])``.

    ``c*``/``e*`` are an :class:`~lfgraph_plugins.baselines.freq_grid.Axis`' ``cand``/``extra``
    (shape ``(2, tiles+1, count)``). The group element g = (r_tv, r_su) reflects (t, v) and/or
    (s, u). Away from Nyquist indices and without alias tiles the cone distance is invariant
    under the group, so only the identity is evaluated there (``full_group`` forces all four).
    Arithmetic is in the dtype of the inputs, as LFToolbox's ``Precision``.
    """
    nt, ns, nv, nu = out.shape
    tt, ts, tv, tu = ct.shape[1], cs.shape[1], cv.shape[1], cu.shape[1]
    for ij in numba.prange(nt * ns):
        i = ij // ns
        j = ij % ns
        for kk in range(nv):
            for l in range(nu):
                groups = 4 if (full_group or nyq_t[i] or nyq_s[j] or nyq_v[kk] or nyq_u[l]) else 1
                best = k[3]
                for g in range(groups):
                    rtv = g & 1
                    rsu = g >> 1
                    for mt in range(tt):
                        pt = ct[rtv, mt, i]
                        wt = et[rtv, mt, i]
                        for ms in range(ts):
                            ps = cs[rsu, ms, j]
                            ws = wt + es[rsu, ms, j]
                            for mv in range(tv):
                                pv = cv[rtv, mv, kk]
                                wv = ws + ev[rtv, mv, kk]
                                for mu in range(tu):
                                    w = wv + eu[rsu, mu, l]
                                    if w == k[3]:
                                        continue
                                    d = _cone(pt, ps, pv, cu[rsu, mu, l], direct, k) + w
                                    if d < best:
                                        best = d
                out[i, j, kk, l] = _rolloff(best, kind, k) * (hsu[j, l] * htv[i, kk])


@numba.njit(cache=True, parallel=True)
def plane_half(etv, esu, kind, k, out):
    """``out[i,j,k,l] = rolloff(esu[j,l] + etv[i,k])`` (separable planar distance)."""
    nt, ns, nv, nu = out.shape
    for ij in numba.prange(nt * ns):
        i = ij // ns
        j = ij % ns
        for kk in range(nv):
            a = etv[i, kk]
            for l in range(nu):
                out[i, j, kk, l] = _rolloff(esu[j, l] + a, kind, k)


def rolloff_constants(dtype, *, gauss_c: float, bw: float, order: float) -> np.ndarray:
    """Pack the kernels' constants ``(1, 2, 4, inf, gauss_c, bw, 2·order, 1/√2)`` in ``dtype``."""
    return np.array([1, 2, 4, np.inf, gauss_c, bw, 2 * order, 1 / math.sqrt(2)], dtype=dtype)


@numba.njit(cache=True, nogil=True)
def multiply_inplace(x, h):
    """``x *= h`` for a complex spectrum and a real filter of the same 4-D shape (``h`` any strides)."""
    nt, ns, nv, nu = x.shape
    for i in range(nt):
        for j in range(ns):
            for k in range(nv):
                for l in range(nu):
                    x[i, j, k, l] *= h[i, j, k, l]


@numba.njit(cache=True, nogil=True)
def store_view(y, wf, normalize, min_weight, clamp, out, c):
    """Crop a filtered view into channel ``c`` of ``out``, dividing by the filtered weight.

    ``out[v, u, c] = y[v, u] / wf[v, u]`` (0 where ``wf ≤ min_weight``) when ``normalize``, else
    ``y[v, u]``, for the ``(v, u)`` of ``out`` (``y`` may be larger: the padded filter size); then
    clamped to [0, 1] when ``clamp``. Single precision, as LFToolbox.
    """
    nv, nu = out.shape[0], out.shape[1]
    zero = np.float32(0.0)
    lo = np.float32(-np.inf)
    hi = np.float32(np.inf)
    if clamp:
        lo, hi = zero, np.float32(1.0)
    minw = np.float32(min_weight)
    for k in range(nv):
        for l in range(nu):
            val = y[k, l]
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
