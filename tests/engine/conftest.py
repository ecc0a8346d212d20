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


def pytest_configure(config):
    # zarr warns on every consolidated write (not yet in the v3 spec); lfgraph.store.stores silences it
    # for the CLI, pytest resets that filter per test
    config.addinivalue_line("filterwarnings", "ignore:Consolidated metadata:UserWarning")

TOY_PLUGIN = textwrap.dedent('''
    """toyplug: a third-party lfgraph plugin used by the engine tests."""
    import os

    import numpy as np
    import xarray as xr

    from lfgraph import Params, Reader, Stage, hookimpl
    from lfgraph.model import make_light_field

    EVENT_DEADLINE = 120.0  # seconds; only a hang ever reaches it


    class RampParams(Params):
        seed: int = 0
        views: int = 3
        size: list[int] = [8, 10]
        fail: bool = False
        set_event: str = ""  # set this dask.distributed Event on starting
        wait_event: str = ""  # then wait for this one (the deadline only bounds a hang)
        crash: bool = False  # kill the dask.distributed worker process running it


    class Ramp(Reader):
        id = "toy-ramp"
        version = "1"
        description = "a seeded random light field"
        Params = RampParams

        def run(self, inputs, params, ctx):
            if params.fail:
                raise ValueError(f"capture {ctx.capture}: told to fail")
            if params.set_event:
                from distributed import Event

                Event(params.set_event).set()
            if params.wait_event:
                from distributed import Event

                if not Event(params.wait_event).wait(timeout=EVENT_DEADLINE):
                    raise TimeoutError(f"capture {ctx.capture}: event {params.wait_event!r} never set")
            if params.crash:
                from distributed import get_worker

                get_worker()  # raises ValueError outside a worker: never kill the test process
                os._exit(3)
            rng = np.random.default_rng(params.seed)
            n = params.views
            return make_light_field(rng.random((n, n, *params.size, 1)), attrs={"seed": params.seed})


    class ScaleParams(Params):
        factor: float = 2.0


    class Scale(Stage):
        id = "toy-scale"
        version = "1"
        description = "multiply the light field"
        Params = ScaleParams
        inputs = ("lf",)

        def run(self, inputs, params, ctx):
            ds = inputs["lf"].copy()
            ds["lf"] = ds["lf"] * np.float32(params.factor)
            return ds


    class Mean(Stage):
        id = "toy-mean"
        version = "1"
        description = "mean over views, optionally plus a second input"
        inputs = ("lf",)
        optional_inputs = ("other",)

        def run(self, inputs, params, ctx):
            out = inputs["lf"]["lf"].mean(("u", "v"))
            if "other" in inputs:
                out = out + inputs["other"]["lf"].mean(("u", "v"))
            return xr.Dataset({"image": out})

        def summarize(self, ds, ctx):
            return [f"mean {float(ds['image'].mean()):.6f}"]


    class NoteParams(Params):
        text: str = "v1"
        fail: bool = False


    class Note(Stage):
        id = "toy-note"
        version = "1"
        description = "write a side file, then optionally fail"
        Params = NoteParams
        inputs = ("lf",)

        def run(self, inputs, params, ctx):
            ctx.artifact("note.txt").write_text(params.text)
            if params.fail:
                raise ValueError(f"{ctx.capture}: note told to fail after writing its file")
            return xr.Dataset({"n": ("k", np.array([len(params.text)], dtype=np.int32))})


    @hookimpl
    def lfgraph_register_readers(register):
        register(Ramp)


    @hookimpl
    def lfgraph_register_stages(register):
        register(Scale)
        register(Mean)
        register(Note)
''')


def install_distribution(root: Path, name: str, entry_points: dict[str, str], modules: dict[str, str]) -> None:
    """Write a minimal installed distribution (dist-info + modules) under ``root``."""
    info = root / f"{name}-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text(f"Metadata-Version: 2.1\nName: {name}\nVersion: 0.1\n")
    eps = "\n".join(f"{k} = {v}" for k, v in entry_points.items())
    (info / "entry_points.txt").write_text(f"[lfgraph]\n{eps}\n")
    for mod, src in modules.items():
        (root / f"{mod}.py").write_text(src)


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
def install_plugin(toy_plugin):
    """``install_plugin(dist_name, {entry_point: module}, {module: source})`` beside the toy plugin."""

    def install(name: str, entry_points: dict[str, str], modules: dict[str, str]) -> None:
        install_distribution(toy_plugin, name, entry_points, modules)
        importlib.invalidate_caches()

    return install


CATALOG = """\
sources:
  cap-a:
    description: first
    driver: toy-ramp
    args: {seed: 1}
  cap-b:
    driver: toy-ramp
    args: {seed: 2}
  cap-c:
    driver: toy-ramp
    args: {seed: 3}
  cap-d:
    driver: toy-ramp
    args: {seed: 4}
  cap-bad:
    driver: toy-ramp
    args: {seed: 5, fail: true}
"""

PIPELINE = """\
catalog: catalog.yaml
sources: [cap-a, cap-b, cap-c, cap-d]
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
def toy_project(tmp_path, toy_plugin):
    """A folder with a catalog and a pipeline over the toy plugin."""
    proj = tmp_path / "proj"
    proj.mkdir()
    (proj / "catalog.yaml").write_text(CATALOG)
    (proj / "pipeline.yaml").write_text(PIPELINE)
    return proj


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

    from lfgraph import Params, Stage, hookimpl


    class RaiseParams(Params):
        what: str = "none"  # none, exit0, exit3, keyboard, generator


    class Raise(Stage):
        id = "fault-raise"
        version = "1"
        Params = RaiseParams
        inputs = ("lf",)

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


    class Wait(Stage):
        id = "fault-wait"
        version = "1"
        Params = WaitParams
        inputs = ("lf",)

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
