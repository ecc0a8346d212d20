"""The stage and reader registries filled by the ``lfgraph_register_*`` hooks.

Every stage and reader is known by its id (``select-views``) and by its qualified id
``distribution:id`` (``lfgraph:select-views``). An id that two distributions provide is
*ambiguous*: neither wins, the bare id is an error naming both, and a pipeline (``plugin:``) or
catalog (``driver:``) picks one by its qualified id. So an installed package can never shadow
another's stage, whatever the order its entry points load in.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from lfgraph.core.errors import did_you_mean
from lfgraph.plugins.recipes import Recipe
from lfgraph.plugins.stage import Params, Reader, Stage


class RegistrationError(ValueError):
    """A plugin registered something malformed or a duplicate id."""


@dataclass
class Registry:
    """Stages and readers by id, each with the plugin that registered it."""

    stages: dict[str, type[Stage]] = field(default_factory=dict)
    readers: dict[str, type[Reader]] = field(default_factory=dict)
    recipes: dict[str, type[Recipe]] = field(default_factory=dict)
    owner: dict[str, str] = field(default_factory=dict)  # "kind:id" → entry-point name
    errors: list[str] = field(default_factory=list)
    #: "kind:id" → [(distribution, entry point, class)] of every provider, in load order.
    providers: dict[str, list[tuple[str, str, type]]] = field(default_factory=dict)

    def register_stage(self, cls: type, *, plugin: str, distribution: str = "?") -> None:
        """Register a :class:`Stage` subclass on behalf of entry point ``plugin`` of ``distribution``."""
        self._add(self.stages, cls, Stage, plugin=plugin, distribution=distribution, kind="stage")

    def register_reader(self, cls: type, *, plugin: str, distribution: str = "?") -> None:
        """Register a :class:`Reader` subclass on behalf of entry point ``plugin`` of ``distribution``."""
        self._add(self.readers, cls, Reader, plugin=plugin, distribution=distribution, kind="reader")

    def register_recipe(self, cls: type, *, plugin: str, distribution: str = "?") -> None:
        """Register a :class:`~lfgraph.plugins.recipes.Recipe` subclass on behalf of entry point ``plugin``."""
        self._add(self.recipes, cls, Recipe, plugin=plugin, distribution=distribution, kind="recipe")

    def recipe(self, recipe_id: str) -> type[Recipe]:
        """Return the recipe class for ``recipe_id`` (or ``distribution:id``); ``KeyError`` when
        unknown or ambiguous."""
        return self._lookup(self.recipes, "recipe", recipe_id, "recipe")

    def _add(self, table: dict, cls: type, base: type, *, plugin: str, distribution: str, kind: str) -> None:
        problem = _problem(cls, base)
        if problem:
            self.errors.append(f"plugin {plugin!r}: {kind} {cls!r} {problem}")
            return
        key = f"{kind}:{cls.id}"
        known = self.providers.setdefault(key, [])
        same = [p for p in known if p[0] == distribution]
        if same:
            self.errors.append(f"plugin {plugin!r}: {kind} id {cls.id!r} is already registered by "
                               f"{same[0][1]!r} of the same distribution {distribution!r}")
            return
        known.append((distribution, plugin, cls))
        if len(known) == 1:
            table[cls.id] = cls
            self.owner[key] = plugin
            return
        table.pop(cls.id, None)  # ambiguous: no provider wins
        self.owner.pop(key, None)
        self.errors.append(f"{kind} id {cls.id!r} is provided by {_providers_text(known)}: it is "
                           f"ambiguous and none is used unless a pipeline names one as "
                           + " or ".join(f"'{d}:{cls.id}'" for d, _, _ in known))

    def stage(self, stage_id: str) -> type[Stage]:
        """Return the stage class for ``stage_id`` (or ``distribution:id``); ``KeyError`` with a
        suggestion when unknown, naming every provider when ambiguous."""
        return self._lookup(self.stages, "stage", stage_id, "plugin")

    def reader(self, reader_id: str) -> type[Reader]:
        """Return the reader class for ``reader_id`` (or ``distribution:id``); ``KeyError`` with a
        suggestion when unknown, naming every provider when ambiguous."""
        return self._lookup(self.readers, "reader", reader_id, "driver")

    def distribution(self, kind: str, cls: type) -> str:
        """The distribution that registered ``cls`` as a ``kind`` ("stage" or "reader")."""
        for dist, _, known in self.providers.get(f"{kind}:{cls.id}", []):
            if known is cls:
                return dist
        return "?"

    def _lookup(self, table: dict, kind: str, key: str, what: str):
        key = str(key)
        known = self.providers.get(f"{kind}:{key}", [])
        if len(known) > 1:
            raise KeyError(f"{what} {key!r} is ambiguous: provided by {_providers_text(known)}; name one as "
                           + " or ".join(f"'{d}:{key}'" for d, _, _ in known))
        if ":" in key and key not in table:
            dist, _, sid = key.partition(":")
            for d, _, cls in self.providers.get(f"{kind}:{sid}", []):
                if d == dist:
                    return cls
            raise KeyError(f"unknown {what} {key!r}: no distribution {dist!r} provides a {kind} {sid!r}"
                           + (f" (provided by {_providers_text(self.providers[f'{kind}:{sid}'])})"
                              if self.providers.get(f"{kind}:{sid}") else ""))
        return _lookup(table, key, what)


def _providers_text(known) -> str:
    return " and ".join(f"distribution {d!r} (entry point {p!r})" for d, p, _ in known)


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
    if base is Recipe:
        return ""
    if not (isinstance(cls.Params, type) and issubclass(cls.Params, Params)):
        return "has a Params that is not an lfgraph.Params model"
    if base is Stage and issubclass(cls, Reader):
        return "is a Reader: register it with lfgraph_register_readers"
    return ""
