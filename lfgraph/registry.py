"""The stage and reader registries filled by the ``lfgraph_register_*`` hooks."""

from __future__ import annotations

import difflib
from dataclasses import dataclass, field

from lfgraph.stage import Params, Reader, Stage


class RegistrationError(ValueError):
    """A plugin registered something malformed or a duplicate id."""


@dataclass
class Registry:
    """Stages and readers by id, each with the plugin that registered it."""

    stages: dict[str, type[Stage]] = field(default_factory=dict)
    readers: dict[str, type[Reader]] = field(default_factory=dict)
    owner: dict[str, str] = field(default_factory=dict)
    errors: list[str] = field(default_factory=list)

    def register_stage(self, cls: type, *, plugin: str) -> None:
        """Register a :class:`Stage` subclass on behalf of ``plugin``."""
        self._add(self.stages, cls, Stage, plugin=plugin, kind="stage")

    def register_reader(self, cls: type, *, plugin: str) -> None:
        """Register a :class:`Reader` subclass on behalf of ``plugin``."""
        self._add(self.readers, cls, Reader, plugin=plugin, kind="reader")

    def _add(self, table: dict, cls: type, base: type, *, plugin: str, kind: str) -> None:
        problem = _problem(cls, base)
        if problem:
            self.errors.append(f"plugin {plugin!r}: {kind} {cls!r} {problem}")
            return
        key = f"{kind}:{cls.id}"
        if cls.id in table:
            self.errors.append(
                f"plugin {plugin!r}: {kind} id {cls.id!r} is already registered by {self.owner[key]!r}"
            )
            return
        table[cls.id] = cls
        self.owner[key] = plugin

    def stage(self, stage_id: str) -> type[Stage]:
        """Return the stage class for ``stage_id`` or raise ``KeyError`` with a suggestion."""
        return _lookup(self.stages, stage_id, "plugin")

    def reader(self, reader_id: str) -> type[Reader]:
        """Return the reader class for ``reader_id`` or raise ``KeyError`` with a suggestion."""
        return _lookup(self.readers, reader_id, "driver")


def did_you_mean(name: str, choices) -> str:
    """Return ``"; did you mean 'x'?"`` for the closest choice, or ``""``.

    A choice with the same letters (a transposition such as ``stpe`` → ``step``) or differing
    only in case wins; otherwise difflib's closest match above a 0.5 ratio.
    """
    name, choices = str(name), [str(c) for c in choices]
    for same in (lambda c: c.lower() == name.lower(), lambda c: sorted(c) == sorted(name)):
        hits = [c for c in choices if c != name and same(c)]
        if hits:
            return f"; did you mean {hits[0]!r}?"
    close = difflib.get_close_matches(name, choices, n=1, cutoff=0.5)
    return f"; did you mean {close[0]!r}?" if close else ""


def _lookup(table: dict, key: str, what: str):
    try:
        return table[key]
    except KeyError:
        raise KeyError(f"unknown {what} {key!r}{did_you_mean(key, table)}") from None


def _problem(cls: type, base: type) -> str:
    if not (isinstance(cls, type) and issubclass(cls, base)):
        return f"is not a subclass of {base.__name__}"
    if not cls.id or not isinstance(cls.id, str):
        return "has no id"
    if not (isinstance(cls.Params, type) and issubclass(cls.Params, Params)):
        return "has a Params that is not an lfgraph.Params model"
    if base is Stage and issubclass(cls, Reader):
        return "is a Reader: register it with lfgraph_register_readers"
    return ""
