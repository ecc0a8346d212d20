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
    drop_border: Annotated[int, Field(ge=1, description="drop this many views on each side (1: 15×15 → 13×13)")] | None = None


class SelectViews(Stage):
    id = "select-views"
    version = "1"
    metadata_keys = ()
    description = "Select views by view-offset coordinate (e.g. 15×15 → 13×13) and crop pixels."
    Params = SelectViewsParams
    inputs = ("lf",)
    outputs = {"lf": LF_DIMS, "weight": WEIGHT_DIMS}

    def run(self, inputs, params, ctx):
        ds = inputs["lf"]
        check_light_field(ds, what="input 'lf'")
        u, v = params.u, params.v
        if params.drop_border is not None:
            if u is not None or v is not None:
                raise ValueError("select-views: give either u/v ranges or drop_border, not both")
            nu, nv = ds.sizes["u"], ds.sizes["v"]
            if min(nu, nv) <= 2 * params.drop_border:
                raise ValueError(f"select-views: cannot drop {params.drop_border} border view(s) on each side "
                                 f"of a {nu}×{nv} light field")
            hu = float(abs(ds["u"].values).max()) - params.drop_border
            hv = float(abs(ds["v"].values).max()) - params.drop_border
            u, v = (-hu, hu), (-hv, hv)
        return select_views(ds, u=u, v=v, crop=params.crop)
