"""Safe YAML loading that remembers where every key and value came from.

The document is composed with PyYAML's safe loader (no Python objects are ever constructed
from tags), then converted to plain dicts / lists while recording the ``(line, col)`` of every
key path, so later validation errors can point at ``file:line:col``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from lfgraph.config.errors import ConfigError, ConfigErrors

KeyPath = tuple  # of str | int


@dataclass
class PositionedYaml:
    """A loaded YAML document and the position of each key path in it."""

    file: str
    data: Any
    positions: dict[KeyPath, tuple[int, int]] = field(default_factory=dict)

    def where(self, path: KeyPath) -> tuple[int, int]:
        """Return ``(line, col)`` of ``path`` or of its nearest recorded ancestor."""
        path = tuple(path)
        while path and path not in self.positions:
            path = path[:-1]
        return self.positions.get(path, (1, 1))

    def error(self, path: KeyPath, message: str) -> ConfigError:
        """Build a :class:`ConfigError` located at ``path``."""
        line, col = self.where(path)
        return ConfigError(self.file, line, col, dotted(path), message)


def dotted(path: KeyPath) -> str:
    """Render a key path as ``stages.stack.params.alpha[0]``."""
    out = ""
    for part in path:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out


def load_yaml(path: str | Path, *, display: str | None = None) -> PositionedYaml:
    """Safe-load ``path`` with positions.

    Anchors and aliases are expanded (each alias path gets the anchor's position), ``<<``
    merge keys follow YAML 1.1 (explicit keys win; earlier maps of a merge list win).

    Raises
    ------
    ConfigErrors
        When the file is missing, unreadable, not valid YAML, has duplicate keys, recursive
        aliases, expands to more than :data:`MAX_VALUES` values (an alias bomb), is nested too
        deeply, or is not a mapping at the top level.
    """
    path = Path(path)
    name = display or str(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise ConfigErrors([ConfigError(name, 0, 0, "", "file not found")]) from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ConfigErrors([ConfigError(name, 0, 0, "", f"cannot read: {exc}")]) from None
    try:
        node = yaml.compose(text, Loader=yaml.SafeLoader)
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        line, col = (mark.line + 1, mark.column + 1) if mark else (0, 0)
        problem = getattr(exc, "problem", None) or str(exc)
        raise ConfigErrors([ConfigError(name, line, col, "", f"invalid YAML: {problem}")]) from None
    except RecursionError:
        raise ConfigErrors([ConfigError(name, 0, 0, "", "invalid YAML: nested too deeply")]) from None
    doc = PositionedYaml(name, None)
    errors: list[ConfigError] = []
    if node is not None:
        _check_size(node, doc, errors)
    if errors:
        raise ConfigErrors(errors)
    try:
        doc.data = {} if node is None else _Converter(doc, errors).convert(node, ())
    except RecursionError:
        raise ConfigErrors([ConfigError(name, 0, 0, "", "invalid YAML: nested too deeply")]) from None
    if not isinstance(doc.data, dict):
        errors.append(ConfigError(name, 1, 1, "", "the top level must be a mapping of keys"))
    if errors:
        raise ConfigErrors(errors)
    return doc


#: Most values a config document may expand to once aliases are resolved (alias bombs).
MAX_VALUES = 200_000

_MERGE_TAG = "tag:yaml.org,2002:merge"
_SAFE_TAGS = {f"tag:yaml.org,2002:{t}" for t in
              ("str", "int", "float", "bool", "null", "map", "seq", "timestamp")}


def _where(node: yaml.Node) -> tuple[int, int]:
    return node.start_mark.line + 1, node.start_mark.column + 1


def _check_size(root: yaml.Node, doc: PositionedYaml, errors: list[ConfigError]) -> None:
    """Refuse recursive aliases and documents whose alias expansion is huge, before expanding."""
    sizes: dict[int, int] = {}
    active: set[int] = set()
    stack: list[tuple[yaml.Node, bool]] = [(root, False)]
    while stack:
        node, done = stack.pop()
        key = id(node)
        if done:
            active.discard(key)
            children = _children(node)
            sizes[key] = 1 + sum(sizes[id(c)] for c in children)
            if sizes[key] > MAX_VALUES:
                line, col = _where(node)
                errors.append(ConfigError(doc.file, line, col, "",
                                          f"the document expands to more than {MAX_VALUES} values "
                                          "through aliases; refusing it"))
                return
            continue
        if key in sizes:
            continue
        if key in active:
            line, col = _where(node)
            errors.append(ConfigError(doc.file, line, col, "", "recursive YAML alias: an anchor refers to itself"))
            return
        active.add(key)
        stack.append((node, True))
        for child in _children(node):
            if id(child) in active:
                line, col = _where(child)
                errors.append(ConfigError(doc.file, line, col, "",
                                          "recursive YAML alias: an anchor refers to itself"))
                return
            if id(child) not in sizes:
                stack.append((child, False))


def _children(node: yaml.Node) -> list[yaml.Node]:
    if isinstance(node, yaml.MappingNode):
        return [n for pair in node.value for n in pair]
    if isinstance(node, yaml.SequenceNode):
        return list(node.value)
    return []


class _Converter:
    """Node tree → plain dicts / lists, recording the position of every key path."""

    def __init__(self, doc: PositionedYaml, errors: list[ConfigError]):
        self.doc = doc
        self.errors = errors
        self.constructor = yaml.SafeLoader("")  # one per document: it caches constructed nodes

    def error(self, node: yaml.Node, path: KeyPath, message: str) -> None:
        line, col = _where(node)
        self.errors.append(ConfigError(self.doc.file, line, col, dotted(path), message))

    def convert(self, node: yaml.Node, path: KeyPath) -> Any:
        self.doc.positions.setdefault(path, _where(node))
        if node.tag not in _SAFE_TAGS:
            self.error(node, path, f"unsupported YAML value: tag {node.tag!r} is not allowed")
            return None
        if isinstance(node, yaml.MappingNode):
            return self._mapping(node, path)
        if isinstance(node, yaml.SequenceNode):
            return [self.convert(item, path + (i,)) for i, item in enumerate(node.value)]
        return self.scalar(node, path)

    def _mapping(self, node: yaml.MappingNode, path: KeyPath) -> dict:
        merged: dict = {}
        for key_node, value_node in node.value:  # merge keys first: explicit keys override them
            if key_node.tag == _MERGE_TAG:
                sources = value_node.value if isinstance(value_node, yaml.SequenceNode) else [value_node]
                for source in sources:
                    if not isinstance(source, yaml.MappingNode):
                        self.error(source, path, "a '<<' merge key needs a mapping or a list of mappings")
                        continue
                    for k, v in self._mapping(source, path).items():
                        merged.setdefault(k, v)
        out: dict = {}
        for key_node, value_node in node.value:
            if key_node.tag == _MERGE_TAG:
                continue
            key = self.scalar(key_node, path)
            if not isinstance(key, (str, int, float, bool)):
                key = str(key)
            key_path = path + (key,)
            if key in out:
                line, col = _where(key_node)
                self.errors.append(ConfigError(self.doc.file, line, col, dotted(key_path), f"duplicate key {key!r}"))
                continue
            out[key] = self.convert(value_node, key_path)
            self.doc.positions[key_path] = _where(key_node)
        return {**{k: v for k, v in merged.items() if k not in out}, **out}

    def scalar(self, node: yaml.Node, path: KeyPath) -> Any:
        if node.tag not in _SAFE_TAGS:
            self.error(node, path, f"unsupported YAML value: tag {node.tag!r} is not allowed")
            return None
        try:
            return self.constructor.construct_object(node, deep=True)
        except yaml.YAMLError as exc:
            problem = getattr(exc, "problem", None) or str(exc)
            self.error(node, path, f"unsupported YAML value: {problem}")
            return None
