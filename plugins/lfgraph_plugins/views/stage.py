"""Stage ``select-views``: a view / pixel window of a light field."""

from __future__ import annotations

from typing import Annotated

from pydantic import Field

from lfgraph import Params, Stage
from lfgraph.model import LF_DIMS, WEIGHT_DIMS, check_light_field
from lfgraph_plugins.views.select import select_views

Range = Annotated[tuple[float, float], Field(description="inclusive [lo, hi] view offsets")]


class SelectViewsParams(Params):
    u: Range | None = None
    v: Range | None = None
    crop: Annotated[tuple[int, int, int, int], Field(description="[y0, y1, x0, x1]")] | None = None


class SelectViews(Stage):
    id = "select-views"
    version = "1"
    description = "Select views by view-offset coordinate (e.g. 15×15 → 13×13) and crop pixels."
    Params = SelectViewsParams
    inputs = ("lf",)
    outputs = {"lf": LF_DIMS, "weight": WEIGHT_DIMS}

    def run(self, inputs, params, ctx):
        ds = inputs["lf"]
        check_light_field(ds, what="input 'lf'")
        return select_views(ds, u=params.u, v=params.v, crop=params.crop)
