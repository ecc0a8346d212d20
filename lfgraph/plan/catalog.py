"""The data catalog of a pipeline: loaded and validated, its captures selected, each capture's
reader resolved and its ``args`` validated — every problem appended with its position."""

from __future__ import annotations

from pathlib import Path

from lfgraph.config.aliases import CATALOG_RENAMES, read_renamed_keys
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
    read_renamed_keys(cat_doc, CATALOG_RENAMES, errors)
    catalog = validate_model(CatalogSpec, cat_doc.data, cat_doc, (), errors)
    if catalog is not None:
        for name in catalog.captures:
            problem = name_problem(name)
            if problem:
                errors.append(cat_doc.error(("captures", name), problem))
    return cat_doc, catalog


def select_captures(spec, doc, catalog, override, catalog_file, errors, *, default=None) -> list[str]:
    """The selected captures, in order, without duplicates.

    A selection given on the command line (``--captures``) is reported as such, not as a
    position in the pipeline file. Without either, every capture of the catalog is selected — or,
    when the pipeline declares groups, ``default``: the members of its groups, in catalog order.
    """
    if catalog is None:
        return []
    if override is None and spec.captures is None:
        if default is not None:
            return [s for s in catalog.captures if s in set(default)]
        return list(catalog.captures)
    out: list[str] = []
    n_errors = len(errors)
    for i, name in enumerate(override if override is not None else spec.captures):
        if name in out:
            if override is None:
                errors.append(doc.error(("captures", i), f"capture {name!r} is listed twice"))
            continue
        if name in catalog.captures:
            out.append(name)
            continue
        message = f"no capture {name!r} in the catalog{did_you_mean(name, catalog.captures)}"
        if override is not None:
            errors.append(ConfigError("command line", 0, 0, "--captures",
                                      f"{message} ({display_path(catalog_file)})"))
        else:
            errors.append(doc.error(("captures", i), message))
    if not out and len(errors) == n_errors:
        if override is not None:
            errors.append(ConfigError("command line", 0, 0, "--captures", "no captures selected"))
        else:
            errors.append(doc.error(("captures",), "no captures selected"))
    return out


def check_per_capture_names(spec, doc, catalog, errors) -> None:
    """Every ``per_capture:`` key of a stage names a capture of the catalog."""
    if catalog is None:
        return
    for name, stage_spec in spec.stages.items():
        for capture in stage_spec.per_capture:
            if capture not in catalog.captures:
                errors.append(doc.error(("stages", name, "per_capture", capture), f"no capture {capture!r} in the "
                                        f"catalog{did_you_mean(capture, catalog.captures)}"))


def check_readers(selected, catalog, cat_doc, registry, catalog_dir, errors) -> dict:
    """Resolve each selected capture's driver and validate its templated ``args``.

    Returns ``{capture: (reader, params)}`` for the captures that are fine; problems are appended
    to ``errors``, located in the catalog file.
    """
    out = {}
    for name in selected:
        entry = catalog.captures[name]
        path = ("captures", name)
        try:
            cls = registry.reader(entry.driver)
        except KeyError as exc:
            errors.append(cat_doc.error(path + ("driver",), exc.args[0]))
            continue
        args = template_catalog_dir(entry.args, catalog_dir)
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
            json_value(catalog.captures[name].metadata, path=("captures", name, "metadata"))
        except FingerprintError as exc:
            errors.append(cat_doc.error(exc.path, exc.message))


select_sources = select_captures  # the old names
check_per_source_names = check_per_capture_names
