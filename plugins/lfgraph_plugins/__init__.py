"""lfgraph's built-in stages, readers and cameras.

Each subpackage is one ``lfgraph`` entry point (see ``pyproject.toml``): a thin stage module over
a pure numpy kernel module. They register exactly as a third-party plugin would.
"""
