"""Lenslet grid: the shared :class:`GridModel` and its estimation from white / raw images.

Stage ``lenslet-grid`` (:mod:`.stage`) over the pure kernels :mod:`.estimate` (orchestration),
:mod:`.lattice` (basis from autocorrelation + spectrum), :mod:`.spots` (sub-pixel centres),
:mod:`.fit` (indexing, least-squares model), :mod:`.overlay` (PNG) and :mod:`.lytro_mla`
(nominal grid from Lytro metadata).
"""

from lfgraph import hookimpl
from lfgraph_plugins.lenslet.stage import LensletGrid


@hookimpl
def lfgraph_register_stages(register):
    register(LensletGrid)
