"""``lfgraph run --profile``: per node, its wall time split into kernel / read / write / other,
measured in the run (printed, ``profile.csv``, ``--json``).

The truths: the run's own node times (``--json``), the run's wall time, which nodes read a
store or write one (the pipeline), and the time a test stage measures of its own ``run`` and of
its input's lazy read, inside the engine's timers.
"""

from __future__ import annotations

import csv
import json
import textwrap

import pytest

from lfgraph.cli import main
from lfgraph.core import profiling
from lfgraph.core.profiling import PARTS, NodeClock

TIMED_PLUGIN = textwrap.dedent('''
    import time

    import numpy as np
    import xarray as xr

    from lfgraph import Stage, hookimpl


    class TimedRead(Stage):
        id = "toy-timed-read"
        description = "reads its (lazily opened) input, timing its own run and that read"
        inputs = ("lf",)
        optional_inputs = ("extra",)   # not read
        metadata_keys = ()

        def run(self, inputs, params, ctx):
            start = time.perf_counter()
            data = np.asarray(inputs["lf"]["lf"].values)   # every chunk read here
            loaded = time.perf_counter()
            out = xr.Dataset({"total": ((), float(data.astype(np.float64).sum()))})
            out.attrs.update(load_s=loaded - start, run_s=time.perf_counter() - start)
            return out


    @hookimpl
    def lfgraph_register_stages(register):
        register(TimedRead)
''')

CATALOG = """\
sources:
  cap-a: {driver: toy-ramp, args: {seed: 1, views: 5, size: [240, 320]}}
  cap-bad: {driver: toy-ramp, args: {seed: 2, fail: true}}
"""
PIPELINE = """\
catalog: catalog.yaml
workdir: work
stages:
  scaled: {plugin: toy-scale, inputs: {lf: source}}
  mean: {plugin: toy-mean, inputs: {lf: scaled}, persist: false}
  total: {plugin: toy-timed-read, inputs: {lf: scaled, extra: mean}}
  after: {plugin: toy-scale, inputs: {lf: scaled}}
"""


@pytest.fixture
def project(tmp_path, install_plugin, monkeypatch):
    install_plugin("timedplug", {"timedplug": "timedplug"}, {"timedplug": TIMED_PLUGIN})
    (tmp_path / "catalog.yaml").write_text(CATALOG)
    (tmp_path / "pipeline.yaml").write_text(PIPELINE)
    monkeypatch.chdir(tmp_path)
    return tmp_path


def run(capsys, *extra) -> tuple[int, str, str]:
    code = main(["run", "pipeline.yaml", "--no-progress", "--scheduler", "synchronous", *extra])
    out = capsys.readouterr()
    return code, out.out, out.err


def test_parts_are_measured_non_negative_and_sum_to_each_nodes_wall(project, capsys):
    import xarray as xr

    code, out, err = run(capsys, "--profile", "--json")
    assert code == 1, err  # cap-bad fails; cap-a runs
    summary = json.loads(out)
    rows = {(r["capture"], r["node"]): r for r in summary["profile"]}
    nodes = summary["captures"]["cap-a"]["nodes"]
    assert set(rows) == {("cap-a", n) for n in nodes} | {("cap-bad", "source")}  # skipped nodes did not run
    for (capture, node), r in rows.items():
        assert r["wall_s"] == pytest.approx(summary["captures"][capture]["nodes"][node]["seconds"], abs=1e-3)
        assert all(r[f"{p}_s"] >= 0 for p in PARTS), r
        assert sum(r[f"{p}_s"] for p in PARTS) == pytest.approx(r["wall_s"], rel=1e-9, abs=1e-9)
    # one synchronous run: the nodes' walls fit in the run's
    assert sum(r["wall_s"] for r in rows.values()) <= summary["wall_seconds"]
    a = {node: rows[("cap-a", node)] for node in nodes}
    assert a["source"]["read_s"] == 0 and a["source"]["write_s"] > 0 and a["source"]["kernel_s"] > 0
    for node in ("scaled", "total", "after"):  # each reads a store and writes one
        assert a[node]["read_s"] > 0 and a[node]["write_s"] > 0 and a[node]["kernel_s"] > 0, node
    assert a["mean"]["write_s"] == 0  # persist: false: no store written
    assert rows[("cap-bad", "source")]["status"] == "failed", rows[("cap-bad", "source")]
    # the chunks the stage read inside its run count as read, not as kernel
    attrs = xr.open_zarr(project / "work" / "cap-a" / "total.zarr").attrs
    assert a["total"]["kernel_s"] < attrs["run_s"]
    assert a["total"]["kernel_s"] >= attrs["run_s"] - attrs["load_s"]
    # profile.csv holds the same rows
    with (project / "work" / "profile.csv").open(newline="") as f:
        written = list(csv.DictReader(f))
    assert [(r["capture"], r["node"], r["status"]) for r in written] == [
        (r["capture"], r["node"], r["status"]) for r in summary["profile"]]
    for w, r in zip(written, summary["profile"]):
        assert all(float(w[f"{p}_s"]) == pytest.approx(r[f"{p}_s"], abs=1e-6) for p in PARTS)


def test_a_reused_node_shows_as_reused_its_time_all_other(project, capsys):
    assert run(capsys)[0] == 1
    assert not (project / "work" / "profile.csv").exists()  # only with --profile
    code, out, _ = run(capsys, "--profile")
    assert code == 1
    table = out[out.index("profile (seconds"):]
    assert table.splitlines()[1].split() == ["node", "status", "wall", "s", *PARTS]
    with (project / "work" / "profile.csv").open(newline="") as f:
        rows = {(r["capture"], r["node"]): r for r in csv.DictReader(f)}
    for node in ("source", "scaled", "total", "after"):
        r = rows[("cap-a", node)]
        assert r["status"] == "reused"
        assert float(r["kernel_s"]) == float(r["read_s"]) == float(r["write_s"]) == 0
        assert float(r["other_s"]) == pytest.approx(float(r["wall_s"]), abs=2e-6)
        assert f"cap-a/{node}" in table and "reused" in table
    assert "node(s) reused" in table


def test_a_users_profile_csv_in_the_workdir_is_refused_before_anything_runs(project, capsys):
    assert run(capsys)[0] == 1
    (project / "work" / "profile.csv").write_text("my own timings\n")
    code, _, err = run(capsys, "--profile", "--force")
    assert code == 2
    assert f"{project / 'work' / 'profile.csv'}: not written by lfgraph" in err and "nothing was run" in err
    assert (project / "work" / "profile.csv").read_text() == "my own timings\n"


def test_nested_parts_are_exclusive(monkeypatch):
    ticks = iter(range(100))
    monkeypatch.setattr(profiling.time, "perf_counter", lambda: float(next(ticks)))
    clock = NodeClock()
    with profiling.clocking(clock):
        with profiling.timed("kernel"):          # t 0 … 7
            with profiling.timed("read"):        # t 1 … 2
                pass
            with profiling.timed("write"):       # t 3 … 6
                with profiling.timed("read"):    # t 4 … 5
                    pass
    assert clock.parts == {"kernel": 7 - 1 - 3, "read": 1 + 1, "write": 3 - 1}
    assert clock.split(10.0) == {"kernel": 3, "read": 2, "write": 2, "other": 3}
    with profiling.timed("read"):  # outside a node: not counted anywhere
        pass
    assert clock.parts["read"] == 2
