"""Kernel: the Portable Float Map (PFM) format used for HCI ground-truth disparity.

Layout: an ASCII header of three whitespace-separated tokens — ``Pf`` (one channel) or ``PF``
(three channels), ``width height``, and a scale whose **sign gives the byte order** (negative:
little-endian, positive: big-endian) — then one whitespace byte, then float32 samples stored
row by row from the **bottom** row up. :func:`read_pfm` returns rows top-down.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np

from lfgraph.core.objectpath import as_path
from lfgraph.errors import InputError


def read_pfm(path: str | os.PathLike) -> np.ndarray:
    """Read a PFM file.

    Parameters
    ----------
    path : path-like
        The ``.pfm`` file.

    Returns
    -------
    numpy.ndarray
        float32 ``(height, width)`` for ``Pf`` or ``(height, width, 3)`` for ``PF``, first row
        at the top of the image (the file's bottom-up order is flipped).

    Raises
    ------
    FileNotFoundError
        When the file is missing.
    ValueError
        When the header is malformed or the data is truncated (the message names the file).
    """
    path = as_path(path)
    if not path.exists():
        raise FileNotFoundError(f"{path}: PFM file not found")
    data = path.read_bytes()
    tokens, pos = _header_tokens(data, 4)
    if len(tokens) < 4:
        raise InputError(f"{path}: not a PFM file (incomplete header)")
    magic, w_text, h_text, scale_text = (t.decode("ascii", "replace") for t in tokens)
    if magic not in ("Pf", "PF"):
        raise InputError(f"{path}: not a PFM file (magic {magic!r}, expected 'Pf' or 'PF')")
    try:
        width, height, scale = int(w_text), int(h_text), float(scale_text)
    except ValueError:
        raise InputError(f"{path}: malformed PFM header ({w_text!r} {h_text!r} {scale_text!r})") from None
    if width <= 0 or height <= 0:
        raise InputError(f"{path}: PFM size {width}×{height} is not positive")
    if scale == 0 or not np.isfinite(scale):
        raise InputError(f"{path}: PFM scale {scale_text!r} must be a non-zero number (its sign is the byte order)")
    channels = 3 if magic == "PF" else 1
    count = width * height * channels
    body = data[pos:]
    if len(body) == 4 * count + 1 and body[:1] == b"\n":  # "\r\n" after the scale
        body = body[1:]
    if len(body) < 4 * count:
        raise InputError(
            f"{path}: PFM data truncated ({len(body)} bytes for {width}×{height}×{channels} floats, "
            f"need {4 * count})"
        )
    dtype = "<f4" if scale < 0 else ">f4"
    values = np.frombuffer(body, dtype=dtype, count=count).astype(np.float32)
    shape = (height, width) if channels == 1 else (height, width, 3)
    return np.ascontiguousarray(values.reshape(shape)[::-1])


def write_pfm(path: str | os.PathLike, image: np.ndarray, *, little_endian: bool = True) -> Path:
    """Write a float image as PFM (top-down input, stored bottom-up).

    Parameters
    ----------
    path : path-like
        Destination file.
    image : numpy.ndarray
        ``(height, width)`` or ``(height, width, 3)`` array.
    little_endian : bool, keyword-only
        Byte order (written as the sign of the scale).

    Returns
    -------
    pathlib.Path
    """
    image = np.asarray(image, dtype=np.float32)
    if image.ndim == 2:
        magic = b"Pf"
    elif image.ndim == 3 and image.shape[2] == 3:
        magic = b"PF"
    else:
        raise ValueError(f"PFM holds (h, w) or (h, w, 3) images, got shape {image.shape}")
    height, width = image.shape[:2]
    dtype = "<f4" if little_endian else ">f4"
    header = magic + b"\n" + f"{width} {height}\n{-1.0 if little_endian else 1.0}\n".encode("ascii")
    path = Path(path)
    path.write_bytes(header + np.ascontiguousarray(image[::-1], dtype=dtype).tobytes())
    return path


def _header_tokens(data: bytes, n: int) -> tuple[list[bytes], int]:
    """Return the first ``n`` whitespace-separated tokens and the offset after the single
    whitespace byte that ends the last one (``#`` comments are skipped)."""
    tokens: list[bytes] = []
    pos, size = 0, min(len(data), 512)  # a header is short; never scan binary data
    while len(tokens) < n and pos < size:
        while pos < size and data[pos : pos + 1].isspace():
            pos += 1
        if pos < size and data[pos : pos + 1] == b"#":
            while pos < size and data[pos : pos + 1] not in (b"\n", b"\r"):
                pos += 1
            continue
        start = pos
        while pos < size and not data[pos : pos + 1].isspace():
            pos += 1
        if pos > start:
            tokens.append(data[start:pos])
    return tokens, pos + 1
