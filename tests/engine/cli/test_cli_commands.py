"""Commands and store checks contributed by plugins (``lfgraph_add_commands``, ``lfgraph_check_store``)."""

from pathlib import Path

import numpy as np
import pytest
import xarray as xr

from lfgraph.cli import main
from lfgraph.plugins.loading import DISABLE_ENV

ROOT = Path(__file__).resolve().parents[3]

GREET = '''
from lfgraph import hookimpl


def _hello(args):
    print(f"hello {args.name}")
    return 7


@hookimpl
def lfgraph_add_commands(subparsers, context):
    p = subparsers.add_parser("hello", help="say hello", formatter_class=context.formatter_class,
                              epilog=context.epilog)
    p.add_argument("name")
    p.set_defaults(func=_hello)


@hookimpl
def lfgraph_check_store(dataset, store):
    from lfgraph.hookspecs import StoreCheck

    if "counts" not in dataset:
        return None
    total = int(dataset["counts"].sum())
    return StoreCheck("counts", total == 10, f"they sum to {total}", "recount them")
'''

BROKEN = '''
from lfgraph import hookimpl


@hookimpl
def lfgraph_add_commands(subparsers, context):
    subparsers.add_parser("half-made")
    raise RuntimeError("needs a terminal with colours")
'''

GREEDY = '''
from lfgraph import hookimpl


@hookimpl
def lfgraph_add_commands(subparsers, context):
    subparsers.add_parser("run").set_defaults(func=lambda args: 99)
'''


def test_a_plugin_adds_a_command_with_the_shared_help(install_plugin, capsys):
    install_plugin("greetplug", {"greet": "greetplug"}, {"greetplug": GREET})
    assert main(["hello", "world"]) == 7  # its own function's exit code
    assert capsys.readouterr().out == "hello world\n"
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "say hello" in capsys.readouterr().out
    with pytest.raises(SystemExit):
        main(["hello", "--help"])
    assert "exit codes: 0 ok" in capsys.readouterr().out  # context.epilog
    assert main(["plugins"]) == 0
    out = capsys.readouterr().out
    assert "greet (greetplug) [greetplug 0.1]: loaded\n    command hello: say hello\n" in out
    assert "    command decode: decode captures to views" in out  # the recipes plugin's


def test_a_failing_or_greedy_plugin_is_named_and_the_rest_works(install_plugin, capsys, tmp_path):
    install_plugin("brokencmd", {"brokencmd": "brokencmd"}, {"brokencmd": BROKEN})
    install_plugin("greedy", {"greedy": "greedy"}, {"greedy": GREEDY})
    assert main(["plugins"]) == 0
    err = capsys.readouterr().err
    assert ("warning: lfgraph plugin 'brokencmd': its commands are not available: "
            "RuntimeError: needs a terminal with colours") in err
    assert "warning: lfgraph plugin 'greedy': its commands are not available: ArgumentError" in err
    assert "conflicting subparser: run" in err
    assert main(["validate", str(tmp_path / "missing.yaml")]) == 2  # the engine's validate, not a plugin's
    assert "missing.yaml file not found" in capsys.readouterr().err
    assert main(["inspect", str(_store(tmp_path / "s.zarr", counts=[1]))]) == 0
    assert "warning: lfgraph plugin" not in capsys.readouterr().err  # inspect loads no plugin (no --check)
    with pytest.raises(SystemExit) as exc:
        main(["half-made"])  # taken back with its plugin
    assert exc.value.code == 2
    assert "invalid choice: 'half-made'" in capsys.readouterr().err


def test_decode_is_the_recipes_plugins_command(monkeypatch, capsys):
    with pytest.raises(SystemExit):
        main(["--help"])
    assert "decode captures to views" in capsys.readouterr().out
    monkeypatch.setenv(DISABLE_ENV, "recipes")
    with pytest.raises(SystemExit) as exc:
        main(["decode", "x.LFR", "--out", "out"])
    assert exc.value.code == 2 and "invalid choice: 'decode'" in capsys.readouterr().err
    # the engine itself names no light-field command or flag
    engine = "\n".join(p.read_text(encoding="utf-8") for p in (ROOT / "lfgraph").rglob("*.py"))
    assert 'add_parser("decode"' not in engine and "transpose: true" not in engine


def _store(path, **variables):
    xr.Dataset({k: (("i",), np.asarray(v)) for k, v in variables.items()}).to_zarr(path, zarr_format=3,
                                                                                   consolidated=False)
    return path


def test_inspect_check_asks_the_plugins(install_plugin, tmp_path, capsys):
    install_plugin("greetplug", {"greet": "greetplug"}, {"greetplug": GREET})
    assert main(["inspect", str(_store(tmp_path / "good.zarr", counts=[3, 7])), "--check"]) == 0
    assert "counts: they sum to 10" in capsys.readouterr().out
    bad = _store(tmp_path / "bad.zarr", counts=[3, 8])
    assert main(["inspect", str(bad), "--check"]) == 1
    out = capsys.readouterr()
    assert "counts: they sum to 11" in out.out and f"warning: {bad}: recount them" in out.err
    other = _store(tmp_path / "other.zarr", weights=[1.0])
    assert main(["inspect", str(other), "--check"]) == 1
    assert (f"error: {other}: no installed plugin has a check for this store (variables ['weights']"
            in capsys.readouterr().err)
