"""The plugin layer: the stage and reader contract, recipes, the registry and plugin loading.

Above :mod:`lfgraph.core` and :mod:`lfgraph.config`; nothing here knows a store, a plan or a run.
(The names of the former module ``lfgraph.plugins`` now live in :mod:`lfgraph.plugins.loading`
and are still found here, with a ``DeprecationWarning``, for one release.)
"""

from lfgraph.core.deprecation import moved_to

__getattr__ = moved_to(__name__, "lfgraph.plugins.loading")
