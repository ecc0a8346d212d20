"""Kernel: prefer the nearest of nearly equal cost minima (a surface is in front of its reflection).

A glossy or mirror-like surface shows two layers at once: its own texture at its own depth and
the reflected scene at the reflection's virtual depth — always *behind* the surface. The cost
curve then has two minima, and the reflection's may be the lower when it carries more contrast.
:func:`nearest_minimum_index` returns per pixel the nearest (lowest-α, lfgraph's α convention:
lower = nearer) local minimum of the cost whose value is within a factor ``1 + tolerance`` of
the global minimum — the global arg-min where no such rival lies nearer.

A single pixel's nearer minimum may also be noise (a weakly textured surface's cost curve has
shallow dips), while a reflection covers a region. :func:`layered_minimum_index` therefore takes
the nearer minimum only where it is *coherent*: where at least a share ``share`` of the pixels
in the ``window × window`` box around it also have a qualifying nearer minimum. On the
validation set (``benchmarks/bench_depth_map.py``) the rule without the coherence test made
HCI buddha worse at every tolerance (3.66 → 3.72–4.08 %); with it every validation scene
improves (docs/guide/depth.md).
"""

from __future__ import annotations

import cv2
import numba
import numpy as np


@numba.njit(cache=True, parallel=True)
def _nearest(cost, factor, out):
    na, ny, nx = cost.shape
    for y in numba.prange(ny):
        for x in range(nx):
            best = 0
            for a in range(1, na):
                if cost[a, y, x] < cost[best, y, x]:
                    best = a
            limit = cost[best, y, x] * factor
            pick = best
            for a in range(1, best):  # the lowest α with a qualifying local minimum before the best
                c = cost[a, y, x]
                if c <= limit and c <= cost[a - 1, y, x] and c <= cost[a + 1, y, x]:
                    pick = a
                    break
            out[y, x] = pick


def nearest_minimum_index(cost: np.ndarray, *, tolerance: float) -> np.ndarray:
    """Return ``(y, x)`` int indices into the α axis of ``cost`` ``(alpha, y, x)``.

    Parameters
    ----------
    cost : numpy.ndarray
        ``(alpha, y, x)`` non-negative cost, α ascending (lower = nearer).
    tolerance : float, keyword-only
        A local minimum counts when its cost is ≤ ``(1 + tolerance) ·`` the global minimum;
        0 returns the global arg-min.
    """
    if cost.ndim != 3 or cost.shape[0] < 3:
        raise ValueError(f"need an (alpha, y, x) cost with at least 3 α, got shape {cost.shape}")
    if tolerance < 0:
        raise ValueError(f"tolerance must be ≥ 0, got {tolerance}")
    out = np.empty(cost.shape[1:], np.int64)
    _nearest(np.ascontiguousarray(cost, dtype=np.float32), np.float32(1 + tolerance), out)
    return out


def layered_minimum_index(cost: np.ndarray, *, tolerance: float, window: int, share: float) -> np.ndarray:
    """Return ``(y, x)`` int α indices: the nearest qualifying minimum where that choice is coherent.

    Per pixel :func:`nearest_minimum_index` (``tolerance``) where it differs from the global
    arg-min and at least ``share`` of the pixels in the ``window × window`` box around it
    (reflected borders) differ too; the global arg-min elsewhere.

    Parameters
    ----------
    cost : numpy.ndarray
        ``(alpha, y, x)`` non-negative cost, α ascending (lower = nearer).
    tolerance : float, keyword-only
        As in :func:`nearest_minimum_index`.
    window : int, keyword-only
        Side of the coherence box (odd, ≥ 1; 1 = the plain rule).
    share : float, keyword-only
        Share in [0, 1) of the box's pixels that must also take a nearer minimum.
    """
    if window < 1 or window % 2 == 0:
        raise ValueError(f"window must be a positive odd number, got {window}")
    if not 0 <= share < 1:
        raise ValueError(f"share must be in [0, 1), got {share}")
    nearest = nearest_minimum_index(cost, tolerance=tolerance)
    best = np.asarray(cost).argmin(axis=0)
    switch = nearest != best
    around = cv2.boxFilter(switch.astype(np.float32), -1, (window, window), borderType=cv2.BORDER_REFLECT_101)
    return np.where(switch & (around > share), nearest, best)
