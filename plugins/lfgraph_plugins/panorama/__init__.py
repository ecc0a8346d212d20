"""Wide scenes from captures turned about the vertical axis: yaw estimation and cylinder merge."""

from lfgraph import hookimpl
from lfgraph_plugins.panorama.stage import WideScene


@hookimpl
def lfgraph_register_stages(register):
    register(WideScene)
