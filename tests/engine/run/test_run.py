"""Running pipelines: stores, caching, failure isolation, schedulers."""


import numpy as np
import pytest
import xarray as xr

from lfgraph.cli import main
from lfgraph.plan.compile import compile_pipeline
from lfgraph.run.execute import run_plan
from lfgraph.run.outcomes import COMPUTED, FAILED, REUSED, SKIPPED
from lfgraph.store.stores import is_complete, read_attrs


def statuses(results):
    return {(r.capture, r.node): r.status for r in results}


def test_run_writes_complete_stores_with_provenance(toy_project, registry):
    plan = compile_pipeline(toy_project / "pipeline.yaml", registry)
    results = run_plan(plan, progress=False)
    assert set(statuses(results).values()) == {COMPUTED}
    store = toy_project / "work" / "cap-a" / "mean.zarr"
    ds = xr.open_zarr(store)
    rng = np.random.default_rng(1)
    lf = rng.random((3, 3, 8, 10, 1)).astype(np.float32)
    expected = 3.0 * lf.mean((0, 1)) + lf.mean((0, 1))
    np.testing.assert_allclose(ds["image"].values, expected, rtol=1e-5)
    attrs = read_attrs(store)
    assert attrs["lfgraph:complete"] is True and attrs["lfgraph:stage"] == "toy-mean"
    assert attrs["lfgraph:inputs"]["lf"]["node"] == "scaled"
    src = xr.open_zarr(toy_project / "work" / "cap-a" / "source.zarr")
    assert src["lf"].encoding["chunks"] == (1, 1, 8, 10, 1)  # chunked by view


def test_rerun_reuses_and_param_edit_recomputes_only_dependents(toy_project, registry, capsys):
    pipeline = toy_project / "pipeline.yaml"
    assert main(["run", str(pipeline), "--no-progress"]) == 0
    capsys.readouterr()
    assert main(["run", str(pipeline), "--no-progress"]) == 0
    out = capsys.readouterr().out
    assert "0 computed, 12 reused, 0 failed" in out
    assert "cap-a/mean: mean" in out  # the stage's own summary line

    pipeline.write_text(pipeline.read_text().replace("factor: 3.0", "factor: 4.0"))
    results = run_plan(compile_pipeline(pipeline, registry), progress=False)
    s = statuses(results)
    for cap in ("cap-a", "cap-b", "cap-c", "cap-d"):
        assert s[(cap, "source")] == REUSED
        assert s[(cap, "scaled")] == COMPUTED and s[(cap, "mean")] == COMPUTED
    results = run_plan(compile_pipeline(pipeline, registry), progress=False, force=True)
    assert set(statuses(results).values()) == {COMPUTED}


def test_failing_capture_does_not_stop_the_others(toy_project, registry, capsys):
    pipeline = toy_project / "pipeline.yaml"
    assert main(["run", str(pipeline), "--no-progress"]) == 0
    before = {p: read_attrs(p) for p in (toy_project / "work").glob("*/*.zarr")}
    capsys.readouterr()
    code = main(["run", str(pipeline), "--no-progress", "--captures", "cap-a,cap-bad,cap-b"])
    out = capsys.readouterr().out
    assert code == 1
    assert "FAILED cap-bad/source: ValueError: capture cap-bad: told to fail" in out
    assert "2/3 captures ok" in out
    bad = toy_project / "work" / "cap-bad"
    assert not is_complete(bad / "source.zarr") and not is_complete(bad / "mean.zarr")
    assert not list(bad.glob(".*tmp*")), "no half-written store left behind"
    after = {p: read_attrs(p) for p in (toy_project / "work").glob("*/*.zarr")}
    for p, attrs in before.items():
        assert after[p] == attrs, f"{p} changed"
    results = run_plan(compile_pipeline(pipeline, registry, captures=["cap-bad", "cap-a"]), progress=False)
    s = statuses(results)
    assert s[("cap-bad", "source")] == FAILED and s[("cap-bad", "mean")] == SKIPPED
    assert s[("cap-a", "mean")] == REUSED


def test_fail_fast_stops_with_error(toy_project, capsys):
    code = main(["run", str(toy_project / "pipeline.yaml"), "--no-progress", "--fail-fast",
                 "--captures", "cap-bad"])
    assert code == 1
    assert "cap-bad/source: ValueError: capture cap-bad: told to fail" in capsys.readouterr().err


def test_processes_scheduler_gives_the_same_result(toy_project, registry, tmp_path):
    plan = compile_pipeline(toy_project / "pipeline.yaml", registry, workdir=tmp_path / "p")
    results = run_plan(plan, scheduler="processes", workers=2, progress=False)
    assert set(statuses(results).values()) == {COMPUTED}
    ref = compile_pipeline(toy_project / "pipeline.yaml", registry, workdir=tmp_path / "t")
    run_plan(ref, progress=False)
    for cap in plan.captures:
        a = xr.open_zarr(tmp_path / "p" / cap / "mean.zarr")["image"].values
        b = xr.open_zarr(tmp_path / "t" / cap / "mean.zarr")["image"].values
        np.testing.assert_array_equal(a, b)


def test_unknown_scheduler_is_an_error(toy_project, registry):
    plan = compile_pipeline(toy_project / "pipeline.yaml", registry)
    with pytest.raises(ValueError, match="unknown scheduler 'gpu'"):
        run_plan(plan, scheduler="gpu", progress=False)


def test_per_capture_params_override_one_capture(toy_project, registry):
    pipeline = toy_project / "pipeline.yaml"
    pipeline.write_text(pipeline.read_text().replace(
        "    params: {factor: 3.0}\n", "    params: {factor: 3.0}\n    per_capture: {cap-b: {factor: 5.0}}\n"))
    plan = compile_pipeline(pipeline, registry)
    assert plan.tasks[("cap-a", "scaled")].params.factor == 3.0
    assert plan.tasks[("cap-b", "scaled")].params.factor == 5.0
    run_plan(plan, progress=False)
    for cap, factor in (("cap-a", 3.0), ("cap-b", 5.0)):
        src = xr.open_zarr(toy_project / "work" / cap / "source.zarr")["lf"].values
        out = xr.open_zarr(toy_project / "work" / cap / "scaled.zarr")["lf"].values
        np.testing.assert_allclose(out, factor * src, rtol=1e-6)


def test_task_names_that_would_collide_stay_separate_nodes(toy_project, registry):
    # node 'a-b' of capture 'c' and node 'a' of capture 'b-c' both read "a-b-c"
    (toy_project / "catalog.yaml").write_text(
        "captures:\n  c:\n    driver: toy-ramp\n    args: {seed: 1}\n"
        "  b-c:\n    driver: toy-ramp\n    args: {seed: 2}\n")
    (toy_project / "pipeline.yaml").write_text(
        "catalog: catalog.yaml\nworkdir: work\nstages:\n"
        "  a:\n    plugin: toy-scale\n    inputs: {lf: source}\n    params: {factor: 2.0}\n"
        "  a-b:\n    plugin: toy-scale\n    inputs: {lf: source}\n    params: {factor: 3.0}\n")
    results = run_plan(compile_pipeline(toy_project / "pipeline.yaml", registry), progress=False)
    assert sorted(statuses(results)) == sorted((c, n) for c in ("c", "b-c") for n in ("source", "a", "a-b"))
    assert set(statuses(results).values()) == {COMPUTED}
    for cap in ("c", "b-c"):
        src = xr.open_zarr(toy_project / "work" / cap / "source.zarr")["lf"].values
        for node, factor in (("a", 2.0), ("a-b", 3.0)):
            out = xr.open_zarr(toy_project / "work" / cap / f"{node}.zarr")["lf"].values
            np.testing.assert_allclose(out, factor * src, rtol=1e-6, err_msg=f"{cap}/{node}")


def test_folder_source_fingerprint_sees_a_file_edited_in_place(tmp_path):
    import os

    from lfgraph.core.fingerprint import file_signature

    folder = tmp_path / "views"
    folder.mkdir()
    (folder / "a.png").write_bytes(b"1234")
    before = file_signature(folder)
    st = folder.stat()
    (folder / "a.png").write_bytes(b"5678")  # same size, same folder listing
    os.utime(folder, ns=(st.st_atime_ns, st.st_mtime_ns))
    os.utime(folder / "a.png", ns=(st.st_atime_ns, st.st_mtime_ns + 1_000_000))
    assert file_signature(folder) != before
