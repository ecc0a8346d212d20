"""Kernel: prefer the nearest of nearly equal cost minima (a surface is in front of its reflection).

A glossy or mirror-like surface shows two layers at once: its own texture at its own depth and
the reflected scene at the reflection's virtual depth — always *behind* the surface. The cost
curve then has two minima, and the reflection's may be the lower when it carries more contrast.
:func:`nearest_minimum_index` returns per pixel the nearest (lowest-α, lfgraph's α convention:
lower = nearer) local minimum of the cost whose value is within a factor ``1 + tolerance`` of
the global minimum — the global arg-min where no such rival lies nearer.
"""

from __future__ import annotations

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
