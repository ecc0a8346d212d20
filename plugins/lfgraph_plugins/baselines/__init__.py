"""LFToolbox baselines: Dansereau's 4-D planar and hyperfan frequency-domain filters.

Kernels: :mod:`.freq_filters` (build H as LFToolbox does), :mod:`.filt4d` (apply it, as
``LFFilt4DFFT``), :mod:`.alpha` (LFToolbox's axis names and slopes in lfgraph's terms, mapped there once: every other
module names the axes ``(u, v, y, x)``). Stages: ``planar-filter`` and
``hyperfan-filter`` (:mod:`.stage`).
"""

from lfgraph import hookimpl
from lfgraph_plugins.baselines.stage import HyperfanFilter, PlanarFilter


@hookimpl
def lfgraph_register_stages(register):
    register(PlanarFilter)
    register(HyperfanFilter)
