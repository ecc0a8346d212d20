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
        Starting with ``what`` (e.g. "input 'search' of capture 'x'") when there is none, or
        when a ROI has no α (its search status is flat / ambiguous), naming the ROI and reason.
    """
    if search is None or "alpha_refined" not in search:
        raise ValueError(f"{what} has no 'alpha_refined' (connect an alpha-search node)")
    alphas = np.asarray(search["alpha_refined"].values, np.float64)
    missing = [i for i, a in enumerate(alphas) if not np.isfinite(a)]
    if missing:
        names = [str(n) for n in search["roi"].values]
        why = [f"{names[i]!r} ({_status(search, i)})" for i in missing]
        raise ValueError(f"{what}: no α for ROI {', '.join(why)}; a per-ROI stage needs an α for every "
                         "ROI — give the ROI texture or leave it out of 'rois'")
    return alphas


def _status(search: xr.Dataset, i: int) -> str:
    if "status" in search and "status_reason" in search:
        return f"{search['status'].values[i]}: {search['status_reason'].values[i]}"
    return "alpha_refined is NaN"


#: Per-ROI metric distances an alpha-search writes when it has a depth calibration.
DISTANCE_VARS = ("distance_mm", "distance_std_mm", "interval_from_mm", "interval_to_mm")


def per_roi_images(lf: xr.Dataset, search: xr.Dataset, images, alphas, *, attrs: dict) -> xr.Dataset:
    """A ``refocused(roi, y, x, channel)`` + ``alpha(roi)`` dataset on ``lf``'s pixel grid, with
    the search's ROIs in attrs (what ``biqa`` and ``fr-iqa`` read); a search given a depth
    calibration passes on its per-ROI ``distance_mm`` (and std, interval)."""
    metric = {k: (("roi",), search[k].values) for k in DISTANCE_VARS if k in search}
    return xr.Dataset(
        {"refocused": (("roi",) + IMAGE_DIMS, np.asarray(np.stack(images), np.float32)),
         "alpha": (("roi",), np.asarray(alphas, np.float64)), **metric},
        coords={"roi": search["roi"].values, "y": lf["y"].values, "x": lf["x"].values,
                "channel": lf["channel"].values},
        attrs={"rois": json_attr(search.attrs.get("rois", {})), **json_attr(attrs)})
