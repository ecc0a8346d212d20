"""On an S3 workdir (moto's server) as on disk: ``persist: false`` nodes handed on in memory and
never stored, side files checked on reuse, the lenslet-grid database a local content-keyed cache.

Truths from outside the code under test: a run of the same pipeline into a local folder, the
objects the S3 server holds and serves (boto3), and the toy stages' own rules (note.txt holds
the ``text`` param).
"""

from __future__ import annotations

import json

import numpy as np
import xarray as xr

from lfgraph.cli import main

import s3fs  # noqa: F401  (in the test extra: never skipped; the server: conftest.py)

PIPELINE = """\
catalog: catalog.yaml
workdir: work
stages:
  scaled: {plugin: toy-scale, inputs: {lf: source}, params: {factor: 3.0}, persist: false}
  mean: {plugin: toy-mean, inputs: {lf: scaled}}
  note: {plugin: toy-note, inputs: {lf: source}, params: {text: "v1"}}
"""


def keys(client, bucket) -> set[str]:
    pages = client.get_paginator("list_objects_v2").paginate(Bucket=bucket)
    return {o["Key"] for page in pages for o in page.get("Contents", [])}


def run(proj, workdir, *extra):
    return main(["run", str(proj / "pipeline.yaml"), "--workdir", workdir, "--no-progress", "--sources", "cap-a",
                 "--json", *extra])


def counts(capsys):
    return json.loads(capsys.readouterr().out)["counts"]


def test_persist_false_and_side_files_on_s3_behave_as_on_disk(toy_project, s3, monkeypatch, capsys):
    from zarr.storage import FsspecStore

    client, bucket = s3
    monkeypatch.chdir(toy_project)
    (toy_project / "pipeline.yaml").write_text(PIPELINE)
    url = f"s3://{bucket}/w"
    assert run(toy_project, str(toy_project / "local")) == 0
    capsys.readouterr()
    assert run(toy_project, url) == 0
    assert counts(capsys)["computed"] == 4  # source, scaled (in memory), mean, note
    found = keys(client, bucket)
    assert not [k for k in found if k.startswith("w/cap-a/scaled.")]  # never stored
    local = xr.open_zarr(toy_project / "local" / "cap-a" / "mean.zarr")
    remote = xr.open_zarr(FsspecStore.from_url(f"{url}/cap-a/mean.zarr", read_only=True))
    np.testing.assert_array_equal(remote["image"].values, local["image"].values)
    note = "w/cap-a/note.files/note.txt"
    assert client.get_object(Bucket=bucket, Key=note)["Body"].read() == b"v1"  # the stage's own rule
    assert run(toy_project, url) == 0
    assert counts(capsys) == {**counts_of(computed=0, reused=4)}  # scaled not needed: mean is up to date
    client.put_object(Bucket=bucket, Key=note, Body=b"v9")  # same size, other bytes
    assert run(toy_project, url) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["counts"]["computed"] == 1
    assert "recomputing note of cap-a: note.files/note.txt changed" in out.err
    assert client.get_object(Bucket=bucket, Key=note)["Body"].read() == b"v1"
    client.delete_object(Bucket=bucket, Key=note)
    assert run(toy_project, url) == 0
    out = capsys.readouterr()
    assert json.loads(out.out)["counts"]["computed"] == 1 and "note.files/note.txt missing" in out.err
    client.delete_object(Bucket=bucket, Key="w/cap-a/mean.zarr/zarr.json")  # mean no longer complete
    assert run(toy_project, url) == 0
    assert counts(capsys)["computed"] == 2  # mean, and the in-memory scaled it reads
    remote = xr.open_zarr(FsspecStore.from_url(f"{url}/cap-a/mean.zarr", read_only=True))
    np.testing.assert_array_equal(remote["image"].values, local["image"].values)


def counts_of(**given):
    return {"computed": 0, "reused": 0, "failed": 0, "skipped": 0, **given}


def test_the_grid_database_of_a_url_workdir_is_one_local_folder_reused_by_content(toy_project, s3, tmp_path,
                                                                                   monkeypatch):
    """Every node of an S3 workdir gets the same local cache folder; the lenslet-grid database
    there estimates a white image's grid once and serves it to the next node."""
    import tempfile

    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.plugins.loading import load_plugins
    from lfgraph.run.remote import local_cache
    from lfgraph_plugins.lenslet import grid_cache
    from lfgraph_plugins.synthetic_camera.optics import camera_for_lenslets, optics
    from lfgraph_plugins.synthetic_camera.render import render_irradiance, to_digital

    client, bucket = s3
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path / "tmp"))
    (tmp_path / "tmp").mkdir()
    plan = compile_pipeline(toy_project / "pipeline.yaml", load_plugins().registry, workdir=f"s3://{bucket}/w")
    folders = {local_cache(t.context.cache_dir) for t in plan.tasks.values()}
    assert len(folders) == 1 and len(plan.tasks) == 12  # 4 captures × 3 nodes (source too), one cache
    (folder,) = folders
    assert folder.parent == tmp_path / "tmp"
    cam = camera_for_lenslets(16, 20)
    white = to_digital(cam, render_irradiance(cam, None)[1], exposure=0.8, noise=False, seed=0, stream=1)
    first, hit1 = grid_cache.cached_estimate(white, cache_dir=folder)
    again, hit2 = grid_cache.cached_estimate(white.copy(), cache_dir=folder)  # another node, same white
    assert (hit1, hit2) == (False, True) and again.model == first.model
    assert abs(again.model.pitch_x - optics(cam).grid.pitch_x) < 0.01  # the camera's own lattice
    assert keys(client, bucket) == set()  # planning wrote nothing on the bucket
