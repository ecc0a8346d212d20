"""``lfgraph.open`` and ``lfgraph inspect [--verify]`` on a store's URL (moto's S3 server, memory://):
the same verified path as a local store — the complete marker, the manifest, each chunk's CRC-32C.

Truths from outside the code under test: the seeded random light field written, and the objects
the S3 server itself lists and serves (boto3: chunk keys, a flipped byte, a deleted chunk).
"""

from __future__ import annotations

import numpy as np
import pytest
import xarray as xr

import lfgraph
from lfgraph.cli import main
from lfgraph.model import make_light_field
from lfgraph.store.integrity import MARKER, CorruptStore, StoreError
from lfgraph.store.location import UnsupportedWorkdir
from lfgraph.store.objectfs import RemoteLocation
from lfgraph.store.remote import write_remote_store

import s3fs  # noqa: F401  (in the test extra: never skipped; the server: conftest.py)


def light_field(seed: int = 7) -> xr.Dataset:
    rng = np.random.default_rng(seed)
    return make_light_field(rng.random((3, 3, 20, 30, 3)).astype(np.float32))


@pytest.fixture
def stored(s3):
    """A store written on S3 by lfgraph: ``(client, bucket, url, dataset written, chunk keys)``."""
    client, bucket = s3
    url = f"s3://{bucket}/w/cap/lf.zarr"
    ds = light_field()
    write_remote_store(ds, RemoteLocation(url), provenance={"lfgraph:fingerprint": "f"})
    keys = [o["Key"] for o in client.list_objects_v2(Bucket=bucket, Prefix="w/cap/lf.zarr/")["Contents"]]
    chunks = [k for k in keys if not k.endswith(("zarr.json", MARKER))]
    return client, bucket, url, ds, chunks


def test_lfgraph_open_and_inspect_verify_read_a_store_by_its_url(stored, capsys):
    client, bucket, url, ds, chunks = stored
    opened = lfgraph.open(url)
    np.testing.assert_array_equal(opened["lf"].values, ds["lf"].values)
    assert opened["lf"].chunks is not None  # lazy, chunked as written
    assert main(["inspect", url, "--verify"]) == 0
    out = capsys.readouterr().out
    assert out.startswith(f"{url}: complete\n")
    lf_chunks = sum(k.startswith("w/cap/lf.zarr/lf/") for k in chunks)
    assert f"{len(chunks)} chunks of " in out and lf_chunks >= 1
    assert "lf('u', 'v', 'y', 'x', 'channel') float32 shape (3, 3, 20, 30, 3)" in out


def test_a_flipped_byte_in_a_chunk_is_named_by_inspect_verify_and_fails_the_read(stored, capsys):
    client, bucket, url, ds, chunks = stored
    key = next(k for k in chunks if k.startswith("w/cap/lf.zarr/lf/"))
    data = bytearray(client.get_object(Bucket=bucket, Key=key)["Body"].read())
    data[len(data) // 2] ^= 0xFF  # same size: only the checksum can tell
    client.put_object(Bucket=bucket, Key=key, Body=bytes(data))
    assert main(["inspect", url, "--verify"]) == 1
    err = capsys.readouterr().err
    assert f"verification failed: {url}: chunk {key[len('w/cap/lf.zarr/'):]}: checksum mismatch" in err
    with pytest.raises(Exception, match="(?i)checksum|crc"):
        lfgraph.open(url)["lf"].values


def test_a_deleted_chunk_or_no_store_is_one_error_naming_the_url(stored, capsys):
    client, bucket, url, ds, chunks = stored
    client.delete_object(Bucket=bucket, Key=chunks[0])
    with pytest.raises(CorruptStore, match=f"^{url}: the objects do not match the manifest"):
        lfgraph.open(url)
    assert main(["inspect", url]) == 1
    assert f"{url}: INCOMPLETE (the objects do not match the manifest" in capsys.readouterr().out
    nothing = f"s3://{bucket}/w/cap/none.zarr"
    with pytest.raises(StoreError, match=f"^{nothing}: no lfgraph store marker"):
        lfgraph.open(nothing)
    assert main(["inspect", nothing]) == 1
    assert f"error: {nothing}: no lfgraph store marker" in capsys.readouterr().err
    with pytest.raises(UnsupportedWorkdir, match="unknown protocol nosuch://"):
        lfgraph.open("nosuch://b/x.zarr")
    assert main(["inspect", "nosuch://b/x.zarr"]) == 2
    assert "nosuch://b/x.zarr: unknown protocol nosuch://" in capsys.readouterr().err


def test_memory_urls_and_the_napari_reader_open_a_store_by_url():
    from lfgraph_plugins.napari import reader

    url = f"memory://lfgraph-open-{np.random.default_rng().integers(1 << 40):x}/cap/lf.zarr"
    ds = light_field(11)
    write_remote_store(ds, RemoteLocation(url), provenance={})
    np.testing.assert_array_equal(lfgraph.open(url)["lf"].values, ds["lf"].values)
    read = reader.get_reader(url)
    assert read is not None
    layers = read(url)
    image = next(data for data, meta, kind in layers if kind == "image")
    np.testing.assert_array_equal(np.asarray(image), ds["lf"].values)
