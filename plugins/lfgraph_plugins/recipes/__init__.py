"""Recipes of the built-in stages: the pipelines commands such as ``lfgraph decode`` build."""

from lfgraph import hookimpl


@hookimpl
def lfgraph_register_recipes(register):
    from lfgraph_plugins.recipes.decode import DecodeRecipe

    register(DecodeRecipe)
