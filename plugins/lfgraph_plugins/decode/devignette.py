"""Kernel: radiometric correction of a lenslet image — dark / black removal, level normalisation,
division by the white image (devignetting), and the white-image confidence weight.

All functions work on a 2-D mosaic ``(y, x)`` (correcting in the Bayer domain, each colour site
divided by the white image at the same site — what LFToolbox does before demosaicing) or on a
demosaiced ``(y, x, channel)`` image with a white image of the same shape.

Normalised values are ``(value − dark) / (white_level − black_level)`` where ``dark`` is the dark
frame when one is given, else the black level. After devignetting a pixel as bright as the white
image at the same place is 1.
"""

from __future__ import annotations

from typing import Sequence

import cv2
import numpy as np

_BINOMIAL = np.array([0.25, 0.5, 0.25], dtype=np.float32)

def site_levels(level: float | Sequence | np.ndarray | None) -> np.ndarray | float | None:
    """A level as a float, or as a ``(2, 2)`` per-Bayer-site array when the sites differ."""
    if level is None:
        return None
    arr = np.asarray(level, dtype=np.float64)
    if arr.size == 1:
        return float(arr.reshape(-1)[0])
    if arr.size != 4:
        raise ValueError(f"a level is one value or 2×2 per-site values, got {level!r}")
    arr = arr.reshape(2, 2)
    return float(arr[0, 0]) if np.all(arr == arr[0, 0]) else arr


def normalise_levels(
    image: np.ndarray,
    *,
    black_level: float | Sequence | None = 0.0,
    white_level: float | Sequence | None = None,
    dark: np.ndarray | None = None,
) -> np.ndarray:
    """Subtract the dark frame (or black level) and scale to ``[0, 1]`` by the level range.

    Parameters
    ----------
    image : numpy.ndarray
        Raw values as stored (any integer or float dtype), ``(y, x)`` or ``(y, x, c)``.
    black_level : float or 2×2, keyword-only
        Sensor black level in raw units (subtracted when ``dark`` is ``None``); a 2×2 list
        gives one level per Bayer site (pixel ``(i, j)`` uses ``[i % 2][j % 2]``).
    white_level : float or 2×2, keyword-only, optional
        Saturation level in raw units; default the integer dtype's maximum (1.0 for floats).
    dark : numpy.ndarray, keyword-only, optional
        Dark frame of ``image``'s shape (it already contains the black level).

    Returns
    -------
    numpy.ndarray
        float32 image; values below the dark level are clipped to 0, not above 1 (the white
        level may be exceeded by hot pixels; callers clip after devignetting).

    Raises
    ------
    ValueError
        When ``dark`` has another shape or the level range is empty.
    """
    image = np.asarray(image)
    black = site_levels(0.0 if black_level is None else black_level)
    white = site_levels(white_level)
    if white is None:
        white = float(np.iinfo(image.dtype).max) if np.issubdtype(image.dtype, np.integer) else 1.0
    span = np.asarray(white, dtype=np.float64) - np.asarray(black, dtype=np.float64)
    if not np.all(span > 0):
        raise ValueError(f"white level {white_level} must exceed the black level {black_level}")
    per_site = np.ndim(span) == 2 or np.ndim(black) == 2
    if per_site and (image.ndim != 2 or image.shape[0] % 2 or image.shape[1] % 2):
        raise ValueError(f"per-site levels need an even-sized 2-D mosaic, got shape {image.shape}")
    out = image.astype(np.float32)  # a copy: the caller's raw stays untouched
    if dark is not None:
        dark = np.asarray(dark)
        if dark.shape != image.shape:
            raise ValueError(f"dark frame shape {dark.shape} does not match the image {image.shape}")
        out -= dark.astype(np.float32, copy=False)
    elif np.any(np.asarray(black) != 0):
        _apply_sites(out, np.asarray(black, dtype=np.float32), np.subtract)
    np.maximum(out, 0.0, out=out)
    _apply_sites(out, (1.0 / np.asarray(span)).astype(np.float32), np.multiply)
    return out


def _apply_sites(out: np.ndarray, value: np.ndarray, op) -> None:
    """``op(out, value)`` in place, ``value`` a scalar or a 2×2 per-site array."""
    if value.ndim == 0:
        op(out, value, out=out)
        return
    view = out.reshape(out.shape[0] // 2, 2, out.shape[1] // 2, 2)
    op(view, np.broadcast_to(value, (2, 2))[None, :, None, :], out=view)


def white_reference(white: np.ndarray, *, percentile: float = 99.5, sample: int = 29) -> float:
    """A robust peak of a normalised white image: its ``percentile``-th value on a pixel subsample."""
    flat = np.asarray(white).reshape(-1)[:: max(1, int(sample))]
    ref = float(np.percentile(flat, percentile))
    if not ref > 0:
        raise ValueError("the white image is black (its robust peak is not positive)")
    return ref


def devignette(
    image: np.ndarray,
    *,
    white: np.ndarray,
    floor: float = 0.05,
    gain: float = 1.0,
    clip: bool = True,
    reference: float | None = None,
) -> np.ndarray:
    """Divide a normalised image by a normalised white image, in place where possible.

    Parameters
    ----------
    image : numpy.ndarray
        float32 normalised image (:func:`normalise_levels`), ``(y, x)`` or ``(y, x, c)``.
    white : numpy.ndarray
        Normalised white image of the same shape (for a demosaiced image: the demosaiced white).
    floor : float, keyword-only
        The divisor is ``max(white, floor · peak)`` with ``peak`` = :func:`white_reference`, so
        the dark gaps between micro-images are not amplified without bound.
    gain : float, keyword-only
        Extra factor applied to the result (exposure compensation).
    clip : bool, keyword-only
        Clip the result to ``[0, 1]`` (LFToolbox does; highlights brighter than the white image
        saturate).
    reference : float, keyword-only, optional
        The white image's peak if already known (default :func:`white_reference`).

    Returns
    -------
    numpy.ndarray
        float32 devignetted image (``image`` itself when it was float32 and contiguous).
    """
    white = np.asarray(white, dtype=np.float32)
    if white.shape != image.shape:
        raise ValueError(f"white image shape {white.shape} does not match the image {image.shape}")
    if not 0 < floor < 1:
        raise ValueError(f"floor must be in (0, 1), got {floor}")
    out = np.ascontiguousarray(image, dtype=np.float32)
    peak = white_reference(white) if reference is None else float(reference)
    divisor = np.maximum(white, np.float32(floor * peak))
    cv2.divide(out, divisor, dst=out, scale=float(gain))
    if clip:
        np.clip(out, 0.0, 1.0, out=out)
    return out


def white_weight(white: np.ndarray, *, bayer: bool, reference: float | None = None) -> np.ndarray:
    """Per-pixel confidence from a normalised white image: ``white / peak`` clipped to [0, 1].

    Parameters
    ----------
    white : numpy.ndarray
        Normalised white image ``(y, x)`` (mosaic or mono) or ``(y, x, c)``.
    bayer : bool, keyword-only
        ``True`` for a Bayer mosaic: the image is first smoothed by the 3×3 binomial kernel,
        which weighs the colours 1/4 R, 1/2 G, 1/4 B at every site, so the weight does not
        inherit the colour filter pattern.
    reference : float, keyword-only, optional
        The peak; default :func:`white_reference` of the (averaged) image.

    Returns
    -------
    numpy.ndarray
        float32 ``(y, x)`` weight.
    """
    white = np.asarray(white, dtype=np.float32)
    if white.ndim == 3:
        white = white.mean(axis=2, dtype=np.float32)
    if bayer:
        white = cv2.sepFilter2D(white, cv2.CV_32F, _BINOMIAL, _BINOMIAL, borderType=cv2.BORDER_REFLECT)
    ref = white_reference(white) if reference is None else float(reference)
    weight = white * np.float32(1.0 / ref)
    np.clip(weight, 0.0, 1.0, out=weight)
    return weight
