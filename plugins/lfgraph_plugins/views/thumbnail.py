"""Kernel: the thumbnail of a light-field store (``lfgraph inspect STORE --png``): its centre view."""

from __future__ import annotations

import numpy as np
import xarray as xr

from lfgraph.model import LF_DIMS, LF_VAR, centre_view


def display_rgb8(image: np.ndarray) -> np.ndarray:
    """A ``(y, x, channel)`` image in [0, 1] as 8-bit RGB: clipped to [0, 1], ×255 rounded; one
    channel repeated three times.

    Parameters
    ----------
    image : numpy.ndarray
        ``(y, x, 1)`` or ``(y, x, 3)``; NaN becomes 0.

    Returns
    -------
    numpy.ndarray
        ``uint8`` of shape ``(y, x, 3)``.
    """
    image = np.nan_to_num(np.asarray(image, dtype=np.float32), nan=0.0)
    if image.ndim != 3 or image.shape[2] not in (1, 3):
        raise ValueError(f"need an image (y, x, 1) or (y, x, 3), got shape {image.shape}")
    out = np.round(np.clip(image, 0.0, 1.0) * 255.0).astype(np.uint8)
    return np.repeat(out, 3, axis=2) if out.shape[2] == 1 else out


def light_field_thumbnail(ds: xr.Dataset) -> np.ndarray | None:
    """The centre view (:func:`lfgraph.model.centre_view`) of a store's light field as 8-bit RGB;
    ``None`` when the store holds no light field ``lf (u, v, y, x, channel)``."""
    if LF_VAR not in ds.data_vars or tuple(ds[LF_VAR].dims) != LF_DIMS:
        return None
    iu, iv = centre_view(ds)
    return display_rgb8(ds[LF_VAR].isel(u=iu, v=iv).values)
