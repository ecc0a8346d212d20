"""Kernel: single-image haze removal with the dark channel prior (He, Sun & Tang, paper ref. 66).

Haze model ``I = J·t + A·(1 − t)`` with scene radiance ``J``, transmission ``t`` and atmospheric
light ``A``. Steps (He et al. 2011, §4):

1. dark channel ``dark(I)(p) = min over the patch Ω(p) of min over channels of I``;
2. ``A`` = the colour of the brightest pixel of ``I`` (sum of channels) among the
   ``top_fraction`` (0.1 %) of pixels with the largest dark channel;
3. coarse transmission ``t̃ = 1 − ω·dark(I / A)`` (ω = 0.95 keeps a little haze);
4. refinement of ``t̃`` by the guided filter (He, Sun & Tang 2010, ECCV; box-filter form, grey
   guide = mean of ``I``'s channels) — ``cv2.ximgproc`` is not in opencv-headless, so it is
   written here;
5. ``J = (I − A) / max(t, t0) + A``, clipped to ``[0, max(1, max I)]``.
"""

from __future__ import annotations

import cv2
import numpy as np


def _planes(image: np.ndarray) -> np.ndarray:
    image = np.asarray(image, dtype=np.float32)
    if image.ndim == 2:
        return image[..., None]
    if image.ndim != 3:
        raise ValueError(f"expected a (y, x[, channel]) image, got shape {image.shape}")
    return image


def dark_channel(image: np.ndarray, *, patch: int = 15) -> np.ndarray:
    """Dark channel: per-pixel minimum over channels, then a ``patch×patch`` minimum filter.

    Parameters
    ----------
    image : numpy.ndarray
        ``(y, x)`` or ``(y, x, channel)`` image.
    patch : int, keyword-only
        Odd side of the square patch Ω (He et al. use 15).

    Returns
    -------
    numpy.ndarray
        float32 ``(y, x)``.
    """
    if patch < 1 or patch % 2 == 0:
        raise ValueError(f"the dark-channel patch must be an odd number ≥ 1, got {patch}")
    planes = _planes(image)
    low = planes[..., 0].copy()
    for k in range(1, planes.shape[2]):  # min over channels: np.minimum per plane, far faster than min(axis=2)
        np.minimum(low, planes[..., k], out=low)
    return cv2.erode(low, np.ones((patch, patch), np.uint8))  # the outside of the image is ignored


def atmospheric_light(image: np.ndarray, dark: np.ndarray, *, top_fraction: float = 0.001) -> np.ndarray:
    """Atmospheric light ``A`` (one value per channel), He et al. §4.4.

    Among the ``top_fraction`` of pixels with the largest dark channel (at least one), the pixel
    of ``image`` with the largest channel sum gives ``A``.
    """
    if not 0 < top_fraction <= 1:
        raise ValueError(f"top_fraction must be in (0, 1], got {top_fraction}")
    planes = _planes(image)
    flat = planes.reshape(-1, planes.shape[2])
    d = np.asarray(dark, dtype=np.float32).ravel()
    n = max(1, int(round(top_fraction * d.size)))
    candidates = np.argpartition(d, d.size - n)[d.size - n:]
    best = candidates[np.argmax(flat[candidates].sum(axis=1))]
    return flat[best].astype(np.float64)


def box_mean(image: np.ndarray, radius: int) -> np.ndarray:
    """Mean over the ``(2r+1)²`` window clipped to the image (He's O(1) box filter normalised by count)."""
    image = np.asarray(image, dtype=np.float64)
    n = _window_counts(image.shape[:2], radius)
    s = cv2.boxFilter(image, -1, (2 * radius + 1, 2 * radius + 1), normalize=False, borderType=cv2.BORDER_CONSTANT)
    s /= n if image.ndim == 2 else n[..., None]
    return s


def _window_counts(shape: tuple[int, int], radius: int) -> np.ndarray:
    """How many pixels of a ``(ny, nx)`` image each clipped ``(2r+1)²`` window holds (float64).

    The outer product of the 1-D counts ``min(i + r, n − 1) − max(i − r, 0) + 1``: the same
    integers the box filter of a ones image gives, exactly.
    """
    def counts(n):
        i = np.arange(n)
        return (np.minimum(i + radius, n - 1) - np.maximum(i - radius, 0) + 1).astype(np.float64)

    return np.multiply.outer(counts(shape[0]), counts(shape[1]))


def guided_filter(guide: np.ndarray, src: np.ndarray, *, radius: int, eps: float) -> np.ndarray:
    """Grey-guide guided filter (He, Sun & Tang 2010, Algorithm 1).

    ``q = mean_a·I + mean_b`` with ``a = cov(I, p) / (var(I) + eps)`` and ``b = mean_p − a·mean_I``
    over ``(2r+1)²`` windows.

    Parameters
    ----------
    guide : numpy.ndarray
        ``(y, x)`` guidance image ``I``.
    src : numpy.ndarray
        ``(y, x)`` image ``p`` to filter.
    radius : int, keyword-only
        Window radius ``r`` (pixels).
    eps : float, keyword-only
        Regularisation ε (in squared guide units).

    Returns
    -------
    numpy.ndarray
        float64 ``(y, x)``.
    """
    guide = np.asarray(guide, dtype=np.float64)
    src = np.asarray(src, dtype=np.float64)
    if guide.shape != src.shape or guide.ndim != 2:
        raise ValueError(f"guided filter needs 2-D guide and source of one shape, got {guide.shape} and {src.shape}")
    if radius < 1 or eps <= 0:
        raise ValueError(f"guided filter needs radius ≥ 1 and eps > 0, got radius={radius}, eps={eps}")
    mean_i = box_mean(guide, radius)
    mean_p = box_mean(src, radius)
    cov_ip = box_mean(guide * src, radius) - mean_i * mean_p
    var_i = box_mean(guide * guide, radius) - mean_i * mean_i
    a = cov_ip / (var_i + eps)
    b = mean_p - a * mean_i
    return box_mean(a, radius) * guide + box_mean(b, radius)


def dehaze(
    image: np.ndarray,
    *,
    patch: int = 15,
    omega: float = 0.95,
    top_fraction: float = 0.001,
    radius: int = 30,
    eps: float = 1e-3,
    t0: float = 0.1,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Remove haze from one image with the dark channel prior (see the module docstring).

    Parameters
    ----------
    image : numpy.ndarray
        ``(y, x)`` or ``(y, x, channel)`` image, nominally in [0, 1].
    patch, omega, top_fraction : keyword-only
        Dark-channel patch (odd), haze-keeping factor ω, fraction of pixels for ``A``.
    radius, eps : keyword-only
        Guided-filter window radius and ε.
    t0 : float, keyword-only
        Lower bound of the transmission.

    Returns
    -------
    (J, t, A)
        Radiance ``J`` (float32, shape of ``image``), refined transmission ``t`` (float32,
        ``(y, x)``) and atmospheric light ``A`` (per channel).
    """
    planes = _planes(image)
    if not 0 < omega <= 1 or not 0 < t0 <= 1:
        raise ValueError(f"dehaze needs 0 < omega ≤ 1 and 0 < t0 ≤ 1, got omega={omega}, t0={t0}")
    dark = dark_channel(planes, patch=patch)
    a = atmospheric_light(planes, dark, top_fraction=top_fraction)
    a_safe = np.maximum(a, 1e-6)
    t_coarse = 1.0 - omega * dark_channel(planes / a_safe.astype(np.float32), patch=patch).astype(np.float64)
    t = guided_filter(planes.mean(axis=2), t_coarse, radius=radius, eps=eps)
    t = np.clip(t, t0, 1.0)
    j = planes.astype(np.float64)  # (I − A) / t + A in place, the same operations in the same order
    j -= a
    j /= t[..., None]
    j += a
    np.clip(j, 0.0, max(1.0, float(planes.max())), out=j)
    j = j.astype(np.float32)
    return (j[..., 0] if np.ndim(image) == 2 else j), t.astype(np.float32), a
