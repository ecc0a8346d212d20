"""Per-pixel depth (α) maps from a light field and its focal stack."""

from lfgraph import hookimpl
from lfgraph_plugins.depth.stage import DepthMap


@hookimpl
def lfgraph_register_stages(register):
    register(DepthMap)
