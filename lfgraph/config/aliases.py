"""Config keys renamed in this release, still read for one more under their old name.

A catalog entry is a *capture* everywhere (:mod:`lfgraph.model`): the YAML keys that called it a
*source* (``sources:`` of a catalog, a pipeline and a group, ``per_source:`` of a stage) are read
as their new names, each with one :class:`ConfigDeprecationWarning` that points at the old key as
config errors do (``file:line:col key: message``).
"""

from __future__ import annotations

import warnings

from lfgraph.config.errors import ConfigError
from lfgraph.config.yamlpos import KeyPath, PositionedYaml, dotted


class ConfigDeprecationWarning(FutureWarning):
    """A config file or command line uses a name that goes in the next release (shown to users)."""


#: ``(where, old, new)``: the key ``old`` of the mapping at ``where`` (``"*"``: any key) is ``new``.
PIPELINE_RENAMES: tuple[tuple[KeyPath, str, str], ...] = (
    ((), "sources", "captures"),
    (("groups", "*"), "sources", "captures"),
    (("stages", "*"), "per_source", "per_capture"),
)
CATALOG_RENAMES: tuple[tuple[KeyPath, str, str], ...] = (((), "sources", "captures"),)


def _mappings(data, where: KeyPath, path: KeyPath = ()):
    """``(key path, mapping)`` of every mapping of ``data`` matching ``where``."""
    if not isinstance(data, dict):
        return
    if not where:
        yield path, data
        return
    head, rest = where[0], where[1:]
    for key, value in list(data.items()):
        if head in ("*", key):
            yield from _mappings(value, rest, path + (key,))


def read_renamed_keys(doc: PositionedYaml, renames, errors: list[ConfigError]) -> None:
    """Read each old key of ``renames`` in ``doc`` as its new name, warning once per key.

    The key keeps its place in its mapping and its position (errors under it point into the
    file as before). Both names in one mapping is an error appended to ``errors``.

    Parameters
    ----------
    doc : PositionedYaml
        A loaded pipeline or catalog; changed in place.
    renames : sequence of (key path, str, str)
        :data:`PIPELINE_RENAMES` or :data:`CATALOG_RENAMES`.
    errors : list of ConfigError
        Where a doubled key is reported.
    """
    for where, old, new in renames:
        for path, mapping in list(_mappings(doc.data, where)):
            if old not in mapping:
                continue
            line, col = doc.where(path + (old,))
            if new in mapping:
                errors.append(doc.error(path + (old,), f"{old!r} is the old name of {new!r}: give only {new!r}"))
                continue
            renamed = {new if k == old else k: v for k, v in mapping.items()}
            mapping.clear()
            mapping.update(renamed)
            n = len(path) + 1
            for key in [k for k in doc.positions if k[:n] == path + (old,)]:
                doc.positions[path + (new,) + key[n:]] = doc.positions.pop(key)
            warnings.warn(f"{doc.file}:{line}:{col} {dotted(path + (old,))}: {old!r} is the old name of {new!r} "
                          f"(a catalog entry is a capture); it is read until the next release",
                          ConfigDeprecationWarning, stacklevel=2)
