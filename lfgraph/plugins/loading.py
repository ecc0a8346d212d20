"""Tolerant plugin discovery through the ``lfgraph`` entry-point group.

pluggy's ``load_setuptools_entrypoints`` lets one broken plugin take the tool down, so — like
xarray's backend loader and napari's npe2 — each entry point is loaded here on its own: a
failure becomes a warning and a record that ``lfgraph plugins`` shows, and the CLI keeps
working. ``LFGRAPH_DISABLE_PLUGINS=name,name`` skips the named entry points (``*`` skips
all). A plugin whose hooks raise registers nothing: its registrations are kept aside and added
only once all its hooks returned.
"""

from __future__ import annotations

import os
import warnings
from dataclasses import dataclass, field
from functools import lru_cache
from importlib.metadata import entry_points

import pluggy

from lfgraph import hookspecs
from lfgraph.plugins.registry import Registry

ENTRY_POINT_GROUP = "lfgraph"
DISABLE_ENV = "LFGRAPH_DISABLE_PLUGINS"


class PluginLoadWarning(UserWarning):
    """A plugin failed to import or register; the others still load."""


@dataclass(frozen=True)
class PluginInfo:
    """One discovered entry point and what became of it."""

    name: str
    value: str
    distribution: str
    version: str
    status: str  # "loaded", "disabled" or "failed"
    error: str = ""


@dataclass
class Plugins:
    """The plugin manager, the filled registry and the load record."""

    manager: pluggy.PluginManager
    registry: Registry
    infos: list[PluginInfo] = field(default_factory=list)


def disabled_names() -> set[str]:
    """Entry-point names listed in ``LFGRAPH_DISABLE_PLUGINS`` (``*`` stands for all)."""
    return {n.strip() for n in os.environ.get(DISABLE_ENV, "").split(",") if n.strip()}


def load_plugins() -> Plugins:
    """Discover, import and register every ``lfgraph`` entry point.

    Returns
    -------
    Plugins
        The manager, a registry of stages and readers, and one :class:`PluginInfo` per entry
        point. Import or registration errors are recorded and warned about, never raised.
    """
    pm = _Manager(hookspecs.PROJECT)
    pm.add_hookspecs(hookspecs)
    registry = Registry()
    infos: list[PluginInfo] = []
    disabled = disabled_names()
    seen: dict[str, str] = {}
    for ep in sorted(entry_points(group=ENTRY_POINT_GROUP), key=lambda e: e.name):
        dist = ep.dist.name if ep.dist else "?"
        version = ep.dist.version if ep.dist else "?"
        if ep.name in seen:
            if seen[ep.name] != dist:  # two distributions claim one name: say so, keep the first
                message = f"entry point name {ep.name!r} is already used by distribution {seen[ep.name]!r}"
                warnings.warn(f"lfgraph plugin {ep.name!r} ({ep.value}) from {dist!r} ignored: {message}",
                              PluginLoadWarning, stacklevel=2)
                infos.append(PluginInfo(ep.name, ep.value, dist, version, "failed", message))
            continue  # else the same distribution found twice on sys.path
        seen[ep.name] = dist
        if ep.name in disabled or "*" in disabled:
            infos.append(PluginInfo(ep.name, ep.value, dist, version, "disabled"))
            continue
        try:
            module = ep.load()
            pm.register(module, name=ep.name)
            pending = _collect_registrations(pm, ep.name)
        except (Exception, SystemExit) as exc:  # noqa: BLE001 - a broken plugin must not break the CLI
            message = f"{type(exc).__name__}: {exc}"
            warnings.warn(f"lfgraph plugin {ep.name!r} ({ep.value}) failed to load: {message}",
                          PluginLoadWarning, stacklevel=2)
            infos.append(PluginInfo(ep.name, ep.value, dist, version, "failed", message))
            if pm.has_plugin(ep.name):
                pm.unregister(name=ep.name)
            continue
        for kind, cls in pending:
            add = {"stage": registry.register_stage, "reader": registry.register_reader,
                   "recipe": registry.register_recipe}[kind]
            add(cls, plugin=ep.name, distribution=dist)
        infos.append(PluginInfo(ep.name, ep.value, dist, version, "loaded"))
    for problem in registry.errors:
        warnings.warn(f"lfgraph: {problem}", PluginLoadWarning, stacklevel=2)
    return Plugins(pm, registry, infos)


class _Manager(pluggy.PluginManager):
    """pluggy's manager; a plugin's ``lfgraph_*`` function is a hook even without ``@hookimpl``
    (as pytest takes ``pytest_*`` functions), as it always was here."""

    def parse_hookimpl_opts(self, plugin, name: str):
        opts = super().parse_hookimpl_opts(plugin, name)
        if opts is None and name.startswith("lfgraph_") and callable(getattr(plugin, name, None)):
            opts = {"wrapper": False, "hookwrapper": False, "optionalhook": False, "tryfirst": False,
                    "trylast": False, "specname": None}
        return opts


def _collect_registrations(pm: pluggy.PluginManager, name: str) -> list[tuple[str, type]]:
    """Call plugin ``name``'s register hooks through pluggy (that plugin alone); return what it
    registered, in order."""
    pending: list[tuple[str, type]] = []
    others = [p for n, p in pm.list_name_plugin() if n != name]
    for hook_name, kind in (("lfgraph_register_stages", "stage"), ("lfgraph_register_readers", "reader"),
                            ("lfgraph_register_recipes", "recipe")):
        caller = pm.subset_hook_caller(hook_name, remove_plugins=others)
        caller(register=lambda cls, _kind=kind: pending.append((_kind, cls)))
    return pending


@lru_cache(maxsize=1)
def default_plugins() -> Plugins:
    """Load the plugins once per process (workers resolve nothing: tasks carry stages)."""
    return load_plugins()
