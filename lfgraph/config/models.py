"""Pipeline and data-catalog models, and pydantic validation mapped onto file positions."""

from __future__ import annotations

import re
import types
from pathlib import Path
from typing import Annotated, Any, Union, get_args, get_origin

from pydantic import BaseModel, ConfigDict, Field, StrictBool, ValidationError, field_validator

from lfgraph.config.errors import ConfigError
from lfgraph.config.yamlpos import KeyPath, PositionedYaml
from lfgraph.core.errors import did_you_mean

SOURCE_NODE = "source"  # the name pipelines use for a capture's reader output
CATALOG_DIR_RE = re.compile(r"\{\{\s*CATALOG_DIR\s*\}\}")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


def _empty_is_default(value: Any) -> Any:
    """``params:`` with everything commented out is YAML null: read it as an empty mapping."""
    return {} if value is None else value


class StageSpec(_Strict):
    """One named stage of a pipeline."""

    plugin: str
    inputs: dict[str, str] = Field(default_factory=dict)
    params: dict[str, Any] = Field(default_factory=dict)
    per_capture: dict[str, dict[str, Any]] = Field(
        default_factory=dict, description="capture name → params that override `params` for that capture "
                                          "(old name: per_source)")
    group: str | None = Field(None, description="run once over this group of captures (a group stage)")
    members_of: str | None = Field(None, description="run only for the members of this group")
    persist: StrictBool = Field(
        True, description="false: the output is passed on in memory to the nodes that read it, never written")

    _empty = field_validator("inputs", "params", "per_capture", mode="before")(_empty_is_default)


class GroupSpec(_Strict):
    """A named group of captures: exactly one of ``captures``, ``glob``, ``metadata``."""

    captures: list[str] | None = Field(None, description="the members, by name (old name: sources)")
    glob: str | None = Field(None, description="shell pattern over capture names (fnmatch, case-sensitive)")
    metadata: str | dict[str, Any] | None = Field(
        None, description="KEY (captures whose metadata KEY is set and truthy) or {KEY: VALUE, ...} (equal)")
    kind: str = Field("", description="what the group holds (e.g. checkerboard-poses); group stages check it")
    description: str = ""


class PipelineSpec(_Strict):
    """A pipeline file: catalog, selection, workdir, groups and named stages."""

    catalog: str = "data-catalog.yaml"
    captures: list[str] | None = Field(None, description="the catalog's captures to run (old name: sources)")
    workdir: str = "work"
    #: fsspec options of a workdir on object storage (endpoint, region …); never stored or shown
    storage_options: dict[str, Any] = Field(default_factory=dict)
    description: str = ""
    groups: dict[str, GroupSpec] = Field(default_factory=dict)
    stages: dict[str, StageSpec]

    _empty = field_validator("groups", mode="before")(_empty_is_default)


class CaptureSpec(_Strict):
    """One capture of a catalog (an intake v1 source's shape)."""

    description: str = ""
    driver: str
    args: dict[str, Any] = Field(default_factory=dict)
    metadata: dict[str, Any] = Field(default_factory=dict)

    _empty = field_validator("args", "metadata", mode="before")(_empty_is_default)


class CatalogSpec(_Strict):
    """A data catalog (intake v1's shape, its ``sources:`` called ``captures:``)."""

    metadata: dict[str, Any] = Field(default_factory=dict)
    captures: dict[str, CaptureSpec]


SourceSpec = CaptureSpec  # the old name


def validate_model(model: type[BaseModel], data: Any, doc: PositionedYaml, base: KeyPath,
                   errors: list[ConfigError], *, only_keys: set | None = None) -> BaseModel | None:
    """Validate ``data`` against ``model``; append located errors and return ``None`` on failure.

    Pydantic's error locations are mapped onto the data's key paths (union-branch markers such
    as ``function-after[…, AlphaRange]`` are dropped by walking the data, so user keys of any
    spelling survive), errors of the union branches that clearly do not apply are left out,
    and unknown keys get a did-you-mean from the model's field names at that place.

    Parameters
    ----------
    only_keys : set, keyword-only, optional
        Report only errors under these top-level keys of ``data`` (and whole-model errors);
        used for per-capture overrides, whose inherited keys are checked on their own.
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raw = exc.errors()
    located = _prune_union_branches(raw, [_locate(err, data) for err in raw])
    if only_keys is not None:
        mine = [(err, path) for err, path in located if not path or path[0] in only_keys]
        located = mine or located  # never fail without saying why
    for err, path in located:
        if err["type"] == "extra_forbidden":
            key = path[-1] if path else err["loc"][-1]
            known = _fields_at(model, path[:-1])
            message = f"unknown key {key!r}{did_you_mean(key, known)}"
            if known:
                message += f" (known: {', '.join(sorted(known))})"
        elif err["type"] == "missing":
            message = "required key is missing"
        else:
            message = f"{err['msg']} (got {_short(err.get('input'))})"
        errors.append(doc.error(base + path, message))
    return None


def _locate(err: dict, data: Any) -> tuple[tuple, tuple | None]:
    """``(key path in data, (prefix, marker) of the first union branch or None)`` of an error."""
    loc = tuple(err["loc"])
    cur, path, branch = data, [], None
    for i, part in enumerate(loc):
        if isinstance(cur, dict) and _has_key(cur, part):
            path.append(part)
            cur = cur[part]
        elif isinstance(cur, list) and isinstance(part, int) and not isinstance(part, bool) and 0 <= part < len(cur):
            path.append(part)
            cur = cur[part]
        elif i == len(loc) - 1 and err["type"] == "missing":
            path.append(part)  # the missing key itself
        elif branch is None:
            branch = (tuple(path), part)  # a union member / validator marker, not a key
    return tuple(path), branch


def _has_key(mapping: dict, key: Any) -> bool:
    try:
        return key in mapping
    except TypeError:
        return False


def _prune_union_branches(raw: list[dict], located: list[tuple]) -> list[tuple[dict, tuple]]:
    """Drop "wrong type" errors of union branches when another branch got further.

    ``alpha: [a]`` against ``AlphaRange | list[float]`` gives "should be a dictionary" and
    "alpha[0] should be a number": only the second helps. When every branch fails on the type
    alone, one combined message remains ("should be a valid dictionary … or a valid list").
    """
    groups: dict[tuple, list[int]] = {}
    for i, (_, branch) in enumerate(located):
        if branch is not None:
            groups.setdefault(branch[0], []).append(i)
    drop: set[int] = set()
    merged: dict[int, dict] = {}
    for prefix, members in groups.items():
        if len({located[i][1][1] for i in members}) < 2:
            continue
        shallow = [i for i in members if located[i][0] == prefix and raw[i]["type"].endswith("_type")]
        if len(shallow) < len(members):
            drop.update(shallow)
        elif shallow:
            texts = [raw[i]["msg"] for i in shallow]
            head = "Input should be "
            parts = [t[len(head):] if t.startswith(head) else t for t in texts]
            merged[shallow[0]] = {**raw[shallow[0]], "msg": head + " or ".join(dict.fromkeys(parts))}
            drop.update(shallow[1:])
    return [(merged.get(i, raw[i]), located[i][0]) for i in range(len(raw)) if i not in drop]


def _members(annotation: Any) -> list:
    """The alternatives of a (possibly Annotated / Optional / union) annotation."""
    origin = get_origin(annotation)
    if origin is Annotated:
        return _members(get_args(annotation)[0])
    if origin in (Union, types.UnionType):
        return [m for a in get_args(annotation) for m in _members(a)]
    return [annotation]


def _fields_at(model: type[BaseModel], path: tuple) -> list[str]:
    """Field names of the (nested) model(s) at the data key ``path``; empty if none there."""
    current: list = [model]
    for part in path:
        following = []
        for member in (m for a in current for m in _members(a)):
            if isinstance(member, type) and issubclass(member, BaseModel):
                field = member.model_fields.get(part) if isinstance(part, str) else None
                if field is not None:
                    following.append(field.annotation)
                continue
            origin, args = get_origin(member), get_args(member)
            if origin is dict and args:
                following.append(args[-1])
            elif origin in (list, tuple, set, frozenset) and args and isinstance(part, int):
                following.append(args[0])
        current = following
    names: list[str] = []
    for member in (m for a in current for m in _members(a)):
        if isinstance(member, type) and issubclass(member, BaseModel):
            names += [n for n in member.model_fields if n not in names]
    return names


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


#: Node and capture names become path components ``{workdir}/{capture}/{node}.zarr``.
_BAD_NAME_CHARS = re.compile(r"[/\\\x00-\x1f]")


def name_problem(name: Any) -> str:
    """Why ``name`` cannot be a capture or node name (a folder / file name), or ``""``."""
    if not isinstance(name, str) or not name.strip():
        return "a name must be a non-empty string"
    if _BAD_NAME_CHARS.search(name):
        return f"name {name!r} contains a path separator or a control character"
    if name.startswith(".") or name != name.strip():
        return f"name {name!r} must not start with '.' nor start or end with a space"
    return ""


def template_catalog_dir(value: Any, catalog_dir: Path) -> Any:
    """Replace ``{{ CATALOG_DIR }}`` in every string of ``value`` (recursively)."""
    if isinstance(value, str):
        return CATALOG_DIR_RE.sub(catalog_dir.as_posix(), value)
    if isinstance(value, dict):
        return {k: template_catalog_dir(v, catalog_dir) for k, v in value.items()}
    if isinstance(value, list):
        return [template_catalog_dir(v, catalog_dir) for v in value]
    return value
