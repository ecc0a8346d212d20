"""dask.distributed: a real LocalCluster with 2 workers, and a scheduler address."""

import distributed
import numpy as np
import xarray as xr

from lfgraph.cli import main


def _catalog_text(*, rendezvous: bool) -> str:
    """Six captures; with ``rendezvous`` cap-0 and cap-1 each wait for the other to have started."""
    args = {0: ", set_event: started-0, wait_event: started-1",
            1: ", set_event: started-1, wait_event: started-0"} if rendezvous else {}
    return "captures:\n" + "".join(
        f"  cap-{i}:\n    driver: toy-ramp\n    args: {{seed: {i}{args.get(i, '')}}}\n" for i in range(6))


def _rendezvous_catalog(proj):
    (proj / "catalog.yaml").write_text(_catalog_text(rendezvous=True))
    (proj / "pipeline.yaml").write_text((proj / "pipeline.yaml").read_text().replace(
        "captures: [cap-a, cap-b, cap-c, cap-d]\n", ""))


def test_local_cluster_matches_threads_and_uses_both_workers(toy_project, tmp_path, capsys):
    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.run.execute import run_plan
    from lfgraph.run.outcomes import COMPUTED
    from lfgraph.plugins.loading import load_plugins

    # cap-0 and cap-1 can only finish while running at the same time: with one thread per
    # worker that takes both workers, whatever the scheduler's placement or the machine's load
    _rendezvous_catalog(toy_project)
    registry = load_plugins().registry
    pipeline = toy_project / "pipeline.yaml"
    plan = compile_pipeline(pipeline, registry, workdir=tmp_path / "cluster")
    results = run_plan(plan, scheduler="distributed", workers=2, progress=True)
    assert {r.status for r in results} == {COMPUTED}
    bar = capsys.readouterr()
    done = f"[{len(results)}/{len(results)}]"
    assert done in bar.err and done not in bar.out  # progress goes to stderr only
    by_node = {(r.capture, r.node): r.worker for r in results}
    assert by_node[("cap-0", "source")] != by_node[("cap-1", "source")]
    assert all(w.startswith("tcp://") for w in by_node.values()), by_node

    # the reference: the same seeds without the events (they exist on a cluster only)
    (toy_project / "catalog.yaml").write_text(_catalog_text(rendezvous=False))
    ref = compile_pipeline(pipeline, registry, workdir=tmp_path / "threads")
    run_plan(ref, scheduler="threads", progress=False)
    for cap in plan.captures:
        for node in ("source", "scaled", "mean"):
            a = xr.open_zarr(tmp_path / "cluster" / cap / f"{node}.zarr")
            b = xr.open_zarr(tmp_path / "threads" / cap / f"{node}.zarr")
            for var in a.data_vars:
                np.testing.assert_array_equal(a[var].values, b[var].values)


def test_run_on_an_existing_scheduler_address(toy_project, tmp_path, capsys, monkeypatch):
    import dask

    # cap-bad's reader kills its worker process once the client holds all three of cap-a's
    # results (a distributed Event set from the client's own stream of completed futures):
    # that capture fails, the other one still runs and is reported
    catalog = toy_project / "catalog.yaml"
    catalog.write_text(catalog.read_text().replace(
        "{seed: 5, fail: true}", "{seed: 5, crash: true, wait_event: cap-a-fetched}"))
    real_as_completed = distributed.as_completed

    class as_completed_then_signal(real_as_completed):  # the stream of completed futures, as the run reads it
        fetched = 0

        def __next__(self):
            future, value = super().__next__()
            self.fetched += getattr(value, "capture", None) == "cap-a"
            if self.fetched == 3:
                distributed.Event("cap-a-fetched", client=future.client).set()
            return future, value

    monkeypatch.setattr(distributed, "as_completed", as_completed_then_signal)
    with dask.config.set({"distributed.scheduler.allowed-failures": 0}), \
            distributed.LocalCluster(n_workers=1, threads_per_worker=2, processes=True,
                                     dashboard_address=None) as cluster:
        code = main(["run", str(toy_project / "pipeline.yaml"), "--no-progress",
                     "--scheduler", cluster.scheduler_address, "--workdir", str(tmp_path / "w"),
                     "--captures", "cap-a,cap-bad"])
    out = capsys.readouterr().out
    assert code == 1, out
    assert "3 computed, 0 reused, 1 failed, 2 skipped; 1/2 captures ok" in out
    assert "FAILED cap-bad/source: KilledWorker" in out
    assert xr.open_zarr(tmp_path / "w" / "cap-a" / "mean.zarr")["image"].shape == (8, 10, 1)
