"""Cache keys that see code, data and only the metadata a stage reads; exact serialisation."""

from __future__ import annotations

import datetime
import importlib
import os
import re
import sys
import textwrap

import numpy as np
import pytest
import xarray as xr

from lfgraph.plan.compile import compile_pipeline
from lfgraph.config.errors import ConfigErrors
from lfgraph.run.execute import run_plan
from lfgraph.run.outcomes import COMPUTED, REUSED
from lfgraph.core.fingerprint import FingerprintError, canonical_json, node_fingerprint
from lfgraph.model import ATTR_CODE
from lfgraph.plugins.loading import load_plugins

# a third-party plugin as a package: two stages in two subpackages, one kernel module imported
# (lazily, inside run) from another subpackage; and a reader without source_files()
KERN_INIT = textwrap.dedent('''
    from lfgraph import hookimpl

    @hookimpl
    def lfgraph_register_stages(register):
        from kernplug.scale.stage import KernScale
        from kernplug.other.stage import KernOther
        register(KernScale)
        register(KernOther)

    @hookimpl
    def lfgraph_register_readers(register):
        from kernplug.read.reader import NpyReader
        register(NpyReader)
''')


def stage_module(cls: str, stage_id: str, run_body: str) -> str:
    """The source of a module with one stage ``cls`` (version 1, input ``lf``) whose ``run`` is ``run_body``."""
    head = (f"from lfgraph import Stage\n\n\nclass {cls}(Stage):\n    id = {stage_id!r}\n    version = '1'\n"
            f"    inputs = ('lf',)\n\n    def run(self, inputs, params, ctx):\n")
    return head + textwrap.indent(textwrap.dedent(run_body), " " * 8)


KERN_SCALE = stage_module("KernScale", "kern-scale", """\
    from kernplug.kernels.gain import gain
    ds = inputs["lf"].copy()
    ds["lf"] = gain(ds["lf"])
    return ds
""")
KERN_GAIN = "def gain(x):\n    return x * 2.0\n"
KERN_OTHER = stage_module("KernOther", "kern-other", 'return inputs["lf"].copy()\n')
NPY_READER = textwrap.dedent('''
    import numpy as np
    from lfgraph import Params, Reader
    from lfgraph.model import make_light_field

    class NpyParams(Params):
        path: str
        folder: str = ""

    class NpyReader(Reader):  # no source_files(): the engine must notice its input itself
        id = "toy-npy"
        version = "1"
        Params = NpyParams

        def run(self, inputs, params, ctx):
            data = np.frombuffer(open(params.path, "rb").read(), dtype=np.uint8).astype(np.float32) / 255
            return make_light_field(data.reshape(2, 2, 2, 3, 1))
''')


@pytest.fixture
def kernplug(toy_plugin):
    """Install the ``kernplug`` distribution (a package) beside the toy plugin."""
    root = toy_plugin
    info = root / "kernplug-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: kernplug\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[lfgraph]\nkern = kernplug\n")
    files = {"__init__.py": KERN_INIT, "scale/__init__.py": "", "scale/stage.py": KERN_SCALE,
             "kernels/__init__.py": "", "kernels/gain.py": KERN_GAIN, "other/__init__.py": "",
             "other/stage.py": KERN_OTHER, "read/__init__.py": "", "read/reader.py": NPY_READER}
    for rel, text in files.items():
        path = root / "kernplug" / rel
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_text(text)
    importlib.invalidate_caches()
    yield root / "kernplug"
    for name in [m for m in sys.modules if m == "kernplug" or m.startswith("kernplug.")]:
        sys.modules.pop(name)


def _run(pipeline, workdir):
    """Compile and run as a fresh process would: the plugin's modules are imported anew."""
    for name in [m for m in sys.modules if m == "kernplug" or m.startswith("kernplug.")]:
        sys.modules.pop(name)
    importlib.invalidate_caches()
    plan = compile_pipeline(pipeline, load_plugins().registry, workdir=workdir)
    return {r.node: r.status for r in run_plan(plan, progress=False)}, plan


def _touch(path, text):
    """Rewrite a file and move its mtime on (a coarse clock must not hide the edit)."""
    st = path.stat()
    path.write_text(text) if isinstance(text, str) else path.write_bytes(text)
    os.utime(path, ns=(st.st_atime_ns, max(path.stat().st_mtime_ns, st.st_mtime_ns + 1_000_000)))


def test_editing_a_kernel_recomputes_its_stage_and_dependents_only(kernplug, toy_project, tmp_path):
    pipe = toy_project / "pipeline.yaml"
    pipe.write_text("catalog: catalog.yaml\ncaptures: [cap-a]\nworkdir: work\nstages:\n"
                    "  k: {plugin: kern-scale, inputs: {lf: source}}\n"
                    "  other: {plugin: kern-other, inputs: {lf: source}}\n"
                    "  mean: {plugin: toy-mean, inputs: {lf: k}}\n")
    work = tmp_path / "w"
    first, plan = _run(pipe, work)
    assert set(first.values()) == {COMPUTED}
    before = xr.open_zarr(work / "cap-a" / "k.zarr")["lf"].values
    code = xr.open_zarr(work / "cap-a" / "k.zarr").attrs[ATTR_CODE]
    assert code["distribution"] == "kernplug" and code["version"] == "0.1" and len(code["digest"]) == 64
    assert code["files"] >= 3  # scale/ (2 files) and the kernel reached through its import

    assert set(_run(pipe, work)[0].values()) == {REUSED}
    _touch(kernplug / "kernels" / "gain.py", "def gain(x):\n    return x * 3.0\n")  # the kernel is fixed
    again, _ = _run(pipe, work)
    assert again == {"source": REUSED, "other": REUSED, "k": COMPUTED, "mean": COMPUTED}
    np.testing.assert_allclose(xr.open_zarr(work / "cap-a" / "k.zarr")["lf"].values, before * 1.5, rtol=1e-6)

    # the same code from an upgraded distribution (version in place) is not the same stage
    meta = kernplug.parent / "kernplug-0.1.dist-info" / "METADATA"
    meta.write_text(meta.read_text().replace("Version: 0.1", "Version: 0.2"))
    from lfgraph.plan.codeid import distribution_version

    distribution_version.cache_clear()
    upgraded, _ = _run(pipe, work)
    assert upgraded == {"source": REUSED, "other": COMPUTED, "k": COMPUTED, "mean": COMPUTED}
    assert xr.open_zarr(work / "cap-a" / "k.zarr").attrs[ATTR_CODE]["version"] == "0.2"


def test_built_in_stage_code_covers_its_package_and_the_kernels_it_imports():
    from lfgraph.plan.codeid import code_files

    registry = load_plugins().registry

    def files(stage_id):
        cls = registry.stage(stage_id)
        return {p.relative_to(p.parents[1]).as_posix()
                for p in code_files(cls.__module__, sys.modules[cls.__module__].__file__)}

    search = files("alpha-search")
    assert {"alpha_search/stage.py", "alpha_search/search.py", "refocus/shift_sum.py"} <= search
    assert not any(f.startswith(("aberration/", "decode/")) for f in search)
    assert "refocus/shift_sum.py" in files("focal-stack")
    assert not any(f.startswith("refocus/") for f in files("vignetting-correction"))


def test_a_reader_without_source_files_still_sees_its_input_change(kernplug, toy_project, tmp_path):
    data = tmp_path / "capture.bin"
    data.write_bytes(bytes(range(24)))
    folder = toy_project / "extra"  # named relative to the catalog folder
    folder.mkdir()
    (folder / "a.txt").write_text("one")
    (toy_project / "catalog.yaml").write_text(
        f"captures:\n  cap-f:\n    driver: toy-npy\n    args: {{path: {data}, folder: extra}}\n")
    pipe = toy_project / "pipeline.yaml"
    pipe.write_text("catalog: catalog.yaml\nworkdir: work\nstages:\n"
                    "  scaled: {plugin: toy-scale, inputs: {lf: source}}\n")
    work = tmp_path / "w"
    assert set(_run(pipe, work)[0].values()) == {COMPUTED}
    assert set(_run(pipe, work)[0].values()) == {REUSED}
    _touch(data, bytes([0]) + bytes(range(1, 24))[:22] + bytes([99]))  # one byte changed, same size
    assert _run(pipe, work)[0] == {"source": COMPUTED, "scaled": COMPUTED}
    assert float(xr.open_zarr(work / "cap-f" / "source.zarr")["lf"].values.ravel()[-1]) == pytest.approx(99 / 255)
    _touch(folder / "a.txt", "two")  # a file inside a folder the args name
    assert _run(pipe, work)[0] == {"source": COMPUTED, "scaled": COMPUTED}


SCENES = """\
captures:
  scene:
    driver: synthetic-scene
    args: {views: 5, size: [40, 60], objects: [{name: near, alpha: 0.6, rect: [8, 32, 6, 26]},
                                              {name: far, alpha: -0.4, rect: [8, 32, 34, 54]}]}
    metadata:
      rois: {near: [8, 32, 6, 26], far: [8, 32, 34, 54]}
      calibration: {distortion: {k1: 0.0}}
      notes: first
"""
SCENE_PIPELINE = """\
catalog: catalog.yaml
workdir: work
stages:
  corrected: {plugin: distortion-correction, inputs: {lf: source}, params: {interpolation: linear}}
  stack: {plugin: focal-stack, inputs: {lf: corrected}, params: {alpha: [-0.5, 0, 0.5]}}
  search: {plugin: alpha-search, inputs: {lf: corrected}, params: {alpha: [-0.6, -0.4, 0, 0.4, 0.6]}}
  biqa: {plugin: biqa, inputs: {images: search}}
"""


def test_editing_one_roi_recomputes_the_search_and_its_dependents_only(tmp_path):
    (tmp_path / "catalog.yaml").write_text(SCENES)
    (tmp_path / "pipeline.yaml").write_text(SCENE_PIPELINE)
    work = tmp_path / "w"
    first, _ = _run(tmp_path / "pipeline.yaml", work)
    assert set(first.values()) == {COMPUTED}
    (tmp_path / "catalog.yaml").write_text(SCENES.replace("notes: first", "notes: second"))  # read by none
    assert set(_run(tmp_path / "pipeline.yaml", work)[0].values()) == {REUSED}
    (tmp_path / "catalog.yaml").write_text(SCENES.replace("far: [8, 32, 34, 54]", "far: [10, 32, 34, 54]"))
    edited, _ = _run(tmp_path / "pipeline.yaml", work)
    assert edited == {"source": REUSED, "corrected": REUSED, "stack": REUSED, "search": COMPUTED, "biqa": COMPUTED}
    (tmp_path / "catalog.yaml").write_text(SCENES.replace("k1: 0.0", "k1: 0.01"))
    recal, _ = _run(tmp_path / "pipeline.yaml", work)
    assert recal == {"source": REUSED, "corrected": COMPUTED, "stack": COMPUTED, "search": COMPUTED,
                     "biqa": COMPUTED}


def _fp(metadata):
    return node_fingerprint(stage_id="d:s", version="1", params={}, inputs={}, metadata=metadata)


class Shown:
    def __str__(self):
        return "2024-01-01"


def test_values_with_the_same_str_never_share_a_key():
    text = _fp({"when": "2024-01-01"})
    for other in (datetime.date(2024, 1, 1), Shown(), np.array(["2024-01-01"])):
        with pytest.raises(FingerprintError, match=r"metadata\.when: a \w+ .* is not a JSON value"):
            _fp({"when": other})
    # numpy scalars become their exact Python value: float32(0.1) is not 0.1, nor the text "0.1"
    keys = {_fp({"x": np.float32(0.1)}), _fp({"x": 0.1}), _fp({"x": "0.1"}), _fp({"x": np.float64(0.1)})}
    assert len(keys) == 3 and _fp({"x": np.float64(0.1)}) == _fp({"x": 0.1})
    assert _fp({"p": __import__("pathlib").Path("/a/b")}) == _fp({"p": "/a/b"})  # the stated Path rule
    assert _fp({"n": np.int64(3), "b": np.bool_(True)}) == _fp({"n": 3, "b": True})
    assert canonical_json({"b": [1, 2.5], "a": None}) == '{"a":null,"b":[1,2.5]}'
    assert text != _fp({"when": "2024-01-02"})


def test_a_yaml_date_in_capture_metadata_is_a_located_config_error(toy_plugin, toy_project):
    cat = toy_project / "catalog.yaml"
    cat.write_text(cat.read_text().replace("    args: {seed: 1}\n", "    args: {seed: 1}\n    metadata:\n"
                                                                   "      taken: 2024-05-01\n"))
    with pytest.raises(ConfigErrors) as err:
        compile_pipeline(toy_project / "pipeline.yaml", load_plugins().registry)
    message = str(err.value)
    assert re.search(r"catalog\.yaml:7:\d+ captures\.cap-a\.metadata\.taken: a date \(datetime\.date\(2024, 5, 1\)\) "
                     r"is not a JSON value \(quote it", message), message
