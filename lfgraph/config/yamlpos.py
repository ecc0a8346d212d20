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

    Raises
    ------
    ConfigErrors
        When the file is missing, unreadable, not valid YAML, has duplicate keys or is not a
        mapping at the top level.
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
    doc = PositionedYaml(name, None)
    errors: list[ConfigError] = []
    doc.data = {} if node is None else _convert(node, (), doc, errors)
    if not isinstance(doc.data, dict):
        errors.append(ConfigError(name, 1, 1, "", "the top level must be a mapping of keys"))
    if errors:
        raise ConfigErrors(errors)
    return doc


_constructor = yaml.SafeLoader("")


_SAFE_TAGS = {f"tag:yaml.org,2002:{t}" for t in
              ("str", "int", "float", "bool", "null", "map", "seq", "timestamp", "merge")}


def _convert(node: yaml.Node, path: KeyPath, doc: PositionedYaml, errors: list[ConfigError]) -> Any:
    doc.positions.setdefault(path, (node.start_mark.line + 1, node.start_mark.column + 1))
    if node.tag not in _SAFE_TAGS:
        line, col = node.start_mark.line + 1, node.start_mark.column + 1
        errors.append(ConfigError(doc.file, line, col, dotted(path),
                                  f"unsupported YAML value: tag {node.tag!r} is not allowed"))
        return None
    if isinstance(node, yaml.MappingNode):
        out: dict = {}
        for key_node, value_node in node.value:
            key = _scalar(key_node, path, doc, errors)
            if not isinstance(key, (str, int, float, bool)):
                key = str(key)
            key_path = path + (key,)
            doc.positions[key_path] = (key_node.start_mark.line + 1, key_node.start_mark.column + 1)
            if key in out:
                errors.append(doc.error(key_path, f"duplicate key {key!r}"))
                continue
            out[key] = _convert(value_node, key_path, doc, errors)
            doc.positions[key_path] = (key_node.start_mark.line + 1, key_node.start_mark.column + 1)
        return out
    if isinstance(node, yaml.SequenceNode):
        return [_convert(item, path + (i,), doc, errors) for i, item in enumerate(node.value)]
    return _scalar(node, path, doc, errors)


def _scalar(node: yaml.Node, path: KeyPath, doc: PositionedYaml, errors: list[ConfigError]) -> Any:
    try:
        return _constructor.construct_object(node, deep=True)
    except yaml.YAMLError as exc:
        line, col = node.start_mark.line + 1, node.start_mark.column + 1
        problem = getattr(exc, "problem", None) or str(exc)
        errors.append(ConfigError(doc.file, line, col, dotted(path), f"unsupported YAML value: {problem}"))
        return None
