"""Kernel: encode linear float images as PNG files.

Transfer functions (input is radiometrically linear, nominally [0, 1], as lfgraph's convention):

* ``"srgb"`` — multiply by ``exposure``, clip to [0, 1], then the IEC 61966-2-1 sRGB encoding
  ``12.92·x`` for ``x ≤ 0.0031308`` else ``1.055·x^(1/2.4) − 0.055`` (what a viewer expects);
* ``"linear"`` — multiply by ``exposure`` and clip to [0, 1], no curve (for data already
  display-encoded, or to inspect raw values).

The result is rounded to 8 (or 16) bits. NaN becomes 0.
"""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np

TRANSFERS = ("srgb", "linear")


def srgb_encode(linear: np.ndarray) -> np.ndarray:
    """IEC 61966-2-1 sRGB encoding of linear values in [0, 1]."""
    x = np.asarray(linear, dtype=np.float64)
    return np.where(x <= 0.0031308, 12.92 * x, 1.055 * np.power(np.maximum(x, 0.0031308), 1 / 2.4) - 0.055)


def encode(image: np.ndarray, *, transfer: str = "srgb", exposure: float = 1.0, bit_depth: int = 8) -> np.ndarray:
    """Return ``image`` (``(y, x)`` or ``(y, x, channel)``, linear) as uint8 / uint16 display values.

    Parameters
    ----------
    image : numpy.ndarray
        Linear image.
    transfer : {"srgb", "linear"}, keyword-only
        Transfer curve (module docstring).
    exposure : float, keyword-only
        Multiplier applied before clipping.
    bit_depth : {8, 16}, keyword-only
        Output integer depth.

    Returns
    -------
    numpy.ndarray
    """
    if transfer not in TRANSFERS:
        raise ValueError(f"unknown transfer {transfer!r} (choose from {list(TRANSFERS)})")
    if bit_depth not in (8, 16):
        raise ValueError(f"bit_depth must be 8 or 16, got {bit_depth}")
    x = np.clip(np.nan_to_num(np.asarray(image, dtype=np.float64) * exposure, nan=0.0), 0.0, 1.0)
    if transfer == "srgb":
        x = srgb_encode(x)
    top = 255 if bit_depth == 8 else 65535
    return np.round(x * top).astype(np.uint8 if bit_depth == 8 else np.uint16)


def safe_name(label: object) -> str:
    """A file-name-safe form of a label (letters, digits, ``._+-``; others become ``_``)."""
    return re.sub(r"[^A-Za-z0-9._+-]+", "_", str(label)).strip("_") or "unnamed"


def _opencv_layout(data: np.ndarray) -> np.ndarray:
    """The channel layout OpenCV encodes: RGB ``(y, x, 3)`` → BGR, ``(y, x, 1)`` → ``(y, x)``.

    Other shapes are returned unchanged.
    """
    if data.ndim == 3 and data.shape[2] == 1:
        return data[..., 0]
    if data.ndim == 3 and data.shape[2] == 3:
        return data[..., ::-1]  # OpenCV writes BGR
    return data


def encode_png(image: np.ndarray, **encode_args) -> bytes:
    """Encode (see :func:`encode`) an RGB, mono or single-channel image as PNG file bytes.

    Parameters
    ----------
    image : numpy.ndarray
        Linear ``(y, x)`` or ``(y, x, 1|3)`` image.
    **encode_args
        ``transfer``, ``exposure`` and ``bit_depth`` of :func:`encode`.

    Returns
    -------
    bytes
    """
    ok, buf = cv2.imencode(".png", np.ascontiguousarray(_opencv_layout(encode(image, **encode_args))))
    if not ok:
        raise ValueError("PNG encoding failed")
    return buf.tobytes()


def write_png(path: Path, image: np.ndarray, **encode_args) -> Path:
    """Encode (see :func:`encode`) and write an RGB, mono or single-channel image as PNG."""
    data = encode(image, **encode_args)
    if not (data.ndim == 2 or (data.ndim == 3 and data.shape[2] in (1, 3))):
        raise ValueError(f"{path.name}: cannot write an image of shape {image.shape} as PNG (need 1 or 3 channels)")
    if not cv2.imwrite(str(path), np.ascontiguousarray(_opencv_layout(data))):
        raise ValueError(f"{path}: OpenCV could not write the PNG")
    return path
