"""Catalog sources given as URLs (``s3://…``): every reader reads through fsspec (moto's S3 server on
loopback, the standard AWS_* environment), and cache keys know an object by its size + ETag.

Truths from outside the code under test: the pixels and mosaics the tests write themselves, the
same files read from the local disk, and the objects the S3 server holds (boto3).
"""

from __future__ import annotations

import json
from dataclasses import replace
import tarfile

import cv2
import numpy as np
import pytest
import xarray as xr

from lfgraph import StageContext
from lfgraph.cli import main
from lfgraph.core.objectpath import ObjectPath

import s3fs  # noqa: F401  (s3fs and moto[server] are in the test extra: never skipped; the server: conftest.py)

H, W = 16, 24


def upload(client, bucket: str, folder, prefix: str) -> None:
    """Every file below ``folder`` as an object ``prefix/<relative path>``."""
    for f in sorted(folder.rglob("*")):
        if f.is_file():
            client.put_object(Bucket=bucket, Key=f"{prefix}/{f.relative_to(folder).as_posix()}", Body=f.read_bytes())


def lytro_files(root):
    """An Illum LFR (serial SN1, zoom 120), a white-image folder of three zoom steps, the same
    whites as a caldata tar; returns the mosaic written."""
    from lfgraph_plugins.lytro.container import write_lfr
    from lfgraph_plugins.lytro.illum_metadata import (illum_picture_metadata, illum_private_metadata,
                                                      illum_white_image_metadata)
    from lfgraph_plugins.lytro.illum_models import WHITE_IMAGE_LENS, IllumLens, IllumRawFormat
    from lfgraph_plugins.lytro.white_db import write_white_image

    mosaic = np.random.default_rng(0).integers(64, 1024, (H, W), dtype=np.uint16)
    md = illum_picture_metadata(raw=IllumRawFormat(width=W, height=H), lens=IllumLens(zoom_step=120, focus_step=-40))
    write_lfr(root / "cap.LFR", metadata=md, raw=mosaic, private_metadata=illum_private_metadata(serial="SN1"))
    for zoom in (0, 100, 200):
        wmd = illum_white_image_metadata(serial="SN1", raw=IllumRawFormat(width=W, height=H),
                                         lens=replace(WHITE_IMAGE_LENS, zoom_step=zoom, focus_step=-40))
        write_white_image(root / "whites", f"z{zoom}", image=np.full((H, W), 500 + zoom, np.uint16), metadata=wmd)
    with tarfile.open(root / "caldata-SN1.tar", "w") as tar:
        for f in sorted((root / "whites").iterdir()):
            tar.add(f, arcname=f"unitdata/{f.name}")
    return mosaic


def image_files(root):
    """16-bit raw / white / dark PNGs, a 3×3 view folder and an HCI-layout scene (9 views,
    parameters.cfg, a ground-truth PFM); returns the raw mosaic and the 9 RGB views."""
    from lfgraph_plugins.readers.pfm import write_pfm

    rng = np.random.default_rng(1)
    raw = rng.integers(0, 65535, (H, W), dtype=np.uint16)
    for name, image in (("raw", raw), ("white", raw // 2 + 7), ("dark", raw // 9)):
        cv2.imwrite(str(root / f"{name}.png"), image)
    views = rng.integers(0, 255, (9, H, W, 3), dtype=np.uint8)
    (root / "views").mkdir()
    (root / "hci").mkdir()
    for i, view in enumerate(views):
        cv2.imwrite(str(root / "views" / f"v_{i // 3 + 1}_{i % 3 + 1}.png"), view[..., ::-1])
        cv2.imwrite(str(root / "hci" / f"input_Cam{i:03d}.png"), view[..., ::-1])
    (root / "hci" / "parameters.cfg").write_text("[extrinsics]\nnum_cams_x = 3\nnum_cams_y = 3\n")
    write_pfm(root / "hci" / "gt_disp_lowres.pfm", rng.normal(size=(H, W)).astype(np.float32))
    return raw, views


READS = [  # (reader module, class, args with {root} for the folder or the URL prefix)
    ("lfgraph_plugins.lytro.readers", "LytroLfrReader", {"path": "{root}/cap.LFR", "white_images": "{root}/whites"}),
    ("lfgraph_plugins.lytro.readers", "LytroLfrReader", {"path": "{root}/cap.LFR",
                                                        "white_images": "{root}/caldata-SN1.tar"}),
    ("lfgraph_plugins.lytro.readers", "RawImageReader", {"path": "{root}/raw.png", "white": "{root}/white.png",
                                                        "dark": "{root}/dark.png"}),
    ("lfgraph_plugins.decode.camera", "LensletCamera", {"path": "{root}/raw.png", "white": "{root}/white.png",
                                                       "pitch": 6.0}),
    ("lfgraph_plugins.readers.stage", "ViewFolderReader", {"path": "{root}/views", "pattern": "v_{{row}}_{{col}}.png"}),
    ("lfgraph_plugins.readers.stage", "Hci4dReader", {"path": "{root}/hci"}),
    ("lfgraph_plugins.readers.stage", "ImageFileReader", {"path": "{root}/views/v_2_2.png"}),
]


@pytest.fixture(scope="module")
def inputs(s3_endpoint, tmp_path_factory):
    """The files of every reader, on disk and in a bucket of the module's S3 server."""
    import boto3

    root = tmp_path_factory.mktemp("inputs")
    mosaic = lytro_files(root)
    raw, views = image_files(root)
    client = boto3.client("s3", endpoint_url=s3_endpoint, aws_access_key_id="testing",
                          aws_secret_access_key="testing", region_name="us-east-1")
    client.create_bucket(Bucket="lfgraph-inputs")
    upload(client, "lfgraph-inputs", root, "in")
    return root, {"mosaic": mosaic, "raw": raw, "views": views}


@pytest.mark.parametrize("module, cls, args", READS, ids=[f"{c}-{i}" for i, (_, c, _) in enumerate(READS)])
def test_every_reader_reads_an_s3_source_as_its_local_copy(inputs, s3, module, cls, args):
    """Same arrays as the local files (and the pixels written), attrs naming the URL where they named the
    file, the source files known by URL; a reader that read the wrong member or a local leftover fails."""
    import importlib

    root, truth = inputs
    reader = getattr(importlib.import_module(module), cls)()
    url = "s3://lfgraph-inputs/in"
    local = reader.Params(**{k: v.format(root=root) if isinstance(v, str) else v for k, v in args.items()})
    remote = reader.Params(**{k: v.format(root=url) if isinstance(v, str) else v for k, v in args.items()})
    ctx = StageContext(capture="c", node="source")
    want, got = reader.run({}, local, ctx), reader.run({}, remote, ctx)
    assert set(got.variables) == set(want.variables)
    for var in want.variables:
        np.testing.assert_array_equal(got[var].values, want[var].values)
    assert json.loads(json.dumps(got.attrs).replace(url, str(root))) == json.loads(json.dumps(want.attrs))
    files = reader.source_files(remote, ctx)
    assert files and all(isinstance(f, ObjectPath) and str(f).startswith(url + "/") for f in files)
    if "LytroLfrReader" == cls:
        np.testing.assert_array_equal(got["raw"].values, truth["mosaic"])
        assert int(got["white"].values[0, 0]) == 600  # zoom 120 → the z100 white (500 + 100)
    if "RawImageReader" == cls:
        np.testing.assert_array_equal(got["raw"].values, truth["raw"])
        np.testing.assert_array_equal(got["dark"].values, truth["raw"] // 9)
    if cls in ("ViewFolderReader", "Hci4dReader"):
        np.testing.assert_allclose(got["lf"].values.reshape(9, H, W, 3), truth["views"] / 255, atol=1e-6)


CATALOG = """\
sources:
  cap-a: {driver: view-folder, args: {path: "s3://BUCKET/in/a", pattern: "v_{row}_{col}.png"}}
  cap-b: {driver: view-folder, args: {path: "s3://BUCKET/in/b", pattern: "v_{row}_{col}.png"}}
  cap-missing: {driver: image-file, args: {path: "s3://BUCKET/in/nope.png"}}
"""
PIPELINE = """\
catalog: catalog.yaml
workdir: work
sources: [cap-a, cap-b]
stages:
  centre: {plugin: select-views, inputs: {lf: source}, params: {u: [0, 0], v: [0, 0]}}
"""


def views_png(seed: int) -> dict[str, bytes]:
    rng = np.random.default_rng(seed)
    return {f"v_{r}_{c}.png": cv2.imencode(".png", rng.integers(0, 255, (H, W, 3), dtype=np.uint8))[1].tobytes()
            for r in (1, 2, 3) for c in (1, 2, 3)}


@pytest.fixture
def project(tmp_path, s3, monkeypatch):
    client, bucket = s3
    (tmp_path / "catalog.yaml").write_text(CATALOG.replace("BUCKET", bucket))
    (tmp_path / "pipeline.yaml").write_text(PIPELINE)
    for capture, seed in (("a", 1), ("b", 2)):
        for name, data in views_png(seed).items():
            client.put_object(Bucket=bucket, Key=f"in/{capture}/{name}", Body=data)
    monkeypatch.chdir(tmp_path)
    return tmp_path, client, bucket


def counts(capsys, *args) -> dict:
    assert main(["run", "pipeline.yaml", "--no-progress", "--json", *args]) == 0
    return json.loads(capsys.readouterr().out)["counts"]


def test_an_overwritten_object_recomputes_its_capture_and_nothing_else(project, capsys):
    tmp_path, client, bucket = project
    assert counts(capsys)["computed"] == 4
    assert counts(capsys)["reused"] == 4
    new = cv2.imencode(".png", np.full((H, W, 3), 200, np.uint8))[1].tobytes()
    client.put_object(Bucket=bucket, Key="in/a/v_2_3.png", Body=new)  # one view of cap-a changes
    again = counts(capsys)
    assert again["computed"] == 2 and again["reused"] == 2
    lf = xr.open_zarr(tmp_path / "work" / "cap-a" / "source.zarr")["lf"].values
    np.testing.assert_allclose(lf[1, 2], 200 / 255, atol=1e-6)  # view (u=1, v=2) is the object written
    assert counts(capsys)["reused"] == 4


def test_planning_knows_objects_by_size_and_etag_without_reading_them(project, monkeypatch):
    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.plugins.loading import load_plugins

    tmp_path, client, bucket = project

    def never(self, *a, **k):
        raise AssertionError(f"{self}: read while planning")

    monkeypatch.setattr(ObjectPath, "open", never)
    plan = compile_pipeline(tmp_path / "pipeline.yaml", load_plugins().registry)
    task = plan.tasks[("cap-a", "source")]
    assert task.error == "" and task.fingerprint
    etag = client.head_object(Bucket=bucket, Key="in/a/v_1_1.png")["ETag"].strip('"')
    sig = ObjectPath(f"s3://{bucket}/in/a/v_1_1.png").signature()
    assert sig == {"path": f"s3://{bucket}/in/a/v_1_1.png", "size": len(views_png(1)["v_1_1.png"]),
                   "etag": f"ETag:{etag}"}


def test_a_missing_object_is_one_error_naming_its_url(project, capsys):
    tmp_path, client, bucket = project
    assert main(["run", "pipeline.yaml", "--no-progress", "--sources", "cap-missing,cap-b"]) == 1
    out = capsys.readouterr().out
    assert f"FAILED cap-missing/source: FileNotFoundError: s3://{bucket}/in: 1 image file(s) not found: nope.png" in out
    assert not (tmp_path / "work" / "cap-missing" / "source.zarr").exists()
    assert (tmp_path / "work" / "cap-b" / "centre.zarr").exists()


def test_the_size_bound_refuses_an_object_before_reading_it(project, capsys, monkeypatch):
    from lfgraph_plugins.readers.stage import ViewFolderReader

    tmp_path, client, bucket = project

    def never(self, *a, **k):
        raise AssertionError(f"{self}: read although larger than the bound")

    monkeypatch.setattr(ViewFolderReader, "max_file_bytes", 64)
    monkeypatch.setattr(ObjectPath, "open", never)
    assert main(["run", "pipeline.yaml", "--no-progress", "--sources", "cap-a"]) == 1
    out = capsys.readouterr().out
    assert f"s3://{bucket}/in/a/v_1_1.png" in out and "larger than the" in out and "'view-folder' accepts" in out
    assert "read although" not in out
