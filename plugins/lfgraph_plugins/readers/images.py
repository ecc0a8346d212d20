"""Kernel: robust reading of view images (8/16-bit PNG, TIFF, JPEG, float TIFF) with OpenCV.

Every reader of the project goes through :func:`read_image` / :func:`read_views`, so a bad file
always fails the same way:

* a missing file → :class:`FileNotFoundError` naming it;
* an empty, truncated or corrupt file → :class:`ValueError` naming it;
* views of different shapes → :class:`ValueError` naming the odd file and both shapes.

Images are returned as float32 ``(y, x, channel)`` arrays in RGB order (OpenCV decodes BGR),
scaled to [0, 1] by the maximum of their integer dtype (255 for 8-bit, 65535 for 16-bit);
float images are passed through unchanged. An alpha channel is dropped; grey images have one
channel. No colour-space (sRGB → linear) conversion is applied.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from typing import Sequence

import numpy as np

from lfgraph.core.objectpath import ObjectPath, as_path
from lfgraph.errors import InputError

#: Threads used by :func:`read_views`; OpenCV's decoders release the GIL.
DEFAULT_THREADS = max(1, min(8, os.cpu_count() or 1))


def decode_image(path: str | os.PathLike) -> np.ndarray:
    """Decode one image file as stored (OpenCV channel order, native dtype).

    Parameters
    ----------
    path : path-like
        The image file.

    Returns
    -------
    numpy.ndarray
        ``(y, x)`` or ``(y, x, channel)`` array of the file's dtype, channels in BGR(A) order.

    Raises
    ------
    FileNotFoundError
        When the file does not exist.
    ValueError
        When it is empty, is a folder, or cannot be decoded (truncated or corrupt).
    """
    path = as_path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: image file not found")
    if path.is_dir():
        raise InputError(f"{path}: is a folder, not an image file")
    if isinstance(path, ObjectPath):
        data = np.frombuffer(path.read_bytes(), dtype=np.uint8)
    else:
        data = np.fromfile(path, dtype=np.uint8)  # also works for non-ASCII paths
    if data.size == 0:
        raise InputError(f"{path}: cannot decode image (the file is empty)")
    import cv2  # imported when a file is read, not when the plugin registers

    image = cv2.imdecode(data, cv2.IMREAD_UNCHANGED)
    if image is None or image.size == 0:
        raise InputError(f"{path}: cannot decode image (truncated or corrupt)")
    return image


def to_float_rgb(image: np.ndarray, *, name: str = "image") -> np.ndarray:
    """Convert a decoded OpenCV image to float32 ``(y, x, channel)`` RGB in [0, 1].

    Parameters
    ----------
    image : numpy.ndarray
        ``(y, x)``, ``(y, x, 1|2|3|4)`` array in OpenCV (BGR/BGRA, grey/grey+alpha) order.
    name : str, keyword-only
        File name used in error messages.

    Returns
    -------
    numpy.ndarray
        float32 ``(y, x, 3)`` (colour) or ``(y, x, 1)`` (grey).
    """
    if image.ndim == 2:
        image = image[:, :, None]
    if image.ndim != 3 or image.shape[2] not in (1, 2, 3, 4):
        raise InputError(f"{name}: unsupported image layout {image.shape}")
    nc = image.shape[2]
    if nc == 2:  # grey + alpha
        image = image[:, :, :1]
    elif nc == 3:
        image = image[:, :, ::-1]
    elif nc == 4:  # BGRA
        image = image[:, :, 2::-1]
    if np.issubdtype(image.dtype, np.integer):
        scale = np.float32(1.0 / np.iinfo(image.dtype).max)
        return np.multiply(image, scale, dtype=np.float32)
    if np.issubdtype(image.dtype, np.floating):
        return np.ascontiguousarray(image, dtype=np.float32)
    raise InputError(f"{name}: unsupported pixel type {image.dtype}")


def read_image(path: str | os.PathLike) -> np.ndarray:
    """Read one image as float32 RGB (or grey) in [0, 1].

    Parameters
    ----------
    path : path-like
        8- or 16-bit PNG / TIFF / JPEG (or a float TIFF).

    Returns
    -------
    numpy.ndarray
        float32 ``(y, x, 3)`` or ``(y, x, 1)``.

    Raises
    ------
    FileNotFoundError
        When the file is missing.
    ValueError
        When it cannot be decoded (the message names the file).
    """
    path = as_path(path)
    return to_float_rgb(decode_image(path), name=str(path))


def read_views(
    paths: Sequence[str | os.PathLike],
    *,
    threads: int | None = None,
) -> np.ndarray:
    """Read equally shaped images into one float32 ``(n, y, x, channel)`` array.

    Parameters
    ----------
    paths : sequence of path-like
        The files, in output order.
    threads : int, keyword-only, optional
        Decoding threads (default :data:`DEFAULT_THREADS`); 1 reads sequentially.

    Returns
    -------
    numpy.ndarray
        float32 ``(len(paths), y, x, channel)`` in [0, 1].

    Raises
    ------
    FileNotFoundError
        When a file is missing (all missing files are named).
    ValueError
        When a file cannot be decoded, or its shape differs from the first file's.
    """
    paths = [as_path(p) for p in paths]
    if not paths:
        raise ValueError("no image files to read")
    missing = [p for p in paths if not p.exists()]
    if missing:
        names = ", ".join(p.name for p in missing[:10]) + (" …" if len(missing) > 10 else "")
        raise FileNotFoundError(f"{missing[0].parent}: {len(missing)} image file(s) not found: {names}")
    first = read_image(paths[0])
    out = np.empty((len(paths),) + first.shape, dtype=np.float32)
    out[0] = first

    def fill(i: int) -> None:
        image = read_image(paths[i])
        if image.shape != first.shape:
            raise InputError(
                f"{paths[i]}: image is {_shape_text(image.shape)} but {paths[0].name} is "
                f"{_shape_text(first.shape)} (all views must have the same shape)"
            )
        out[i] = image

    threads = DEFAULT_THREADS if threads is None else max(1, int(threads))
    if threads == 1 or len(paths) < 4:
        for i in range(1, len(paths)):
            fill(i)
    else:
        with ThreadPoolExecutor(max_workers=threads) as pool:
            # list() re-raises the first failure in file order
            list(pool.map(fill, range(1, len(paths))))
    return out


def _shape_text(shape: tuple[int, ...]) -> str:
    y, x, c = shape
    return f"{y}×{x} with {c} channel{'s' if c != 1 else ''}"


def srgb_to_linear(values: np.ndarray) -> np.ndarray:
    """Undo the IEC 61966-2-1 sRGB transfer curve on values in [0, 1] (float32 out)."""
    x = np.asarray(values, dtype=np.float32)
    return np.where(x <= 0.04045, x / 12.92, ((x + 0.055) / 1.055) ** 2.4).astype(np.float32)
