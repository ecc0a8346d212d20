"""``lfgraph run`` with its workdir on S3 (moto's server on loopback, the standard AWS_* environment).

Truths from outside the code under test: a run of the same pipeline into a local folder (its
stores read with plain ``xarray.open_zarr``), and the objects the S3 server lists (boto3).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from lfgraph.cli import main
from lfgraph.store.integrity import MARKER

import s3fs  # noqa: F401  (s3fs and moto[server] are in the test extra: never skipped; the server: conftest.py)

NODES = ("source", "scaled", "mean")


@pytest.fixture
def bucket(s3):
    """A fresh bucket on the conftest's moto server: ``(client, name)``."""
    return s3


def keys(client, bucket) -> set[str]:
    pages = client.get_paginator("list_objects_v2").paginate(Bucket=bucket)
    return {o["Key"] for page in pages for o in page.get("Contents", [])}


def run(toy_project, workdir, *extra) -> int:
    return main(["run", str(toy_project / "pipeline.yaml"), "--workdir", workdir, "--no-progress",
                 "--sources", "cap-a,cap-b", *extra])


def test_a_run_on_s3_gives_the_local_arrays_and_a_rerun_computes_nothing(toy_project, bucket, monkeypatch, capsys):
    client, name = bucket
    monkeypatch.chdir(toy_project)
    assert run(toy_project, str(toy_project / "local")) == 0
    capsys.readouterr()
    assert run(toy_project, f"s3://{name}/demo", "--json") == 0
    out = capsys.readouterr()
    assert "concurrent lfgraph runs on one prefix are unsupported" not in out.err  # s3:// has leases
    summary = json.loads(out.out)
    assert summary["counts"]["computed"] == 6 and summary["workdir"] == f"s3://{name}/demo"
    assert summary["results_csv"] == f"s3://{name}/demo/results.csv"
    found = keys(client, name)
    assert "demo/results.csv" in found and f"demo/{MARKER}" in found
    local_csv = (toy_project / "local" / "results.csv").read_text()
    assert client.get_object(Bucket=name, Key="demo/results.csv")["Body"].read().decode() == local_csv
    from zarr.storage import FsspecStore

    for capture in ("cap-a", "cap-b"):
        for node in NODES:
            assert f"demo/{capture}/{node}.zarr/{MARKER}" in found
            local = xr.open_zarr(toy_project / "local" / capture / f"{node}.zarr")
            remote = xr.open_zarr(FsspecStore.from_url(f"s3://{name}/demo/{capture}/{node}.zarr", read_only=True))
            for var in local.variables:
                np.testing.assert_array_equal(remote[var].values, local[var].values)
    assert not (toy_project / "s3:").exists()
    before = {k: client.head_object(Bucket=name, Key=k)["ETag"] for k in found}
    assert run(toy_project, f"s3://{name}/demo", "--json") == 0
    again = json.loads(capsys.readouterr().out)["counts"]
    assert again["reused"] == 6 and again["computed"] == 0
    assert {k: client.head_object(Bucket=name, Key=k)["ETag"] for k in keys(client, name)} == before


def test_a_missing_bucket_fails_before_any_work(toy_project, bucket, monkeypatch, capsys):
    client, name = bucket
    monkeypatch.chdir(toy_project)
    assert run(toy_project, "s3://no-such-bucket-lfgraph/demo") == 2
    err = capsys.readouterr().err
    assert "s3://no-such-bucket-lfgraph/demo: no such bucket 'no-such-bucket-lfgraph'" in err
    assert "nothing was run" in err and keys(client, name) == set()


def test_objects_lfgraph_did_not_write_refuse_the_run(toy_project, bucket, monkeypatch, capsys):
    client, name = bucket
    monkeypatch.chdir(toy_project)
    client.put_object(Bucket=name, Key="theirs/data.csv", Body=b"a,b\n")
    assert run(toy_project, f"s3://{name}/theirs") == 2
    err = capsys.readouterr().err
    assert f"s3://{name}/theirs: a prefix holding objects without lfgraph's workdir marker" in err
    assert keys(client, name) == {"theirs/data.csv"}


def test_unknown_protocol_and_missing_backend_fail_at_once(toy_project, monkeypatch, capsys):
    monkeypatch.chdir(toy_project)
    assert run(toy_project, "nosuch://b/demo") == 2
    assert "--workdir nosuch://b/demo: unknown protocol nosuch://" in capsys.readouterr().err
    try:
        import gcsfs  # noqa: F401
    except ImportError:
        assert run(toy_project, "gs://b/demo") == 2
        assert "gs://b/demo: the fsspec backend for gs:// is not installed (pip install gcsfs" in capsys.readouterr().err
    assert sorted(p.name for p in toy_project.iterdir() if p.name.endswith(":")) == []


def test_wrong_credentials_fail_before_any_work_naming_the_url(toy_project, bucket, monkeypatch, capsys):
    from moto import settings

    client, name = bucket
    monkeypatch.chdir(toy_project)
    monkeypatch.setattr(settings, "INITIAL_NO_AUTH_ACTION_COUNT", 0)  # the server now checks every key
    monkeypatch.setenv("AWS_ACCESS_KEY_ID", "AKIAWRONGKEY")
    assert run(toy_project, f"s3://{name}/demo") == 2
    err = capsys.readouterr().err
    assert f"s3://{name}/demo: access to bucket '{name}' refused (check the credentials" in err
    assert "nothing was run" in err and "AKIAWRONGKEY" not in err and "testing" not in err
    monkeypatch.setattr(settings, "INITIAL_NO_AUTH_ACTION_COUNT", float("inf"))
    assert keys(client, name) == set()


SCENE_CATALOG = """\
sources:
  scene:
    driver: synthetic-scene
    args: {seed: 1, views: 5, size: [40, 64],
           objects: [{name: near, alpha: 0.8, rect: [6, 34, 4, 30]}, {name: far, alpha: -0.6, rect: [6, 34, 34, 60]}]}
  broken:
    driver: view-folder
    args: {path: does-not-exist, pattern: "v_{row}_{col}.png"}
"""
SCENE_PIPELINE = """\
catalog: catalog.yaml
workdir: work
stages:
  stack: {plugin: focal-stack, inputs: {lf: source}, params: {alpha: {start: -1.2, stop: 1.2, step: 0.2}}}
  search: {plugin: alpha-search, inputs: {lf: source}, params: {alpha: {start: -1.2, stop: 1.2, step: 0.2}}}
"""


def test_the_layered_scene_pipeline_on_s3_equals_the_local_run(tmp_path, bucket, monkeypatch, capsys):
    """Real stages (synthetic-scene reader → focal-stack, alpha-search): the same arrays as a local
    run, the α found per object is the scene's own, a failing capture leaves nothing complete."""
    from zarr.storage import FsspecStore

    client, name = bucket
    (tmp_path / "catalog.yaml").write_text(SCENE_CATALOG)
    (tmp_path / "pipeline.yaml").write_text(SCENE_PIPELINE)
    monkeypatch.chdir(tmp_path)
    assert main(["run", "pipeline.yaml", "--no-progress"]) == 1  # broken fails, scene runs
    assert main(["run", "pipeline.yaml", "--no-progress", "--workdir", f"s3://{name}/w"]) == 1
    capsys.readouterr()
    found = keys(client, name)
    assert not [k for k in found if k.startswith("w/broken/")]  # nothing of the failed capture
    for node in ("source", "stack", "search"):
        local = xr.open_zarr(tmp_path / "work" / "scene" / f"{node}.zarr")
        remote = xr.open_zarr(FsspecStore.from_url(f"s3://{name}/w/scene/{node}.zarr", read_only=True))
        assert set(remote.variables) == set(local.variables)
        for var in local.variables:
            np.testing.assert_array_equal(remote[var].values, local[var].values)
    rows = client.get_object(Bucket=name, Key="w/results.csv")["Body"].read().decode()
    assert rows == (tmp_path / "work" / "results.csv").read_text()
    search = xr.open_zarr(FsspecStore.from_url(f"s3://{name}/w/scene/search.zarr", read_only=True))
    found_alpha = dict(zip(search["roi"].values.tolist(), search["alpha_refined"].values.tolist()))
    assert found_alpha == pytest.approx({"near": 0.8, "far": -0.6}, abs=0.05)  # the scene's own α


def test_claim_workdir_and_foreign_objects_in_a_node_prefix_behave_as_on_disk(toy_project, bucket, monkeypatch,
                                                                              capsys):
    """--claim-workdir marks a prefix holding others' objects and leaves them alone; an object in a
    node's prefix lfgraph did not write refuses the run (claim or not), naming it — as a folder does."""
    client, name = bucket
    monkeypatch.chdir(toy_project)
    local = toy_project / "theirs"
    local.mkdir()
    (local / "data.csv").write_text("a,b\n")
    client.put_object(Bucket=name, Key="theirs/data.csv", Body=b"a,b\n")
    assert run(toy_project, str(local)) == 2 and run(toy_project, f"s3://{name}/theirs") == 2
    err = capsys.readouterr().err
    assert "--claim-workdir" in err and err.count("nothing was run") == 2
    assert run(toy_project, str(local), "--claim-workdir") == 0
    assert run(toy_project, f"s3://{name}/theirs", "--claim-workdir") == 0
    assert (local / "data.csv").read_text() == "a,b\n"
    assert client.get_object(Bucket=name, Key="theirs/data.csv")["Body"].read() == b"a,b\n"
    assert json.loads(client.get_object(Bucket=name, Key=f"theirs/{MARKER}")["Body"].read())["kind"] == "workdir"
    capsys.readouterr()
    (local / "cap-a" / "scaled.zarr" / "thesis.tex").write_text("mine")
    client.put_object(Bucket=name, Key="theirs/cap-a/scaled.zarr/thesis.tex", Body=b"mine")
    for workdir in (str(local), f"s3://{name}/theirs"):
        assert run(toy_project, workdir, "--claim-workdir") == 2
        err = capsys.readouterr().err
        assert f"{workdir}/cap-a/scaled.zarr/thesis.tex: not written by lfgraph (not in scaled.zarr/{MARKER})" in err
    assert client.get_object(Bucket=name, Key="theirs/cap-a/scaled.zarr/thesis.tex")["Body"].read() == b"mine"
    assert (local / "cap-a" / "scaled.zarr" / "thesis.tex").read_text() == "mine"
