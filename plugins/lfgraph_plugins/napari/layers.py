"""lfgraph datasets as napari layer data (pure: no napari import, testable without Qt).

Each function returns napari's *LayerData* tuples ``(data, kwargs, layer_type)``:

* a light field ``lf`` → one image layer, axes ``u, v, y, x`` (RGB last), u/v sliders in view
  offsets (``scale`` 1, ``translate`` the first offset);
* a focal stack ``focal_stack`` (also the wide scene's depth images) → one image layer with an α
  slider whose world coordinate *is* α (``scale`` = the α step, ``translate`` = the first α) on a
  uniform grid, or the α index with the α values in the layer's metadata otherwise;
* an α map ``alpha_map`` → an image layer with a colormap, plus its ``confidence`` (or the wide
  scene's ``coverage``) as a second layer;
* ROIs (the ``rois`` attr, with α from a search's ``alpha_refined`` when given) → one shapes
  layer of rectangles with their names and α as features and text.
"""

from __future__ import annotations

import json
from typing import Any

import numpy as np
import xarray as xr

from lfgraph.model import ATTR_ROIS, FOCAL_STACK_VAR, LEGACY_FOCAL_STACK_VAR, LF_VAR

LayerData = tuple[Any, dict[str, Any], str]

#: Relative spread of α steps below which a grid counts as uniform (α becomes the slider's world axis).
UNIFORM_TOL = 1e-6


def _rgb(data: xr.DataArray) -> tuple[Any, bool]:
    """Image data with the channel axis last kept for RGB, dropped for one channel."""
    n = data.sizes["channel"]
    if n == 3:
        return data.data, True
    if n == 1:
        return data.isel(channel=0).data, False
    raise ValueError(f"{n} channels: napari shows 1 (grey) or 3 (RGB)")


def _attr(ds: xr.Dataset, key: str) -> Any:
    value = ds.attrs.get(key)
    if isinstance(value, str):
        try:
            return json.loads(value)
        except json.JSONDecodeError:
            return value
    return value


def light_field_layers(ds: xr.Dataset, *, name: str) -> list[LayerData]:
    """A light field as one image layer with u/v sliders (see the module docstring)."""
    lf = ds[LF_VAR]
    if tuple(lf.dims) != ("u", "v", "y", "x", "channel"):
        raise ValueError(f"{name}: 'lf' has dims {lf.dims}, need (u, v, y, x, channel)")
    data, rgb = _rgb(lf)
    u, v = (np.asarray(ds[d].values, dtype=float) for d in ("u", "v"))
    kwargs = {
        "name": name, "rgb": rgb, "axis_labels": ("u", "v", "y", "x"),
        "scale": (1.0, 1.0, 1.0, 1.0), "translate": (float(u[0]), float(v[0]), 0.0, 0.0),
        "metadata": {"lfgraph": "light-field", "u": u.tolist(), "v": v.tolist()},
        "contrast_limits": (0.0, 1.0),
    }
    return [(data, kwargs, "image")]


def _alpha_axis(alphas: np.ndarray) -> tuple[float, float]:
    """``(scale, translate)`` of the α axis: α itself on a uniform ascending grid, the index otherwise."""
    if alphas.size > 1:
        steps = np.diff(alphas)
        if steps.min() > 0 and np.ptp(steps) <= UNIFORM_TOL * abs(steps.mean()):
            return float(steps.mean()), float(alphas[0])
        return 1.0, 0.0
    return 1.0, float(alphas[0]) if alphas.size else 0.0


def focal_stack_layers(ds: xr.Dataset, *, name: str) -> list[LayerData]:
    """A focal stack (or wide-scene depth images) as one image layer with an α slider."""
    var = FOCAL_STACK_VAR if FOCAL_STACK_VAR in ds.data_vars else LEGACY_FOCAL_STACK_VAR
    stack = ds[var]
    data, rgb = _rgb(stack)
    alphas = np.asarray(ds["alpha"].values, dtype=float)
    scale, translate = _alpha_axis(alphas)
    kwargs = {
        "name": name, "rgb": rgb, "axis_labels": ("alpha", "y", "x"),
        "scale": (scale, 1.0, 1.0), "translate": (translate, 0.0, 0.0),
        "metadata": {"lfgraph": "focal-stack", "alpha": alphas.tolist(),
                     "alpha_axis": "alpha" if (scale, translate) != (1.0, 0.0) else "index"},
        "contrast_limits": (0.0, 1.0),
    }
    return [(data, kwargs, "image")]


def alpha_map_layers(ds: xr.Dataset, *, name: str) -> list[LayerData]:
    """An α map with a colormap, and its confidence (or coverage) as a second layer."""
    amap = np.asarray(ds["alpha_map"].values, dtype=np.float32)
    finite = amap[np.isfinite(amap)]
    limits = (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)
    if limits[0] == limits[1]:
        limits = (limits[0] - 0.5, limits[1] + 0.5)
    out: list[LayerData] = [(amap, {"name": f"{name} α map", "colormap": "turbo", "contrast_limits": limits,
                                    "metadata": {"lfgraph": "alpha-map"}}, "image")]
    for extra in ("confidence", "coverage"):
        if extra in ds.data_vars and tuple(ds[extra].dims) == ("y", "x"):
            out.append((np.asarray(ds[extra].values, dtype=np.float32),
                        {"name": f"{name} {extra}", "colormap": "gray", "visible": False,
                         "metadata": {"lfgraph": extra}}, "image"))
    return out


def roi_layers(ds: xr.Dataset, *, name: str, search: xr.Dataset | None = None, ndim: int = 2) -> list[LayerData]:
    """The dataset's ROIs as one shapes layer (rectangles; names and α as features and text).

    Parameters
    ----------
    ds : xarray.Dataset
        A dataset with a ``rois`` attr ``{name: [y0, y1, x0, x1]}``.
    name : str
        Layer name prefix.
    search : xarray.Dataset, optional
        An alpha-search result (``alpha_refined`` over ``roi``): each ROI's α.
    ndim : int
        Dimensionality of the layers the shapes sit on (leading axes get 0).
    """
    rois = _attr(ds, ATTR_ROIS) or {}
    if not rois:
        return []
    alpha_of: dict[str, float] = {}
    if search is not None and "alpha_refined" in search.data_vars:
        alpha_of = {str(r): float(a) for r, a in zip(search["roi"].values, search["alpha_refined"].values)}
    lead = [0.0] * (ndim - 2)
    shapes, names, alphas = [], [], []
    for roi_name, (y0, y1, x0, x1) in rois.items():
        corners = [(y0, x0), (y0, x1), (y1, x1), (y1, x0)]
        shapes.append(np.array([lead + [float(y), float(x)] for y, x in corners]))
        names.append(str(roi_name))
        alphas.append(alpha_of.get(str(roi_name), np.nan))
    kwargs = {
        "name": f"{name} ROIs", "shape_type": "rectangle", "edge_color": "yellow", "face_color": "transparent",
        "edge_width": 2, "features": {"name": names, "alpha": alphas},
        "text": {"string": "{name} α={alpha:.2f}", "color": "yellow", "anchor": "upper_left"},
    }
    return [(shapes, kwargs, "shapes")]


def dataset_layers(ds: xr.Dataset, *, name: str) -> list[LayerData]:
    """All layers of one lfgraph dataset, by what it holds; a ValueError when it holds none of them."""
    out: list[LayerData] = []
    if LF_VAR in ds.data_vars:
        out += light_field_layers(ds, name=name)
        out += roi_layers(ds, name=name, ndim=4)
    if FOCAL_STACK_VAR in ds.data_vars or LEGACY_FOCAL_STACK_VAR in ds.data_vars:
        out += focal_stack_layers(ds, name=name)
    if "alpha_map" in ds.data_vars:
        out += alpha_map_layers(ds, name=name)
    if not out:
        raise ValueError(f"{name}: no light field, focal stack or α map to show (variables {sorted(ds.data_vars)})")
    return out
