"""Kernel: a caption strip above an encoded image (capture, ROI, α), so a PNG says what it shows.

The strip is added *above* the picture: the image's own pixels are unchanged (row ``strip:`` of
the file is the encoded image). Text is drawn with the DejaVu Sans font that matplotlib ships
(so "α" renders without any system font), white on dark grey.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np


def caption_height(width: int) -> int:
    """Height of the strip for an image ``width`` pixels wide (legible from 100 px up)."""
    return int(np.clip(round(width / 22), 14, 40))


def _font(size: int):
    import matplotlib
    from PIL import ImageFont

    path = os.path.join(matplotlib.get_data_path(), "fonts", "ttf", "DejaVuSans.ttf")
    return ImageFont.truetype(path, size)


def with_caption(data: np.ndarray, text: str) -> np.ndarray:
    """``data`` (uint8 / uint16, ``(y, x)`` or ``(y, x, 1|3)``) with a captioned strip on top.

    Parameters
    ----------
    data : numpy.ndarray
        An encoded image (display values).
    text : str
        The caption; cut with "…" when wider than the image.

    Returns
    -------
    numpy.ndarray
        Same dtype and channels, ``caption_height(width)`` rows taller.
    """
    from PIL import Image, ImageDraw

    data = np.asarray(data)
    width = data.shape[1]
    h = caption_height(width)
    strip = Image.new("L", (width, h), 48)
    draw = ImageDraw.Draw(strip)
    font = _font(max(8, int(h * 0.7)))
    shown = text
    while shown and draw.textlength(shown, font=font) > width - 4:
        shown = shown[:-2] + "…" if len(shown) > 2 else ""
    draw.text((3, h / 2), shown, fill=255, font=font, anchor="lm")
    grey = np.asarray(strip, np.float64) / 255.0
    full = np.iinfo(data.dtype).max
    band = np.round(grey * full).astype(data.dtype)
    if data.ndim == 3:
        band = np.repeat(band[..., None], data.shape[2], axis=2)
    return np.concatenate([band, data], axis=0)


def write_captioned_png(path: str | os.PathLike, image: np.ndarray, text: str, **encode_args) -> Path:
    """Encode a linear image (:func:`.png.encode`), add the caption strip and write a PNG."""
    import cv2

    from lfgraph_plugins.export.png import _opencv_layout, encode

    path = Path(path)
    data = with_caption(encode(image, **encode_args), text)
    if not cv2.imwrite(str(path), np.ascontiguousarray(_opencv_layout(data))):
        raise ValueError(f"{path}: OpenCV could not write the PNG")
    return path
