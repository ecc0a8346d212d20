"""Stage ``depth-map``: a per-pixel α (depth) map and its confidence from a light field and its focal stack."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import FOCAL_STACK_VAR, json_attr, lf_arrays
from lfgraph_plugins.depth.settings import DepthSettings

ALPHA_MAP_VAR = "alpha_map"
CONFIDENCE_VAR = "confidence"
DISTANCE_VAR = "distance_mm"
MAP_DIMS = ("y", "x")
PNG_NAME = "alpha_map.png"
_D = DepthSettings()


class DepthMapParams(Params):
    data_cost: Literal["gradient", "colour"] = Field(
        default=_D.data_cost, description="what the angular-variance cost matches: the views' luma gradients or their RGB"
    )
    half_sets: Annotated[int, Field(ge=2)] = Field(
        default=_D.half_sets, description="occlusion-aware cost: number of half sets of views (lines every 360°/n)"
    )
    focus_weight: Annotated[float, Field(ge=0)] = Field(
        default=_D.focus_weight, description="weight of the defocus (Tenengrad) cost beside the angular-variance cost"
    )
    focus_window: Annotated[int, Field(ge=1)] = Field(default=_D.focus_window, description="Tenengrad window side (odd)")
    cost_window: Annotated[int, Field(ge=1)] = Field(default=_D.cost_window, description="box window of the variance cost (odd)")
    p1: Annotated[float, Field(ge=0)] = Field(default=_D.p1, description="SGM penalty for a one-step α change")
    p2: Annotated[float, Field(ge=0)] = Field(default=_D.p2, description="SGM penalty for a larger α jump")
    median_radius: Annotated[int, Field(ge=0)] = Field(
        default=_D.median_radius, description="weighted-median window half-side (0 = off)"
    )
    nearest_tolerance: Annotated[float, Field(ge=0)] = Field(
        default=_D.nearest_tolerance,
        description="prefer the nearest local cost minimum within 1 + this factor of the best (a surface before its "
                    "reflection; 0 = the best) where the choice is coherent (layer_window, layer_share)",
    )
    layer_window: Annotated[int, Field(ge=1)] = Field(
        default=_D.layer_window, description="side of the box in which a nearer minimum must be coherent (odd)"
    )
    layer_share: Annotated[float, Field(ge=0, lt=1)] = Field(
        default=_D.layer_share, description="share of that box's pixels that must also take a nearer minimum"
    )
    png: bool = Field(default=True, description="write the colour-mapped alpha_map.png with a legend")


class DepthMap(Stage):
    id = "depth-map"
    version = "1"
    metadata_keys = ()
    description = (
        "Per pixel the α of best focus: occlusion-aware angular variance of the views' luma gradients plus the "
        "focal stack's windowed Tenengrad, semi-global aggregation, sub-step parabola, joint "
        "weighted median; alpha_map, confidence and a colour-mapped PNG."
    )
    Params = DepthMapParams
    inputs = ("lf", "stack")
    optional_inputs = ("depth_calibration",)  # a depth-calibration store: α(z) → distance_mm per pixel
    outputs = {ALPHA_MAP_VAR: MAP_DIMS, CONFIDENCE_VAR: MAP_DIMS, DISTANCE_VAR: MAP_DIMS}

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.depth.colormap import write_depth_png  # kernels load when the stage runs
        from lfgraph_plugins.depth.estimate import estimate_alpha_map

        lf_ds, stack_ds = inputs["lf"], inputs["stack"]
        where = f"capture {ctx.capture!r}"
        if FOCAL_STACK_VAR not in stack_ds:
            raise ValueError(f"{where}: input 'stack' has no variable {FOCAL_STACK_VAR!r} (has {sorted(stack_ds.data_vars)})")
        lf, _, u, v = lf_arrays(lf_ds)
        stack = np.asarray(stack_ds[FOCAL_STACK_VAR].values, dtype=np.float32)
        alphas = np.asarray(stack_ds["alpha"].values, dtype=np.float64)
        if 0 in lf.shape or 0 in stack.shape:
            raise ValueError(f"{where}: empty input (light field {lf.shape}, focal stack {stack.shape})")
        settings = DepthSettings(
            data_cost=params.data_cost,
            half_sets=params.half_sets,
            focus_weight=params.focus_weight,
            focus_window=params.focus_window,
            cost_window=params.cost_window,
            p1=params.p1,
            p2=params.p2,
            median_radius=params.median_radius,
            nearest_tolerance=params.nearest_tolerance,
            layer_window=params.layer_window,
            layer_share=params.layer_share,
        )
        try:
            alpha, conf = estimate_alpha_map(lf, stack, alphas=alphas, u=u, v=v, settings=settings)
        except ValueError as exc:
            raise ValueError(f"{where}: depth map from inputs 'lf' and 'stack': {exc}") from None
        if not np.isfinite(alpha).all():
            raise ValueError(f"{where}: the depth map holds {int((~np.isfinite(alpha)).sum())} NaN/inf pixels")
        attrs = {k: val for k, val in lf_ds.attrs.items() if not str(k).startswith("lfgraph:")}
        attrs["depth_map"] = {
            "alpha_convention": "α = disparity in pixels per unit view offset (lfgraph.model); lower = nearer",
            "alpha_grid": [float(alphas[0]), float(alphas[-1]), float(alphas[1] - alphas[0])],
            "cues": [f"occlusion-aware angular variance ({params.data_cost}, {params.half_sets} half sets of views)", "windowed Tenengrad of the focal stack"],
        }
        data = {ALPHA_MAP_VAR: (MAP_DIMS, alpha), CONFIDENCE_VAR: (MAP_DIMS, conf)}
        cal = inputs.get("depth_calibration")
        if cal is not None:  # the calibration plugin's α(z) model (its kernel loads here)
            from lfgraph_plugins.calibration.depth import AlphaDistanceModel

            if "model_params" not in cal:
                raise ValueError(f"{where}: input 'depth_calibration' is no depth-calibration store "
                                 f"(no 'model_params'; has {sorted(cal.data_vars)})")
            a, b, z0 = (float(x) for x in cal["model_params"].values)
            model = AlphaDistanceModel(a, b, z0, np.asarray(cal["model_cov"].values, float), float(cal["sigma_alpha"]))
            data[DISTANCE_VAR] = (MAP_DIMS, model.distance(alpha).astype(np.float32))  # NaN beyond the asymptote
            attrs["depth_map"]["distance_model"] = {"formula": "z_mm = z0 + b / (a - alpha)", "a": a, "b": b, "z0_mm": z0}
        else:
            attrs["depth_map"]["distance_mm"] = "not computed: give a depth-calibration store as input 'depth_calibration'"
        ds = xr.Dataset(
            data,
            coords={"y": lf_ds["y"].values, "x": lf_ds["x"].values},
            attrs=json_attr(attrs),
        )
        if params.png:
            write_depth_png(ctx.artifact(PNG_NAME), alpha, title=f"{ctx.capture}: α map")
        return ds

    def summarize(self, ds, ctx):
        a = ds[ALPHA_MAP_VAR].values
        return [f"{ctx.capture}: α map {a.shape[1]}×{a.shape[0]}, α {np.percentile(a, 1):.2f} … {np.percentile(a, 99):.2f} (1–99 %)"]
