"""Stage ``plot-depth-calibration`` (group): the paper's Figs. 11–13 from a ``depth-calibration`` store."""

from __future__ import annotations

import numpy as np
import xarray as xr

from lfgraph import Params, Stage

from lfgraph_plugins.calibration.depth_stage import SWEEP_KIND


class PlotDepthCalibration(Stage):
    id = "plot-depth-calibration"
    version = "1"
    description = ("Figs. 11a (α vs distance: measured, the fitted α(z), refocusing intervals shaded), 11b (normalised "
                   "Tenengrad vs α per distance, maxima marked), 12 (step-edge width / slope vs distance) and 13 "
                   "(text-ROI sharpness vs distance) of a depth-calibration store: PNGs in the side-file folder and "
                   "the same images as the variable image (linear RGB) for the html-report.")
    Params = Params
    inputs = ("depth_calibration",)
    metadata_keys = ()
    group_stage = True
    group_kinds = (SWEEP_KIND,)
    outputs = {"image": ("figure", "y", "x", "channel")}

    def run(self, inputs, params, ctx):
        import cv2

        from lfgraph_plugins.calibration.depth_plots import depth_calibration_figures, missing_variables
        from lfgraph_plugins.readers.images import srgb_to_linear

        ds = inputs["depth_calibration"]
        missing = missing_variables(ds)
        if missing:
            detail = "; ".join(f"{fig} needs {', '.join(v)}" for fig, v in missing.items())
            raise ValueError(f"{ctx.capture}/{ctx.node}: input depth_calibration is not a complete depth-calibration "
                             f"store — {detail} (set edge_roi and text_roi on the depth-calibration stage)")
        figures = depth_calibration_figures(ds)
        for name, rgb in figures.items():
            path = ctx.artifact(f"{name}.png")
            if not cv2.imwrite(str(path), np.ascontiguousarray(rgb[..., ::-1])):
                raise OSError(f"{path}: could not write the PNG")
        names = list(figures)
        stack = srgb_to_linear(np.stack([figures[n] for n in names]) / np.float32(255))
        return xr.Dataset({"image": (("figure", "y", "x", "channel"), stack)},
                          coords={"figure": names},
                          attrs={"files": [f"{n}.png" for n in names],
                                 "note": "image: the PNGs' pixels, linear RGB in [0, 1] (sRGB decoded)"})

    def summarize(self, ds, ctx):
        return [f"{ds.sizes['figure']} figures ({', '.join(ds.attrs['files'])}) in {ctx.artifact_dir}"]
