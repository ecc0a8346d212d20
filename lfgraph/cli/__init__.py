"""The ``lfgraph`` command: run, validate, plugins, catalog, inspect — and the plugins' commands.

One module per command group (:mod:`~lfgraph.cli.run`, :mod:`~lfgraph.cli.listing`,
:mod:`~lfgraph.cli.inspect`); a plugin adds its own commands through the hook
:func:`lfgraph.hookspecs.lfgraph_add_commands` (the recipes plugin adds ``lfgraph decode``).
"""

from __future__ import annotations

import argparse
import os
import sys
import warnings

from lfgraph.config.aliases import ConfigDeprecationWarning
from lfgraph.config.errors import ConfigErrors
from lfgraph.hookspecs import CommandContext

EPILOG = """exit codes: 0 ok; 1 a node or the scheduler failed; 2 bad config or usage (every problem is
listed as file:line:col key.path: message), or a workdir / path lfgraph will not write into
(named; nothing is run); 130 interrupted.
plugins: any distribution with an entry point in the group 'lfgraph';
LFGRAPH_DISABLE_PLUGINS=name,other skips some ('*' skips all)."""
_EPILOG = EPILOG  # the old name


def main(argv: list[str] | None = None) -> int:
    """Entry point of the ``lfgraph`` console script; returns the exit code.

    Exit codes: 0 success, 1 a node failed (or the scheduler did), 2 bad config or usage
    (every problem listed with ``file:line:col``) or a workdir / path lfgraph will not write
    (named), 130 interrupted.
    """
    argv = sys.argv[1:] if argv is None else list(argv)
    command = next((a for a in argv if not a.startswith("-")), None)
    context = CommandContext(argparse.RawDescriptionHelpFormatter, EPILOG, _PluginsOnce())
    parser = build_parser(context, plugin_commands=command not in ENGINE_COMMANDS)
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default", ConfigDeprecationWarning)  # once per file position
            warnings.showwarning = _config_warnings_as_lines(warnings.showwarning)
            return args.func(args)
    except ConfigErrors as exc:
        for err in exc.errors:
            print(f"error: {err}", file=sys.stderr)
        print(f"{len(exc.errors)} error(s); nothing was run.", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("interrupted; complete stores are kept, nothing half-written is marked complete.",
              file=sys.stderr)
        return 130
    except BrokenPipeError:  # `lfgraph catalog | head`: the reader left; no traceback
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        return 1


def _config_warnings_as_lines(show):
    """``warnings.showwarning`` printing a :class:`ConfigDeprecationWarning` as ``warning: file:line:col …``
    (as config errors are), and any other warning as ``show`` does."""

    def showwarning(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, ConfigDeprecationWarning):
            print(f"warning: {message}", file=sys.stderr)
        else:
            show(message, category, filename, lineno, file, line)

    return showwarning


class _PluginsOnce:
    """Load the plugins on first use, print their load warnings once, then hand out the same ones."""

    def __init__(self):
        self._plugins = None

    def __call__(self):
        if self._plugins is None:
            from lfgraph.plugins.loading import load_plugins

            with warnings.catch_warnings(record=True) as caught:
                warnings.simplefilter("always")
                self._plugins = load_plugins()
            for w in caught:
                print(f"warning: {w.message}", file=sys.stderr)
        return self._plugins


def load_registry():
    """The loaded plugins (``.registry``), their load warnings printed on stderr."""
    return _PluginsOnce()()


_load_registry = load_registry  # the old name


def _version() -> str:
    """The installed distribution's version (the package's own when run from a source tree)."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("lfgraph")
    except PackageNotFoundError:
        from lfgraph import __version__

        return __version__


#: Engine commands that need no plugin's command in the parser (``plugins`` lists them, ``--help`` too).
ENGINE_COMMANDS = frozenset({"run", "validate", "catalog", "inspect"})


def build_parser(context: CommandContext, *, plugin_commands: bool = True) -> argparse.ArgumentParser:
    """The ``lfgraph`` parser: the engine's commands, then each plugin's (:func:`add_plugin_commands`;
    skipped with ``plugin_commands=False``, so ``lfgraph inspect`` loads no plugin it does not use)."""
    from lfgraph.cli import inspect, listing, run

    p = argparse.ArgumentParser(
        prog="lfgraph", formatter_class=context.formatter_class, epilog=context.epilog,
        description="Light-field batch engine: pipeline YAML + data catalog → one Dask graph over "
                    "captures × stages → zarr stores {workdir}/{capture}/{node}.zarr.")
    p.add_argument("--version", action="version", version=f"%(prog)s {_version()}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    run.add_parsers(sub, context)
    listing.add_parsers(sub, context)
    inspect.add_parsers(sub, context)
    if plugin_commands:
        add_plugin_commands(sub, context)
    return p


def add_plugin_commands(sub, context: CommandContext) -> None:
    """Call every plugin's ``lfgraph_add_commands`` through pluggy, one plugin at a time.

    A plugin whose hook raises (or takes a command name already used) is skipped with a warning
    naming it; the commands of the others, and the engine's, keep working.
    """
    pm = context.plugins().manager
    named = pm.list_name_plugin()
    for name, plugin in named:
        others = [p for n, p in named if n != name]
        caller = pm.subset_hook_caller("lfgraph_add_commands", remove_plugins=others)
        before = set(sub.choices)
        try:
            caller(subparsers=sub, context=context)
        except (Exception, SystemExit) as exc:  # noqa: BLE001 - a broken plugin must not break the CLI
            for added in set(sub.choices) - before:  # what it added before failing is taken back
                _drop_command(sub, added)
            print(f"warning: lfgraph plugin {name!r}: its commands are not available: "
                  f"{type(exc).__name__}: {exc}", file=sys.stderr)
            continue
        helps = {a.dest: a.help or "" for a in sub._choices_actions}
        added = [(c, helps.get(c, "")) for c in sub.choices if c not in before]
        if added:
            context.commands[name] = added


def _drop_command(sub, name: str) -> None:
    sub.choices.pop(name, None)
    sub._choices_actions[:] = [a for a in sub._choices_actions if a.dest != name]


if __name__ == "__main__":
    sys.exit(main())
