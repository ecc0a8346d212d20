"""Deprecated aliases of names that moved: one release of warning, then gone."""

from __future__ import annotations

import importlib
import warnings


def moved(module: str, name: str, table: dict[str, str]):
    """The object ``name`` of ``module`` that moved to ``table[name]``, with a ``DeprecationWarning``.

    For a module's ``__getattr__``; the new home is imported only when the old name is used.

    Raises
    ------
    AttributeError
        When ``name`` is not in ``table`` (the module never had it).
    """
    if name not in table:
        raise AttributeError(f"module {module!r} has no attribute {name!r}")
    warnings.warn(f"{module}.{name} moved to {table[name]}.{name}; the old name goes in the next release",
                  DeprecationWarning, stacklevel=3)
    return getattr(importlib.import_module(table[name]), name)
