"""Exports for people: PNGs of refocused images and focal stacks, sharpness-vs-α plots, every view
as PNG / TIFF, animated GIFs (refocus sweep, wiggle)."""

from lfgraph import hookimpl
from lfgraph_plugins.export.stage import ExportPng, PlotSharpness
from lfgraph_plugins.export.views_stage import ExportGif, ExportViews


@hookimpl
def lfgraph_register_stages(register):
    register(ExportPng)
    register(PlotSharpness)
    register(ExportViews)
    register(ExportGif)
