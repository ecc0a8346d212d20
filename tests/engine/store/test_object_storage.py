"""Stores on object storage (moto's S3 server on loopback, fsspec's memory://), by the commit
protocol of :mod:`lfgraph.store.remote`: zarr's FsspecStore for the arrays, the marker object last.

Truths from outside the code under test: the arrays written (a seeded random light field) and
their byte-identical local store written by :func:`lfgraph.store.stores.write_store`; the
objects the S3 server itself lists (boto3, not fsspec).
"""

from __future__ import annotations

import json

import numpy as np
import pytest
import xarray as xr

from lfgraph.model import make_light_field
from lfgraph.store.integrity import MARKER, CorruptStore
from lfgraph.store.location import UnsupportedWorkdir
from lfgraph.store.objectfs import RemoteLocation, connect
from lfgraph.store.ownership import NotOwned
from lfgraph.store.remote import check_remote_store, is_remote_complete, open_remote_store, write_remote_store
from lfgraph.store.stores import open_store, write_store

import s3fs  # noqa: F401  (s3fs and moto[server] are in the test extra: never skipped; the server: conftest.py)

PROVENANCE = {"lfgraph:fingerprint": "f1", "lfgraph:stage": "toy"}

def light_field(seed: int = 3) -> xr.Dataset:
    rng = np.random.default_rng(seed)
    return make_light_field(rng.random((3, 3, 40, 50, 3)).astype(np.float32), attrs={"seed": seed})


def test_s3_store_round_trips_identical_to_the_local_store(s3, tmp_path):
    client, bucket = s3
    ds = light_field()
    loc = RemoteLocation(f"s3://{bucket}/w/cap/node.zarr")
    write_remote_store(ds, loc, provenance=PROVENANCE)
    write_store(ds, tmp_path / "node.zarr", provenance=PROVENANCE)
    remote, local = open_remote_store(loc, verify=True), open_store(tmp_path / "node.zarr")
    for name in ds.variables:
        np.testing.assert_array_equal(remote[name].values, ds[name].values)
        np.testing.assert_array_equal(remote[name].values, local[name].values)
    assert remote.attrs["lfgraph:complete"] is True and remote.attrs["seed"] == 3
    keys = {o["Key"] for o in client.list_objects_v2(Bucket=bucket)["Contents"]}
    assert f"w/cap/node.zarr/{MARKER}" in keys and "w/cap/node.zarr/lf/c/0/0/0/0/0" in keys
    assert is_remote_complete(loc, "f1", chunks=True) and not is_remote_complete(loc, "other")


def test_memory_store_round_trips():
    ds = light_field(5)
    loc = RemoteLocation(f"memory://lfgraph-test-{np.random.default_rng().integers(1 << 40):x}/n.zarr")
    write_remote_store(ds, loc, provenance=PROVENANCE)
    np.testing.assert_array_equal(open_remote_store(loc, verify=True)["lf"].values, ds["lf"].values)


def test_no_marker_no_store_and_a_killed_writer_is_never_complete(s3):
    client, bucket = s3
    loc = RemoteLocation(f"s3://{bucket}/w/node.zarr")
    write_remote_store(light_field(), loc, provenance=PROVENANCE)
    marker = client.get_object(Bucket=bucket, Key=f"w/node.zarr/{MARKER}")["Body"].read()
    client.delete_object(Bucket=bucket, Key=f"w/node.zarr/{MARKER}")  # all data there, the commit not
    assert not is_remote_complete(loc, "f1")
    with pytest.raises(CorruptStore, match=f"s3://{bucket}/w/node.zarr: no lfgraph store marker"):
        open_remote_store(loc)
    writing = json.loads(marker) | {"state": "writing"}  # a writer killed before its last write
    client.put_object(Bucket=bucket, Key=f"w/node.zarr/{MARKER}", Body=json.dumps(writing).encode())
    assert not is_remote_complete(loc, "f1")
    write_remote_store(light_field(4), loc, provenance=PROVENANCE)  # the next write replaces it
    assert is_remote_complete(loc, "f1", chunks=True)
    np.testing.assert_array_equal(open_remote_store(loc)["lf"].values, light_field(4)["lf"].values)


def test_changed_objects_are_not_accepted(s3):
    client, bucket = s3
    loc = RemoteLocation(f"s3://{bucket}/node.zarr")
    write_remote_store(light_field(), loc, provenance=PROVENANCE)
    key = "node.zarr/lf/c/1/1/0/0/0"
    body = bytearray(client.get_object(Bucket=bucket, Key=key)["Body"].read())
    body[10] ^= 0xFF  # same size: only the chunk checksum can tell
    client.put_object(Bucket=bucket, Key=key, Body=bytes(body))
    assert is_remote_complete(loc, "f1") and not is_remote_complete(loc, "f1", chunks=True)
    with pytest.raises(CorruptStore, match="chunk lf/c/1/1/0/0/0: checksum mismatch"):
        check_remote_store(loc, chunks=True)
    client.put_object(Bucket=bucket, Key="node.zarr/extra.txt", Body=b"x")
    with pytest.raises(CorruptStore, match="do not match the manifest"):
        check_remote_store(loc)


def test_objects_lfgraph_did_not_write_are_never_replaced(s3):
    client, bucket = s3
    client.put_object(Bucket=bucket, Key="theirs.zarr/data.bin", Body=b"user data")
    with pytest.raises(NotOwned, match=f"s3://{bucket}/theirs.zarr: objects under this prefix were not written"):
        write_remote_store(light_field(), RemoteLocation(f"s3://{bucket}/theirs.zarr"), provenance=PROVENANCE)
    keys = [o["Key"] for o in client.list_objects_v2(Bucket=bucket)["Contents"]]
    assert keys == ["theirs.zarr/data.bin"]


def test_bad_locations_are_one_clear_error_naming_the_url(s3):
    with pytest.raises(UnsupportedWorkdir, match=r"^s3://no-such-bucket-lfgraph/w: no such bucket"):
        connect(RemoteLocation("s3://no-such-bucket-lfgraph/w"))
    with pytest.raises(UnsupportedWorkdir, match=r"^nosuch://b/w: unknown protocol nosuch://"):
        connect(RemoteLocation("nosuch://b/w"))
    try:
        import gcsfs  # noqa: F401
    except ImportError:
        with pytest.raises(UnsupportedWorkdir, match=r"^gs://b/w: the fsspec backend for gs:// is not installed "
                                                     r"\(pip install gcsfs"):
            connect(RemoteLocation("gs://b/w"))


def test_storage_options_never_show(s3):
    loc = RemoteLocation("s3://b/x", {"key": "AKIA-SECRET", "secret": "s3cr3t"})
    assert "SECRET" not in repr(loc) and "s3cr3t" not in str(loc) and "s3cr3t" not in repr(loc / "y")
