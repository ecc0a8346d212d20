"""Stage ``alpha-search``: the sharpest α of each ROI and the image refocused there."""

from __future__ import annotations

import warnings
from typing import Annotated, Literal

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import IMAGE_DIMS, json_attr, lf_arrays
from lfgraph.params import ROI, AlphaRange, AlphaSpec, alpha_values
from lfgraph_plugins.refocus.grid import PAPER_ALPHA

BOUNDS = ("y0", "y1", "x0", "x1")


class NoAlphaWarning(UserWarning):
    """A ROI's focus curve is flat or ambiguous: its α is NaN (see the store's ``status``)."""


class AlphaSearchParams(Params):
    alpha: AlphaSpec = Field(
        default=AlphaRange(**PAPER_ALPHA),
        description="α grid of the greedy search {start, stop, step} or an explicit list",
    )
    rois: dict[str, ROI] | None = Field(
        default=None, description="{name: [y0, y1, x0, x1]}; default the capture's metadata 'rois'"
    )
    refine_step: Annotated[float, Field(gt=0)] | None = Field(
        default=None, description="fine-grid spacing (default grid step / 10)"
    )
    refine_halfwidth: Annotated[float, Field(ge=0)] | None = Field(
        default=None, description="fine-grid half-width around the grid argmax (default one grid step)"
    )
    refine_interpolation: Literal["cubic", "linear"] = Field(
        default="cubic",
        description="refocus of the fine search: cubic B-spline (no pixel-locking bias) or bilinear",
    )


class AlphaSearch(Stage):
    id = "alpha-search"
    version = "2"
    metadata_keys = ("rois", "ground_truth")
    description = (
        "Per ROI: Tenengrad (eq. 12) at every α of a grid, its argmax (eq. 11), a sub-step "
        "refinement (cubic-spline refocus of a window, parabola fit), and the whole image "
        "refocused (bilinear) at the refined α: the paper's depth-reconstructed image. A flat or "
        "ambiguous curve gives α = NaN with a per-ROI status and reason."
    )
    Params = AlphaSearchParams
    inputs = ("lf",)
    optional_inputs = ("depth_calibration",)  # a depth-calibration store: α → distance_mm per ROI
    outputs = {
        "sharpness": ("roi", "alpha"),
        "alpha_best": ("roi",),
        "alpha_refined": ("roi",),
        "status": ("roi",),
        "status_reason": ("roi",),
        "sharpness_fine": ("roi", "refine_offset"),
        "roi_bounds": ("roi", "bound"),
        "refocused": ("roi",) + IMAGE_DIMS,
        "alpha_truth": ("roi",),
    }

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.alpha_search.search import search_alpha  # kernels load when the stage runs
        from lfgraph_plugins.refocus.shift_sum import focal_stack

        ds = inputs["lf"]
        lf, weight, u, v = lf_arrays(ds)
        rois = params.rois or ctx.metadata.get("rois") or ds.attrs.get("rois")
        if not rois:
            raise ValueError(
                f"alpha-search on capture {ctx.capture!r}: no ROIs; give params.rois, the "
                "catalog entry's metadata.rois ({name: [y0, y1, x0, x1]}) or an input with attrs 'rois'"
            )
        try:
            res = search_alpha(
                lf,
                u=u,
                v=v,
                rois=dict(rois),
                alphas=alpha_values(params.alpha),
                refine_step=params.refine_step,
                refine_halfwidth=params.refine_halfwidth,
                refine_interpolation=params.refine_interpolation,
                weight=weight,
            )
        except ValueError as err:
            raise ValueError(f"alpha-search on capture {ctx.capture!r}, input 'lf': {err}") from None
        found = np.isfinite(res.alpha_refined)
        refocused = np.full((len(res.names),) + lf.shape[2:], np.nan, np.float32)
        if found.any():
            refocused[found], _ = focal_stack(lf, alphas=res.alpha_refined[found], u=u, v=v, weight=weight)
        for name, status, reason in zip(res.names, res.status, res.reason):
            if status != "ok":
                warnings.warn(f"alpha-search: capture {ctx.capture!r}, ROI {name!r}: no α ({status}: {reason})",
                              NoAlphaWarning, stacklevel=2)
        distances = {}
        if "depth_calibration" in inputs:  # the calibration plugin's model (its kernel loads here)
            from lfgraph_plugins.calibration.depth_stage import distance_of_alpha

            distances = {k: (("roi",), v) for k, v in distance_of_alpha(inputs["depth_calibration"], res.alpha_refined).items()}
        attrs = {k: val for k, val in ds.attrs.items() if not str(k).startswith("lfgraph:")}
        attrs["rois"] = {name: [int(c) for c in rois[name]] for name in res.names}
        attrs["metric"] = "tenengrad (seed paper eq. 12) on the ROI of the refocused image"
        return xr.Dataset(
            {
                "sharpness": (("roi", "alpha"), res.sharpness),
                "alpha_best": (("roi",), res.alpha_best),
                "alpha_refined": (("roi",), res.alpha_refined),
                "status": (("roi",), np.array(res.status, dtype=str)),
                "status_reason": (("roi",), np.array(res.reason, dtype=str)),
                "sharpness_fine": (("roi", "refine_offset"), res.sharpness_fine),
                "roi_bounds": (("roi", "bound"), np.array([attrs["rois"][n] for n in res.names], np.int64)),
                "refocused": (("roi",) + IMAGE_DIMS, refocused),
                "alpha_truth": (("roi",), _truth(ds, ctx, attrs["rois"], res.names)),
                **distances,
            },
            coords={
                "roi": list(res.names),
                "alpha": res.alphas,
                "refine_offset": res.refine_offsets,
                "bound": list(BOUNDS),
                "y": ds["y"].values,
                "x": ds["x"].values,
                "channel": ds["channel"].values,
            },
            attrs=json_attr(attrs),
        )

    def summarize(self, ds, ctx):
        lines = []
        for name in ds["roi"].values:
            found = float(ds["alpha_refined"].sel(roi=name))
            if "status" in ds and str(ds["status"].sel(roi=name).values) != "ok":
                lines.append(f"{name}: no alpha — {ds['status'].sel(roi=name).values}: "
                             f"{ds['status_reason'].sel(roi=name).values}")
                continue
            grid = float(ds["alpha_best"].sel(roi=name))
            truth = float(ds["alpha_truth"].sel(roi=name)) + 0.0  # no "-0.000"
            text = f"{name}: alpha {found:+.3f} (grid argmax {grid:+.2f})"
            if np.isfinite(truth):
                text += f", ground truth {truth:+.3f}, error {abs(found - truth):.3f}"
            if "distance_mm" in ds:
                text += (f", distance {float(ds['distance_mm'].sel(roi=name)):.1f} ± "
                         f"{float(ds['distance_std_mm'].sel(roi=name)):.1f} mm")
            lines.append(text)
        return lines


def _truth(ds: xr.Dataset, ctx, rois: dict, names) -> np.ndarray:
    """Ground-truth α per ROI: the mean of a ``gt_alpha`` map over the ROI, else the
    ``ground_truth.objects[name].alpha`` of the catalog metadata or of the input; NaN if unknown."""
    out = np.full(len(names), np.nan)
    objects = {**(ds.attrs.get("ground_truth") or {}).get("objects", {}),
               **(ctx.metadata.get("ground_truth") or {}).get("objects", {})}
    for i, name in enumerate(names):
        if "gt_alpha" in ds:
            y0, y1, x0, x1 = rois[name]
            out[i] = float(np.mean(ds["gt_alpha"].values[y0:y1, x0:x1]))
        elif name in objects and "alpha" in objects[name]:
            out[i] = float(objects[name]["alpha"])
    return out
