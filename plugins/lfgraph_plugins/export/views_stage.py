"""Stages ``export-views`` (every view as PNG / TIFF) and ``export-gif`` (refocus sweep, wiggle)."""

from __future__ import annotations

from typing import Annotated, Literal

import numpy as np
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import check_light_field, focal_stack_of
from lfgraph_plugins.export.names import view_file_stem
from lfgraph_plugins.export.listing import FILE_LISTING, file_listing

SWEEP_GIF = "refocus_sweep.gif"
WIGGLE_GIF = "wiggle.gif"


class ExportViewsParams(Params):
    format: Annotated[Literal["png", "tiff"], Field(description="png: 8-bit sRGB; tiff: 16-bit linear")] = "png"
    exposure: Annotated[float, Field(gt=0, description="multiplier before clipping to [0, 1]")] = 1.0


class ExportViews(Stage):
    id = "export-views"
    version = "1"
    metadata_keys = ()
    description = ("Every view of a light field as an image named view_{row:02d}_{col:02d} (0-based along u, v): "
                   "8-bit sRGB PNG or 16-bit linear TIFF.")
    Params = ExportViewsParams
    inputs = ("lf",)
    outputs = FILE_LISTING

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.export.views import write_views  # kernels load when the stage runs

        ds = inputs["lf"]
        check_light_field(ds, what="input 'lf'")
        lf = np.asarray(ds["lf"].values, dtype=np.float32)
        names = write_views(ctx.artifact_dir, lf, fmt=params.format, exposure=params.exposure)
        u, v = ds["u"].values, ds["v"].values
        views = {view_file_stem(r, c): [float(u[r]), float(v[c])] for r in range(len(u)) for c in range(len(v))}
        return file_listing(ctx, names, {"format": params.format, "view_offsets": views,
                                     "naming": "view_{row:02d}_{col:02d}: 0-based indices along u (rows), v (cols)"})


class ExportGifParams(Params):
    duration_ms: Annotated[int, Field(ge=10, le=10_000, description="time per frame")] = 100
    exposure: Annotated[float, Field(gt=0)] = 1.0
    wiggle_frames: Annotated[int, Field(ge=2, le=720, description="views visited by the circular walk")] = 24
    wiggle_radius: Annotated[float, Field(gt=0, le=1, description="circle radius, a fraction of the largest view offset")] = 0.6


class ExportGif(Stage):
    id = "export-gif"
    version = "1"
    metadata_keys = ()
    description = ("Animated GIFs: the focal stack swept over α (refocus_sweep.gif, one frame per α) and a circular "
                   "walk over the views (wiggle.gif).")
    Params = ExportGifParams
    optional_inputs = ("stack", "lf")
    outputs = FILE_LISTING

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.export.gif import wiggle_path, write_gif  # kernels load when the stage runs

        if not inputs:
            raise ValueError("export-gif needs input 'stack' (a focal stack), 'lf' (a light field) or both")
        files, extra = [], {}
        if "stack" in inputs:
            ds = inputs["stack"]
            try:
                stack = np.asarray(focal_stack_of(ds).values, dtype=np.float32)  # also a pre-rename store's 'stack'
            except ValueError as exc:
                raise ValueError(f"input 'stack': {exc}") from None
            write_gif(ctx.artifact(SWEEP_GIF), list(stack), duration_ms=params.duration_ms, exposure=params.exposure)
            files.append(SWEEP_GIF)
            extra["sweep_alpha"] = [float(a) for a in ds["alpha"].values]
        if "lf" in inputs:
            ds = inputs["lf"]
            check_light_field(ds, what="input 'lf'")
            u, v = ds["u"].values, ds["v"].values
            radius = params.wiggle_radius * float(min(np.abs(u).max(), np.abs(v).max()))
            path = wiggle_path(u, v, frames=params.wiggle_frames, radius=radius)
            frames = [np.asarray(ds["lf"].isel(u=r, v=c).values, dtype=np.float32) for r, c in path]
            write_gif(ctx.artifact(WIGGLE_GIF), frames, duration_ms=params.duration_ms, exposure=params.exposure)
            files.append(WIGGLE_GIF)
            extra["wiggle_views"] = [view_file_stem(r, c) for r, c in path]
        return file_listing(ctx, files, extra)
