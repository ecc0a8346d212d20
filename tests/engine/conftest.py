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

TOY_PLUGIN = textwrap.dedent('''
    """toyplug: a third-party lfgraph plugin used by the engine tests."""
    import time

    import numpy as np
    import xarray as xr

    from lfgraph import Params, Reader, Stage, hookimpl
    from lfgraph.model import make_light_field


    class RampParams(Params):
        seed: int = 0
        views: int = 3
        size: list[int] = [8, 10]
        fail: bool = False
        delay: float = 0.0


    class Ramp(Reader):
        id = "toy-ramp"
        version = "1"
        description = "a seeded random light field"
        Params = RampParams

        def run(self, inputs, params, ctx):
            if params.fail:
                raise ValueError(f"capture {ctx.capture}: told to fail")
            time.sleep(params.delay)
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


    @hookimpl
    def lfgraph_register_readers(register):
        register(Ramp)


    @hookimpl
    def lfgraph_register_stages(register):
        register(Scale)
        register(Mean)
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
    from lfgraph.plugins import default_plugins

    default_plugins.cache_clear()
    yield root
    sys.modules.pop("toyplug", None)
    default_plugins.cache_clear()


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
