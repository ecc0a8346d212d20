"""Helpers for stages that work once per ROI of an ``alpha-search`` result."""

from __future__ import annotations

import numpy as np
import xarray as xr

from lfgraph.model import IMAGE_DIMS, json_attr


def refined_alphas(search: xr.Dataset | None, *, what: str) -> np.ndarray:
    """Each ROI's ``alpha_refined`` of an alpha-search result, as float64.

    Raises
    ------
    ValueError
        Starting with ``what`` (e.g. "input 'search' of capture 'x'") when there is none.
    """
    if search is None or "alpha_refined" not in search:
        raise ValueError(f"{what} has no 'alpha_refined' (connect an alpha-search node)")
    return np.asarray(search["alpha_refined"].values, np.float64)


def per_roi_images(lf: xr.Dataset, search: xr.Dataset, images, alphas, *, attrs: dict) -> xr.Dataset:
    """A ``refocused(roi, y, x, channel)`` + ``alpha(roi)`` dataset on ``lf``'s pixel grid, with
    the search's ROIs in attrs (what ``biqa`` and ``fr-iqa`` read)."""
    return xr.Dataset(
        {"refocused": (("roi",) + IMAGE_DIMS, np.asarray(np.stack(images), np.float32)),
         "alpha": (("roi",), np.asarray(alphas, np.float64))},
        coords={"roi": search["roi"].values, "y": lf["y"].values, "x": lf["x"].values,
                "channel": lf["channel"].values},
        attrs={"rois": json_attr(search.attrs.get("rois", {})), **json_attr(attrs)})
