"""Kernel: how far refocus samples reach, and the image window a ROI's refocus needs.

View ``(u, v)`` is sampled at ``(y + α·u, x + α·v)`` (:mod:`lfgraph.model`), so no sample of a
refocus over the α values lies further than ``max|α| · max(max|u|, max|v|)`` pixels from its
output pixel. Both window refocuses of the α search (bilinear, :mod:`.search`, and cubic
B-spline, :mod:`.spline`) grow the ROI by that reach.
"""

from __future__ import annotations

import math

import numpy as np


def sample_reach(alphas, *, u, v) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
    """Return the α values and view offsets as float64 arrays and the largest sample offset.

    Parameters
    ----------
    alphas : array_like
        α values (a scalar is one value).
    u, v : array_like, keyword-only
        View offsets.

    Returns
    -------
    alphas, u, v : numpy.ndarray
        float64; ``alphas`` at least 1-D.
    reach : float
        ``max|α| · max(max|u|, max|v|)``: the largest ``|α·offset|`` of any sample.
    """
    alphas = np.atleast_1d(np.asarray(alphas, dtype=np.float64))
    u = np.asarray(u, dtype=np.float64)
    v = np.asarray(v, dtype=np.float64)
    reach = float(np.max(np.abs(alphas))) * float(max(np.max(np.abs(u)), np.max(np.abs(v))))
    return alphas, u, v, reach


def window_for(roi: tuple[slice, slice], shape: tuple[int, int], *, reach: float) -> tuple[slice, slice]:
    """Return the image window that refocusing the ROI slices exactly needs.

    Parameters
    ----------
    roi : (slice, slice)
        ROI rows and columns (from :func:`lfgraph.params.check_roi`).
    shape : (int, int)
        Image rows and columns.
    reach : float, keyword-only
        Largest ``|α·offset|`` of any sample.

    Returns
    -------
    (slice, slice)
        The ROI grown by ``⌈reach⌉ + 1`` pixels, clipped to the image.
    """
    pad = int(math.ceil(reach)) + 1
    ys, xs = roi
    return (
        slice(max(0, ys.start - pad), min(shape[0], ys.stop + pad)),
        slice(max(0, xs.start - pad), min(shape[1], xs.stop + pad)),
    )
