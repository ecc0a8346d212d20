"""Kernel: select views by view-offset coordinate and crop pixels."""

from __future__ import annotations

import numpy as np
import xarray as xr

from lfgraph.model import view_offsets


def select_views(
    ds: xr.Dataset,
    *,
    u: tuple[float, float] | None = None,
    v: tuple[float, float] | None = None,
    crop: tuple[int, int, int, int] | None = None,
) -> xr.Dataset:
    """Keep views with ``u0 ≤ u ≤ u1`` and ``v0 ≤ v ≤ v1`` and crop pixels ``[y0:y1, x0:x1]``.

    Parameters
    ----------
    ds : xarray.Dataset
        A light field (``lf`` with dims ``u, v, y, x, channel``).
    u, v : (float, float), keyword-only, optional
        Inclusive view-offset ranges; ``None`` keeps all.
    crop : (y0, y1, x0, x1), keyword-only, optional
        Half-open pixel ranges.

    Returns
    -------
    xarray.Dataset
        The selection, with ``u``/``v`` re-centred when the kept block is off-centre.

    Raises
    ------
    ValueError
        When the selection is empty or the crop leaves the image.
    """
    out = ds
    for dim, rng in (("u", u), ("v", v)):
        if rng is None:
            continue
        lo, hi = rng
        coords = out[dim].values
        keep = (coords >= lo - 1e-9) & (coords <= hi + 1e-9)
        if not keep.any():
            raise ValueError(f"no view has {lo} ≤ {dim} ≤ {hi} (the light field has {dim} = {coords.min():g} … {coords.max():g})")
        idx = np.flatnonzero(keep)
        contiguous = idx[-1] - idx[0] + 1 == idx.size  # a slice keeps numpy data a view (no copy)
        out = out.isel({dim: slice(int(idx[0]), int(idx[-1]) + 1) if contiguous else idx})
        offsets = view_offsets(out.sizes[dim])
        if not np.allclose(out[dim].values, offsets):
            out = out.assign_coords({dim: offsets})
    if crop is not None:
        y0, y1, x0, x1 = crop
        ny, nx = out.sizes["y"], out.sizes["x"]
        if not (0 <= y0 < y1 <= ny and 0 <= x0 < x1 <= nx):
            raise ValueError(f"crop [{y0}, {y1}, {x0}, {x1}] leaves the {ny}×{nx} views")
        out = out.isel(y=slice(y0, y1), x=slice(x0, x1))
        out = out.assign_coords(y=np.arange(y1 - y0), x=np.arange(x1 - x0))
    return out
