"""Stage ``html-report``: one offline HTML page per capture (or per group), written for a researcher.

The page opens with the capture's card (:mod:`.card`): the central view with the ROIs drawn and
named, each ROI refocused at its α, the sharpness-vs-α curves with the chosen α (and the ground
truth) marked, a quality table with units and "higher / lower is better" marks, and the inputs'
timings. Then the paper-table analogues the ``paper`` parameter names (ours beside the seed
paper's figures, :mod:`.paper`), then every other input generically: small numeric variables as
tables, ``(…, y, x[, channel])`` images as thumbnails.

Run over a group (``group: NAME`` in the pipeline) it makes one page for the group
(:mod:`.group`): the group nodes' results first, then each member's card and inputs.
"""

from __future__ import annotations

import xarray as xr
from pydantic import Field

from lfgraph import Params, Stage
from lfgraph_plugins.report.paper import PaperKey


class ReportParams(Params):
    title: str = "lfgraph report"
    thumbnail_width: int = Field(520, ge=64, le=4000, description="width of the card's images (px)")
    paper: dict[str, PaperKey | list[PaperKey]] = Field(
        default_factory=dict,
        description="input name → the seed paper's table it is the analogue of (table3, "
                    "table7:original-corrected, …, table8:planar, table10:original): shown beside the paper's figures")


class HtmlReport(Stage):
    id = "html-report"
    version = "3"
    metadata_keys = ()
    description = ("One offline HTML page per capture: a card (central view with named ROIs, refocused crops at "
                   "each ROI's α, sharpness-vs-α plot, quality table with units, timings), the paper-table "
                   "analogues beside the paper's figures, then every other input. With `group:`, one page for "
                   "the group: the group nodes' results, then every member's card and inputs.")
    Params = ReportParams
    variadic_inputs = True
    group_form = True
    outputs = {"sections": ("section",)}

    def run(self, inputs, params, ctx):
        from lfgraph_plugins.report.html import page  # kernels (matplotlib, OpenCV) load at run
        from lfgraph_plugins.report.sections import capture_blocks

        if ctx.group:
            from lfgraph_plugins.report.group import group_blocks

            blocks, titles = group_blocks(inputs, params, ctx)
            heading = f"{params.title} — group {ctx.group}"
        else:
            blocks, titles = capture_blocks(ctx.capture, inputs, params)
            heading = f"{params.title} — {ctx.capture}"
        path = ctx.artifact("report.html")
        path.write_text(page(heading, blocks), encoding="utf-8")
        return xr.Dataset({"sections": ("section", titles)}, attrs={"report": str(path)})

    def summarize(self, ds, ctx):
        return [f"report {ds.attrs['report']}"]
