"""Stage ``depth-calibration`` (group, paper §3.3): α per distance, the fitted α(z), refocusing intervals,
step-edge slope and text sharpness per depth; and :func:`distance_of_alpha` for per-ROI results."""

from __future__ import annotations

from typing import Annotated

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import json_attr

SWEEP_KIND = "depth-sweep"
PAPER_DEPTH_IMAGES = 6  # §3.3: "a total of six depth images can be reconstructed within 20 cm to 40 cm"


class DepthCalibrationParams(Params):
    roi: Annotated[str, Field(description="the target's ROI in each member's alpha-search")] = "board"
    distance_key: Annotated[str, Field(description="member metadata holding its distance from the main lens, "
                                                   "mm")] = "distance_mm"
    z0_mm: Annotated[float | None, Field(description="fix z0 of α = a − b/(z − z0) (e.g. f_M); null: fitted")] = None
    grid_start: float = -2.0
    grid_step: Annotated[float, Field(gt=0)] = 0.21
    range_mm: tuple[float, float] = (200.0, 400.0)
    edge_roi: Annotated[str | None, Field(description="a step-edge ROI (Fig. 12): its 10–90 % width per depth")] = None
    text_roi: Annotated[str | None, Field(description="a text ROI (Figs. 13–14): its Tenengrad per depth")] = None


class DepthCalibration(Stage):
    id = "depth-calibration"
    version = "1"
    description = ("Depth calibration over a sweep of a target (§3.3): α per distance by the Tenengrad maximum, the α–T "
                   "curves (Fig. 11b), α–distance (Fig. 11a), a fitted thin-lens α(z) = a − b/(z − z0) that maps α to mm "
                   "with an uncertainty, the refocusing intervals on the α grid and the number of depth images; step-edge "
                   "slope and text sharpness per depth.")
    Params = DepthCalibrationParams
    inputs = ("search",)
    metadata_keys = None  # the distance key is a parameter (distance_key)
    group_stage = True
    group_kinds = (SWEEP_KIND,)
    min_members = 2

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.calibration.depth import edge_slope, fit_alpha_distance, refocus_intervals
        from lfgraph_plugins.calibration.depth_evidence import check_sweep, observed_range
        from lfgraph_plugins.quality.metrics import tenengrad

        searches = inputs["search"]
        names = list(searches)
        missing = [n for n in names if params.distance_key not in (ctx.member_metadata.get(n) or {})]
        if missing:
            raise ValueError(f"group {ctx.group}: no metadata {params.distance_key!r} for {', '.join(missing)}")
        for n in names:
            if params.roi not in [str(r) for r in searches[n]["roi"].values]:
                raise ValueError(f"capture {n}: its alpha-search has no ROI {params.roi!r} "
                                 f"(has {', '.join(map(str, searches[n]['roi'].values))})")
        z = np.array([float(ctx.member_metadata[n][params.distance_key]) for n in names])
        order = np.argsort(z, kind="stable")
        names, z = [names[i] for i in order], z[order]
        alpha = np.array([float(searches[n]["alpha_refined"].sel(roi=params.roi)) for n in names])
        truth = np.array([float(searches[n]["alpha_truth"].sel(roi=params.roi)) if "alpha_truth" in searches[n]
                          else np.nan for n in names])
        bad = [n for n, a in zip(names, alpha) if not np.isfinite(a)]
        if not bad:  # NaN α is named by the fit
            check_sweep(z, alpha, names, key=params.distance_key, range_mm=params.range_mm)
        model = fit_alpha_distance(z, alpha, names=names, z0_mm=params.z0_mm)
        # depth images only where the sweep measured: never extrapolated
        observed = observed_range(z, params.range_mm, names=names)
        intervals = refocus_intervals(model, z_range_mm=observed, start=params.grid_start, step=params.grid_step)
        grid = searches[names[0]]["alpha"].values
        curves = np.full((len(names), len(grid)), np.nan)
        for i, n in enumerate(names):
            s = searches[n]["sharpness"].sel(roi=params.roi)
            if len(s["alpha"]) == len(grid) and np.allclose(s["alpha"].values, grid):
                curves[i] = s.values
        data = {
            "distance_mm": ("capture", z), "alpha": ("capture", alpha), "alpha_truth": ("capture", truth),
            "alpha_model": ("capture", model.alpha(z)), "alpha_residual": ("capture", alpha - model.alpha(z)),
            "distance_from_alpha_mm": ("capture", model.distance(alpha)),
            "sharpness": (("capture", "alpha_grid"), curves),
            "model_params": ("param", [model.a, model.b, model.z0]),
            "model_cov": (("param", "param2"), model.cov), "sigma_alpha": ((), model.sigma_alpha),
            "interval_alpha": ("interval", [iv["alpha"] for iv in intervals]),
            "interval_from_mm": ("interval", [iv["z_from_mm"] for iv in intervals]),
            "interval_to_mm": ("interval", [iv["z_to_mm"] for iv in intervals]),
            "depth_images": ((), len(intervals)), "paper_depth_images": ((), PAPER_DEPTH_IMAGES),
        }
        for key, roi, measure in (("edge_width_px", params.edge_roi, "edge"), ("text_tenengrad", params.text_roi, "text")):
            if roi is None:
                continue
            vals = []
            for n in names:
                img = searches[n]["refocused"].sel(roi=roi).values.mean(axis=-1)
                y0, y1, x0, x1 = (int(v) for v in searches[n]["roi_bounds"].sel(roi=roi).values)
                patch = img[y0:y1, x0:x1]
                vals.append(edge_slope(patch[patch.shape[0] // 2]) if measure == "edge" else float(tenengrad(patch)))
            data[key] = ("capture", np.array(vals))
        return xr.Dataset(
            data, coords={"capture": names, "alpha_grid": grid, "param": ["a", "b", "z0_mm"],
                          "param2": ["a", "b", "z0_mm"], "interval": np.arange(len(intervals))},
            attrs=json_attr({"model": "alpha(z) = a - b / (z - z0), z in mm from the main lens (thin lens: z0 = f, "
                                      "a = c (L_M - f), b = c f^2)", "roi": params.roi,
                             "grid": {"start": params.grid_start, "step": params.grid_step},
                             "range_mm": list(params.range_mm), "range_observed_mm": list(observed),
                             "range_clipped": bool(observed != tuple(float(v) for v in params.range_mm))}))

    def summarize(self, ds, ctx):
        a, b, z0 = (float(v) for v in ds["model_params"].values)
        err = np.abs(ds["alpha"].values - ds["alpha_truth"].values)
        truth = f"; |α − truth| ≤ {np.nanmax(err):.3f}" if np.isfinite(err).any() else ""
        lo, hi = ds.attrs.get("range_observed_mm", ds.attrs["range_mm"])
        clipped = (f" (range_mm {ds.attrs['range_mm'][0]:g}–{ds.attrs['range_mm'][1]:g} clipped to the measured "
                   f"distances: nothing extrapolated)") if ds.attrs.get("range_clipped") else ""
        return [f"α(z) = {a:+.4f} − {b:.2f}/(z − {z0:.1f} mm), σ_α {float(ds['sigma_alpha']):.4f}{truth}; "
                f"{int(ds['depth_images'])} depth images in {lo:g}–{hi:g} mm{clipped} "
                f"on the {ds.attrs['grid']['step']:g} grid (the paper: {PAPER_DEPTH_IMAGES})"]


def distance_of_alpha(depth_cal: xr.Dataset, alpha: np.ndarray) -> dict[str, np.ndarray]:
    """``distance_mm``, ``distance_std_mm`` and the grid interval ``[from, to]`` of α from a depth-calibration store.

    A distance outside the sweep's measured distances is not reported (NaN) and flagged
    ``distance_extrapolated``."""
    from lfgraph_plugins.calibration.depth import AlphaDistanceModel

    a, b, z0 = (float(v) for v in depth_cal["model_params"].values)
    model = AlphaDistanceModel(a, b, z0, np.asarray(depth_cal["model_cov"].values, float), float(depth_cal["sigma_alpha"]))
    al = np.asarray(alpha, float)
    grid_alpha = depth_cal["interval_alpha"].values
    lo, hi = np.full(al.shape, np.nan), np.full(al.shape, np.nan)
    step = float(depth_cal.attrs["grid"]["step"]) if isinstance(depth_cal.attrs.get("grid"), dict) else 0.21
    for i, v in enumerate(al.ravel()):
        k = np.flatnonzero(np.abs(grid_alpha - v) <= step / 2 + 1e-9)
        if k.size:
            lo.flat[i] = float(depth_cal["interval_from_mm"].values[k[0]])
            hi.flat[i] = float(depth_cal["interval_to_mm"].values[k[0]])
    # only inside the distances the sweep measured: beyond them the model is extrapolated
    z_seen = np.asarray(depth_cal["distance_mm"].values, float)
    dist = model.distance(al)
    outside = ~((dist >= z_seen.min()) & (dist <= z_seen.max()))
    return {"distance_mm": np.where(outside, np.nan, dist),
            "distance_std_mm": np.where(outside, np.nan, model.distance_std(al)),
            "distance_extrapolated": outside & np.isfinite(al),
            "interval_from_mm": lo, "interval_to_mm": hi}
