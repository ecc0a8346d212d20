"""Kernel: checkerboard inner corners, sub-pixel, in one grey image (the central sub-aperture view).

Pixel convention: pixel ``(row i, column j)`` is centred at ``(x, y) = (j, i)`` (OpenCV's), and
corners are returned as ``(x, y)`` in that frame. The board's own coordinates (mm) put corner
``(col c, row r)`` of the ``cols × rows`` inner-corner grid at ``(c·sx, r·sy, 0)``; the corners
come in OpenCV's order (row by row), so ``board_points(...)[k]`` is the 3-D point of
``corners[k]``.

Detection uses OpenCV's sector-based detector (``findChessboardCornersSB``, Duda & Frese 2018),
falling back to the classic ``findChessboardCorners`` on an upsampled image for small, blurred
boards; either way each corner is then refined by ``cornerSubPix`` (the saddle point of the
grey levels) in a window of about a third of the corner spacing — on small boards that is more
accurate than the sector detector's own refinement (0.1 px against 1 px in the tests). Both are
deterministic.
"""

from __future__ import annotations

import cv2
import numpy as np


class BoardNotFound(ValueError):
    """No checkerboard of the expected size was found in the image."""


def board_points(pattern: tuple[int, int], square_mm: tuple[float, float]) -> np.ndarray:
    """``(cols·rows, 3)`` float64 board coordinates (mm) of the inner corners, row by row.

    Parameters
    ----------
    pattern : (int, int)
        Inner corners ``(cols, rows)`` — a board of 9 × 7 squares has 8 × 6.
    square_mm : (float, float)
        Square size along the columns (x) and rows (y), mm.
    """
    cols, rows = pattern
    grid = np.mgrid[0:cols, 0:rows].T.reshape(-1, 2).astype(np.float64)
    out = np.zeros((cols * rows, 3))
    out[:, 0] = grid[:, 0] * square_mm[0]
    out[:, 1] = grid[:, 1] * square_mm[1]
    return out


def to_grey_u8(image: np.ndarray) -> np.ndarray:
    """A float image (any range, ``(y, x)`` or ``(y, x, channel)``) as 8-bit grey, stretched to its 0.5–99.5 % range."""
    img = np.asarray(image, np.float64)
    if img.ndim == 3:
        img = img.mean(axis=2)
    finite = np.isfinite(img)
    if not finite.any():
        raise BoardNotFound("the image has no finite pixel")
    lo, hi = np.percentile(img[finite], [0.5, 99.5])
    if hi <= lo:
        raise BoardNotFound("the image is flat (no contrast)")
    img = np.where(finite, img, lo)
    return np.clip((img - lo) / (hi - lo) * 255.0 + 0.5, 0, 255).astype(np.uint8)


def find_corners(image: np.ndarray, pattern: tuple[int, int], *, upsample: int = 2) -> tuple[np.ndarray, str]:
    """Find the ``cols × rows`` inner corners of a checkerboard to sub-pixel accuracy.

    Parameters
    ----------
    image : numpy.ndarray
        ``(y, x)`` or ``(y, x, channel)`` image, any numeric range.
    pattern : (int, int)
        Inner corners ``(cols, rows)``.
    upsample : int, keyword-only
        Upsampling of the fallback detector (small boards).

    Returns
    -------
    corners : numpy.ndarray
        ``(cols·rows, 2)`` float64 ``(x, y)`` pixel positions, OpenCV's row-by-row order, with
        the first corner the one nearest the image origin of the two ends of the grid (so that
        two views of one board agree on the order).
    method : str
        ``"sector"`` or ``"classic"``: which detector found it.

    Raises
    ------
    BoardNotFound
        When neither detector finds the whole grid.
    """
    grey = to_grey_u8(image)
    cols, rows = pattern
    flags = cv2.CALIB_CB_NORMALIZE_IMAGE | cv2.CALIB_CB_EXHAUSTIVE | cv2.CALIB_CB_ACCURACY
    ok, found = cv2.findChessboardCornersSB(grey, (cols, rows), flags=flags)
    method = "sector"
    if not ok:
        big = cv2.resize(grey, None, fx=upsample, fy=upsample, interpolation=cv2.INTER_CUBIC)
        ok, found = cv2.findChessboardCorners(big, (cols, rows), flags=cv2.CALIB_CB_ADAPTIVE_THRESH
                                              | cv2.CALIB_CB_NORMALIZE_IMAGE)
        if ok:
            crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
            found = cv2.cornerSubPix(big, found, (2 * upsample + 1, 2 * upsample + 1), (-1, -1), crit)
            # pixel centres: x_small = (x_big + 0.5) / s − 0.5
            found = (found.astype(np.float64) + 0.5) / upsample - 0.5
            method = "classic"
    if not ok:
        raise BoardNotFound(f"no {cols}×{rows} inner-corner checkerboard found in the {grey.shape[1]}×"
                            f"{grey.shape[0]} image (check the pattern counts inner corners and that the "
                            "whole board is in view)")
    corners = np.asarray(found, np.float64).reshape(-1, 2)
    if method == "sector":
        corners = refine_corners(grey, corners, pattern)
    if np.hypot(*corners[-1]) < np.hypot(*corners[0]):
        corners = corners[::-1].copy()  # a 180° relabelling of the same grid
    return corners, method


def refine_corners(grey: np.ndarray, corners: np.ndarray, pattern: tuple[int, int]) -> np.ndarray:
    """Refine ``(x, y)`` corners to the grey-level saddle point (``cornerSubPix``), window ≈ spacing / 3."""
    spacing = min(grid_spacing_px(corners, pattern))
    half = int(np.clip(round(spacing / 3), 2, 10)) if np.isfinite(spacing) else 3
    crit = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 100, 1e-4)
    out = cv2.cornerSubPix(grey, corners.astype(np.float32).reshape(-1, 1, 2), (half, half), (-1, -1), crit)
    return out.reshape(-1, 2).astype(np.float64)


def grid_spacing_px(corners: np.ndarray, pattern: tuple[int, int]) -> tuple[float, float]:
    """Mean corner-to-corner distance (px) along the grid's columns (x) and rows (y)."""
    cols, rows = pattern
    c = corners.reshape(rows, cols, 2)
    along_x = np.linalg.norm(np.diff(c, axis=1), axis=2).mean() if cols > 1 else np.nan
    along_y = np.linalg.norm(np.diff(c, axis=0), axis=2).mean() if rows > 1 else np.nan
    return float(along_x), float(along_y)
