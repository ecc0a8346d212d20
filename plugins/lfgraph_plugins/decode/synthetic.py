"""Kernel: render synthetic lenslet images from a grid model, with known views (tests, benchmarks).

Every raw pixel is assigned to its nearest lenslet centre; its offset from that centre, in the
grid frame and in units of the decode's view step, is the continuous view coordinate
``(u, v)`` it records. The pixel's value is ``fn(u, v, lx, ly)`` where ``(lx, ly)`` is the
lenslet's grid-frame centre, times a disc mask of the micro-image. A decode with the same grid
and view step must therefore return ``fn(u, v, lx, ly)`` at every view sample — exactly for
functions that linear interpolation reproduces. A scene with disparity ``d`` (output pixels per
view) is ``fn = T(ly/p − d·u, lx/p − d·v)`` for a texture ``T`` and output pixel pitch ``p``.
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np

from lfgraph_plugins.lenslet.grid_model import GridModel

LensletFn = Callable[[np.ndarray, np.ndarray, np.ndarray, np.ndarray], np.ndarray]


def nearest_lenslet(grid: GridModel, y: np.ndarray, x: np.ndarray) -> tuple[np.ndarray, ...]:
    """Nearest lenslet ``(r, c)`` of raw points and their grid-frame offsets ``(dly, dlx)``.

    Returns ``(r, c, dly, dlx)``; ``r`` / ``c`` may fall outside the grid (callers mask them).
    """
    cos, sin = math.cos(grid.rotation), math.sin(grid.rotation)
    xs = np.asarray(x, dtype=np.float64) - grid.offset_x
    ys = np.asarray(y, dtype=np.float64) - grid.offset_y
    lx = cos * xs + sin * ys
    ly = -sin * xs + cos * ys
    best = None
    r_base = np.floor(ly / grid.pitch_y)
    for dr in (0.0, 1.0):
        r = r_base + dr
        shift = np.where(np.mod(r, 2) == 1, grid.hex_shift, 0.0)
        c = np.round(lx / grid.pitch_x - shift)
        dlx = lx - (c + shift) * grid.pitch_x
        dly = ly - r * grid.pitch_y
        d2 = dlx * dlx + dly * dly
        if best is None:
            best = [r, c, dly, dlx, d2]
        else:
            closer = d2 < best[4]
            for k, val in enumerate((r, c, dly, dlx, d2)):
                best[k] = np.where(closer, val, best[k])
    r, c, dly, dlx, _ = best
    return r.astype(np.int64), c.astype(np.int64), dly, dlx


def render_lenslet_image(
    grid: GridModel,
    *,
    shape: tuple[int, int],
    steps: tuple[float, float],
    fn: LensletFn,
    radius: float | None = None,
    rows_per_chunk: int = 256,
) -> np.ndarray:
    """Render a float32 ``shape`` lenslet image (see the module docstring).

    Parameters
    ----------
    grid : GridModel
        The lenslet grid.
    shape : (int, int), keyword-only
        Raw image size.
    steps : (float, float), keyword-only
        ``(step_y, step_x)`` raw pixels per view (as :func:`~lfgraph_plugins.decode.resample.view_steps`).
    fn : callable, keyword-only
        ``fn(u, v, lx, ly)``: value at continuous view coordinates ``(u, v)`` of the lenslet
        whose grid-frame centre is ``(lx, ly)`` (all float64 arrays of one shape).
    radius : float, keyword-only, optional
        Micro-image disc radius in raw pixels (default half the x pitch); 0 outside.
    rows_per_chunk : int, keyword-only
        Raw rows rendered at a time (memory bound).

    Returns
    -------
    numpy.ndarray
    """
    ny, nx = shape
    radius = grid.pitch_x / 2 if radius is None else float(radius)
    out = np.zeros(shape, dtype=np.float32)
    xs = np.arange(nx, dtype=np.float64)[None, :]
    for y0 in range(0, ny, rows_per_chunk):
        y1 = min(ny, y0 + rows_per_chunk)
        ys = np.arange(y0, y1, dtype=np.float64)[:, None]
        r, c, dly, dlx = nearest_lenslet(grid, np.broadcast_to(ys, (y1 - y0, nx)), np.broadcast_to(xs, (y1 - y0, nx)))
        shift = np.where(r % 2 == 1, grid.hex_shift, 0.0)
        val = fn(dly / steps[0], dlx / steps[1], (c + shift) * grid.pitch_x, r * grid.pitch_y * np.ones_like(dlx))
        inside = (dlx * dlx + dly * dly <= radius * radius) & (r >= 0) & (r < grid.n_rows) & (c >= 0) & (c < grid.n_cols)
        out[y0:y1] = np.where(inside, val, 0.0)
    return out
