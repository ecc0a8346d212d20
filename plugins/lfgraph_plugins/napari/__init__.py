"""lfgraph in napari: a reader for stores, workdirs and raw captures, sample data and a refocus widget.

Installed with ``pip install "lfgraph[napari]"`` plus a Qt binding; napari discovers it through
the ``napari.manifest`` entry point (``napari.yaml`` beside this file). :mod:`.layers` turns
lfgraph datasets into napari layer data without importing napari.
"""
