"""Shift-and-sum refocusing: focal stacks over an α grid."""

from lfgraph import hookimpl
from lfgraph_plugins.refocus.rois import RefocusRois
from lfgraph_plugins.refocus.stage import FocalStack


@hookimpl
def lfgraph_register_stages(register):
    register(FocalStack)
    register(RefocusRois)
