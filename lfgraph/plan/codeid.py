"""The code behind a stage, as a digest that joins its cache key.

A stage's code is the source of its own package — every ``.py`` file in the folder of the
module that defines the class (just that file for a single-module plugin) — plus, followed
through their ``import`` statements (also those inside functions), the modules of the same
top-level package they use. So a built-in ``alpha-search`` covers ``lfgraph_plugins/alpha_search``
and the refocus kernels it imports, and a third-party plugin is covered the same way. The
engine (``lfgraph``) is not part of any stage's code.

Nothing is imported to find the files: module names are mapped to paths under the top-level
package's folder. Files are hashed and parsed once per (path, size, ``mtime_ns``), and only for
the stages a plan uses, so ``lfgraph plugins`` never pays for it.
"""

from __future__ import annotations

import hashlib
import os
import re
import sys
import threading
from functools import lru_cache
from pathlib import Path

from lfgraph.core.fingerprint import file_sha256

ENGINE_PACKAGE = "lfgraph"

_imports: dict[tuple[str, int, int], tuple[str, ...]] = {}
_lock = threading.Lock()


def _module_path(root: Path, top: str, name: str) -> Path | None:
    """File of module ``name`` (``top.a.b``) under the top-level folder ``root``, or None."""
    parts = name.split(".")
    if parts[0] != top:
        return None
    base = root.joinpath(*parts[1:]) if len(parts) > 1 else root
    for candidate in (base / "__init__.py", base.with_suffix(".py")) if len(parts) > 1 else (base / "__init__.py",):
        if candidate.is_file():
            return candidate
    return None


def _top_root(top: str, module_file: Path) -> tuple[Path, bool]:
    """(folder of the top-level package, True) or (the single module file, False)."""
    mod = sys.modules.get(top)
    paths = list(getattr(mod, "__path__", []) or [])
    if paths:
        return Path(paths[0]).resolve(), True
    if mod is not None and getattr(mod, "__file__", None):
        return Path(mod.__file__).resolve(), False
    return module_file, False


_FROM = re.compile(r"^[ \t]*from[ \t]+(\.*[\w.]*)[ \t]+import[ \t]+(\([^)]*\)|[^\n#;]*)", re.M)
_IMPORT = re.compile(r"^[ \t]*import[ \t]+([^\n#;]*)", re.M)


def _imported_names(path: Path, module: str, is_package: bool) -> tuple[str, ...]:
    """Absolute module names imported anywhere in ``path`` (cached by size + mtime).

    A line scan, not a parse (fast enough for every compile): ``import a.b`` and
    ``from .x import y`` at any indentation, so imports inside functions count. A match inside
    a string only adds a file to the digest, never drops one.
    """
    st = os.stat(path)
    key = (str(path), st.st_size, st.st_mtime_ns)
    with _lock:
        hit = _imports.get(key)
    if hit is not None:
        return hit
    text = path.read_text(encoding="utf-8", errors="replace")
    package = module if is_package else module.rpartition(".")[0]
    found: list[str] = []
    for m in _IMPORT.finditer(text):
        found += [part.split(" as ")[0].strip() for part in m.group(1).split(",")]
    for m in _FROM.finditer(text):
        target, names = m.group(1), m.group(2).strip("() \t\n")
        level = len(target) - len(target.lstrip("."))
        if level:
            base = package.split(".")
            base = base[: len(base) - (level - 1)] if level > 1 else base
            prefix = ".".join(base + ([target.lstrip(".")] if target.lstrip(".") else []))
        else:
            prefix = target
        found.append(prefix)
        for part in names.replace("\n", " ").split(","):
            name = part.split(" as ")[0].strip()
            if name and name != "*":
                found.append(f"{prefix}.{name}")
    names_t = tuple(dict.fromkeys(n for n in found if n and all(p.isidentifier() for p in n.split("."))))
    with _lock:
        _imports[key] = names_t
    return names_t


def code_files(module: str, module_file: str | Path) -> list[Path]:
    """The source files that make up the code of a stage defined in ``module``.

    Parameters
    ----------
    module : str
        The defining module's name (``cls.__module__``).
    module_file : path
        Its file.

    Returns
    -------
    list of pathlib.Path
        Sorted, resolved ``.py`` files: the module's own package folder (or the module alone)
        and every module of the same top-level package reached through imports.
    """
    module_file = Path(module_file).resolve()
    top = module.split(".")[0]
    if top == ENGINE_PACKAGE:
        return [module_file]
    root, is_package = _top_root(top, module_file)
    start: list[tuple[Path, str, bool]] = []
    if is_package and "." in module or module_file.name == "__init__.py":
        folder = module_file.parent
        pkg = module if module_file.name == "__init__.py" else module.rpartition(".")[0]
        for f in sorted(folder.glob("*.py")):
            name = pkg if f.name == "__init__.py" else f"{pkg}.{f.stem}"
            start.append((f.resolve(), name, f.name == "__init__.py"))
    else:
        start.append((module_file, module, False))
    seen: dict[Path, None] = {}
    todo = list(start)
    while todo:
        path, name, pkg_init = todo.pop()
        if path in seen:
            continue
        seen[path] = None
        if not is_package:
            continue
        for imported in _imported_names(path, name, pkg_init):
            target = _module_path(root, top, imported)
            if target is not None and target.resolve() not in seen:
                todo.append((target.resolve(), imported, target.name == "__init__.py"))
    return sorted(seen)


def code_digest(files: list[Path]) -> str:
    """sha-256 over each file's path (relative to their common folder) and content digest."""
    if not files:
        return ""
    common = Path(os.path.commonpath([str(f.parent) for f in files]))
    h = hashlib.sha256()
    for f in files:
        h.update(f"{f.relative_to(common).as_posix()}\0{file_sha256(f)}\n".encode())
    return h.hexdigest()


@lru_cache(maxsize=None)
def distribution_version(name: str) -> str:
    """The installed version of distribution ``name`` ("?" when unknown)."""
    if not name or name == "?":
        return "?"
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version(name)
    except PackageNotFoundError:
        return "?"


def code_identity(cls: type, *, distribution: str = "?") -> dict:
    """``{"distribution", "version", "digest", "files"}`` of the code behind stage class ``cls``.

    ``digest`` is :func:`code_digest` of :func:`code_files`; a class whose module has no file
    (defined interactively) gets ``""``. Recomputed from the files' sizes and ``mtime_ns``
    each call; content is re-hashed only when those change.
    """
    mod = sys.modules.get(cls.__module__)
    module_file = getattr(mod, "__file__", None)
    files = code_files(cls.__module__, module_file) if module_file else []
    return {"distribution": distribution, "version": distribution_version(distribution),
            "digest": code_digest(files), "files": len(files)}
