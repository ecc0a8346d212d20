"""Best-focus α per region of interest (Tenengrad greedy search + sub-step refinement)."""

from lfgraph import hookimpl
from lfgraph_plugins.alpha_search.stage import AlphaSearch


@hookimpl
def lfgraph_register_stages(register):
    register(AlphaSearch)
