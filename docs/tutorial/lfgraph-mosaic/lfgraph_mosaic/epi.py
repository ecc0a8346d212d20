"""Epipolar-plane images (pure numpy)."""

import numpy as np


def horizontal_epi(lf: np.ndarray, *, u_index: int, row: int) -> np.ndarray:
    """The horizontal EPI of a light field: pixel row ``row`` of every view in view row ``u_index``.

    Parameters
    ----------
    lf : numpy.ndarray
        ``(u, v, y, x, channel)`` light field.
    u_index, row : int, keyword-only
        The view row (an index along ``u``) and the pixel row (along ``y``).

    Returns
    -------
    numpy.ndarray
        ``(v, x, channel)``: a scene point at disparity ``d`` draws a line of slope ``d``
        pixels per view — ``x = x0 + d·v`` (the α convention of ``lfgraph.model``).
    """
    if not 0 <= row < lf.shape[2]:
        raise ValueError(f"row {row} is outside the views' {lf.shape[2]} pixel rows")
    return np.ascontiguousarray(lf[u_index, :, row, :, :])
