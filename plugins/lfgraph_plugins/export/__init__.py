"""Exports for people: PNGs of refocused images and focal stacks, sharpness-vs-α plots."""

from lfgraph import hookimpl
from lfgraph_plugins.export.stage import ExportPng, PlotSharpness


@hookimpl
def lfgraph_register_stages(register):
    register(ExportPng)
    register(PlotSharpness)
