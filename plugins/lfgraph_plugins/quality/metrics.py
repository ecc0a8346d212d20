"""Kernels: blind image-quality metrics of the seed paper (§2.3.1) on 2-D grey images."""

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


def tenengrad(image: np.ndarray) -> float:
    """Tenengrad sharpness, paper eq. 12: the mean over the image of ``G² = gx² + gy²`` (Sobel).

    Parameters
    ----------
    image : numpy.ndarray
        ``(y, x)`` or ``(y, x, channel)`` image (a ROI); colour is reduced to luma first.

    Returns
    -------
    float
    """
    gx, gy = sobel_gradients(to_grey(image))
    return float(np.mean(gx.astype(np.float64) ** 2 + gy.astype(np.float64) ** 2))
