"""Stage ``check-orientation``: warn when a capture's views are loaded the wrong way round."""

from __future__ import annotations

import warnings
from typing import Annotated

import numpy as np
import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph_plugins.views.orientation import check_orientation

FIX = ("the reader's view axes are transposed: set `transpose: true` in the catalog args of a "
       "view-folder source (or swap {row} and {col} in its pattern)")


class OrientationWarning(UserWarning):
    """A capture's views look transposed (u moves the image in x)."""


class CheckOrientationParams(Params):
    region: Annotated[float, Field(gt=0, le=1, description="side of the central region analysed (fraction)")] = 0.6


class CheckOrientation(Stage):
    id = "check-orientation"
    version = "1"
    metadata_keys = ()
    description = ("Measure the parallax between views along u and v (phase correlation of the central luma) "
                   "and warn, naming the fix, when u does not move the image in y and v in x.")
    Params = CheckOrientationParams
    inputs = ("lf",)
    outputs = {"motion": ("view_axis", "image_axis")}

    def run(self, inputs, params, ctx):
        found = check_orientation(inputs["lf"], region=params.region)
        text = f"capture {ctx.capture!r}: {found.describe()}"
        if found.verdict == "swapped":
            warnings.warn(f"{text}; {FIX}", OrientationWarning, stacklevel=2)
        return xr.Dataset(
            {"motion": (("view_axis", "image_axis"), np.array([found.u_motion, found.v_motion], np.float64))},
            coords={"view_axis": ["u", "v"], "image_axis": ["y", "x"]},
            attrs={"orientation": found.verdict, "reason": found.reason, "message": text,
                   "fix": FIX if found.verdict == "swapped" else ""},
        )

    def summarize(self, ds, ctx):
        verdict = ds.attrs.get("orientation")
        line = ds.attrs.get("message", "")
        if verdict == "swapped":
            return [f"WARNING {line}; {ds.attrs.get('fix')}"]
        return [line]
