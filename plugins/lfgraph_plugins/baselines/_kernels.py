"""Numba kernels of the baselines: filter evaluation on the half spectrum and the FFT glue.

All loops run in parallel over the two angular dimensions and write float32 (or the caller's
dtype) outputs in place, so no 4-D temporary is ever materialised.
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


@numba.njit(cache=True, parallel=True)
def multiply_inplace(x, h):
    """``x *= h`` for a complex spectrum and a real filter of the same 4-D shape."""
    nt, ns, nv, nu = x.shape
    for ij in numba.prange(nt * ns):
        i = ij // ns
        j = ij % ns
        for k in range(nv):
            for l in range(nu):
                x[i, j, k, l] *= h[i, j, k, l]


@numba.njit(cache=True, parallel=True)
def premultiply(lf, w, out):
    """``out[..., c] = lf[..., c] · w`` for every channel (one contiguous pass)."""
    nt, ns, nv, nu, nc = lf.shape
    for ij in numba.prange(nt * ns):
        i = ij // ns
        j = ij % ns
        for k in range(nv):
            for l in range(nu):
                wv = w[i, j, k, l]
                for c in range(nc):
                    out[i, j, k, l, c] = lf[i, j, k, l, c] * wv


@numba.njit(cache=True, parallel=True)
def store_channel(y, wf_t, normalize, min_weight, clamp, out_t, c):
    """Crop a filtered view row into channel ``c``, dividing by the filtered weight.

    ``out_t[s, v, u, c] = y[s, v, u] / wf_t[s, v, u]`` (0 where ``wf_t ≤ min_weight``) when
    ``normalize``, else ``y``; then clamped to [0, 1] when ``clamp``. Single precision, as
    LFToolbox.
    """
    ns, nv, nu = out_t.shape[0], out_t.shape[1], out_t.shape[2]
    zero = np.float32(0.0)
    one = np.float32(1.0)
    lo = np.float32(-np.inf)
    hi = np.float32(np.inf)
    if clamp:
        lo, hi = zero, one
    minw = np.float32(min_weight)
    for jk in numba.prange(ns * nv):
        j = jk // nv
        k = jk % nv
        if normalize:
            for l in range(nu):
                wv = wf_t[j, k, l]
                val = y[j, k, l] / wv if wv > minw else zero
                out_t[j, k, l, c] = min(max(val, lo), hi)
        else:
            for l in range(nu):
                out_t[j, k, l, c] = min(max(y[j, k, l], lo), hi)


@numba.njit(cache=True, parallel=True)
def finish_weight(wf, normalize, min_weight, clamp):
    """Zero the filtered weight where ``≤ min_weight`` (when normalising), then clamp, in place."""
    nt, ns, nv, nu = wf.shape
    for ij in numba.prange(nt * ns):
        i = ij // ns
        j = ij % ns
        for k in range(nv):
            for l in range(nu):
                val = wf[i, j, k, l]
                if normalize and val <= min_weight:
                    val = 0.0
                if clamp:
                    val = min(max(val, 0.0), 1.0)
                wf[i, j, k, l] = val


def count_nonfinite(arr: np.ndarray) -> int:
    """Number of NaN / ±inf entries; one fast float64 sum first (finite sum ⇒ none)."""
    if np.isfinite(np.sum(arr, dtype=np.float64)):
        return 0
    return int(np.count_nonzero(~np.isfinite(arr)))
