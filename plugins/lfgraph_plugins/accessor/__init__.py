"""The ``ds.lf`` xarray accessor (:mod:`.lightfield`): importing this package registers it.

:mod:`lfgraph_plugins` imports it, so ``ds.lf`` exists on every dataset once any lfgraph plugin
(or ``lfgraph.open``) has been loaded; in a notebook, ``import lfgraph_plugins.accessor`` does it
explicitly.
"""

from lfgraph_plugins.accessor.lightfield import LightFieldAccessor

__all__ = ["LightFieldAccessor"]
