"""Kernel: scale-free Tenengrad comparison of a decode's central view with reference images.

The central view, the naive per-lenslet average (:mod:`.naive`) and the weighted mean of all
views (the refocus at α = 0) differ in brightness scale — the decode applies a gain, the naive
average none — so each image's Tenengrad (seed paper eq. 12, :func:`~lfgraph_plugins.quality.
metrics.tenengrad`: the mean of the squared 3×3 Sobel gradient of the Rec. 601 luma) is taken
of the luma **divided by its own mean over the region**. The ratio of two such values says how
much sharper one image is, independent of exposure.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import numpy as np

from lfgraph.params import check_roi
from lfgraph_plugins.quality.metrics import tenengrad, to_grey


def relative_tenengrad(image: np.ndarray) -> float:
    """Tenengrad of ``image``'s luma divided by its mean (NaN for a black image).

    Parameters
    ----------
    image : numpy.ndarray
        ``(y, x)`` or ``(y, x, channel)`` image (a region).

    Returns
    -------
    float
    """
    grey = to_grey(image)
    mean = float(np.mean(grey, dtype=np.float64))
    if not mean > 0:
        return float("nan")
    return tenengrad(grey / np.float32(mean))


def views_mean(lf: np.ndarray, *, weight: np.ndarray | None = None) -> np.ndarray:
    """Weighted mean over the views of ``lf(u, v, y, x, channel)`` (the refocus at α = 0)."""
    lf = np.asarray(lf, dtype=np.float32)
    if weight is None:
        return lf.mean(axis=(0, 1))
    w = np.asarray(weight, dtype=np.float32)
    acc = np.zeros(lf.shape[2:], dtype=np.float64)
    for idx in np.ndindex(*lf.shape[:2]):
        if w[idx].any():
            acc += lf[idx] * w[idx][..., None]
    return (acc / np.maximum(w.sum(axis=(0, 1)), 1e-6)[..., None]).astype(np.float32)


def default_region(shape: tuple[int, int], *, border: int) -> list[int]:
    """``[y0, y1, x0, x1]`` of an image of ``shape`` without ``border`` pixels on each side."""
    ny, nx = shape
    b = int(border)
    if not (0 <= b and 2 * b < ny and 2 * b < nx):
        raise ValueError(f"border {b} leaves nothing of the {ny}×{nx} image")
    return [b, ny - b, b, nx - b]


def compare_sharpness(
    images: Mapping[str, np.ndarray],
    *,
    region: Sequence[int],
    rois: Mapping[str, Sequence[int]] | None = None,
) -> tuple[dict[str, float], dict[str, dict[str, float]]]:
    """Relative Tenengrad of each image over ``region`` and over each ROI.

    Parameters
    ----------
    images : mapping of str to numpy.ndarray
        Same-size ``(y, x[, channel])`` images (e.g. ``central``, ``naive``, ``views_mean``).
    region : [y0, y1, x0, x1], keyword-only
        The comparison region.
    rois : mapping, keyword-only, optional
        Named ``[y0, y1, x0, x1]`` regions scored as well.

    Returns
    -------
    (dict, dict)
        ``{image: value}`` over the region and ``{roi: {image: value}}``.

    Raises
    ------
    ValueError
        When the images differ in size or a region lies outside them.
    """
    shapes = {name: np.shape(img)[:2] for name, img in images.items()}
    if len(set(shapes.values())) != 1:
        raise ValueError(f"images to compare differ in size: {shapes}")
    shape = next(iter(shapes.values()))
    sy, sx = check_roi("region", list(region), shape)
    overall = {name: relative_tenengrad(np.asarray(img)[sy, sx]) for name, img in images.items()}
    per_roi: dict[str, dict[str, float]] = {}
    for roi_name, bounds in (rois or {}).items():
        ry, rx = check_roi(roi_name, list(bounds), shape)
        per_roi[roi_name] = {name: relative_tenengrad(np.asarray(img)[ry, rx]) for name, img in images.items()}
    return overall, per_roi
