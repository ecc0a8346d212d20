"""Kernel helpers: turn an images dataset and its ROIs into ``(roi, y, x, channel)`` arrays.

An *images dataset* holds either

* ``refocused`` with dims ``(roi, y, x, channel)`` — one full image per ROI, refocused at that
  ROI's α (the α-search output), or
* ``image`` with dims ``(y, x, channel)`` — one image scored at every ROI.

ROI windows ``[y0, y1, x0, x1]`` (half-open) are looked up by name in, first to last: the
variable's attr ``rois``, the dataset's attr ``rois``, a variable ``roi_bounds(roi, bound)``
(as the α search writes), then the capture metadata ``rois``. An
attr may be a mapping ``{name: [y0, y1, x0, x1]}``, its JSON text, or a list of
``[name, [y0, y1, x0, x1]]`` pairs.
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from typing import Any, Mapping

import numpy as np
import xarray as xr

from lfgraph.model import IMAGE_DIMS
from lfgraph.params import check_roi

REFOCUSED_VAR = "refocused"
IMAGE_VAR = "image"
REFOCUSED_DIMS = ("roi",) + IMAGE_DIMS
#: Name of the single window used when an ``image`` comes with no ROIs at all.
FULL = "full"


@dataclass(frozen=True)
class RoiImages:
    """Images of one input, one per ROI, and the ROI windows.

    Attributes
    ----------
    names : tuple of str
        ROI names (the ``roi`` coordinate).
    images : numpy.ndarray
        float32 ``(roi, y, x, channel)``; for an ``image`` input a broadcast view.
    windows : dict
        ROI name → ``[y0, y1, x0, x1]``.
    variable : str
        The variable the images came from.
    channels : tuple of str
        Channel labels.
    """

    names: tuple[str, ...]
    images: np.ndarray
    windows: dict[str, list[int]]
    variable: str
    channels: tuple[str, ...]

    def window(self, i: int) -> np.ndarray:
        """Return image ``i`` cropped to its ROI window."""
        y0, y1, x0, x1 = self.windows[self.names[i]]
        return self.images[i, y0:y1, x0:x1]


def parse_rois(value: Any, *, what: str) -> dict[str, list[int]]:
    """Return ``{name: [y0, y1, x0, x1]}`` from a mapping, JSON text or list of pairs."""
    if value is None:
        return {}
    if isinstance(value, str):
        try:
            value = json.loads(value)
        except json.JSONDecodeError as exc:
            raise ValueError(f"{what}: 'rois' is not valid JSON ({exc})") from None
    if isinstance(value, Mapping):
        items = list(value.items())
    elif isinstance(value, (list, tuple)):
        items = list(value)
    else:
        raise ValueError(f"{what}: 'rois' must map names to [y0, y1, x0, x1], got {type(value).__name__}")
    out: dict[str, list[int]] = {}
    for item in items:
        try:
            name, box = item
            box = [int(c) for c in box]
        except (TypeError, ValueError):
            raise ValueError(f"{what}: bad 'rois' entry {item!r} (need name → [y0, y1, x0, x1])") from None
        if len(box) != 4:
            raise ValueError(f"{what}: ROI {name!r} = {box} must have 4 bounds [y0, y1, x0, x1]")
        out[str(name)] = box
    return out


def image_variable(ds: xr.Dataset, what: str) -> str:
    """The images variable of an input: ``refocused`` if present, else ``image``."""
    for var in (REFOCUSED_VAR, IMAGE_VAR):
        if var in ds:
            return var
    raise ValueError(
        f"{what}: no variable {REFOCUSED_VAR!r} (roi, y, x, channel) or {IMAGE_VAR!r} (y, x, channel) "
        f"(has {sorted(ds.data_vars)})"
    )


def _sources(ds: xr.Dataset, var: str, what: str, metadata, fallback) -> list[tuple[str, dict[str, list[int]]]]:
    da = ds[var]
    bounds = {}
    if "roi_bounds" in ds and tuple(ds["roi_bounds"].dims) == ("roi", "bound") and "roi" in ds.coords:
        rb = ds["roi_bounds"]
        if "bound" in rb.coords and {str(b) for b in rb["bound"].values} == {"y0", "y1", "x0", "x1"}:
            rb = rb.sel(bound=["y0", "y1", "x0", "x1"])
        bounds = {str(n): [int(c) for c in b] for n, b in zip(ds["roi"].values, rb.values)}
    return [
        (f"{what} {var}.attrs['rois']", parse_rois(da.attrs.get("rois"), what=what)),
        (f"{what} attrs['rois']", parse_rois(ds.attrs.get("rois"), what=what)),
        (f"{what} 'roi_bounds'", bounds),
        ("the other input", dict(fallback or {})),
        ("capture metadata 'rois'", parse_rois((metadata or {}).get("rois"), what="capture metadata")),
    ]


def known_rois(ds: xr.Dataset, *, what: str) -> dict[str, list[int]]:
    """All ROI windows an input knows of (its attrs and ``roi_bounds``; not the metadata)."""
    known: dict[str, list[int]] = {}
    for _, rois in reversed(_sources(ds, image_variable(ds, what), what, None, None)):
        known.update(rois)
    return known


def roi_images(
    ds: xr.Dataset,
    *,
    what: str,
    metadata: Mapping[str, Any] | None = None,
    fallback: Mapping[str, list[int]] | None = None,
) -> RoiImages:
    """Collect one input's images and ROI windows (see the module docstring).

    Parameters
    ----------
    ds : xarray.Dataset
        The input dataset.
    what : str, keyword-only
        The input's name, used in messages (``"input 'images'"``).
    metadata : mapping, keyword-only, optional
        The capture metadata (``ctx.metadata``); its ``rois`` is the last place looked.
    fallback : mapping, keyword-only, optional
        Windows known from another input (looked up before the metadata).

    Returns
    -------
    RoiImages

    Raises
    ------
    ValueError
        When the variable is missing or mis-shaped, a ROI has no window, or a window leaves
        the image.
    """
    var = image_variable(ds, what)
    da = ds[var]
    sources = _sources(ds, var, what, metadata, fallback)
    known: dict[str, list[int]] = {}
    for _, rois in reversed(sources):
        known.update(rois)

    if var == REFOCUSED_VAR:
        if tuple(da.dims) != REFOCUSED_DIMS:
            raise ValueError(f"{what}: {var!r} has dims {da.dims}, expected {REFOCUSED_DIMS}")
        images = np.asarray(da.values, dtype=np.float32)
        if "roi" in da.coords:
            names = tuple(str(n) for n in da["roi"].values)
        else:
            first = next((r for _, r in sources if r), {})
            if len(first) != images.shape[0]:
                raise ValueError(
                    f"{what}: {var!r} has {images.shape[0]} ROI images but no 'roi' coordinate "
                    f"and {len(first)} known ROIs to name them"
                )
            names = tuple(first)
    else:
        if tuple(da.dims) != IMAGE_DIMS:
            raise ValueError(f"{what}: {var!r} has dims {da.dims}, expected {IMAGE_DIMS}")
        image = np.asarray(da.values, dtype=np.float32)
        first = next((r for _, r in sources if r), {})
        names = tuple(first) if first else (FULL,)
        if not first:
            known = {FULL: [0, image.shape[0], 0, image.shape[1]]}
        images = np.broadcast_to(image, (len(names),) + image.shape)

    shape = images.shape[1:3]
    windows: dict[str, list[int]] = {}
    for name in names:
        if name not in known:
            where = "; ".join(f"{src}: {sorted(r) or 'none'}" for src, r in sources)
            raise ValueError(f"{what}: ROI {name!r} has no window ({where})")
        check_roi(name, known[name], shape)
        windows[name] = [int(c) for c in known[name]]
    channels = tuple(str(c) for c in da["channel"].values) if "channel" in da.coords else ()
    return RoiImages(names=names, images=images, windows=windows, variable=var, channels=channels)
