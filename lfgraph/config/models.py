"""Pipeline and data-catalog models, and pydantic validation mapped onto file positions."""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

from pydantic import BaseModel, ConfigDict, Field, ValidationError

from lfgraph.config.errors import ConfigError
from lfgraph.config.yamlpos import KeyPath, PositionedYaml
from lfgraph.registry import did_you_mean

SOURCE_NODE = "source"  # the name pipelines use for a capture's reader output
CATALOG_DIR_RE = re.compile(r"\{\{\s*CATALOG_DIR\s*\}\}")


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class StageSpec(_Strict):
    """One named stage of a pipeline."""

    plugin: str
    inputs: dict[str, str] = Field(default_factory=dict)
    params: dict[str, Any] = Field(default_factory=dict)
    per_source: dict[str, dict[str, Any]] = Field(
        default_factory=dict, description="source name → params that override `params` for that capture")


class PipelineSpec(_Strict):
    """A pipeline file: catalog, selection, workdir and named stages."""

    catalog: str = "data-catalog.yaml"
    sources: list[str] | None = None
    workdir: str = "work"
    description: str = ""
    stages: dict[str, StageSpec]


class SourceSpec(_Strict):
    """One catalog source (intake v1 shape)."""

    description: str = ""
    driver: str
    args: dict[str, Any] = Field(default_factory=dict)
    metadata: dict[str, Any] = Field(default_factory=dict)


class CatalogSpec(_Strict):
    """A data catalog (intake v1 shape)."""

    metadata: dict[str, Any] = Field(default_factory=dict)
    sources: dict[str, SourceSpec]


def validate_model(model: type[BaseModel], data: Any, doc: PositionedYaml, base: KeyPath,
                   errors: list[ConfigError]) -> BaseModel | None:
    """Validate ``data`` against ``model``; append located errors and return ``None`` on failure.

    Unknown keys get a did-you-mean from the model's field names.
    """
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        for err in exc.errors():
            loc = tuple(err["loc"])
            path = base + loc
            if err["type"] == "extra_forbidden":
                known = _fields_at(model, loc[:-1])
                message = f"unknown key {loc[-1]!r}{did_you_mean(loc[-1], known)}"
                if known:
                    message += f" (known: {', '.join(sorted(known))})"
            elif err["type"] == "missing":
                message = "required key is missing"
            else:
                message = f"{err['msg']} (got {_short(err.get('input'))})"
            errors.append(doc.error(_clean_loc(path), message))
        return None


def _fields_at(model: type[BaseModel], loc: tuple) -> list[str]:
    """Field names of the (nested) model at ``loc``; empty if not a model there."""
    current: Any = model
    for part in loc:
        if isinstance(part, int) or not (isinstance(current, type) and issubclass(current, BaseModel)):
            return []
        field = current.model_fields.get(part)
        if field is None:
            return []
        current = field.annotation
    if isinstance(current, type) and issubclass(current, BaseModel):
        return list(current.model_fields)
    return []


def _clean_loc(path: tuple) -> tuple:
    """Drop pydantic's union-branch markers (e.g. 'AlphaRange', 'list[float]') from a loc."""
    return tuple(p for p in path if not (isinstance(p, str) and ("[" in p or p[:1].isupper())))


def _short(value: Any) -> str:
    text = repr(value)
    return text if len(text) <= 60 else text[:57] + "..."


def template_catalog_dir(value: Any, catalog_dir: Path) -> Any:
    """Replace ``{{ CATALOG_DIR }}`` in every string of ``value`` (recursively)."""
    if isinstance(value, str):
        return CATALOG_DIR_RE.sub(catalog_dir.as_posix(), value)
    if isinstance(value, dict):
        return {k: template_catalog_dir(v, catalog_dir) for k, v in value.items()}
    if isinstance(value, list):
        return [template_catalog_dir(v, catalog_dir) for v in value]
    return value
