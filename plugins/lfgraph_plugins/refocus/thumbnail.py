"""Kernel: the thumbnail of a focal-stack store (``lfgraph inspect STORE --png``): the slice at
the α nearest 0 (the captured focal plane)."""

from __future__ import annotations

import numpy as np
import xarray as xr

from lfgraph.model import FOCAL_STACK_DIMS, FOCAL_STACK_VAR, LEGACY_FOCAL_STACK_VAR, centre_index_of_offsets
from lfgraph_plugins.views.thumbnail import display_rgb8


def focal_stack_thumbnail(ds: xr.Dataset) -> np.ndarray | None:
    """The focal-stack slice at the α nearest 0 as 8-bit RGB (clipped to [0, 1]); ``None`` when
    the store holds no focal stack ``(alpha, y, x, channel)``."""
    for name in (FOCAL_STACK_VAR, LEGACY_FOCAL_STACK_VAR):
        if name in ds.data_vars and tuple(ds[name].dims) == FOCAL_STACK_DIMS:
            index = centre_index_of_offsets(ds["alpha"].values)
            return display_rgb8(ds[name].isel(alpha=index).values)
    return None
