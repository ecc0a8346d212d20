"""Kernel: resample a lenslet image so every lenslet centre falls on a regular integer grid.

The output, the *lenslet mosaic*, is a ``(n_rows·P, n_cols·P[, channel])`` image (``P`` =
``n_views``): lenslet ``(r, c)`` of the :class:`~lfgraph_plugins.lenslet.grid_model.GridModel`
owns the ``P × P`` cell ``[r·P, (r+1)·P) × [c·P, (c+1)·P)`` and its centre sits at cell pixel
``(h, h)``, ``h = (P − 1)/2`` (an integer for odd ``P``). Cell pixel ``(i, j)`` samples the raw at

    centre(r, c) + (j − h)·step_x·e_x + (i − h)·step_y·e_y

where ``e_x = (cos θ, sin θ)`` and ``e_y = (−sin θ, cos θ)`` are the grid's axes (θ = its
rotation) in raw ``(x, y)``. This is the rotation + scale of LFToolbox's
``LFDecodeLensletImageSimple`` (which scales the raw so the lenslet spacing becomes an even
integer ``S`` and keeps ``S − 1`` views after trimming): with the default step
``pitch_x / (n_views + 1)`` the two sample the same points. The hexagonal half-lenslet row shift
is absorbed here — every cell is centred on its own lenslet — so the mosaic is a rectangular
array of cells; :mod:`~lfgraph_plugins.decode.dehex` then corrects the *spatial* positions.

Unlike LFToolbox the step is the same along both grid axes (square angular samples), so no
"square s, t" resize is needed afterwards. One ``cv2.remap`` pass samples each image; it runs in
bands of lenslet rows so the coordinate maps stay small. :func:`resample_views` takes the same
samples laid out view by view (the slicing fused into the pass), for speed.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

from lfgraph_plugins.lenslet.grid_model import GridModel

INTERPOLATION = {"nearest": cv2.INTER_NEAREST, "linear": cv2.INTER_LINEAR, "cubic": cv2.INTER_CUBIC, "lanczos": cv2.INTER_LANCZOS4}
#: Lenslet rows resampled per ``cv2.remap`` call (bounds the map memory to ~10 MB per band).
BAND_ROWS = 16
#: ``cv2.remap`` works in fixed point internally and addresses at most ±32767 pixels.
_MAX_FIXED = 32767


def view_steps(grid: GridModel, *, n_views: int, view_step: float | None = None) -> tuple[float, float]:
    """Raw-pixel distance between adjacent views along the grid's y and x axes.

    Parameters
    ----------
    grid : GridModel
        The lenslet grid.
    n_views : int, keyword-only
        Views per angular axis.
    view_step : float, keyword-only, optional
        Step along the grid x axis in raw pixels; default ``pitch_x / (n_views + 1)``
        (LFToolbox's sampling when ``n_views + 1`` is its even integer spacing).

    Returns
    -------
    (step_y, step_x) : tuple of float
        ``step_y = step_x · pitch_y / pitch_x`` on a square grid and
        ``step_x · pitch_y / (pitch_x·√3/2)`` on a hexagonal one, i.e. equal steps unless the
        grid is stretched (non-square sensor pixels).
    """
    if n_views < 1:
        raise ValueError(f"n_views must be ≥ 1, got {n_views}")
    step_x = grid.pitch_x / (n_views + 1) if view_step is None else float(view_step)
    if not step_x > 0:
        raise ValueError(f"view_step must be positive, got {view_step}")
    nominal_y = grid.pitch_x * (math.sqrt(3) / 2 if grid.kind == "hex" else 1.0)
    return step_x * grid.pitch_y / nominal_y, step_x


def _offsets(grid: GridModel, n_views: int, steps: tuple[float, float]) -> tuple[np.ndarray, ...]:
    """float32 raw-pixel offsets ``(dx_i, dy_i, dx_j, dy_j)`` of cell row ``i`` / column ``j``."""
    p = int(n_views)
    step_y, step_x = steps
    cos, sin = math.cos(grid.rotation), math.sin(grid.rotation)
    off = np.arange(p, dtype=np.float64) - (p - 1) / 2.0
    return tuple(a.astype(np.float32) for a in (-sin * step_y * off, cos * step_y * off, cos * step_x * off, sin * step_x * off))


def _rows(grid: GridModel, rows: tuple[int, int] | None) -> tuple[int, int]:
    r0, r1 = (0, grid.n_rows) if rows is None else (int(rows[0]), int(rows[1]))
    if not 0 <= r0 < r1 <= grid.n_rows:
        raise ValueError(f"lenslet rows [{r0}, {r1}) outside the grid's {grid.n_rows} rows")
    return r0, r1


def _band_centres(grid: GridModel, r0: int, r1: int) -> np.ndarray:
    """float32 ``grid.centres()[r0:r1]``, computed for those rows only (same arithmetic)."""
    return grid.centre_at(np.arange(r0, r1)[:, None], np.arange(grid.n_cols)[None, :]).astype(np.float32)


def lenslet_maps(
    grid: GridModel,
    *,
    n_views: int,
    steps: tuple[float, float],
    rows: tuple[int, int] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The float32 raw ``(map_x, map_y)`` of the lenslet mosaic of lenslet ``rows``:
    two ``((r1 − r0)·P, n_cols·P)`` arrays with axes ``(r, i, c, j)`` (module docstring)."""
    r0, r1 = _rows(grid, rows)
    p = int(n_views)
    centres = _band_centres(grid, r0, r1)  # (nb, n_cols, 2) as (y, x)
    dx_i, dy_i, dx_j, dy_j = _offsets(grid, p, steps)
    nb, nc = centres.shape[:2]
    maps = []
    for cen, d_i, d_j in ((centres[..., 1], dx_i, dx_j), (centres[..., 0], dy_i, dy_j)):
        m = np.empty((nb, p, nc, p), dtype=np.float32)
        d_ij = d_i[:, None] + d_j[None, :]  # same float32 rounding as view_maps
        np.add(cen[:, None, :, None], d_ij[None, :, None, :], out=m)
        maps.append(m.reshape(nb * p, nc * p))
    return maps[0], maps[1]


def view_maps(
    grid: GridModel,
    *,
    n_views: int,
    steps: tuple[float, float],
    views: np.ndarray,
    rows: tuple[int, int] | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """The float32 raw ``(map_x, map_y)`` of the listed views: ``(len(views)·nb, n_cols)`` each,
    view ``k`` = cell ``views[k] = (i, j)`` of every lenslet of ``rows``."""
    r0, r1 = _rows(grid, rows)
    views = np.asarray(views, dtype=np.int64).reshape(-1, 2)
    centres = _band_centres(grid, r0, r1)
    dx_i, dy_i, dx_j, dy_j = _offsets(grid, int(n_views), steps)
    i, j = views[:, 0], views[:, 1]
    mx = centres[None, :, :, 1] + (dx_i[i] + dx_j[j])[:, None, None]
    my = centres[None, :, :, 0] + (dy_i[i] + dy_j[j])[:, None, None]
    return mx.reshape(-1, centres.shape[1]), my.reshape(-1, centres.shape[1])


def _check_image(image: np.ndarray, interpolation: str) -> np.ndarray:
    image = np.asarray(image)
    if image.ndim not in (2, 3) or (image.ndim == 3 and image.shape[2] > 4):
        raise ValueError(f"expected a (y, x) or (y, x, ≤4 channels) image, got shape {image.shape}")
    if max(image.shape[:2]) > _MAX_FIXED:
        raise ValueError(f"image {image.shape[0]}×{image.shape[1]} exceeds OpenCV's remap limit of {_MAX_FIXED} px")
    if interpolation not in INTERPOLATION:
        raise ValueError(f"unknown interpolation {interpolation!r}: expected one of {', '.join(INTERPOLATION)}")
    if image.dtype not in (np.uint8, np.uint16, np.float32):
        image = image.astype(np.float32)
    return np.ascontiguousarray(image)


def _remap_into(image, map_x, map_y, flag, out):
    res = cv2.remap(image, map_x, map_y, flag, dst=out, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
    if not np.shares_memory(res, out):  # OpenCV reallocated: copy back
        out[...] = res.reshape(out.shape)


def resample_lenslets(
    image: np.ndarray,
    *,
    grid: GridModel,
    n_views: int,
    steps: tuple[float, float] | None = None,
    rows: tuple[int, int] | None = None,
    interpolation: str = "linear",
    out: np.ndarray | None = None,
    band_rows: int = BAND_ROWS,
) -> np.ndarray:
    """Resample a (demosaiced, devignetted) lenslet image into the lenslet mosaic.

    Parameters
    ----------
    image : numpy.ndarray
        ``(y, x)`` or ``(y, x, channel)`` raw-geometry image (≤ 4 channels; uint8, uint16 or
        float32).
    grid : GridModel, keyword-only
        Lenslet grid in ``image``'s pixel coordinates.
    n_views : int, keyword-only
        Cell size ``P`` (views per angular axis).
    steps : (float, float), keyword-only, optional
        ``(step_y, step_x)`` raw pixels per view; default :func:`view_steps`.
    rows : (int, int), keyword-only, optional
        Half-open range of lenslet rows to produce (default all).
    interpolation : str, keyword-only
        ``"linear"`` (default), ``"cubic"``, ``"lanczos"`` or ``"nearest"``.
    out : numpy.ndarray, keyword-only, optional
        C-contiguous destination of the mosaic's shape and ``image``'s dtype.
    band_rows : int, keyword-only
        Lenslet rows per ``cv2.remap`` call.

    Returns
    -------
    numpy.ndarray
        ``((r1 − r0)·P, n_cols·P[, channel])`` mosaic, ``image``'s dtype, lenslet centres on
        the integer cell centres; samples outside the image are 0.
    """
    image = _check_image(image, interpolation)
    steps = view_steps(grid, n_views=n_views) if steps is None else steps
    p = int(n_views)
    r0, r1 = _rows(grid, rows)
    shape = ((r1 - r0) * p, grid.n_cols * p) + image.shape[2:]
    out = _destination(out, shape, image.dtype)
    band = max(1, int(band_rows))
    for b0 in range(r0, r1, band):
        b1 = min(r1, b0 + band)
        map_x, map_y = lenslet_maps(grid, n_views=p, steps=steps, rows=(b0, b1))
        _remap_into(image, map_x, map_y, INTERPOLATION[interpolation], out[(b0 - r0) * p : (b1 - r0) * p])
    return out


def resample_views(
    image: np.ndarray,
    *,
    grid: GridModel,
    n_views: int,
    views: np.ndarray,
    steps: tuple[float, float] | None = None,
    rows: tuple[int, int] | None = None,
    interpolation: str = "linear",
    out: np.ndarray | None = None,
) -> np.ndarray:
    """The same samples as :func:`resample_lenslets`, laid out as whole views (slicing fused in).

    ``views`` lists cells ``(i, j)`` (``u`` and ``v`` indices); the result is
    ``(len(views), r1 − r0, n_cols[, channel])``: ``out[k]`` equals
    ``slice_lenslets(resample_lenslets(...))[i, j]``, each view C-contiguous. One ``cv2.remap``
    call; what :func:`~lfgraph_plugins.decode.pipeline.decode_lenslet` uses, band by band, so
    views outside the aperture are never sampled.
    """
    image = _check_image(image, interpolation)
    steps = view_steps(grid, n_views=n_views) if steps is None else steps
    r0, r1 = _rows(grid, rows)
    views = np.asarray(views, dtype=np.int64).reshape(-1, 2)
    if views.size and (views.min() < 0 or views.max() >= n_views):
        raise ValueError(f"view indices must lie in [0, {n_views}), got {views.min()} … {views.max()}")
    shape = (len(views), r1 - r0, grid.n_cols) + image.shape[2:]
    out = _destination(out, shape, image.dtype)
    if len(views):
        map_x, map_y = view_maps(grid, n_views=n_views, steps=steps, views=views, rows=(r0, r1))
        _remap_into(image, map_x, map_y, INTERPOLATION[interpolation], out.reshape((-1,) + shape[2:]))
    return out


def _destination(out: np.ndarray | None, shape: tuple[int, ...], dtype) -> np.ndarray:
    if out is None:
        return np.empty(shape, dtype=dtype)
    if out.shape != shape or out.dtype != dtype or not out.flags.c_contiguous:
        raise ValueError(f"out must be a C-contiguous {np.dtype(dtype)} array of shape {shape}, got {out.dtype} {out.shape}")
    return out
