"""lfgraph-mosaic: a mosaic-camera reader and an epipolar-plane-image stage.

Only the registration lives here; the stage classes import their kernels inside ``run`` so that
``lfgraph plugins`` and ``lfgraph validate`` stay fast.
"""

from lfgraph import hookimpl

from lfgraph_mosaic.stages import EpiStage, MosaicReader


@hookimpl
def lfgraph_register_readers(register):
    register(MosaicReader)


@hookimpl
def lfgraph_register_stages(register):
    register(EpiStage)
