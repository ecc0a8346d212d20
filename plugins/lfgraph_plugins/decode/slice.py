"""Kernel: slice the lenslet mosaic into sub-aperture views and build the aperture weight.

The mosaic from :func:`~lfgraph_plugins.decode.resample.resample_lenslets` is
``(n_rows·P, n_cols·P[, channel])``; reshaped it is ``(lens_row, py, lens_col, px, channel)``
and transposed it is the light field ``lf(u, v, y, x, channel)`` of :mod:`lfgraph.model`:

* ``u`` = ``py`` − h, the sample row **top → bottom within the micro-image** (raw image
  orientation, grid frame); ``v`` = ``px`` − h the column, left → right. The coordinates are
  :func:`lfgraph.model.view_offsets` (``−7 … 7`` for 15 views).
* ``y`` = lenslet row, ``x`` = lenslet column (before de-hexing).

Plenoptic 1.0 sign: a micro-lens images the main-lens aperture **inverted**, so the view at
micro-image offset ``u`` (top) looks through the **bottom** of the main aperture. lfgraph keeps
the micro-image order (as LFToolbox does), so a scene point nearer than the captured focal plane
moves by ``d < 0`` output pixels per unit view offset (sharp at α = d < 0) and a point farther
away has α > 0. See the package docstring.
"""

from __future__ import annotations

import numpy as np

from lfgraph.model import view_offsets


def slice_lenslets(mosaic: np.ndarray, *, n_views: int) -> np.ndarray:
    """Return the ``(u, v, y, x, channel)`` view of a lenslet mosaic (no copy).

    Parameters
    ----------
    mosaic : numpy.ndarray
        ``(n_rows·P, n_cols·P)`` or ``(n_rows·P, n_cols·P, channel)`` array.
    n_views : int, keyword-only
        Cell size ``P``.

    Returns
    -------
    numpy.ndarray
        A strided view of shape ``(P, P, n_rows, n_cols, channel)`` (``channel`` = 1 for a 2-D
        mosaic).
    """
    mosaic = np.asarray(mosaic)
    p = int(n_views)
    if mosaic.ndim == 2:
        mosaic = mosaic[..., None]
    if mosaic.ndim != 3 or mosaic.shape[0] % p or mosaic.shape[1] % p:
        raise ValueError(f"mosaic of shape {mosaic.shape} is not a grid of {p}×{p} cells")
    nr, nc, ch = mosaic.shape[0] // p, mosaic.shape[1] // p, mosaic.shape[2]
    return mosaic.reshape(nr, p, nc, p, ch).transpose(1, 3, 0, 2, 4)


def aperture_mask(n_views: int, *, radius: float | None = None, aspect: float = 1.0) -> np.ndarray:
    """Circular aperture mask over the views: 1 where ``(u·aspect)² + v² < radius²``, else 0.

    Parameters
    ----------
    n_views : int
        Views per axis.
    radius : float, keyword-only, optional
        Radius in view-offset units; default ``(n_views + 1)/2`` — LFToolbox's mask
        ``R < spacing/2`` for its ``spacing = n_views + 1`` (it removes 8 views in each corner of
        15 × 15, 32 in all). ``numpy.inf`` keeps every view.
    aspect : float, keyword-only
        Ratio of the u to the v sample step (1 for square angular samples).

    Returns
    -------
    numpy.ndarray
        float32 ``(u, v)`` array of 0 / 1.
    """
    r = (n_views + 1) / 2.0 if radius is None else float(radius)
    if not r > 0:
        raise ValueError(f"aperture radius must be positive, got {radius}")
    off = view_offsets(n_views)
    rr = (off[:, None] * aspect) ** 2 + off[None, :] ** 2
    return (rr < r * r).astype(np.float32)
