"""Kernel: per-pixel confidence of an α map from its aggregated cost curve (peak ratio).

The confidence of the arg-min of a cost curve ``C(α)`` is how much lower it is than the best
*competing* minimum: ``1 − C_min / C_2``, where ``C_2`` is the smallest cost more than
``exclude`` α steps away from the arg-min (the peak-ratio measure, PKRN, of Hu & Mordohai,
"A quantitative evaluation of confidence measures for stereo vision", PAMI 2012, with the
neighbours of the minimum left out so that a smooth curve's own slope does not count as a rival).
A flat or doubly-minimal curve gives ≈ 0, a single sharp minimum → 1.
"""

from __future__ import annotations

import numpy as np


def peak_ratio_confidence(cost: np.ndarray, *, exclude: int = 2) -> np.ndarray:
    """Return ``1 − C_min / C_2`` per pixel, clipped to [0, 1] (float32 ``(y, x)``).

    Parameters
    ----------
    cost : numpy.ndarray
        ``(alpha, y, x)`` non-negative cost volume (low = good).
    exclude : int, keyword-only
        α steps on each side of the arg-min that do not count as a competing minimum.

    Raises
    ------
    ValueError
        If the volume has no α sample outside ``±exclude`` of every arg-min.
    """
    cost = np.asarray(cost, dtype=np.float32)
    n = cost.shape[0]
    if cost.ndim != 3 or n <= exclude + 1:
        raise ValueError(f"need an (alpha, y, x) cost volume with more than {exclude + 1} α, got shape {cost.shape}")
    best = cost.argmin(axis=0)
    c_min = np.take_along_axis(cost, best[None], axis=0)[0]
    steps = np.arange(n)[:, None, None]
    rival = np.where(np.abs(steps - best[None]) > exclude, cost, np.inf).min(axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        conf = 1 - c_min / rival
    conf = np.where(np.isfinite(conf), conf, 0.0)
    return np.clip(conf, 0, 1).astype(np.float32)
