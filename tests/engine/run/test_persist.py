"""``persist: false``: a node passed on in memory, never stored, its dependents cached correctly."""

import warnings

import numpy as np
import pytest
import xarray as xr

from lfgraph.cli import main
from lfgraph.plan.compile import compile_pipeline
from lfgraph.run.execute import run_plan
from lfgraph.run.outcomes import COMPUTED, REUSED
from lfgraph.plugins.loading import load_plugins
from lfgraph.store.stores import read_attrs

CATALOG = """\
captures:
  cap-a: {driver: toy-ramp, args: {seed: 1}}
  cap-b: {driver: toy-ramp, args: {seed: 2}}
"""

#: source → scaled (not persisted) → twice (not persisted) → mean, and scaled → total
PIPELINE = """\
catalog: catalog.yaml
workdir: work
stages:
  scaled:
    plugin: toy-scale
    inputs: {lf: source}
    params: {factor: 3.0}
    persist: false
  twice:
    plugin: toy-scale
    inputs: {lf: scaled}
    persist: false
  mean:
    plugin: toy-mean
    inputs: {lf: twice}
  total:
    plugin: toy-mean
    inputs: {lf: scaled, other: source}
"""


@pytest.fixture
def project(write_project):
    return write_project(CATALOG, PIPELINE)


def truth(seed: int):
    """What the toy reader makes (its seeded light field), by the stages' definitions."""
    lf = np.random.default_rng(seed).random((3, 3, 8, 10, 1)).astype(np.float32)
    mean = (lf * np.float32(3.0) * np.float32(2.0)).mean((0, 1))
    total = (lf * np.float32(3.0)).mean((0, 1)) + lf.mean((0, 1))
    return mean, total


def statuses(results):
    return {(r.capture, r.node): r.status for r in results}


def run(project, registry, **kw):
    return run_plan(compile_pipeline(project / "pipeline.yaml", registry), progress=False, **kw)


@pytest.mark.parametrize("scheduler", ["threads", "synchronous"])
def test_not_persisted_nodes_are_never_stored_and_dependents_are_right(project, registry, scheduler):
    results = run(project, registry, scheduler=scheduler)
    assert set(statuses(results).values()) == {COMPUTED}
    for cap, seed in (("cap-a", 1), ("cap-b", 2)):
        folder = project / "work" / cap
        assert not (folder / "scaled.zarr").exists() and not (folder / "twice.zarr").exists()
        assert not list(folder.glob(".scaled.zarr*")) and not list(folder.glob(".twice.zarr*"))  # no lock, no temp
        mean, total = truth(seed)
        np.testing.assert_allclose(xr.open_zarr(folder / "mean.zarr")["image"].values, mean, rtol=1e-6)
        np.testing.assert_allclose(xr.open_zarr(folder / "total.zarr")["image"].values, total, rtol=1e-6)
        inputs = read_attrs(folder / "mean.zarr")["lfgraph:inputs"]
        assert inputs["lf"] == {"node": "twice", "store": None}  # nothing on disk to point at


def test_rerun_computes_nothing_and_an_edit_recomputes_through_memory(project, registry):
    run(project, registry)
    again = statuses(run(project, registry))
    assert set(again.values()) == {REUSED}  # the not-persisted nodes are not needed: not computed
    # an edit of the not-persisted node changes its dependents' keys: they recompute, through it
    pipeline = project / "pipeline.yaml"
    pipeline.write_text(pipeline.read_text().replace("factor: 3.0", "factor: 5.0"))
    s = statuses(run(project, registry))
    assert s[("cap-a", "scaled")] == COMPUTED and s[("cap-a", "twice")] == COMPUTED
    assert s[("cap-a", "mean")] == COMPUTED and s[("cap-a", "total")] == COMPUTED
    assert s[("cap-a", "source")] == REUSED
    lf = np.random.default_rng(1).random((3, 3, 8, 10, 1)).astype(np.float32)
    mean = xr.open_zarr(project / "work" / "cap-a" / "mean.zarr")["image"].values
    np.testing.assert_allclose(mean, (lf * np.float32(5.0) * np.float32(2.0)).mean((0, 1)), rtol=1e-6)


def test_a_dependent_whose_store_went_missing_recomputes_its_memory_inputs(project, registry):
    import shutil

    run(project, registry)
    shutil.rmtree(project / "work" / "cap-b" / "mean.zarr")
    s = statuses(run(project, registry))
    assert s[("cap-b", "scaled")] == COMPUTED and s[("cap-b", "twice")] == COMPUTED
    assert s[("cap-b", "mean")] == COMPUTED and s[("cap-b", "total")] == REUSED
    assert s[("cap-a", "scaled")] == REUSED and s[("cap-a", "mean")] == REUSED
    np.testing.assert_allclose(xr.open_zarr(project / "work" / "cap-b" / "mean.zarr")["image"].values,
                               truth(2)[0], rtol=1e-6)


def test_a_dependent_that_finds_no_memory_input_computes_it(project, registry):
    """The race a concurrent run can cause: the not-persisted node saw its readers up to date
    (so kept nothing), then a reader's store went away before that reader ran."""
    import shutil

    from lfgraph.run.node import execute_node
    from lfgraph.run.outcomes import InMemory

    run(project, registry)
    plan = compile_pipeline(project / "pipeline.yaml", registry)
    upstream = {}
    for key in [("cap-a", "source"), ("cap-a", "scaled"), ("cap-a", "twice")]:
        task = plan.tasks[key]
        upstream[key] = execute_node(task, False, False, None, *[upstream[u] for u in task.upstream])
    assert isinstance(upstream[("cap-a", "twice")], InMemory) and upstream[("cap-a", "twice")].data is None
    shutil.rmtree(project / "work" / "cap-a" / "mean.zarr")
    mean = plan.tasks[("cap-a", "mean")]
    result = execute_node(mean, False, False, None, upstream[("cap-a", "twice")])
    assert result.status == COMPUTED, result.error
    np.testing.assert_allclose(xr.open_zarr(project / "work" / "cap-a" / "mean.zarr")["image"].values,
                               truth(1)[0], rtol=1e-6)


def test_force_recomputes_the_memory_nodes_too(project, registry):
    run(project, registry)
    assert set(statuses(run(project, registry, force=True)).values()) == {COMPUTED}


def test_a_stage_cannot_modify_a_shared_memory_input(project, registry, install_plugin):
    install_plugin("inplaceplug", {"inplace": "inplaceplug"}, {"inplaceplug": INPLACE})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        registry = load_plugins().registry
    pipeline = project / "pipeline.yaml"
    pipeline.write_text(PIPELINE.replace("plugin: toy-mean\n    inputs: {lf: scaled, other: source}",
                                         "plugin: toy-inplace\n    inputs: {lf: scaled}"))
    results = {(r.capture, r.node): r for r in run(project, registry)}
    bad = results[("cap-a", "total")]
    assert bad.status == "failed" and "read-only" in bad.error
    np.testing.assert_allclose(xr.open_zarr(project / "work" / "cap-a" / "mean.zarr")["image"].values,
                               truth(1)[0], rtol=1e-6)  # the other reader saw the data untouched


INPLACE = '''
import xarray as xr
from lfgraph import Stage, hookimpl


class InPlace(Stage):
    id = "toy-inplace"
    version = "1"
    description = "modifies its input in place (a bug)"
    inputs = ("lf",)

    def run(self, inputs, params, ctx):
        values = inputs["lf"]["lf"].values
        values *= 0
        return xr.Dataset({"image": inputs["lf"]["lf"].mean(("u", "v"))})


@hookimpl
def lfgraph_register_stages(register):
    register(InPlace)
'''


def test_a_local_cluster_moves_memory_outputs_between_workers(project, registry):
    results = run(project, registry, scheduler="distributed", workers=2)
    assert set(statuses(results).values()) == {COMPUTED}
    for cap, seed in (("cap-a", 1), ("cap-b", 2)):
        assert not (project / "work" / cap / "scaled.zarr").exists()
        mean, total = truth(seed)
        np.testing.assert_allclose(xr.open_zarr(project / "work" / cap / "mean.zarr")["image"].values, mean, rtol=1e-6)
        np.testing.assert_allclose(xr.open_zarr(project / "work" / cap / "total.zarr")["image"].values, total,
                                   rtol=1e-6)


@pytest.mark.parametrize("value, message", [
    ("maybe", "stages.scaled.persist: Input should be a valid boolean (got 'maybe')"),
    ("'false'", "stages.scaled.persist: Input should be a valid boolean (got 'false')"),
])
def test_a_bad_persist_value_is_a_located_config_error(project, capsys, toy_plugin, value, message):
    pipeline = project / "pipeline.yaml"
    pipeline.write_text(PIPELINE.replace("params: {factor: 3.0}\n    persist: false",
                                         f"params: {{factor: 3.0}}\n    persist: {value}"))
    assert main(["validate", str(pipeline)]) == 2
    err = capsys.readouterr().err
    assert f"pipeline.yaml:8:5 {message}" in err, err


def test_persist_false_on_a_node_nobody_reads_is_refused(project, capsys, toy_plugin):
    pipeline = project / "pipeline.yaml"
    pipeline.write_text(PIPELINE.replace("    inputs: {lf: scaled, other: source}\n",
                                         "    inputs: {lf: scaled, other: source}\n    persist: false\n"))
    assert main(["validate", str(pipeline)]) == 2
    err = capsys.readouterr().err
    assert "pipeline.yaml:19:5 stages.total.persist: no node reads 'total'" in err, err


ALIVE = '''
import gc
import weakref

import numpy as np
import xarray as xr
from lfgraph import Stage, hookimpl

OUTPUTS = []  # weak references to what Make returned


class Make(Stage):
    id = "toy-make"
    version = "1"
    description = "a dataset, watched by a weak reference"
    inputs = ("lf",)

    def run(self, inputs, params, ctx):
        ds = xr.Dataset({"lf": inputs["lf"]["lf"] * np.float32(1)})
        OUTPUTS.append(weakref.ref(ds))
        return ds


class Alive(Stage):
    id = "toy-alive"
    version = "1"
    description = "how many of Make's outputs are still in memory"
    inputs = ("x",)

    def run(self, inputs, params, ctx):
        gc.collect()
        return xr.Dataset({"alive": ("k", np.array([sum(r() is not None for r in OUTPUTS)], dtype=np.int32))})


@hookimpl
def lfgraph_register_stages(register):
    register(Make)
    register(Alive)
'''


@pytest.mark.parametrize("scheduler", ["synchronous", "threads"])
def test_an_in_memory_output_is_freed_once_its_readers_have_run(tmp_path, toy_plugin, install_plugin, scheduler):
    """made (in memory) → scaled (stored) → probe: while probe runs, nothing reads `made` any
    more, so its dataset must be gone — not held until the run ends."""
    install_plugin("aliveplug", {"alive": "aliveplug"}, {"aliveplug": ALIVE})
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        registry = load_plugins().registry
    (tmp_path / "catalog.yaml").write_text("captures:\n  cap-a: {driver: toy-ramp, args: {seed: 1}}\n")
    (tmp_path / "pipeline.yaml").write_text(
        "catalog: catalog.yaml\nworkdir: work\nstages:\n"
        "  made: {plugin: toy-make, inputs: {lf: source}, persist: false}\n"
        "  scaled: {plugin: toy-scale, inputs: {lf: made}}\n"
        "  probe: {plugin: toy-alive, inputs: {x: scaled}}\n")
    import aliveplug

    aliveplug.OUTPUTS.clear()  # the module outlives one parametrised run
    results = run_plan(compile_pipeline(tmp_path / "pipeline.yaml", registry), scheduler=scheduler, progress=False)
    assert set(statuses(results).values()) == {COMPUTED}
    assert len(aliveplug.OUTPUTS) == 1
    assert xr.open_zarr(tmp_path / "work" / "cap-a" / "probe.zarr")["alive"].values.tolist() == [0]
