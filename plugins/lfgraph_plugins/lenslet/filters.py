"""Small image filters shared by the grid-estimation kernels (float32 images, reflected borders)."""

from __future__ import annotations

import cv2
import numpy as np

_BORDER = cv2.BORDER_REFLECT_101


def as_grey(image: np.ndarray, *, what: str = "image") -> np.ndarray:
    """Return a 2-D float32 copy of ``image``; a ``(y, x, channel)`` image is averaged over channels.

    Raises
    ------
    ValueError
        When the array is not 2-D / 3-D, is too small, or holds non-finite values.
    """
    a = np.asarray(image)
    if a.ndim == 3:
        a = a.astype(np.float32).mean(axis=2)
    if a.ndim != 2:
        raise ValueError(f"{what}: expected a (row, col) image, got shape {np.shape(image)}")
    if min(a.shape) < 16:
        raise ValueError(f"{what}: image {a.shape[0]}×{a.shape[1]} is too small to hold a lenslet grid")
    finite = np.issubdtype(a.dtype, np.integer) or a.dtype == np.bool_  # nothing to check
    a = np.array(a, dtype=np.float32)
    if not finite and not np.all(np.isfinite(a)):
        raise ValueError(f"{what}: image holds non-finite values (NaN or inf)")
    return a


def debayer_smooth(image: np.ndarray) -> np.ndarray:
    """Separable ``[1, 2, 1] / 4`` filter: removes any 2×2-periodic (Bayer) modulation, no shift.

    Its response is exactly zero at the Nyquist frequency of both axes, so a Bayer mosaic's
    channel gains average out without demosaicing, and the filter is symmetric, so the centroid
    of a spot is unchanged.
    """
    k = np.array([0.25, 0.5, 0.25], dtype=np.float32)
    return cv2.sepFilter2D(image, cv2.CV_32F, k, k, borderType=_BORDER)


def gaussian(image: np.ndarray, sigma: float) -> np.ndarray:
    """Gaussian blur with standard deviation ``sigma`` pixels (kernel ±4σ)."""
    if sigma <= 0:
        return image.copy()
    half = max(1, int(np.ceil(4.0 * sigma)))
    k = cv2.getGaussianKernel(2 * half + 1, sigma, cv2.CV_32F)
    return cv2.sepFilter2D(image, cv2.CV_32F, k, k, borderType=_BORDER)


def smooth_large(image: np.ndarray, sigma: float) -> np.ndarray:
    """An approximate Gaussian blur for large ``sigma``: blur a reduced copy, then upsample.

    Used for illumination envelopes (vignetting), where only the low frequencies matter.
    """
    factor = int(sigma // 4)
    if factor < 2:
        return gaussian(image, sigma)
    h, w = image.shape
    small = cv2.resize(image, (max(1, w // factor), max(1, h // factor)), interpolation=cv2.INTER_AREA)
    small = gaussian(small, sigma / factor)
    return cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR)


def has_mosaic(image: np.ndarray, *, threshold: float = 0.03) -> bool:
    """True when the four 2×2 pixel phases differ in mean level (a Bayer / CFA mosaic).

    The phase means of a grey image agree to well under a per cent; a raw CFA image with
    unequal channel responses (white balance not applied) differs by several per cent.
    """
    means = np.array([image[a::2, b::2].mean(dtype=np.float64) for a in (0, 1) for b in (0, 1)])
    level = abs(float(image.mean(dtype=np.float64))) + 1e-12
    return bool((means.max() - means.min()) / level > threshold)
