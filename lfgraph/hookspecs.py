"""The ``lfgraph_*`` hooks a plugin may implement.

Registration is by callback (as in simonw/llm and tox 4): the engine passes a ``register``
callable, so duplicates and malformed stages are caught in one place with the plugin named.
A plugin also contributes commands (:func:`lfgraph_add_commands`, as pytest's
``pytest_addoption``) and store checks for ``lfgraph inspect --check``
(:func:`lfgraph_check_store`). Every hook is called through the plugin manager's ``pm.hook``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

import pluggy

PROJECT = "lfgraph"
hookspec = pluggy.HookspecMarker(PROJECT)
hookimpl = pluggy.HookimplMarker(PROJECT)


@hookspec
def lfgraph_register_stages(register: Callable[[type], None]) -> None:
    """Register processing stages.

    Parameters
    ----------
    register : callable
        Call ``register(StageClass)`` once per :class:`lfgraph.plugins.stage.Stage` subclass.
    """


@hookspec
def lfgraph_register_readers(register: Callable[[type], None]) -> None:
    """Register readers and cameras: the drivers a capture of a data catalog may name.

    Parameters
    ----------
    register : callable
        Call ``register(ReaderClass)`` once per :class:`lfgraph.plugins.stage.Reader` subclass. A
        camera plugin registers its decode reader here, with the file patterns it opens.
    """


@hookspec
def lfgraph_register_recipes(register: Callable[[type], None]) -> None:
    """Register recipes: pipeline templates a command builds without YAML from the user.

    Parameters
    ----------
    register : callable
        Call ``register(RecipeClass)`` once per :class:`lfgraph.plugins.recipes.Recipe` subclass (e.g.
        the ``decode`` recipe ``lfgraph decode`` uses).
    """


@dataclass(frozen=True)
class CommandContext:
    """What ``lfgraph`` hands a plugin that adds commands (:func:`lfgraph_add_commands`).

    Attributes
    ----------
    formatter_class : type
        The ``argparse`` help formatter every ``lfgraph`` command uses.
    epilog : str
        The help epilog every ``lfgraph`` command shows (exit codes, plugin discovery).
    plugins : callable
        ``plugins()`` returns the loaded plugins (``.registry`` is the filled
        :class:`lfgraph.plugins.registry.Registry`); their load warnings were printed once already.
    commands : dict
        Filled by the CLI: plugin name → ``[(command, help)]`` it added (``lfgraph plugins`` lists them).
    """

    formatter_class: type
    epilog: str
    plugins: Callable[[], Any]
    commands: dict = field(default_factory=dict)

    def add_parser(self, subparsers, name: str, *, help: str, description: str):  # noqa: A002 - argparse's name
        """Add the subcommand ``name`` with lfgraph's help formatter and epilog.

        Parameters
        ----------
        subparsers : argparse._SubParsersAction
            What :func:`lfgraph_add_commands` receives.
        name : str
            The command (``lfgraph NAME``).
        help : str
            Its line in ``lfgraph --help``.
        description : str
            Its ``lfgraph NAME --help`` text.

        Returns
        -------
        argparse.ArgumentParser
            The command's parser, for its arguments and ``set_defaults(func=...)``.
        """
        return subparsers.add_parser(name, help=help, description=description,
                                     formatter_class=self.formatter_class, epilog=self.epilog)

    @staticmethod
    def add_switches(parser, switches: dict[str, str]) -> None:
        """Add on/off options (``action="store_true"``), in order.

        Parameters
        ----------
        parser : argparse.ArgumentParser
            A command's parser.
        switches : dict
            Option strings (``"-v --verbose"``: space-separated aliases) → help text.
        """
        for flags, text in switches.items():
            parser.add_argument(*flags.split(), action="store_true", help=text)


@dataclass(frozen=True)
class StoreCheck:
    """One finding of :func:`lfgraph_check_store` (``lfgraph inspect --check``).

    Attributes
    ----------
    name : str
        What was checked (``orientation``): the line printed starts with it.
    ok : bool
        False when the store fails the check (``inspect --check`` exits 1).
    text : str
        What was measured, printed on stdout.
    advice : str
        The fix, printed as a warning naming the store when the check fails.
    """

    name: str
    ok: bool
    text: str
    advice: str = ""


@hookspec
def lfgraph_add_commands(subparsers, context: CommandContext) -> None:
    """Add ``lfgraph`` subcommands (as pytest's ``pytest_addoption`` adds options).

    Parameters
    ----------
    subparsers : argparse._SubParsersAction
        Call ``context.add_parser(subparsers, NAME, ...)`` (or ``subparsers.add_parser``) and
        ``set_defaults(func=f)``, where ``f(args)`` returns the exit code. A name already taken is refused with a warning naming the plugin.
    context : CommandContext
        The shared help formatter and epilog, and the loaded plugins.
    """


@hookspec
def lfgraph_check_store(dataset, store) -> "StoreCheck | None":
    """Check a store's dataset for ``lfgraph inspect --check``.

    Parameters
    ----------
    dataset : xarray.Dataset
        The store, opened lazily.
    store : pathlib.Path
        Its folder (for messages).

    Returns
    -------
    StoreCheck or None
        ``None`` when the check does not apply to this store (e.g. no light field in it); raise
        ``ValueError`` naming the cause when it applies but cannot be measured.
    """


@hookspec(firstresult=True)
def lfgraph_store_thumbnail(dataset, store) -> "Any | None":
    """Draw a store's thumbnail for ``lfgraph inspect STORE --png OUT.png`` (the first answer wins).

    Parameters
    ----------
    dataset, store
        As for :func:`lfgraph_check_store`.

    Returns
    -------
    numpy.ndarray or None
        An RGB image, ``uint8`` of shape ``(y, x, 3)``; ``None`` when the plugin does not know
        this kind of store. Raise ``ValueError`` naming the cause when it knows the kind but
        cannot draw it.
    """
