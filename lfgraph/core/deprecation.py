"""Old import paths kept for one release, for third-party plugins written against them.

The engine's modules moved into layer subpackages; :data:`MOVED` lists each old module and where
its names went. :func:`install` (called by ``lfgraph/__init__.py``) registers a lazy alias
module for each, so ``from lfgraph.stage import Stage`` still works, warning once per name with
a ``DeprecationWarning`` that names the new module. A package whose module became a folder
(``lfgraph.store``, ``lfgraph.plugins``) forwards its old names with :func:`moved_to` instead,
and a module that keeps its path but lost some names forwards those with :func:`moved`.
Nothing in this repository imports an old path (``tests/engine/test_layers.py`` checks).
"""

from __future__ import annotations

import importlib
import sys
import types
import warnings
from typing import Any, Callable

#: Old module → the modules its names moved to, searched in order.
MOVED: dict[str, tuple[str, ...]] = {
    "lfgraph.stage": ("lfgraph.plugins.stage",),
    "lfgraph.recipes": ("lfgraph.plugins.recipes",),
    "lfgraph.registry": ("lfgraph.plugins.registry",),
    "lfgraph.progress": ("lfgraph.core.progress",),
    "lfgraph.compile": ("lfgraph.plan.compile",),
    "lfgraph.results": ("lfgraph.run.results", "lfgraph.plugins.stage"),
    "lfgraph.execute": ("lfgraph.run.outcomes", "lfgraph.run.execute", "lfgraph.run.node", "lfgraph.run.graph",
                        "lfgraph.run.reuse", "lfgraph.run.schedulers"),
}


def moved_to(old: str, *new: str) -> Callable[[str], Any]:
    """A module ``__getattr__`` for ``old`` that finds each name in the first of ``new`` defining it.

    Parameters
    ----------
    old : str
        The old module's name (for the warning).
    *new : str
        The modules the names moved to, searched in order; imported on first use.
    """

    def __getattr__(name: str) -> Any:
        if name.startswith("__"):
            raise AttributeError(name)
        for target in new:
            module = importlib.import_module(target)
            if name in vars(module):
                warnings.warn(f"{old}.{name} moved to {target}.{name}; the old path goes in the next release",
                              DeprecationWarning, stacklevel=2)
                value = vars(sys.modules[old])[name] = vars(module)[name]  # found directly from now on
                return value
        raise AttributeError(f"module {old!r} has no attribute {name!r}")

    return __getattr__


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


def install() -> None:
    """Register an alias module for every entry of :data:`MOVED` (importing none of the targets)."""
    for old, new in MOVED.items():
        if old in sys.modules:
            continue
        alias = types.ModuleType(old, f"Deprecated: moved to {', '.join(new)}; this path goes in the next release.")
        alias.__getattr__ = moved_to(old, *new)
        sys.modules[old] = alias
        parent, _, child = old.rpartition(".")
        setattr(sys.modules[parent], child, alias)


def models_from_keywords(keywords: dict[str, Any], models: tuple[Any, ...], *, what: str, instead: str,
                         stacklevel: int = 3) -> tuple[Any, ...]:
    """Frozen dataclasses built from a function's old flat keywords, with a ``DeprecationWarning``.

    For a function whose loose keyword parameters were grouped into models: each keyword goes to
    the model with a field of that name.

    Parameters
    ----------
    keywords : dict
        The old keywords as passed (each a field name of one of ``models``).
    models : tuple
        Per model, its class (built from the keywords it takes) or a default instance (copied
        with ``dataclasses.replace`` and the keywords it takes).
    what, instead : str
        The function's name, and the new call form, for the messages.
    stacklevel : int
        Of the warning (3: the caller of the function that calls this).

    Returns
    -------
    tuple
        One instance per entry of ``models``, in order.

    Raises
    ------
    TypeError
        On a keyword that is no field of any model.
    """
    import dataclasses

    names = [{f.name for f in dataclasses.fields(m)} for m in models]
    unknown = sorted(set(keywords).difference(*names))
    if unknown:
        raise TypeError(f"{what}() got unexpected keyword argument(s) {', '.join(unknown)}")
    warnings.warn(f"{what}() with the flat keywords {', '.join(sorted(keywords))} is deprecated (they go in the next "
                  f"release): pass {instead}", DeprecationWarning, stacklevel=stacklevel)
    built = []
    for model, fields in zip(models, names):
        given = {k: v for k, v in keywords.items() if k in fields}
        built.append(model(**given) if isinstance(model, type) else dataclasses.replace(model, **given))
    return tuple(built)
