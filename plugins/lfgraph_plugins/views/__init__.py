"""View selection and pixel cropping; the view-orientation check."""

from lfgraph import hookimpl
from lfgraph_plugins.views.orientation_stage import CheckOrientation
from lfgraph_plugins.views.stage import SelectViews


@hookimpl
def lfgraph_register_stages(register):
    register(SelectViews)
    register(CheckOrientation)
