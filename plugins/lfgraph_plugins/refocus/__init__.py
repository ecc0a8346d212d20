"""Shift-and-sum refocusing: focal stacks over an α grid."""

from lfgraph import hookimpl
from lfgraph_plugins.refocus.rois import RefocusRois
from lfgraph_plugins.refocus.stage import FocalStack


@hookimpl
def lfgraph_register_stages(register):
    register(FocalStack)
    register(RefocusRois)


@hookimpl
def lfgraph_store_thumbnail(dataset, store):
    """The slice at the α nearest 0 of a store holding a focal stack (``None`` for any other store)."""
    from lfgraph_plugins.refocus.thumbnail import focal_stack_thumbnail

    return focal_stack_thumbnail(dataset)
