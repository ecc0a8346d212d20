"""The offline click-to-refocus viewer with WebXR."""

from lfgraph import hookimpl
from lfgraph_plugins.viewer.stage import VrViewer


@hookimpl
def lfgraph_register_stages(register):
    register(VrViewer)
