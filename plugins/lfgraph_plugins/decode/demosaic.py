"""Kernel: Bayer demosaicing (GRBG / BGGR / RGGB / GBRG → RGB) with OpenCV.

Pattern names give the colours of the **top-left 2×2 block** of the sensor, row by row: ``GRBG``
means pixel (0, 0) is green, (0, 1) red, (1, 0) blue and (1, 1) green. OpenCV names its
``COLOR_Bayer??2RGB`` codes after the second and third pixel of the *second* row instead, which
swaps the pattern's name; :data:`OPENCV_CODES` holds the right code for each pattern (checked by
``tests/plugins/decode/test_decode.py`` on synthetic mosaics).

OpenCV demosaics integer images only; float input in [0, 1] is quantised to 16 bits (as
LFToolbox does before MATLAB's ``demosaic``) and the result is returned as float32 in [0, 1].
"""

from __future__ import annotations

import cv2
import numpy as np

#: Bayer pattern (top-left 2×2, row-major) → OpenCV colour-conversion code giving RGB.
OPENCV_CODES = {
    "RGGB": cv2.COLOR_BayerBG2RGB,
    "BGGR": cv2.COLOR_BayerRG2RGB,
    "GRBG": cv2.COLOR_BayerGB2RGB,
    "GBRG": cv2.COLOR_BayerGR2RGB,
}
#: Edge-aware variants (slower, fewer zipper artefacts).
OPENCV_CODES_EA = {
    "RGGB": cv2.COLOR_BayerBG2RGB_EA,
    "BGGR": cv2.COLOR_BayerRG2RGB_EA,
    "GRBG": cv2.COLOR_BayerGB2RGB_EA,
    "GBRG": cv2.COLOR_BayerGR2RGB_EA,
}
PATTERNS = tuple(OPENCV_CODES)

#: Lytro metadata spellings of the mosaic, keyed by the upper-left pixel (``"r,gr:gb,b"`` style).
_LYTRO_UPPER_LEFT = {"r": "RGGB", "gr": "GRBG", "gb": "GBRG", "b": "BGGR"}


def normalise_pattern(pattern: str | None) -> str | None:
    """Return the canonical pattern name (``"GRBG"`` …) or ``None`` for a mono sensor.

    Accepts any case (``"grbg"``), ``"mono"`` / ``"none"`` / ``""`` for no mosaic, and the Lytro
    upper-left spellings ``"gr"``, ``"r"``, ``"gb"``, ``"b"``.

    Raises
    ------
    ValueError
        Naming the unknown pattern and the accepted ones.
    """
    if pattern is None:
        return None
    key = str(pattern).strip()
    if key.lower() in ("", "mono", "none", "grey", "gray", "l"):
        return None
    if key.upper() in OPENCV_CODES:
        return key.upper()
    if key.lower() in _LYTRO_UPPER_LEFT:
        return _LYTRO_UPPER_LEFT[key.lower()]
    raise ValueError(f"unknown Bayer pattern {pattern!r}: expected one of {', '.join(PATTERNS)} or 'mono'")


def bayer_masks(shape: tuple[int, int], pattern: str) -> dict[str, np.ndarray]:
    """Boolean masks ``{"R", "G", "B"}`` of the sites of each colour for a mosaic of ``shape``."""
    pattern = normalise_pattern(pattern)
    if pattern is None:
        raise ValueError("bayer_masks needs a Bayer pattern, got a mono sensor")
    masks = {c: np.zeros(shape, dtype=bool) for c in "RGB"}
    for k, colour in enumerate(pattern):
        i, j = divmod(k, 2)
        masks[colour][i::2, j::2] = True
    return masks


def mosaic_rgb(rgb: np.ndarray, *, pattern: str) -> np.ndarray:
    """Sample an RGB image ``(y, x, 3)`` through a Bayer filter (the inverse of demosaicing).

    Used by tests and synthetic cameras; returns a ``(y, x)`` array of ``rgb``'s dtype.
    """
    rgb = np.asarray(rgb)
    if rgb.ndim != 3 or rgb.shape[2] != 3:
        raise ValueError(f"mosaic_rgb expects a (y, x, 3) image, got shape {rgb.shape}")
    out = np.empty(rgb.shape[:2], dtype=rgb.dtype)
    for colour, mask in bayer_masks(rgb.shape[:2], pattern).items():
        out[mask] = rgb[..., "RGB".index(colour)][mask]
    return out


def demosaic(
    mosaic: np.ndarray,
    *,
    pattern: str,
    edge_aware: bool = False,
    out_dtype: type = np.float32,
) -> np.ndarray:
    """Demosaic a Bayer mosaic to RGB.

    Parameters
    ----------
    mosaic : numpy.ndarray
        ``(y, x)`` mosaic: ``uint8`` / ``uint16`` as stored, or float in [0, 1] (clipped and
        quantised to 16 bits for OpenCV). Both dimensions must be even.
    pattern : str, keyword-only
        Top-left 2×2 pattern (``"GRBG"``, ``"BGGR"``, ``"RGGB"``, ``"GBRG"``; see
        :func:`normalise_pattern` for accepted spellings).
    edge_aware : bool, keyword-only
        Use OpenCV's edge-aware (``_EA``) interpolation instead of bilinear.
    out_dtype : dtype, keyword-only
        ``numpy.float32`` (default): RGB in [0, 1] (integers are divided by their dtype's
        maximum, floats keep their scale up to the 16-bit quantisation). ``numpy.uint16`` /
        ``numpy.uint8``: OpenCV's integer result, unscaled (float input is quantised to 16 bits).

    Returns
    -------
    numpy.ndarray
        ``(y, x, 3)`` RGB image.

    Raises
    ------
    ValueError
        On a non-2-D mosaic, odd dimensions or an unknown pattern.
    """
    pat = normalise_pattern(pattern)
    if pat is None:
        raise ValueError("demosaic needs a Bayer pattern; a mono sensor has nothing to demosaic")
    mosaic = np.asarray(mosaic)
    if mosaic.ndim != 2:
        raise ValueError(f"a Bayer mosaic is 2-D (y, x), got shape {mosaic.shape}")
    if mosaic.shape[0] % 2 or mosaic.shape[1] % 2:
        raise ValueError(f"a Bayer mosaic needs even dimensions, got {mosaic.shape[0]}×{mosaic.shape[1]}")
    code = (OPENCV_CODES_EA if edge_aware else OPENCV_CODES)[pat]
    if mosaic.dtype in (np.uint8, np.uint16):
        scale = float(np.iinfo(mosaic.dtype).max)
        src = np.ascontiguousarray(mosaic)
    elif np.issubdtype(mosaic.dtype, np.floating):
        scale = 65535.0
        src = quantise_u16(mosaic)
    else:
        raise ValueError(f"cannot demosaic a {mosaic.dtype} mosaic (expected uint8, uint16 or float)")
    rgb = cv2.cvtColor(src, code)
    if np.dtype(out_dtype) == np.float32:
        return cv2.multiply(rgb, 1.0 / scale, dtype=cv2.CV_32F)
    return rgb.astype(out_dtype, copy=False)


def quantise_u16(image: np.ndarray) -> np.ndarray:
    """Clip a float image to [0, 1] and round it to ``uint16`` (``0 … 65535``)."""
    image = np.ascontiguousarray(image, dtype=np.float32)
    # saturate_cast rounds and clips to [0, 65535]; NaN becomes 0.
    return cv2.multiply(image, 65535.0, dtype=cv2.CV_16U)
