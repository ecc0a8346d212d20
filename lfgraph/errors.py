"""The project's error for input files it cannot read, and the bounds on sizes read from files.

Every reader failure is one :class:`InputError` (a ``ValueError``) whose message starts with the
file and names the key or byte offset and what was expected, e.g.
``scene/parameters.cfg: [extrinsics] num_cams_x = 1000000000: expected a whole number 1…256``.

Sizes and counts read from a file are checked against bounds and against the files that exist
*before* anything is allocated: a hostile header never makes lfgraph build a huge list or array.
The bounds of a format live with its reader (``lfgraph_plugins.readers.bounds``,
``lfgraph_plugins.lytro.bounds``); only the generic JSON nesting bound is here.
"""

from __future__ import annotations

#: Deepest JSON nesting accepted in file metadata (real Lytro metadata is < 10 deep).
MAX_JSON_DEPTH = 64


#: Names that moved to the plugin whose bound they are (deprecated aliases, one release).
_MOVED = {"MAX_VIEWS_PER_AXIS": "lfgraph_plugins.readers.bounds", "MAX_VIEWS": "lfgraph_plugins.readers.bounds",
          "MAX_IMAGE_SIDE": "lfgraph_plugins.lytro.bounds", "MAX_CONTAINER_BYTES": "lfgraph_plugins.lytro.bounds"}


def __getattr__(name: str):
    from lfgraph.core.deprecation import moved

    return moved(__name__, name, _MOVED)


class InputError(ValueError):
    """A file lfgraph reads is malformed or out of bounds; the message names the file and why."""


def json_depth_problem(doc, *, limit: int = MAX_JSON_DEPTH) -> str:
    """``""`` when ``doc`` nests at most ``limit`` deep, else the key path where it goes deeper.

    Iterative, so any depth is checked without recursion.
    """
    stack = [(doc, "", 1)]
    while stack:
        node, path, depth = stack.pop()
        if isinstance(node, dict):
            items = [(f"{path}.{k}" if path else str(k), v) for k, v in node.items()]
        elif isinstance(node, list):
            items = [(f"{path}[{i}]", v) for i, v in enumerate(node)]
        else:
            continue
        if depth > limit:
            return f"nested more than {limit} deep at {path or 'the top level'}"
        stack.extend((v, p, depth + 1) for p, v in items)
    return ""
