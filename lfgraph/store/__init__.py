"""The store layer: lfgraph's zarr stores (written atomically, read with every chunk checked),
their integrity checks, the chunk codecs, and which files of a workdir are lfgraph's.

Above :mod:`lfgraph.core`; knows no stage, plan or run. (The names of the former module
``lfgraph.store`` now live in :mod:`lfgraph.store.stores` and :mod:`lfgraph.store.replace` and are still found here, with a
``DeprecationWarning``, for one release.)
"""

from lfgraph.core.deprecation import moved_to

__getattr__ = moved_to(__name__, "lfgraph.store.stores", "lfgraph.store.replace", "lfgraph.store.integrity")
