"""Kernel: edge-aware regularisation of an α map (a joint weighted median filter).

Each pixel takes the weighted median of the α values in a square window, each neighbour
weighted by its confidence times a colour-similarity term ``exp(−|I_p − I_q|² / (2σ²))`` of the
guide image: isolated wrong estimates are voted out while α does not bleed across image edges
(the weighted median filter of Ma et al., "Constant time weighted median filtering for stereo
matching and beyond", ICCV 2013, here in its direct form over a small window).
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, parallel=True)
def _weighted_median(alpha, conf, guide, radius, inv2s2, out):
    ny, nx = alpha.shape
    nc = guide.shape[2]
    side = 2 * radius + 1
    for y in numba.prange(ny):
        vals = np.empty(side * side, np.float32)
        wts = np.empty(side * side, np.float32)
        for x in range(nx):
            n = 0
            total = np.float32(0.0)
            for dy in range(-radius, radius + 1):
                yy = min(max(y + dy, 0), ny - 1)
                for dx in range(-radius, radius + 1):
                    xx = min(max(x + dx, 0), nx - 1)
                    d2 = np.float32(0.0)
                    for c in range(nc):
                        d = guide[y, x, c] - guide[yy, xx, c]
                        d2 += d * d
                    w = conf[yy, xx] * np.exp(-d2 * inv2s2) + np.float32(1e-6)
                    vals[n] = alpha[yy, xx]
                    wts[n] = w
                    total += w
                    n += 1
            order = np.argsort(vals[:n])
            acc = np.float32(0.0)
            half = total * 0.5
            res = vals[order[n - 1]]
            for k in range(n):
                acc += wts[order[k]]
                if acc >= half:
                    res = vals[order[k]]
                    break
            out[y, x] = res


def weighted_median(
    alpha: np.ndarray, *, confidence: np.ndarray, guide: np.ndarray, radius: int = 2, sigma: float = 0.05
) -> np.ndarray:
    """Return the confidence- and colour-weighted median of ``alpha`` over a window.

    Parameters
    ----------
    alpha : numpy.ndarray
        ``(y, x)`` α map.
    confidence : numpy.ndarray, keyword-only
        ``(y, x)`` weights in [0, 1].
    guide : numpy.ndarray, keyword-only
        ``(y, x)`` or ``(y, x, channel)`` image whose edges the filter keeps.
    radius : int, keyword-only
        Window half-side (window ``2·radius + 1`` square); 0 returns a copy.
    sigma : float, keyword-only
        Colour distance (guide units) at which a neighbour's weight falls to e^-½.
    """
    alpha = np.ascontiguousarray(alpha, dtype=np.float32)
    confidence = np.ascontiguousarray(confidence, dtype=np.float32)
    guide = np.asarray(guide, dtype=np.float32)
    if guide.ndim == 2:
        guide = guide[..., None]
    if alpha.shape != confidence.shape or alpha.shape != guide.shape[:2]:
        raise ValueError(f"shapes differ: alpha {alpha.shape}, confidence {confidence.shape}, guide {guide.shape}")
    if radius < 0 or sigma <= 0:
        raise ValueError(f"need radius ≥ 0 and sigma > 0, got {radius}, {sigma}")
    if radius == 0:
        return alpha.copy()
    out = np.empty_like(alpha)
    _weighted_median(alpha, confidence, np.ascontiguousarray(guide), int(radius), np.float32(0.5 / sigma**2), out)
    return out
