"""Kernel: the naive per-lenslet average — one output pixel per lenslet, the mean of its micro-image.

This is the conventional photograph a plenoptic 1.0 camera takes through its full main-lens
aperture, focused on the plane conjugate to the micro-lens array: every lenslet's micro-image
averaged to one value. A sub-aperture view of a correct decode samples one point of each
micro-image instead, so it has the same spatial sampling but a small aperture (a larger depth
of field): it is sharper wherever the scene is off the captured focal plane and as sharp where
the scene lies on it.

The average is taken on the same sensor image the decode samples (dark / black removed, levels
normalised, divided by the white image, demosaiced; :func:`sensor_image` composes the decode's
own kernels), over the pixels whose centres lie within ``radius`` of each lenslet's sub-pixel
centre. It needs no resampling of the raw image, so it does not share the decode's geometry
code. On a hexagonal grid the lenslet image is then de-hexed and squared with the decode's
row interpolation (:func:`lfgraph_plugins.decode.dehex.dehex`), so it lands on exactly the
decode's output pixels and the two can be compared pixel for pixel.
"""

from __future__ import annotations

import math
from typing import Any, Sequence

import numpy as np

from lfgraph_plugins.decode.dehex import dehex
from lfgraph_plugins.decode.demosaic import demosaic, normalise_pattern
from lfgraph_plugins.decode.devignette import devignette, normalise_levels, white_reference
from lfgraph_plugins.lenslet.grid_model import GridModel

#: Lenslet rows averaged per vectorised block (bounds the gather's memory).
BLOCK_ROWS = 32


def sensor_image(
    raw: np.ndarray,
    *,
    white: np.ndarray | None = None,
    dark: np.ndarray | None = None,
    bayer: str | None = None,
    black_level: float | Sequence = 0.0,
    white_level: float | Sequence | None = None,
    white_levels: tuple[Any, Any] | None = None,
    white_floor: float = 0.05,
) -> np.ndarray:
    """The normalised, devignetted (and demosaiced) sensor image the decode samples.

    Parameters
    ----------
    raw : numpy.ndarray
        ``(row, col)`` raw mosaic or mono image as stored.
    white, dark : numpy.ndarray, keyword-only, optional
        White and dark frames of ``raw``'s shape.
    bayer : str, keyword-only, optional
        Bayer pattern (``None`` / ``"mono"`` for a mono sensor).
    black_level, white_level : float or 2×2 per-site list, keyword-only
        Raw levels, as given to the decode.
    white_levels : (black, white), keyword-only, optional
        Levels of the white frame when they differ from the raw's.
    white_floor : float, keyword-only
        The decode's divisor floor (a fraction of the white image's robust peak).

    Returns
    -------
    numpy.ndarray
        float32 ``(row, col, channel)`` (1 channel for mono, 3 after demosaicing), ≥ 0; not
        clipped above (no gain is applied: the comparison is scale-free).
    """
    raw = np.asarray(raw)
    pattern = normalise_pattern(bayer)
    if pattern is not None and (raw.shape[0] % 2 or raw.shape[1] % 2):  # keep the 2×2 phase, as the decode
        crop = (slice(0, raw.shape[0] // 2 * 2), slice(0, raw.shape[1] // 2 * 2))
        raw = raw[crop]
        white = None if white is None else np.asarray(white)[crop]
        dark = None if dark is None else np.asarray(dark)[crop]
    image = normalise_levels(raw, black_level=black_level, white_level=white_level, dark=dark)
    if white is not None:
        wb, ww = (black_level, white_level) if white_levels is None else white_levels
        white_n = normalise_levels(white, black_level=wb, white_level=ww, dark=dark)
        image = devignette(image, white=white_n, floor=white_floor, clip=False, reference=white_reference(white_n))
    np.maximum(image, 0.0, out=image)
    if pattern is None:
        return image[..., None] if image.ndim == 2 else image
    top = float(image.max())
    scale = top if top > 1.0 else 1.0  # demosaic quantises [0, 1]; the scale is irrelevant downstream
    rgb = demosaic(image / np.float32(scale), pattern=pattern)
    return rgb * np.float32(scale) if scale != 1.0 else rgb


def lenslet_means(image: np.ndarray, *, grid: GridModel, radius: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean of ``image`` over the pixels within ``radius`` of each lenslet centre.

    Parameters
    ----------
    image : numpy.ndarray
        ``(row, col)`` or ``(row, col, channel)`` image in raw pixel coordinates.
    grid : GridModel, keyword-only
        The lenslet grid (centres in the same coordinates).
    radius : float, keyword-only
        Disk radius in pixels (a pixel counts when its centre is inside).

    Returns
    -------
    means : numpy.ndarray
        float32 ``(n_rows, n_cols, channel)``; 0 for lenslets with no pixel in the image.
    counts : numpy.ndarray
        int ``(n_rows, n_cols)`` pixels averaged per lenslet.
    """
    if not radius > 0:
        raise ValueError(f"radius must be positive, got {radius}")
    img = np.asarray(image, dtype=np.float32)
    if img.ndim == 2:
        img = img[..., None]
    if img.ndim != 3:
        raise ValueError(f"expected a (row, col[, channel]) image, got shape {img.shape}")
    ny, nx, nc = img.shape
    centres = grid.centres()  # (n_rows, n_cols, 2) y, x
    r = int(math.ceil(radius))
    oy, ox = (a.ravel() for a in np.mgrid[-r : r + 1, -r : r + 1])
    means = np.zeros(centres.shape[:2] + (nc,), dtype=np.float32)
    counts = np.zeros(centres.shape[:2], dtype=np.int64)
    for r0 in range(0, centres.shape[0], BLOCK_ROWS):
        c = centres[r0 : r0 + BLOCK_ROWS].reshape(-1, 2)
        yy = np.rint(c[:, :1]).astype(np.int64) + oy[None, :]
        xx = np.rint(c[:, 1:]).astype(np.int64) + ox[None, :]
        inside = ((yy - c[:, :1]) ** 2 + (xx - c[:, 1:]) ** 2 <= radius * radius)
        inside &= (yy >= 0) & (yy < ny) & (xx >= 0) & (xx < nx)
        vals = img[np.clip(yy, 0, ny - 1), np.clip(xx, 0, nx - 1)]  # (k, m, channel)
        n = inside.sum(axis=1)
        total = np.einsum("km,kmc->kc", inside.astype(np.float32), vals)
        block = np.where(n[:, None] > 0, total / np.maximum(n, 1)[:, None], 0.0)
        rows = slice(r0, r0 + len(c) // centres.shape[1])
        means[rows] = block.reshape(-1, centres.shape[1], nc)
        counts[rows] = n.reshape(-1, centres.shape[1])
    return means, counts


def naive_lenslet_image(
    image: np.ndarray,
    *,
    grid: GridModel,
    radius: float,
    squared: bool,
    x_scale: float = 1.0,
    n_out: int | None = None,
) -> np.ndarray:
    """The naive per-lenslet average on the decode's output pixels.

    Parameters
    ----------
    image : numpy.ndarray
        The sensor image (:func:`sensor_image`).
    grid : GridModel, keyword-only
        The lenslet grid the decode used.
    radius : float, keyword-only
        Averaging radius in raw pixels.
    squared : bool, keyword-only
        Whether the decode de-hexed / squared its spatial axes (its ``decode.squared_pixels``).
    x_scale : float, keyword-only
        The decode's ``x_scale`` (output columns per lenslet column).
    n_out : int, keyword-only, optional
        The decode's output width (default from ``x_scale``).

    Returns
    -------
    numpy.ndarray
        float32 ``(y, x, channel)``, the decode's ``(y, x)`` sampling.
    """
    means, _ = lenslet_means(image, grid=grid, radius=radius)
    if not squared:
        return means
    shift = grid.hex_shift if grid.kind == "hex" else 0.0
    return dehex(means, hex_shift=shift, x_scale=x_scale, n_out=n_out)
