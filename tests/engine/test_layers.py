"""The engine's import layers: every import in ``lfgraph/`` and ``plugins/`` runs downward, and
no modules (nor plugin packages) import each other in a circle.

The truth is the ordered list :data:`LAYERS` below, written by hand from the design (see
``lfgraph/__init__.py``); the imports are read from the source with :mod:`ast` (those inside
functions and under ``TYPE_CHECKING`` too), nothing is imported.
"""

from __future__ import annotations

import ast
from pathlib import Path

from lfgraph.core.deprecation import MOVED

ROOT = Path(__file__).resolve().parents[2]
PACKAGES = {"lfgraph": ROOT / "lfgraph", "lfgraph_plugins": ROOT / "plugins" / "lfgraph_plugins"}

#: The engine's layers, bottom up: a module may import its own layer and those below. A module
#: belongs to the layer of the longest prefix listed (``lfgraph.store.stores`` → "store").
LAYERS = [
    ("core", ["lfgraph.core", "lfgraph.errors", "lfgraph.model"]),
    ("config", ["lfgraph.config"]),
    ("plugins", ["lfgraph.params", "lfgraph.hookspecs", "lfgraph.plugins"]),
    ("store", ["lfgraph.store"]),
    ("plan", ["lfgraph.plan"]),
    ("run", ["lfgraph.run"]),
    ("surface", ["lfgraph", "lfgraph.opening", "lfgraph.cli", "lfgraph.testing", "lfgraph.__main__", *sorted(MOVED)]),
    ("plugin packages", ["lfgraph_plugins"]),
]

#: Old module paths kept one release for third-party plugins (alias modules without a file): no
#: module of this repository imports them.
DEPRECATED = set(MOVED)

#: Circles between plugin packages that exist today, left to the plugins' owners: a pair listed
#: here may import each other; any other circle fails.
KNOWN_PLUGIN_CIRCLES: set[frozenset[str]] = set()

#: Module circles inside one plugin package that exist today, left to the plugin's owner.
KNOWN_MODULE_CIRCLES: list[list[str]] = []

#: Private names imported from another package that exist today, left to the plugin's owner.
KNOWN_PRIVATE_IMPORTS: set[tuple[str, str]] = set()


def module_name(path: Path) -> str:
    for top, folder in PACKAGES.items():
        if path.is_relative_to(folder):
            parts = (top,) + path.relative_to(folder).with_suffix("").parts
            return ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
    raise ValueError(path)


def all_modules() -> dict[str, Path]:
    """Every module of the repository by name (the deprecated aliases too, at their old path)."""
    known = {module_name(p): p for folder in PACKAGES.values() for p in sorted(folder.rglob("*.py"))}
    return {**known, **{old: ROOT / "lfgraph" / "core" / "deprecation.py" for old in MOVED}}


def imports_of(name: str, path: Path, known: dict[str, Path]) -> list[tuple[str, int]]:
    """(imported module of this repository, line) for every import statement in ``path``."""
    package = name if path.name == "__init__.py" else name.rpartition(".")[0]
    found = []
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"), str(path))):
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = package.split(".")[: len(package.split(".")) - node.level + 1]
                base = ".".join(parts + ([base] if base else []))
            # ``from pkg import mod`` imports the module pkg.mod; ``from mod import name`` imports mod
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        else:
            continue
        for target in dict.fromkeys(targets):
            while target and target not in known:  # ``import a.b.c`` of a name inside a.b
                target = target.rpartition(".")[0]
            if target and target != name:
                found.append((target, node.lineno))
    return found


def layer_of(name: str) -> int:
    best, index = "", None
    for i, (_, prefixes) in enumerate(LAYERS):
        for prefix in prefixes:
            if (name == prefix or name.startswith(prefix + ".")) and len(prefix) > len(best):
                best, index = prefix, i
    assert index is not None, f"module {name} is in no layer: add it to LAYERS in {__file__}"
    return index


def import_graph() -> tuple[dict[str, Path], dict[str, list[tuple[str, int]]]]:
    known = all_modules()
    return known, {name: imports_of(name, path, known) for name, path in known.items() if name not in MOVED}


def circles(graph: dict[str, set[str]]) -> list[list[str]]:
    """The strongly connected components of more than one node (Tarjan, iterative)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    found: list[list[str]] = []
    for root in sorted(graph):
        if root in index:
            continue
        work = [(root, iter(sorted(graph[root])))]
        index[root] = low[root] = len(index)
        stack.append(root)
        on_stack.add(root)
        while work:
            node, children = work[-1]
            child = next(children, None)
            if child is not None:
                if child not in index:
                    index[child] = low[child] = len(index)
                    stack.append(child)
                    on_stack.add(child)
                    work.append((child, iter(sorted(graph.get(child, ())))))
                elif child in on_stack:
                    low[node] = min(low[node], index[child])
                continue
            work.pop()
            if work:
                low[work[-1][0]] = min(low[work[-1][0]], low[node])
            if low[node] == index[node]:
                component = []
                while True:
                    member = stack.pop()
                    on_stack.discard(member)
                    component.append(member)
                    if member == node:
                        break
                if len(component) > 1:
                    found.append(sorted(component))
    return found


def test_every_import_runs_down_the_layers():
    known, graph = import_graph()
    upward = [f"{known[name].relative_to(ROOT)}:{line}: {name} ({LAYERS[layer_of(name)][0]}) imports "
              f"{target} ({LAYERS[layer_of(target)][0]})"
              for name, targets in graph.items() for target, line in targets
              if layer_of(target) > layer_of(name)]
    assert not upward, "imports that run up the layers:\n" + "\n".join(upward)


def test_no_module_imports_a_deprecated_path():
    known, graph = import_graph()
    used = [f"{known[name].relative_to(ROOT)}:{line}: {name} imports the deprecated {target}"
            for name, targets in graph.items() for target, line in targets if target in DEPRECATED]
    assert not used, "\n".join(used)


def test_private_names_stay_inside_their_package():
    known = all_modules()
    found = []
    for name, path in known.items():
        if name in MOVED:
            continue
        package = name if path.name == "__init__.py" else name.rpartition(".")[0]
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if not (isinstance(node, ast.ImportFrom) and node.module and not node.level
                    and node.module.split(".")[0] in PACKAGES):
                continue
            source_package = node.module if node.module in known and known[node.module].name == "__init__.py" \
                else node.module.rpartition(".")[0]
            for alias in node.names:
                private = alias.name.startswith("_") and not alias.name.startswith("__")
                if private and source_package != package and (name, f"{node.module}.{alias.name}") not in KNOWN_PRIVATE_IMPORTS:
                    found.append(f"{path.relative_to(ROOT)}:{node.lineno}: {name} imports the private "
                                 f"{node.module}.{alias.name} of another package")
    assert not found, "\n".join(found)


def test_no_import_circle_between_modules():
    known, graph = import_graph()
    found = [c for c in circles({name: {t for t, _ in targets} for name, targets in graph.items()})
             if c not in KNOWN_MODULE_CIRCLES]
    assert not found, "modules importing each other in a circle:\n" + "\n".join(
        " -> ".join(c) for c in found)


def test_no_import_circle_between_plugin_packages():
    known, graph = import_graph()

    def package(name: str) -> str | None:
        parts = name.split(".")
        return parts[1] if parts[0] == "lfgraph_plugins" and len(parts) > 1 else None

    edges: dict[str, set[str]] = {}
    for name, targets in graph.items():
        for target, _ in targets:
            a, b = package(name), package(target)
            if a and b and a != b:
                edges.setdefault(a, set()).add(b)
                edges.setdefault(b, set())
    unknown = []
    for component in circles(edges):
        inside = {(a, b) for a in component for b in edges[a] if b in component}
        unknown += [f"{a} -> {b}" for a, b in sorted(inside) if frozenset((a, b)) not in KNOWN_PLUGIN_CIRCLES]
    assert not unknown, "plugin packages importing each other in a circle (not a known one):\n" + "\n".join(unknown)


#: One name each old module had (from the release before the layers) and where it lives now.
OLD_NAMES = [("lfgraph.stage", "Stage", "lfgraph.plugins.stage"), ("lfgraph.recipes", "Recipe", "lfgraph.plugins.recipes"),
             ("lfgraph.registry", "RegistrationError", "lfgraph.plugins.registry"),
             ("lfgraph.progress", "report", "lfgraph.core.progress"),
             ("lfgraph.compile", "compile_pipeline", "lfgraph.plan.compile"),
             ("lfgraph.results", "roi_table", "lfgraph.plugins.stage"),
             ("lfgraph.execute", "NodeResult", "lfgraph.run.outcomes"),
             ("lfgraph.execute", "run_plan", "lfgraph.run.execute"),
             ("lfgraph.store", "write_store", "lfgraph.store.stores"),
             ("lfgraph.plugins", "load_plugins", "lfgraph.plugins.loading")]


def test_old_paths_still_import_with_a_deprecation_warning():
    import importlib
    import warnings

    for old, name, new in OLD_NAMES:
        module = importlib.import_module(old)
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            value = getattr(module, name) if name not in vars(module) else None
        if value is None:  # already forwarded once in this process: found directly, no warning
            value = vars(module)[name]
        else:
            assert any(issubclass(w.category, DeprecationWarning) and new in str(w.message) for w in caught), (old, name)
        assert value is getattr(importlib.import_module(new), name), (old, name)
