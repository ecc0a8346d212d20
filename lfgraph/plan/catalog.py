"""The data catalog of a pipeline: loaded and validated, its sources selected, each source's
reader resolved and its ``args`` validated — every problem appended with its position."""

from __future__ import annotations

from pathlib import Path

from lfgraph.config.errors import ConfigError, ConfigErrors
from lfgraph.config.models import CatalogSpec, name_problem, template_catalog_dir, validate_model
from lfgraph.config.yamlpos import PositionedYaml, load_yaml
from lfgraph.core.errors import did_you_mean
from lfgraph.core.fingerprint import FingerprintError, json_value


def display_path(path: Path) -> str:
    """A path relative to the working directory when possible (for messages)."""
    try:
        return str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        return str(path)


def load_catalog(catalog_file: Path, errors: list[ConfigError]) -> tuple[PositionedYaml | None, CatalogSpec | None]:
    """Load and validate a data catalog, appending located errors.

    Returns ``(document, catalog)``; the document is ``None`` when the file cannot be read or
    parsed, the catalog ``None`` when it does not validate.
    """
    try:
        cat_doc = load_yaml(catalog_file, display=display_path(catalog_file))
    except ConfigErrors as exc:
        errors.extend(exc.errors)
        return None, None
    catalog = validate_model(CatalogSpec, cat_doc.data, cat_doc, (), errors)
    if catalog is not None:
        for name in catalog.sources:
            problem = name_problem(name)
            if problem:
                errors.append(cat_doc.error(("sources", name), problem))
    return cat_doc, catalog


def select_sources(spec, doc, catalog, override, catalog_file, errors, *, default=None) -> list[str]:
    """The selected catalog sources, in order, without duplicates.

    A selection given on the command line (``--sources``) is reported as such, not as a
    position in the pipeline file. Without either, every catalog source is selected — or, when
    the pipeline declares groups, ``default``: the members of its groups, in catalog order.
    """
    if catalog is None:
        return []
    if override is None and spec.sources is None:
        if default is not None:
            return [s for s in catalog.sources if s in set(default)]
        return list(catalog.sources)
    out: list[str] = []
    n_errors = len(errors)
    for i, name in enumerate(override if override is not None else spec.sources):
        if name in out:
            if override is None:
                errors.append(doc.error(("sources", i), f"source {name!r} is listed twice"))
            continue
        if name in catalog.sources:
            out.append(name)
            continue
        message = f"no source {name!r} in the catalog{did_you_mean(name, catalog.sources)}"
        if override is not None:
            errors.append(ConfigError("command line", 0, 0, "--sources",
                                      f"{message} ({display_path(catalog_file)})"))
        else:
            errors.append(doc.error(("sources", i), message))
    if not out and len(errors) == n_errors:
        if override is not None:
            errors.append(ConfigError("command line", 0, 0, "--sources", "no sources selected"))
        else:
            errors.append(doc.error(("sources",), "no sources selected"))
    return out


def check_per_source_names(spec, doc, catalog, errors) -> None:
    if catalog is None:
        return
    for name, stage_spec in spec.stages.items():
        for source in stage_spec.per_source:
            if source not in catalog.sources:
                errors.append(doc.error(("stages", name, "per_source", source),
                                        f"no source {source!r} in the catalog{did_you_mean(source, catalog.sources)}"))


def check_readers(selected, catalog, cat_doc, registry, catalog_dir, errors) -> dict:
    """Resolve each selected source's driver and validate its templated ``args``.

    Returns ``{source: (reader, params)}`` for the sources that are fine; problems are appended
    to ``errors``, located in the catalog file.
    """
    out = {}
    for name in selected:
        source = catalog.sources[name]
        path = ("sources", name)
        try:
            cls = registry.reader(source.driver)
        except KeyError as exc:
            errors.append(cat_doc.error(path + ("driver",), exc.args[0]))
            continue
        args = template_catalog_dir(source.args, catalog_dir)
        params = validate_model(cls.Params, args, cat_doc, path + ("args",), errors)
        if params is None:
            continue
        try:
            out[name] = (cls(), params)
        except Exception as exc:  # noqa: BLE001 - a plugin bug is reported, not a traceback
            errors.append(cat_doc.error(path + ("driver",), f"reader {cls.id!r} cannot be created: "
                                                            f"{type(exc).__name__}: {exc}"))
    return out


def check_metadata_values(selected, catalog, cat_doc, errors) -> None:
    """Capture metadata enters cache keys: only JSON values (a YAML date, say, is refused)."""
    for name in selected:
        try:
            json_value(catalog.sources[name].metadata, path=("sources", name, "metadata"))
        except FingerprintError as exc:
            errors.append(cat_doc.error(exc.path, exc.message))
