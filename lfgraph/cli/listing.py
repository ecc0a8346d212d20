"""``lfgraph plugins`` and ``lfgraph catalog``: what is installed, and what a catalog holds."""

from __future__ import annotations

import json
from functools import partial
from pathlib import Path

from lfgraph.config.errors import ConfigErrors
from lfgraph.hookspecs import CommandContext


def add_parsers(sub, context: CommandContext) -> None:
    """Add ``plugins`` and ``catalog`` to the ``lfgraph`` subparsers."""
    plug = context.add_parser(
        sub, "plugins", help="list plugins, their stages and readers, and load errors",
        description="List the plugins discovered through the entry-point group 'lfgraph': version,\n"
                    "status (loaded / disabled / failed, with the error), and the stages and readers\n"
                    "each registered, with their inputs and file patterns.")
    context.add_switches(plug, {"--params": "also list each stage's and reader's parameters (type, default, "
                                            "description)"})
    plug.set_defaults(func=partial(_cmd_plugins, context=context))

    cat = context.add_parser(
        sub, "catalog", help="list (and check) the captures of a data catalog",
        description="List the captures of CATALOG: driver, description, templated args and metadata\n"
                    "keys. Each capture's driver and args are checked against the plugins; problems\n"
                    "are reported as file:line:col and give exit code 2.")
    cat.add_argument("catalog", type=Path, nargs="?", default=Path("data-catalog.yaml"),
                     help="data catalog YAML (default: data-catalog.yaml)")
    cat.set_defaults(func=partial(_cmd_catalog, context=context))


def _cmd_plugins(args, *, context: CommandContext) -> int:
    plugins = context.plugins()
    reg = plugins.registry
    for info in plugins.infos:
        print(f"{info.name} ({info.value}) [{info.distribution} {info.version}]: {info.status}"
              + (f" — {info.error}" if info.error else ""))
        for kind in ("reader", "stage", "recipe"):
            for key, known in sorted(reg.providers.items()):
                for dist, plugin, cls in known:
                    if not key.startswith(kind + ":") or (plugin, dist) != (info.name, info.distribution):
                        continue
                    sid = cls.id if len(known) == 1 else f"{dist}:{cls.id} (AMBIGUOUS id {cls.id!r})"
                    extra = f" patterns {list(cls.patterns)}" if getattr(cls, "patterns", ()) else ""
                    ins = f" inputs {list(cls.inputs)}" if getattr(cls, "inputs", ()) else ""
                    print(f"    {kind} {sid} v{cls.version}{ins}{extra}: {cls.description}")
                    if getattr(args, "params", False) and hasattr(cls, "Params"):
                        for line in _param_lines(cls.Params):
                            print(f"        {line}")
        for command, text in context.commands.get(info.name, []):
            print(f"    command {command}: {text}")
    for problem in reg.errors:
        print(f"registration error: {problem}")
    return 0


def _type_name(tp) -> str:
    """A readable name for a type annotation: ``float | None``, ``'cubic' | 'linear'``, ``list[int]``."""
    import types
    import typing

    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Annotated:
        return _type_name(args[0])
    if origin in (typing.Union, types.UnionType):
        return " | ".join(_type_name(a) for a in args)
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if origin is not None:
        inner = ", ".join("..." if a is Ellipsis else _type_name(a) for a in args)
        return f"{getattr(origin, '__name__', str(origin))}[{inner}]" if inner else getattr(origin, "__name__", str(origin))
    if tp is type(None):
        return "None"
    return getattr(tp, "__name__", str(tp))


def _param_lines(model) -> list[str]:
    """``name: type = default — description`` for each field of a Params model."""
    lines = []
    for name, field in model.model_fields.items():
        kind = _type_name(field.annotation)
        default = "required" if field.is_required() else f"= {field.get_default(call_default_factory=True)!r}"
        text = f"{name}: {kind} {default}"
        if field.description:
            text += f" — {field.description}"
        lines.append(text if len(text) <= 160 else text[:157] + "...")
    return lines


def _cmd_catalog(args, *, context: CommandContext) -> int:
    from lfgraph.plan.catalog import check_readers, load_catalog
    from lfgraph.config.models import template_catalog_dir

    errors: list = []
    catalog_file = args.catalog.resolve()
    cat_doc, catalog = load_catalog(catalog_file, errors)
    if catalog is not None:
        check_readers(list(catalog.captures), catalog, cat_doc, context.plugins().registry,
                      catalog_file.parent, errors)
    if errors:
        raise ConfigErrors(errors)
    for name, src in catalog.captures.items():
        print(f"{name}: driver {src.driver} — {src.description}")
        print(f"    args: {json.dumps(template_catalog_dir(src.args, catalog_file.parent), default=str)}")
        if src.metadata:
            print(f"    metadata: {', '.join(sorted(map(str, src.metadata)))}")
    return 0


