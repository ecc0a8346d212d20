"""lfgraph: a batch engine for plenoptic captures.

The engine (this package) knows no particular stage. It is built in layers, each a folder that
imports only the layers below it (``tests/engine/test_layers.py`` holds the list and checks it):

* ``core`` — error vocabulary, fingerprints, file locks, progress, deprecated aliases;
* ``config`` — YAML with source positions, the pipeline and catalog models;
* ``plugins`` — the stage and reader contract, recipes, the registry, plugin loading (with
  ``hookspecs``, ``params`` and the shared data model ``model``);
* ``store`` — zarr stores written atomically and read verified, which files are lfgraph's;
* ``plan`` — a pipeline and catalog compiled into (capture × node) tasks with their cache keys;
* ``run`` — the tasks run on dask: each node reused or computed, results.csv, the summary;
* ``cli`` and :func:`open` on top.

The built-in stages live in the ``lfgraph_plugins`` distribution folder ``plugins/`` and
register through the ``lfgraph`` entry-point group, as any third-party plugin does.
"""

from lfgraph.core import deprecation
from lfgraph.hookspecs import hookimpl
from lfgraph.plugins.stage import Params, Reader, Stage, StageContext

deprecation.install()  # the module paths of the release before the layers (lfgraph.plugins.stage …)


def open(path, *, white=None, reader=None, decode=False, storage_options=None):  # noqa: A001 - like xarray's
    """Open a capture (any installed reader's) or an lfgraph store — a folder, or a URL such as
    ``s3://bucket/w/cap/node.zarr`` — as an ``xarray.Dataset``.

    See :func:`lfgraph.opening.open_any` for the parameters.
    """
    from lfgraph.opening import open_any

    return open_any(path, white=white, reader=reader, decode=decode, storage_options=storage_options)


__all__ = ["hookimpl", "open", "Params", "Reader", "Stage", "StageContext"]
__version__ = "0.1.0"
