"""The ``lfgraph_*`` hooks a plugin may implement.

Registration is by callback (as in simonw/llm and tox 4): the engine passes a ``register``
callable, so duplicates and malformed stages are caught in one place with the plugin named.
"""

from __future__ import annotations

from typing import Callable

import pluggy

PROJECT = "lfgraph"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def lfgraph_register_stages(register: Callable[[type], None]) -> None:
    """Register processing stages.

    Parameters
    ----------
    register : callable
        Call ``register(StageClass)`` once per :class:`lfgraph.stage.Stage` subclass.
    """


@hookspec
def lfgraph_register_readers(register: Callable[[type], None]) -> None:
    """Register readers and cameras: the drivers a data-catalog source may name.

    Parameters
    ----------
    register : callable
        Call ``register(ReaderClass)`` once per :class:`lfgraph.stage.Reader` subclass. A
        camera plugin registers its decode reader here, with the file patterns it opens.
    """


@hookspec
def lfgraph_register_recipes(register: Callable[[type], None]) -> None:
    """Register recipes: pipeline templates a command builds without YAML from the user.

    Parameters
    ----------
    register : callable
        Call ``register(RecipeClass)`` once per :class:`lfgraph.recipes.Recipe` subclass (e.g.
        the ``decode`` recipe ``lfgraph decode`` uses).
    """
