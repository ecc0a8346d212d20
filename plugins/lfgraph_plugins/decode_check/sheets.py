"""Kernels: display-only helpers for contact sheets and labelled image panels (PNG).

Decoded views are linear camera RGB without white balance. An optional grey-world balance
(per-channel gains equalising the channel means of the well-lit central view) changes only the
displayed copy — the stores never change; it is off by default, because on the foliage scenes
of the F01 captures it tints everything purple while their camera RGB already looks natural.
Each panel image gets its own robust white point (a percentile), since the compared images
differ in exposure scale.
"""

from __future__ import annotations

import os
from pathlib import Path
from typing import Sequence

import cv2
import numpy as np

from lfgraph_plugins.decode.contact import write_png

LABEL_HEIGHT = 22


def grey_world_gains(image: np.ndarray, *, weight: np.ndarray | None = None) -> np.ndarray:
    """Per-channel gains that equalise the channel means of ``image`` (mean gain 1).

    Parameters
    ----------
    image : numpy.ndarray
        ``(y, x, channel)`` linear image (e.g. the central view).
    weight : numpy.ndarray, keyword-only, optional
        ``(y, x)`` confidence; only pixels with weight > 0.5 count.

    Returns
    -------
    numpy.ndarray
        float32 ``(channel,)`` gains; all ones for one channel or a black image.
    """
    img = np.asarray(image, dtype=np.float64)
    if img.ndim != 3:
        raise ValueError(f"expected a (y, x, channel) image, got shape {img.shape}")
    nc = img.shape[2]
    if nc == 1:
        return np.ones(1, dtype=np.float32)
    pix = img.reshape(-1, nc)
    if weight is not None:
        keep = np.asarray(weight).reshape(-1) > 0.5
        if keep.any():
            pix = pix[keep]
    means = pix.mean(axis=0)
    if not np.all(means > 0):
        return np.ones(nc, dtype=np.float32)
    gains = means.mean() / means
    return (gains / gains.mean()).astype(np.float32)


def to_display(image: np.ndarray, *, gamma: float = 2.2, percentile: float = 99.5) -> np.ndarray:
    """8-bit display values of a linear ``(y, x[, channel])`` image (its own robust white point)."""
    img = np.asarray(image, dtype=np.float32)
    if img.ndim == 2:
        img = img[..., None]
    finite = np.isfinite(img)
    high = float(np.percentile(img[finite], percentile)) if finite.any() else 1.0
    out = np.where(finite, img, 0.0) / max(high, 1e-12)
    np.clip(out, 0.0, 1.0, out=out)
    if gamma != 1.0:
        out **= np.float32(1.0 / gamma)
    return (out * 255.0 + 0.5).astype(np.uint8)


def _to_rgb(tile: np.ndarray) -> np.ndarray:
    return np.repeat(tile, 3, axis=2) if tile.shape[2] == 1 else tile


def labelled_panel(
    images: Sequence[tuple[str, np.ndarray]],
    path: str | os.PathLike,
    *,
    boxes: Sequence[Sequence[Sequence[int]]] | None = None,
    gamma: float = 2.2,
    percentile: float = 99.5,
    min_width: int = 320,
    max_width: int = 3000,
    gap: int = 4,
) -> Path:
    """Write same-size images side by side, each under a text label, as one RGB PNG.

    Parameters
    ----------
    images : sequence of (label, image)
        Linear ``(y, x[, channel])`` images of one size; each is displayed with its own white
        point (:func:`to_display`).
    path : path-like
        The PNG to write.
    boxes : sequence, keyword-only, optional
        Per image, a list of ``[y0, y1, x0, x1]`` rectangles drawn in yellow (e.g. the ROIs).
    gamma, percentile : float, keyword-only
        Display gamma and white-point percentile.
    min_width : int, keyword-only
        Small images are enlarged by an integer factor (nearest neighbour) to at least this width.
    max_width : int, keyword-only
        Large images are shrunk (area averaging) so the panel is at most about this wide.
    gap : int, keyword-only
        Black pixels between the images.

    Returns
    -------
    pathlib.Path
    """
    if not images:
        raise ValueError("labelled_panel needs at least one image")
    shapes = {np.shape(img)[:2] for _, img in images}
    if len(shapes) != 1:
        raise ValueError(f"panel images differ in size: {sorted(shapes)}")
    ny, nx = shapes.pop()
    n = len(images)
    room = max_width - gap * (n - 1)
    if nx * n > room:  # shrink
        scale = room / float(nx * n)
    elif nx < min_width:  # enlarge by an integer factor
        scale = float(max(1, min(int(np.ceil(min_width / nx)), room // (n * nx))))
    else:
        scale = 1.0
    ty, tx = max(1, int(round(ny * scale))), max(1, int(round(nx * scale)))
    sheet = np.zeros((LABEL_HEIGHT + ty, n * tx + gap * (n - 1), 3), dtype=np.uint8)
    for k, (label, image) in enumerate(images):
        tile = _to_rgb(to_display(image, gamma=gamma, percentile=percentile))
        if (ty, tx) != (ny, nx):
            inter = cv2.INTER_NEAREST if scale > 1 else cv2.INTER_AREA
            tile = _to_rgb(cv2.resize(tile, (tx, ty), interpolation=inter).reshape(ty, tx, -1))
        tile = np.ascontiguousarray(tile)
        for y0, y1, x0, x1 in (boxes[k] if boxes else ()):
            p0 = (int(round(x0 * scale)), int(round(y0 * scale)))
            p1 = (max(p0[0], int(round(x1 * scale)) - 1), max(p0[1], int(round(y1 * scale)) - 1))
            cv2.rectangle(tile, p0, p1, (255, 220, 0), 1)
        x0 = k * (tx + gap)
        sheet[LABEL_HEIGHT:, x0 : x0 + tx] = tile
        text = label if len(label) * 8 <= tx else label[: max(1, tx // 8 - 1)] + "~"  # Hershey fonts: ASCII only
        cv2.putText(sheet, text, (x0 + 3, LABEL_HEIGHT - 7), cv2.FONT_HERSHEY_SIMPLEX, 0.45, (255, 255, 255), 1,
                    cv2.LINE_AA)
    return write_png(sheet, path)
