"""Kernel: de-hexing and pixel squaring of the spatial axes, by 1-D interpolation along rows.

After slicing, view pixel ``(y, x)`` is lenslet ``(r, c) = (y, x)``, whose grid-frame position
is ``lx = (c + s_r)·pitch_x``, ``ly = r·pitch_y`` (``s_r`` = ``hex_shift`` on odd rows, 0 on even
ones; see :class:`~lfgraph_plugins.lenslet.grid_model.GridModel`). Two things are wrong with that
spatial sampling on a hexagonal grid:

* the odd rows are offset by half a lenslet (``hex_shift``), and
* rows are ``pitch_y = pitch_x·√3/2`` apart while columns are ``pitch_x`` apart: the pixels are
  wider than tall.

Both are fixed in one 1-D linear (or cubic) interpolation along each row, sampling output column
``k`` at lenslet-column position ``x_k = k / x_scale`` (``x_scale = pitch_x / pitch_y``, ``2/√3``
on a regular hex grid), i.e. at source index ``x_k − s_r``. Output pixel ``(y, k)`` then sits at
grid-frame ``(lx, ly) = (k·pitch_y, y·pitch_y)``: square pixels of side ``pitch_y``. The width
grows from ``n_cols`` to ``ceil(n_cols·x_scale)`` (541 → 625 lenslet columns for the Lytro
Illum, as LFToolbox); samples past the last column replicate the border.
"""

from __future__ import annotations

import math

import cv2
import numpy as np

_INTERP = {"linear": cv2.INTER_LINEAR, "cubic": cv2.INTER_CUBIC}


def output_width(n_cols: int, *, x_scale: float) -> int:
    """Number of output columns: ``ceil(n_cols · x_scale)`` (tolerant to rounding noise)."""
    return max(1, int(math.ceil(n_cols * x_scale - 1e-6)))


def dehex_maps(
    n_rows: int,
    n_cols: int,
    *,
    hex_shift: float,
    x_scale: float,
    first_row: int = 0,
    n_out: int | None = None,
) -> tuple[np.ndarray, np.ndarray]:
    """``cv2.remap`` maps ``(map_x, map_y)``, each ``(n_rows, n_out)`` float32, for one view.

    ``first_row`` is the absolute lenslet row of the first row (its parity decides which rows
    are shifted).
    """
    if not x_scale > 0:
        raise ValueError(f"x_scale must be positive, got {x_scale}")
    n_out = output_width(n_cols, x_scale=x_scale) if n_out is None else int(n_out)
    xk = np.arange(n_out, dtype=np.float64) / x_scale
    parity = (np.arange(n_rows) + first_row) % 2 == 1
    shift = np.where(parity, hex_shift, 0.0)[:, None]
    map_x = (xk[None, :] - shift).astype(np.float32)
    map_y = np.broadcast_to(np.arange(n_rows, dtype=np.float32)[:, None], map_x.shape).copy()
    return map_x, map_y


def dehex(
    views: np.ndarray,
    *,
    hex_shift: float,
    x_scale: float,
    first_row: int = 0,
    n_out: int | None = None,
    scale: float = 1.0,
    interpolation: str = "linear",
    out: np.ndarray | None = None,
    skip: np.ndarray | None = None,
) -> np.ndarray:
    """De-hex and square the spatial pixels of every view.

    Parameters
    ----------
    views : numpy.ndarray
        ``(..., y, x, channel)`` views (e.g. ``(u, v, y, x, channel)``, possibly a strided
        :func:`~lfgraph_plugins.decode.slice.slice_lenslets` view of uint16 or float32 data),
        ≤ 4 channels.
    hex_shift : float, keyword-only
        Odd-row offset in lenslet columns (±0.5; 0 for a square grid).
    x_scale : float, keyword-only
        Output columns per lenslet column, ``pitch_x / pitch_y`` (1 keeps the width).
    first_row : int, keyword-only
        Absolute lenslet row of ``y = 0`` (for processing bands of rows).
    n_out : int, keyword-only, optional
        Output width; default :func:`output_width`.
    scale : float, keyword-only
        Factor applied while converting to float32 (``1/65535`` for 16-bit data).
    interpolation : str, keyword-only
        ``"linear"`` (default, as LFToolbox's ``interp1``) or ``"cubic"``.
    out : numpy.ndarray, keyword-only, optional
        float32 destination ``(..., y, n_out, channel)``; each ``out[i]`` for a leading index
        should be C-contiguous (e.g. a row band ``lf[:, :, r0:r1]`` of a full light field).
    skip : numpy.ndarray, keyword-only, optional
        Boolean array of the leading shape: views to leave untouched in ``out`` (e.g. those
        outside the aperture mask).

    Returns
    -------
    numpy.ndarray
        float32 ``(..., y, n_out, channel)``.
    """
    views = np.asarray(views)
    if views.ndim < 3 or views.shape[-1] > 4:
        raise ValueError(f"expected (..., y, x, channel ≤ 4) views, got shape {views.shape}")
    if interpolation not in _INTERP:
        raise ValueError(f"unknown interpolation {interpolation!r}: expected 'linear' or 'cubic'")
    ny, nx, ch = views.shape[-3:]
    map_x, map_y = dehex_maps(ny, nx, hex_shift=hex_shift, x_scale=x_scale, first_row=first_row, n_out=n_out)
    lead = views.shape[:-3]
    shape = lead + (ny, map_x.shape[1], ch)
    if out is None:
        out = np.empty(shape, dtype=np.float32)
    elif out.shape != shape or out.dtype != np.float32:
        raise ValueError(f"out must be float32 of shape {shape}, got {out.dtype} {out.shape}")
    if skip is not None and np.shape(skip) != lead:
        raise ValueError(f"skip mask shape {np.shape(skip)} does not match the leading view shape {lead}")
    src = np.empty((ny, nx, ch), dtype=np.float32)
    for idx in np.ndindex(*lead):
        if skip is not None and skip[idx]:
            continue
        view = views[idx]
        if not (scale == 1.0 and view.dtype == np.float32 and view.strides[-1] == 4 and view.strides[-2] == 4 * ch):
            np.multiply(view, np.float32(scale), out=src, casting="unsafe")
            view = src
        dehex_view(view, map_x=map_x, map_y=map_y, out=out[idx], interpolation=interpolation)
    return out


def dehex_view(view: np.ndarray, *, map_x: np.ndarray, map_y: np.ndarray, out: np.ndarray, interpolation: str = "linear") -> None:
    """De-hex one float32 ``(y, x, channel)`` view into ``out`` ``(y, n_out, channel)`` with
    :func:`dehex_maps` maps (``view`` may be row-strided; ``out`` is written in place)."""
    flag = _INTERP[interpolation]
    img = view[..., 0] if view.shape[-1] == 1 else view
    target = out[..., 0] if out.shape[-1] == 1 else out
    if target.flags.c_contiguous:
        res = cv2.remap(img, map_x, map_y, flag, dst=target, borderMode=cv2.BORDER_REPLICATE)
        if not np.shares_memory(res, target):
            target[...] = res.reshape(target.shape)
    else:
        target[...] = cv2.remap(img, map_x, map_y, flag, borderMode=cv2.BORDER_REPLICATE).reshape(target.shape)
