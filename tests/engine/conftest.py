"""A tiny third-party plugin, installed as a real distribution on sys.path for the tests.

It is discovered through the ``lfgraph`` entry-point group exactly as a pip-installed plugin
would be (a ``*.dist-info`` folder with ``entry_points.txt``).
"""

from __future__ import annotations

import importlib
import sys
import textwrap
from pathlib import Path

import pytest

from lfgraph.testing.toyplugins import TOY_CATALOG, TOY_PLUGIN, install_distribution


def pytest_configure(config):
    # zarr warns on every consolidated write (not yet in the v3 spec); lfgraph.store.stores silences it
    # for the CLI, pytest resets that filter per test
    config.addinivalue_line("filterwarnings", "ignore:Consolidated metadata:UserWarning")


@pytest.fixture
def toy_plugin(tmp_path, monkeypatch):
    """Install ``toyplug`` (and a broken plugin) on sys.path and PYTHONPATH for subprocesses."""
    root = tmp_path / "site"
    install_distribution(root, "toyplug", {"toy": "toyplug"}, {"toyplug": TOY_PLUGIN})
    install_distribution(root, "brokenplug", {"broken": "brokenplug"},
                         {"brokenplug": "raise ImportError('needs libfoo 3')\n"})
    monkeypatch.syspath_prepend(str(root))
    monkeypatch.setenv("PYTHONPATH", str(root) + ":" + ":".join(sys.path))
    importlib.invalidate_caches()
    from lfgraph.plugins.loading import default_plugins

    default_plugins.cache_clear()
    yield root
    sys.modules.pop("toyplug", None)
    default_plugins.cache_clear()


@pytest.fixture
def registry(toy_plugin):
    """The registry of every installed plugin, the toy one included (load warnings silenced)."""
    import warnings

    from lfgraph.plugins.loading import load_plugins

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_plugins().registry


@pytest.fixture
def install_plugin(toy_plugin):
    """``install_plugin(dist_name, {entry_point: module}, {module: source})`` beside the toy plugin."""

    def install(name: str, entry_points: dict[str, str], modules: dict[str, str]) -> None:
        install_distribution(toy_plugin, name, entry_points, modules)
        importlib.invalidate_caches()

    return install


CATALOG = TOY_CATALOG

PIPELINE = """\
catalog: catalog.yaml
captures: [cap-a, cap-b, cap-c, cap-d]
workdir: work
stages:
  scaled:
    plugin: toy-scale
    inputs: {lf: source}
    params: {factor: 3.0}
  mean:
    plugin: toy-mean
    inputs: {lf: scaled, other: source}
"""


@pytest.fixture
def write_project(tmp_path, toy_plugin):
    """``write_project(catalog, pipeline)``: the folder ``proj`` holding ``catalog.yaml`` and
    ``pipeline.yaml`` with these texts (by default the toy project's), the toy plugin installed."""

    def write(catalog: str = CATALOG, pipeline: str = PIPELINE) -> Path:
        proj = tmp_path / "proj"
        proj.mkdir()
        (proj / "catalog.yaml").write_text(catalog)
        (proj / "pipeline.yaml").write_text(pipeline)
        return proj

    return write


@pytest.fixture
def toy_project(write_project):
    """A folder with a catalog and a pipeline over the toy plugin."""
    return write_project()


@pytest.fixture
def toy_only(toy_plugin, monkeypatch):
    """Skip every entry point but the toy one (fast subprocesses: no numba stage imports)."""
    from importlib.metadata import entry_points

    from lfgraph.plugins.loading import DISABLE_ENV

    names = sorted({e.name for e in entry_points(group="lfgraph")} - {"toy"})
    monkeypatch.setenv(DISABLE_ENV, ",".join(names))
    return names


FAULT_PLUGIN = textwrap.dedent('''
    """faultplug: stages that raise what a careless library might, and one that waits."""
    import os
    import sys
    import time
    from pathlib import Path

    import numpy as np
    import xarray as xr

    from lfgraph import Params, hookimpl
    from toyplug import ToyStage  # installed beside it


    class RaiseParams(Params):
        what: str = "none"  # none, exit0, exit3, keyboard, generator


    class Raise(ToyStage):
        id = "fault-raise"
        Params = RaiseParams

        def run(self, inputs, params, ctx):
            if params.what == "exit0":
                sys.exit(0)
            if params.what == "exit3":
                raise SystemExit(3)
            if params.what == "keyboard":
                raise KeyboardInterrupt
            if params.what == "generator":
                raise GeneratorExit("closed")
            return inputs["lf"].copy()


    class WaitParams(Params):
        started: str = ""   # file written when the stage starts
        release: str = ""   # file the stage waits for (a deadline only bounds a hang)


    class Wait(ToyStage):
        id = "fault-wait"
        Params = WaitParams

        def run(self, inputs, params, ctx):
            if params.started:
                Path(params.started, f"{ctx.capture}.started").write_text(str(os.getpid()))
            deadline = time.monotonic() + 60
            while params.release and not Path(params.release).exists():
                if time.monotonic() > deadline:
                    raise TimeoutError("never released")
                time.sleep(0.02)
            return inputs["lf"].copy()


    @hookimpl
    def lfgraph_register_stages(register):
        register(Raise)
        register(Wait)
''')


@pytest.fixture
def fault_plugin(install_plugin, monkeypatch):
    """Install ``faultplug`` (stages that raise, and one that waits for a file) beside the toy
    plugin; every other entry point is disabled so subprocesses start quickly."""
    from importlib.metadata import entry_points

    from lfgraph.plugins.loading import DISABLE_ENV

    install_plugin("faultplug", {"fault": "faultplug"}, {"faultplug": FAULT_PLUGIN})
    names = sorted({e.name for e in entry_points(group="lfgraph")} - {"toy", "fault"})
    monkeypatch.setenv(DISABLE_ENV, ",".join(names))
