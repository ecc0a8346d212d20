"""MkDocs hook: pages generated at build time from the installed code, never written by hand.

* ``reference/stages.md``, ``reference/readers.md``, ``reference/recipes.md``: every stage,
  reader and recipe the installed plugins register (the same discovery as ``lfgraph plugins
  --params``), with its inputs, outputs and the fields of its own pydantic ``Params`` model.
* The marker ``<!-- generated: lfgraph.model -->`` in a page becomes the module docstring of
  :mod:`lfgraph.model`, the one written definition of the shared conventions.
* ``<!-- generated: hooks -->`` / ``<!-- generated: entry points -->`` / ``<!-- generated: lfgraph.model
  constants -->``: the hooks a plugin may implement, the installed entry points, the model's names.
* The marker ``<!-- generated: modules -->`` becomes a table of every module of ``lfgraph/`` and
  every plugin package, each with the first line of its docstring (read with :mod:`ast`, so
  nothing is imported and no module can be left out).

A plugin that fails to load, a registration error, or a registered id with no section in the
generated pages is logged as a warning, which ``mkdocs build --strict`` turns into a failed build.
"""

from __future__ import annotations

import ast
import html
import logging
import re
import typing
from pathlib import Path

log = logging.getLogger("mkdocs.hooks.lfgraph_reference")

ROOT = Path(__file__).resolve().parents[2]
KINDS = {"stage": "stages", "reader": "readers", "recipe": "recipes"}
INTRO = {
    "stage": "Stages are what a pipeline's `stages.NAME.plugin` names. `[name]` marks an optional "
             "input; a group stage runs once per group of captures (see "
             "[Groups](../guide/groups.md)).",
    "reader": "Readers are what a data catalog's `sources.NAME.driver` names; their parameters "
              "are the catalog entry's `args` (see [Catalogs](../guide/catalogs.md)).",
    "recipe": "Recipes are pipeline templates that commands build without YAML from the user "
              "(`lfgraph decode` asks for the recipe `decode`; see "
              "[lfgraph decode](../guide/decode.md)).",
}


# --------------------------------------------------------------------------- the reference
def loading_module():
    """The engine's plugin-discovery module (``lfgraph.plugins``, or its ``loading`` submodule)."""
    import importlib

    for name in ("lfgraph.plugins.loading", "lfgraph.plugins"):
        try:
            module = importlib.import_module(name)
        except ImportError:
            continue
        if hasattr(module, "load_plugins"):
            return module
    raise ImportError("lfgraph's plugin discovery (load_plugins) was not found")


def load():
    """Discover the installed plugins exactly as the CLI does."""
    return loading_module().load_plugins()


def registered(plugins) -> dict[str, dict[str, type]]:
    """``{kind: {id: class}}`` of everything registered, ambiguous ids included once per provider."""
    out: dict[str, dict[str, type]] = {k: {} for k in KINDS}
    for key, known in plugins.registry.providers.items():
        kind, _, sid = key.partition(":")
        for dist, _plugin, cls in known:
            out.setdefault(kind, {})[sid if len(known) == 1 else f"{dist}:{sid}"] = cls
    return out


def problems(plugins, pages: dict[str, str]) -> list[str]:
    """What makes the reference incomplete: failed plugins, registration errors, missing ids."""
    found = [f"plugin {i.name!r} ({i.value}) failed to load, so its stages and readers are missing "
             f"from the reference: {i.error}" for i in plugins.infos if i.status == "failed"]
    found += [f"registration error: {e}" for e in plugins.registry.errors]
    for kind, table in registered(plugins).items():
        text = pages.get(f"reference/{KINDS[kind]}.md", "")
        found += [f"{kind} {sid!r} is registered but has no section in reference/{KINDS[kind]}.md"
                  for sid in table if f"## `{sid}`" not in text]
    return found


def reference_pages(plugins) -> dict[str, str]:
    """``{path inside docs/: markdown}`` for the stage, reader and recipe reference."""
    owners = {}
    for key, known in plugins.registry.providers.items():
        for dist, plugin, cls in known:
            owners[cls] = (dist, plugin)
    versions = {(i.distribution, i.name): i.version for i in plugins.infos}
    pages = {}
    for kind, table in registered(plugins).items():
        title = KINDS[kind].capitalize()
        lines = [f"# {title}", "",
                 "*Generated at build time from the installed plugins (`lfgraph plugins --params`"
                 " shows the same); never edited by hand.*", "", INTRO[kind], "",
                 "| id | what it does |", "|---|---|"]
        lines += [f"| [`{sid}`](#{_anchor(sid)}) | {_cell(cls.description)} |" for sid, cls in sorted(table.items())]
        lines.append("")
        for sid, cls in sorted(table.items()):
            dist, plugin = owners.get(cls, ("?", "?"))
            lines += _section(kind, sid, cls, dist, plugin, versions.get((dist, plugin), "?"))
        pages[f"reference/{KINDS[kind]}.md"] = "\n".join(lines) + "\n"
    return pages


def _section(kind: str, sid: str, cls: type, dist: str, plugin: str, version: str) -> list[str]:
    lines = [f"## `{sid}` {{#{_anchor(sid)}}}", "", cls.description or "*(no description)*", "",
             "| | |", "|---|---|",
             f"| {kind} version | `{cls.version}` |",
             f"| provided by | entry point `{plugin}` of distribution `{dist}` {version} |",
             f"| class | `{cls.__module__}.{cls.__qualname__}` |"]
    inputs = [f"`{n}`" for n in getattr(cls, "inputs", ())]
    inputs += [f"[`{n}`]" for n in getattr(cls, "optional_inputs", ())]
    if getattr(cls, "variadic_inputs", False):
        inputs.append("any names")
    if kind == "stage":
        lines.append(f"| inputs | {', '.join(inputs) or '—'} |")
    outputs = getattr(cls, "outputs", {}) or {}
    if outputs:
        lines.append("| outputs | " + ", ".join(f"`{v}({', '.join(d)})`" for v, d in outputs.items()) + " |")
    if getattr(cls, "group_stage", False):
        kinds = ", ".join(f"`{k}`" for k in cls.group_kinds) or "any"
        lines.append(f"| group stage | kinds {kinds}; at least {cls.min_members} member(s) |")
    keys = getattr(cls, "metadata_keys", None)
    if kind == "stage" and keys is not None:
        lines.append(f"| capture metadata read | {', '.join(f'`{k}`' for k in keys) or 'none'} |")
    if getattr(cls, "patterns", ()):
        lines.append("| file patterns | " + ", ".join(f"`{p}`" for p in cls.patterns) + " |")
    lines.append("")
    model = getattr(cls, "Params", None)
    fields = getattr(model, "model_fields", {}) if model is not None else {}
    if fields:
        lines += ["| parameter | type | default | description |", "|---|---|---|---|"]
        for name, f in fields.items():
            default = "*required*" if f.is_required() else _code(repr(f.get_default(call_default_factory=True)))
            lines.append(f"| `{name}` | {_code(_type(f.annotation))} | {default} | {_cell(f.description or '')} |")
    elif kind != "recipe":
        lines.append("No parameters.")
    lines.append("")
    return lines


def _type(tp) -> str:
    """A short spelling of a type annotation: ``float > 0 | None``, ``'cubic' | 'linear'``."""
    origin, args = typing.get_origin(tp), typing.get_args(tp)
    if origin is typing.Annotated:
        limits = [_limit(m) for m in args[1:]]
        for meta in args[1:]:
            limits += [_limit(m) for m in getattr(meta, "metadata", ())]
        return " ".join([_type(args[0])] + [x for x in limits if x])
    if origin is typing.Literal:
        return " | ".join(repr(a) for a in args)
    if origin is typing.Union or type(tp).__name__ == "UnionType":
        return " | ".join(_type(a) for a in args)
    if origin is not None:
        name = getattr(origin, "__name__", str(origin))
        return f"{name}[{', '.join('...' if a is Ellipsis else _type(a) for a in args)}]"
    return "None" if tp is type(None) else getattr(tp, "__name__", str(tp))


def _limit(meta) -> str:
    """An annotated-types bound as text (``> 0``, ``≥ 1``, ``length ≥ 4``)."""
    for attr, sign in (("gt", ">"), ("ge", "≥"), ("lt", "<"), ("le", "≤")):
        if type(meta).__name__.lower() == attr and hasattr(meta, attr):
            return f"{sign} {getattr(meta, attr)}"
    if type(meta).__name__ == "MinLen":
        return f"(length ≥ {meta.min_length})"
    if type(meta).__name__ == "MaxLen":
        return f"(length ≤ {meta.max_length})"
    return ""


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _code(text: str) -> str:
    """Inline code that survives a Markdown table cell (a ``|`` inside backticks would split it)."""
    return "<code>" + html.escape(str(text)).replace("|", "&#124;") + "</code>"


def _anchor(sid: str) -> str:
    return re.sub(r"[^a-z0-9-]+", "-", sid.lower()).strip("-")


# --------------------------------------------------------------------------- the command line
def cli_page() -> str:
    """``lfgraph --help`` and every command's help (the plugins' commands too), as argparse prints it."""
    import argparse

    import lfgraph.cli as cli
    from lfgraph.hookspecs import CommandContext

    context = CommandContext(argparse.RawDescriptionHelpFormatter, cli.EPILOG, cli.load_registry)
    parser = cli.build_parser(context)
    parser.prog = "lfgraph"
    commands = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction)).choices
    lines = ["# Command line", "",
             "*Generated at build time from the installed `lfgraph` command and plugins; never edited by "
             "hand.* Commands a plugin contributes (hook `lfgraph_add_commands`) appear here like the "
             "engine's.", "", "```text", parser.format_help().rstrip(), "```", ""]
    for name, sub in commands.items():
        lines += [f"## `lfgraph {name}` {{#{_anchor(name)}}}", "", "```text", sub.format_help().rstrip(), "```", ""]
    return "\n".join(lines) + "\n"


# --------------------------------------------------------------------------- generated sections
def model_docstring() -> str:
    """:mod:`lfgraph.model`'s docstring as Markdown (numpydoc headings → ``###``)."""
    import lfgraph.model

    return rst_to_markdown(lfgraph.model.__doc__ or "")


def rst_to_markdown(doc: str) -> str:
    """The few reStructuredText forms the project's docstrings use, as Markdown."""
    lines = doc.strip("\n").splitlines()
    out: list[str] = []
    i = 0
    while i < len(lines):
        line = lines[i]
        if i + 1 < len(lines) and line.strip() and set(lines[i + 1].strip()) == {"-"} \
                and len(lines[i + 1].strip()) >= len(line.strip()):
            out += [f"### {line.strip()}", ""]
            i += 2
            continue
        out.append(line)
        i += 1
    text = "\n".join(out)
    text = re.sub(r":(?:func|data|class|mod|attr|meth):`~?([^`]+)`", r"`\1`", text)
    text = text.replace("``", "`")
    return re.sub(r"^\* ", "- ", text, flags=re.M)


def module_table() -> str:
    """Every module of ``lfgraph/`` and plugin package, with its docstring's first line."""
    rows = ["| module | what it is |", "|---|---|"]
    for base in (ROOT / "lfgraph", ROOT / "plugins" / "lfgraph_plugins"):
        for path in sorted(base.rglob("*.py")):
            if "__pycache__" in path.parts or (base.name == "lfgraph_plugins" and path.name != "__init__.py"
                                               and path.parent != base):
                continue
            rel = path.relative_to(base.parent).with_suffix("")
            name = ".".join(rel.parts[:-1] if rel.name == "__init__" else rel.parts)
            doc = ast.get_docstring(ast.parse(path.read_text(encoding="utf-8"))) or ""
            first = doc.strip().split("\n\n")[0].replace("\n", " ")
            rows.append(f"| `{name}` | {_cell(rst_to_markdown(first))} |")
    return "\n".join(rows)


def model_constants() -> str:
    """The names :mod:`lfgraph.model` defines for variables, dims, channels and attrs."""
    import lfgraph.model as model

    rows = ["| constant | value |", "|---|---|"]
    for name, value in vars(model).items():
        if name.isupper() and not name.startswith("_") and isinstance(value, (str, tuple)):
            rows.append(f"| `{name}` | {_code(repr(value))} |")
    return "\n".join(rows)


def entry_point_table() -> str:
    """The installed ``lfgraph`` entry points (the built-in plugins register exactly this way)."""
    from importlib.metadata import entry_points

    rows = ["| entry point | module | distribution |", "|---|---|---|"]
    for ep in sorted(entry_points(group="lfgraph"), key=lambda e: e.name):
        rows.append(f"| `{ep.name}` | `{ep.value}` | {ep.dist.name if ep.dist else '?'} |")
    return "\n".join(rows)


def hook_table() -> str:
    """Every hook a plugin may implement (:mod:`lfgraph.hookspecs`), with its signature."""
    import inspect

    import lfgraph.hookspecs as specs

    rows = ["| hook | what a plugin does with it |", "|---|---|"]
    for name, func in sorted(vars(specs).items()):
        if name.startswith("lfgraph_") and callable(func):
            doc = (inspect.getdoc(func) or "").split("\n\n")[0].replace("\n", " ")
            rows.append(f"| {_code(name + str(inspect.signature(func)).replace(chr(39), '').replace(chr(34), ''))} | {_cell(rst_to_markdown(doc))} |")
    return "\n".join(rows)


GENERATED = {
    "<!-- generated: hooks -->": hook_table,
    "<!-- generated: entry points -->": entry_point_table,
    "<!-- generated: lfgraph.model -->": model_docstring,
    "<!-- generated: lfgraph.model constants -->": model_constants,
    "<!-- generated: modules -->": module_table,
}


# --------------------------------------------------------------------------- MkDocs events
def on_files(files, config):
    from mkdocs.structure.files import File

    plugins = load()
    pages = reference_pages(plugins)
    pages["reference/cli.md"] = cli_page()
    for problem in problems(plugins, pages):
        log.warning(problem)
    for uri, text in pages.items():
        files.append(File.generated(config, uri, content=text))
    return files


def on_page_markdown(markdown, page, config, files):
    for marker, make in GENERATED.items():
        if marker in markdown:
            markdown = markdown.replace(marker, make())
    return markdown
