"""Per-node leases on S3 (moto's server on loopback): conditional writes decide who writes a node.

Truths from outside the code under test: the lease and marker objects the S3 server itself holds
(boto3), how many times the gated stage ran (its own log), exit codes, and the stores' arrays.
"""

from __future__ import annotations

import json
import threading
import time

import numpy as np
import pytest
import xarray as xr

from lfgraph.model import make_light_field
from lfgraph.store.integrity import MARKER
from lfgraph.store.lease import LeaseLost, acquire, holding, lease_location
from lfgraph.store.objectfs import RemoteLocation, connect
from lfgraph.store.remote import check_remote_store, write_remote_store

import s3fs  # noqa: F401  (in the test extra: never skipped; the server: conftest.py)

DEADLINE = 90.0  # bounds a hang only


def light_field(seed: int = 3) -> xr.Dataset:
    rng = np.random.default_rng(seed)
    return make_light_field(rng.random((3, 3, 20, 30, 3)).astype(np.float32))


def lease_doc(client, bucket, key):
    return json.loads(client.get_object(Bucket=bucket, Key=key)["Body"].read())


def test_a_held_lease_makes_the_second_taker_wait_until_it_is_released(s3):
    client, bucket = s3
    store = RemoteLocation(f"s3://{bucket}/w/cap/node.zarr")
    fs = connect(store, check=False)
    key = lease_location(store).path.split("/", 1)[1]
    assert key == "w/cap/.node.zarr.lease"
    waiting, got = threading.Event(), []
    with holding(fs, store) as first:
        assert lease_doc(client, bucket, key)["owner"] == first.owner
        second = threading.Thread(target=lambda: got.append(acquire(fs, store, on_wait=waiting.set)))
        second.start()
        assert waiting.wait(DEADLINE), "the second taker never said it waits"
        assert not got, "a live lease was taken twice"
    second.join(DEADLINE)
    assert got and got[0].owner != first.owner and got[0].took_over is None  # released, not stale
    assert lease_doc(client, bucket, key)["owner"] == got[0].owner


def test_a_stale_lease_of_a_dead_owner_is_taken_over(s3):
    client, bucket = s3
    store = RemoteLocation(f"s3://{bucket}/w/cap/node.zarr")
    dead = {"written_by": "lfgraph", "kind": "lease", "owner": "gone-host:4242:dead", "nonce": "x", "ttl": 60,
            "expires": time.time() - 3600, "state": "held"}
    client.put_object(Bucket=bucket, Key="w/cap/.node.zarr.lease", Body=json.dumps(dead).encode())
    lease = acquire(connect(store, check=False), store, on_wait=lambda: pytest.fail("waited for a dead owner"))
    assert lease.took_over.startswith("gone-host:4242:dead, expired")
    assert lease_doc(client, bucket, "w/cap/.node.zarr.lease")["owner"] == lease.owner


def test_a_writer_that_lost_its_lease_never_marks_the_store_complete(s3):
    client, bucket = s3
    store = RemoteLocation(f"s3://{bucket}/w/cap/node.zarr")
    lease = acquire(connect(store, check=False), store)
    other = {"written_by": "lfgraph", "kind": "lease", "owner": "other:1:run", "ttl": 60, "expires": time.time() + 60}
    client.put_object(Bucket=bucket, Key="w/cap/.node.zarr.lease", Body=json.dumps(other).encode())  # taken over
    assert lease.renew() is False and lease.lost.is_set()
    with pytest.raises(LeaseLost, match="took this node's lease over"):
        write_remote_store(light_field(), store, provenance={}, guard=lease)
    listed = client.list_objects_v2(Bucket=bucket, Prefix="w/cap/node.zarr/").get("KeyCount", 0)
    assert listed == 0, "nothing written by a writer without its lease"


def test_a_marker_replaced_mid_write_is_never_marked_complete(s3):
    """Another writer takes the store over while this one writes its chunks: this one's complete
    marker is refused by the server (If-Match on its own writing marker)."""
    import dask.array as da

    client, bucket = s3
    store = RemoteLocation(f"s3://{bucket}/w/cap/node.zarr")
    theirs = json.dumps({"written_by": "lfgraph", "kind": "store", "state": "writing", "write_id": "theirs"})

    def take_over(block):
        client.put_object(Bucket=bucket, Key=f"w/cap/node.zarr/{MARKER}", Body=theirs.encode())
        return block

    ds = light_field()
    ds["lf"] = ds["lf"].copy(data=da.from_array(ds["lf"].values, chunks=-1).map_blocks(take_over))
    with pytest.raises(LeaseLost, match="replaced this store's marker"):
        write_remote_store(ds, store, provenance={}, guard=acquire(connect(store, check=False), store))
    assert json.loads(client.get_object(Bucket=bucket, Key=f"w/cap/node.zarr/{MARKER}")["Body"].read()) == \
        json.loads(theirs)
    with pytest.raises(Exception, match="never completed"):
        check_remote_store(store)


def test_an_input_rewritten_while_a_node_read_it_fails_the_commit(s3):
    """A concurrent --force run rewrote an input store after the node opened it: the node's own
    store is not committed from a mix (the input's write_id changed)."""
    from lfgraph.run.remote import _check_inputs_unchanged
    from lfgraph.store.integrity import StoreError

    client, bucket = s3
    source = RemoteLocation(f"s3://{bucket}/w/cap/source.zarr")
    write_remote_store(light_field(1), source, provenance={})
    opened = check_remote_store(source)["write_id"]
    _check_inputs_unchanged({source: opened})  # unchanged: no error
    write_remote_store(light_field(2), source, provenance={})  # the other run's rewrite
    assert check_remote_store(source)["write_id"] != opened
    with pytest.raises(StoreError, match=f"^{source.url}: this input was rewritten by another lfgraph run"):
        _check_inputs_unchanged({source: opened})
