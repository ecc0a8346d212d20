"""Kernels: blind image-quality metrics of the seed paper (§2.3.1, eq. 12 and 13).

All metrics (:func:`tenengrad`, :func:`variance_of_laplacian`, :func:`mean_gradient_magnitude`,
:func:`mean_intensity`) take one parameter, ``image``: a ``(y, x)`` or ``(y, x, channel)`` numpy
image (a ROI); they reduce colour to Rec. 601 luma, are computed over the pixels of that image
(borders replicated), so the α search and the BIQA stage score a ROI identically, and return a
float.
"""

from __future__ import annotations

import cv2
import numpy as np

LUMA = np.array([0.299, 0.587, 0.114], dtype=np.float32)


def to_grey(image: np.ndarray) -> np.ndarray:
    """Return a float32 grey image from ``(y, x)``, ``(y, x, 1)`` or ``(y, x, 3)`` data (Rec. 601 luma)."""
    image = np.asarray(image, dtype=np.float32)
    if image.ndim == 2:
        return image
    if image.ndim == 3 and image.shape[2] == 1:
        return image[..., 0]
    if image.ndim == 3 and image.shape[2] == 3:
        return image @ LUMA
    raise ValueError(f"expected a (y, x[, channel]) image with 1 or 3 channels, got shape {image.shape}")


def sobel_gradients(grey: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """3×3 Sobel derivatives ``(gx, gy)`` with replicated borders."""
    grey = np.ascontiguousarray(grey, dtype=np.float32)
    gx = cv2.Sobel(grey, cv2.CV_32F, 1, 0, ksize=3, borderType=cv2.BORDER_REPLICATE)
    gy = cv2.Sobel(grey, cv2.CV_32F, 0, 1, ksize=3, borderType=cv2.BORDER_REPLICATE)
    return gx, gy


def _luma_gradients(image: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """:func:`sobel_gradients` of the luma of ``image``, as float64 (the metrics' accumulation type)."""
    gx, gy = sobel_gradients(to_grey(image))
    return gx.astype(np.float64), gy.astype(np.float64)


def tenengrad(image: np.ndarray) -> float:
    """Tenengrad sharpness, paper eq. 12: the mean over the image of ``G² = gx² + gy²`` (Sobel).
    """
    gx, gy = _luma_gradients(image)
    return float(np.mean(gx**2 + gy**2))


def laplacian(grey: np.ndarray) -> np.ndarray:
    """4-neighbour Laplacian ``f(y−1,x) + f(y+1,x) + f(y,x−1) + f(y,x+1) − 4·f(y,x)``, replicated borders.

    This is ``cv2.Laplacian(…, ksize=1)`` (kernel ``[[0, 1, 0], [1, −4, 1], [0, 1, 0]]``).
    """
    grey = np.ascontiguousarray(grey, dtype=np.float32)
    return cv2.Laplacian(grey, cv2.CV_32F, ksize=1, borderType=cv2.BORDER_REPLICATE)


def variance_of_laplacian(image: np.ndarray) -> float:
    """LoV sharpness δ (paper §2.3.1, ref. 71 — Bansal et al. 2016, ``cv2.Laplacian(img).var()``).

    δ = (1/N) Σ (L − L̄)², the population variance over the ROI of the 4-neighbour Laplacian
    ``L`` of the luma image (see :func:`laplacian`; replicated borders, as :func:`tenengrad`).
    """
    lap = laplacian(to_grey(image)).astype(np.float64)
    return float(np.var(lap))


def mean_gradient_magnitude(image: np.ndarray) -> float:
    """Gradient-magnitude sharpness G (paper §2.3.1, ref. 72 — Sobel edge magnitude).

    G = (1/N) Σ √(gx² + gy²) with the same unnormalised 3×3 Sobel derivatives (replicated
    borders) as :func:`tenengrad`, so ``tenengrad = mean(|∇|²) ≥ G²``.
    """
    return float(np.mean(np.hypot(*_luma_gradients(image))))


def mean_intensity(image: np.ndarray) -> float:
    """Grey-level intensity In (paper §2.3.1): the mean of the Rec. 601 luma over the ROI.

    In the data's own units (lfgraph light fields are linear, nominally [0, 1]).
    """
    return float(np.mean(to_grey(image), dtype=np.float64))


#: The BIQA metrics of the paper, in the order of the ``metric`` coordinate.
BIQA_METRICS = {
    "tenengrad": tenengrad,
    "lov": variance_of_laplacian,
    "gradient": mean_gradient_magnitude,
    "intensity": mean_intensity,
}


def biqa_metrics(image: np.ndarray) -> np.ndarray:
    """Return ``[tenengrad, lov, gradient, intensity]`` of one image (order of :data:`BIQA_METRICS`)."""
    return np.array([fn(image) for fn in BIQA_METRICS.values()], dtype=np.float64)


def diff_percent(test: np.ndarray, original: np.ndarray) -> np.ndarray:
    """Paper eq. 13: ``Diff % = (M_test − M_orig) / M_orig × 100`` elementwise.

    Positive means the test (corrected / uncorrected) image scores higher than the original.
    Where ``M_orig == 0`` the ratio is undefined and the result is NaN.

    Parameters
    ----------
    test, original : array_like
        Metric values of the same shape.

    Returns
    -------
    numpy.ndarray
        float64 percentages.
    """
    test = np.asarray(test, dtype=np.float64)
    original = np.asarray(original, dtype=np.float64)
    if test.shape != original.shape:
        raise ValueError(f"Diff %: test metrics have shape {test.shape}, original {original.shape}")
    out = np.full(test.shape, np.nan)
    ok = original != 0
    out[ok] = (test[ok] - original[ok]) / original[ok] * 100.0
    return out
