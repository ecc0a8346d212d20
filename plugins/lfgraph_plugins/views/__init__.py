"""View selection and pixel cropping."""

from lfgraph import hookimpl
from lfgraph_plugins.views.stage import SelectViews


@hookimpl
def lfgraph_register_stages(register):
    register(SelectViews)
