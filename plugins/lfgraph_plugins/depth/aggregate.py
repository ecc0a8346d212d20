"""Kernel: semi-global aggregation of a cost volume (Hirschmüller's SGM, four scan directions).

Window aggregation alone leaves weakly textured regions (a plain wall, a marble bust) to noise.
Semi-global matching adds, along each scan line, a penalty ``p1`` for a change of one α step
between neighbouring pixels and ``p2`` for a larger jump, and sums the path costs of the four
directions (left→right, right→left, top→bottom, bottom→top). The penalty ``p2`` is divided by
``1 + |ΔI|/edge`` of the guide image, so depth may jump where the image has an edge.
"""

from __future__ import annotations

import numba
import numpy as np


@numba.njit(cache=True, inline="always")
def _step(prev, cost_here, p1, p2, out):
    na = prev.shape[0]
    m = prev[0]
    for a in range(1, na):
        m = min(m, prev[a])
    jump = m + p2
    for a in range(na):
        best = min(prev[a], jump)
        if a > 0:
            best = min(best, prev[a - 1] + p1)
        if a < na - 1:
            best = min(best, prev[a + 1] + p1)
        out[a] = cost_here[a] + best - m


@numba.njit(cache=True, parallel=True)
def _sgm_lines(cost, guide, p1, p2, edge, reverse, total):
    """Add the path costs along the rows of ``cost`` ``(alpha, line, position)`` into ``total``
    (columns: the caller passes the transposed arrays)."""
    na, nl, npos = cost.shape
    for line in numba.prange(nl):
        prev = np.empty(na, np.float32)
        cur = np.empty(na, np.float32)
        here = np.empty(na, np.float32)
        for k in range(npos):
            x = npos - 1 - k if reverse else k
            for a in range(na):
                here[a] = cost[a, line, x]
            if k == 0:
                cur[:] = here
            else:
                xp = x + 1 if reverse else x - 1
                q2 = p2 / (1.0 + abs(guide[line, x] - guide[line, xp]) / edge)
                _step(prev, here, p1, max(q2, p1), cur)
            for a in range(na):
                total[a, line, x] += cur[a]
            prev[:] = cur


def semi_global(cost: np.ndarray, *, guide: np.ndarray, p1: float, p2: float, edge: float = 0.05) -> np.ndarray:
    """Return the sum of the four SGM path costs of ``cost`` (same shape).

    Parameters
    ----------
    cost : numpy.ndarray
        ``(alpha, y, x)`` float32 matching cost (low = good), α ascending in equal steps.
    guide : numpy.ndarray, keyword-only
        ``(y, x)`` image (e.g. the centre view's luma) whose edges relax the jump penalty.
    p1, p2 : float, keyword-only
        Penalty for a change of one α step between neighbours / for any larger jump.
    edge : float, keyword-only
        Guide-intensity difference at which the jump penalty is halved.
    """
    cost = np.ascontiguousarray(cost, dtype=np.float32)
    guide = np.ascontiguousarray(guide, dtype=np.float32)
    if guide.shape != cost.shape[1:]:
        raise ValueError(f"guide shape {guide.shape} does not match the cost volume {cost.shape[1:]}")
    total = np.zeros_like(cost)
    p1, p2, edge = np.float32(p1), np.float32(p2), np.float32(edge)
    for reverse in (False, True):
        _sgm_lines(cost, guide, p1, p2, edge, reverse, total)  # along rows
        _sgm_lines(cost.transpose(0, 2, 1), guide.T, p1, p2, edge, reverse, total.transpose(0, 2, 1))  # columns
    return total
