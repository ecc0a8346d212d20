"""Kernel: edge-preserving aggregation of a cost volume with the guided filter (He et al., 2010).

Each α slice of the cost is replaced by a local linear function of the guide image (the centre
view's luma), fitted in a ``(2r + 1)²`` window: ``q = ā·I + b̄`` with
``a = cov(I, p) / (var(I) + ε)``, ``b = p̄ − a·Ī`` (bars: box means). Where the guide is flat the
filter averages the cost over the window (aggregation into weak texture); across a guide edge
it keeps the cost of each side apart (no fattening across edges a box filter would cause) — the
cost-volume filtering of Hosni et al., "Fast cost-volume filtering for visual correspondence and
beyond" (PAMI 2013). Cost O(1) per pixel and slice (box filters).
"""

from __future__ import annotations

import cv2
import numpy as np


def guided_cost_filter(cost: np.ndarray, *, guide: np.ndarray, radius: int, eps: float) -> np.ndarray:
    """Return ``cost`` ``(alpha, y, x)`` with every α slice guided-filtered by ``guide`` ``(y, x)``.

    Parameters
    ----------
    cost : numpy.ndarray
        ``(alpha, y, x)`` float32 cost volume; filtered in place and returned.
    guide : numpy.ndarray, keyword-only
        ``(y, x)`` guide image (e.g. luma in [0, 1]).
    radius : int, keyword-only
        Window half-side (≥ 1).
    eps : float, keyword-only
        Regulariser ε (guide variance below which a window counts as flat), > 0.
    """
    if cost.ndim != 3 or guide.shape != cost.shape[1:]:
        raise ValueError(f"need an (alpha, y, x) cost and a (y, x) guide, got {cost.shape}, {guide.shape}")
    if radius < 1 or eps <= 0:
        raise ValueError(f"need radius ≥ 1 and eps > 0, got {radius}, {eps}")
    size = (2 * radius + 1, 2 * radius + 1)

    def box(img):
        return cv2.boxFilter(img, -1, size, borderType=cv2.BORDER_REFLECT)

    guide = np.ascontiguousarray(guide, dtype=np.float32)
    mean_i = box(guide)
    inv = 1.0 / (box(guide * guide) - mean_i * mean_i + np.float32(eps))
    for k in range(cost.shape[0]):
        p = cost[k]
        mean_p = box(p)
        a = (box(guide * p) - mean_i * mean_p) * inv
        b = mean_p - a * mean_i
        cost[k] = box(a) * guide + box(b)
    return cost
