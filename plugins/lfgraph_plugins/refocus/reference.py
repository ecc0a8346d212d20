"""The straightforward shift-and-sum refocus: every view shifted by ``α·(u, v)`` and averaged, one
α at a time, by a general-purpose image library.

Not used by the stages: it is the baseline :func:`lfgraph_plugins.refocus.shift_sum.focal_stack`
is measured against (``benchmarks/bench_focal_stack.py``) and checked against (the refocus audit
test), written once so both compare with the same loop.
"""

from __future__ import annotations

from typing import Callable

import numpy as np


def warp_view_cv2(view: np.ndarray, dy: float, dx: float) -> np.ndarray:
    """``view`` (y, x, channel) sampled at ``(y + dy, x + dx)``: ``cv2.warpAffine``, bilinear, border replicated."""
    import cv2

    ny, nx = view.shape[:2]
    m = np.array([[1, 0, -dx], [0, 1, -dy]], np.float64)
    out = cv2.warpAffine(view, m, (nx, ny), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    return out.reshape(view.shape)


def shift_and_sum(lf: np.ndarray, alphas, u, v, *,
                  shift: Callable[[np.ndarray, float, float], np.ndarray] = warp_view_cv2) -> np.ndarray:
    """The focal stack ``(alpha, y, x, channel)`` of ``lf`` ``(u, v, y, x, channel)``, view by view.

    Parameters
    ----------
    lf : numpy.ndarray
        float32 light field.
    alphas : sequence of float
        The refocus parameters (pixels per unit view offset).
    u, v : sequence of float
        The view offsets along each view axis.
    shift : callable, keyword-only
        ``shift(view, dy, dx)``: the view resampled by ``(dy, dx)`` (default :func:`warp_view_cv2`).

    Returns
    -------
    numpy.ndarray
        float32, the mean over views of each shifted view, per α.
    """
    nu, nv, ny, nx, nc = lf.shape
    out = np.empty((len(alphas), ny, nx, nc), np.float32)
    for k, a in enumerate(alphas):
        acc = np.zeros((ny, nx, nc), np.float32)
        for i in range(nu):
            for j in range(nv):
                acc += shift(lf[i, j], a * u[i], a * v[j])
        out[k] = acc / (nu * nv)
    return out
