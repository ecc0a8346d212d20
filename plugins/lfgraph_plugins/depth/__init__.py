"""Per-pixel depth (α) maps from a light field and its focal stack."""

from lfgraph import hookimpl
from lfgraph_plugins.depth.stage import DepthMap


@hookimpl
def lfgraph_register_stages(register):
    register(DepthMap)


@hookimpl
def lfgraph_store_thumbnail(dataset, store):
    """The α map of a depth store through viridis (``None`` for any other store)."""
    from lfgraph_plugins.depth.colormap import alpha_map_rgb
    from lfgraph_plugins.depth.stage import ALPHA_MAP_VAR, MAP_DIMS

    if ALPHA_MAP_VAR not in dataset.data_vars or tuple(dataset[ALPHA_MAP_VAR].dims) != tuple(MAP_DIMS):
        return None
    return alpha_map_rgb(dataset[ALPHA_MAP_VAR].values)
