"""napari sample data: the demo's embedded synthetic Illum capture, generated on demand.

The synthetic camera renders the raw capture and its white images into a temporary folder (as
the demo's ``source`` node does, with the demo catalog's ``size`` and ``seed``); the capture is
then decoded like any Lytro file through ``lfgraph.open(..., decode=True)``.
"""

from __future__ import annotations

import tempfile
from pathlib import Path

from lfgraph_plugins.napari.layers import LayerData, dataset_layers

#: The demo catalog's ``synthetic-illum`` entry: a 120×170-lenslet crop, seed 0.
DEMO_SIZE = (120, 170)


def synthetic_capture(size: tuple[int, int] = DEMO_SIZE, seed: int = 0) -> list[LayerData]:
    """Render the demo's synthetic capture and return its decoded light field's layers.

    Parameters
    ----------
    size : (int, int)
        Lenslet rows × columns of the sensor crop.
    seed : int

    Returns
    -------
    list of napari LayerData tuples
    """
    import lfgraph
    from lfgraph import StageContext
    from lfgraph_plugins.synthetic_camera.reader import SyntheticLytro

    folder = Path(tempfile.mkdtemp(prefix="lfgraph-napari-sample-"))
    reader = SyntheticLytro()
    ctx = StageContext(capture="synthetic-illum", node="source", artifact_dir=folder)
    raw = reader.run({}, reader.Params(size=tuple(size), seed=seed), ctx)
    files = raw.attrs["synthetic_files"]
    ds = lfgraph.open(files["lfr"], white=files["white_images"], decode=True)
    return dataset_layers(ds, name="synthetic-illum")
