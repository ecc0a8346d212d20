"""Recipes of the built-in stages — the pipelines commands such as ``lfgraph decode`` build — and
the ``lfgraph decode`` command itself."""

from lfgraph import hookimpl


@hookimpl
def lfgraph_register_recipes(register):
    from lfgraph_plugins.recipes.decode import DecodeRecipe

    register(DecodeRecipe)


@hookimpl
def lfgraph_add_commands(subparsers, context):
    from lfgraph_plugins.recipes.decode_command import add_parser

    add_parser(subparsers, context)
