"""Stores on object storage: zarr v3 through ``zarr.storage.FsspecStore``, committed by a marker.

Object storage has no atomic rename, so a store under a prefix (``s3://bucket/w/cap/node.zarr``)
is committed by the order of its writes — the protocol (``docs/guide/object-storage.md``):

1. The prefix must be empty or lfgraph's: an object there without lfgraph's marker object
   (:data:`~lfgraph.store.integrity.MARKER`) refuses the write (:class:`NotOwned`, nothing
   touched), exactly as on disk.
2. The marker is (re)written first with ``state: writing`` — from here on the store is owned
   and *not complete* — then every other object of an earlier store is deleted.
3. The arrays are written by zarr's own :class:`zarr.storage.FsspecStore` with lfgraph's codec
   pipeline (every chunk ends in its CRC-32C), the provenance attrs with ``lfgraph:complete``
   and the consolidated metadata.
4. The prefix is listed and the manifest (every object's size, the CRC-32C of each
   ``zarr.json``) is put into the marker, written last with ``state: complete``.

A reader (:func:`check_remote_store`, :func:`is_remote_complete`, :func:`open_remote_store`)
accepts a store only with a complete marker whose manifest matches the listing (nothing
missing, added or resized, metadata unchanged, the codec/data-type allow-list of
:mod:`lfgraph.store.integrity`), and with ``chunks=True`` every chunk's checksum. What a killed
writer left (a ``writing`` marker and some objects) is never accepted and is replaced by the
next write. Unlike on disk, the previous complete store is not kept while a new one is written
(step 2 removes it): a failed rewrite leaves no complete store, never a wrong one.
"""

from __future__ import annotations

import json
import time
import uuid
from typing import Any

import xarray as xr

from lfgraph.model import ATTR_COMPLETE, ATTR_FINGERPRINT
from lfgraph.store.conditional import current_token, put_if_match, supports_conditional
from lfgraph.store.integrity import (CHECKSUM_CODEC, MARKER, STORE_FORMAT, CorruptStore, StoreError, _check_array,
                                     crc32c)
from lfgraph.store.objectfs import RemoteLocation, connect, zarr_store
from lfgraph.store.lease import LeaseLost
from lfgraph.store.ownership import HINT, NotOwned


def _key(location: RemoteLocation, rel: str = "") -> str:
    return f"{location.path}/{rel}" if rel else location.path


def list_objects(fs, location: RemoteLocation) -> dict[str, int]:
    """``{relative key: size}`` of every object under the store's prefix except the marker."""
    fs.invalidate_cache()
    root = location.path + "/"
    try:
        found = fs.find(location.path, detail=True)
    except FileNotFoundError:
        return {}
    out = {}
    for key, info in found.items():
        key = key.split("://", 1)[-1].lstrip("/") if location.protocol == "memory" else key
        rel = key[len(root.lstrip("/")):] if key.startswith(root.lstrip("/")) else None
        if rel and rel != MARKER and info.get("type", "file") == "file":
            out[rel] = int(info["size"])
    return out


def read_remote_marker(fs, location: RemoteLocation) -> dict[str, Any] | None:
    """The store's marker object when it is lfgraph's, else ``None``."""
    try:
        marker = json.loads(fs.cat_file(_key(location, MARKER)))
    except (OSError, ValueError):
        return None
    return marker if isinstance(marker, dict) and marker.get("written_by") == "lfgraph" else None


def _marker_body(state: str, **extra: Any) -> bytes:
    return json.dumps({"written_by": "lfgraph", "kind": "store", "state": state, **extra}, sort_keys=True).encode()


def _write_marker(fs, location: RemoteLocation, state: str, **extra: Any) -> str | None:
    """Put the marker; return its token (ETag) where conditional writes exist, else ``None``."""
    key = _key(location, MARKER)
    if not supports_conditional(fs):
        fs.pipe_file(key, _marker_body(state, **extra))
        return None
    body = _marker_body(state, write_id=uuid.uuid4().hex, **extra)
    fs.pipe_file(key, body)
    return current_token(fs, key)


def _commit_marker(fs, location: RemoteLocation, token: str | None, guard, **extra: Any) -> None:
    """Write the complete marker, only over this writer's own ``writing`` marker (``If-Match``)."""
    guard.check()
    body = _marker_body("complete", **extra)
    if token is None:
        fs.pipe_file(_key(location, MARKER), body)
    elif put_if_match(fs, _key(location, MARKER), body, token) is None:
        raise LeaseLost(location.url, "another writer replaced this store's marker while this run wrote it: "
                                      "not marked complete by this run")


class _Unguarded:
    """The guard of a write that holds no lease (a protocol without conditional writes)."""

    @staticmethod
    def check() -> None:
        return None


def _guarded_store(location: RemoteLocation, guard):
    """zarr's FsspecStore whose every write first checks ``guard`` (the node's lease)."""
    from zarr.storage import WrapperStore

    class Guarded(WrapperStore):
        async def set(self, key, value):
            guard.check()
            return await super().set(key, value)

    return Guarded(zarr_store(location, read_only=False))


def write_remote_store(ds: xr.Dataset, location: RemoteLocation, *, provenance: dict[str, Any],
                       guard=None) -> None:
    """Write ``ds`` under ``location`` by the commit protocol of this module (marker last).

    Parameters
    ----------
    ds : xarray.Dataset
        In-memory dataset; attrs must be JSON-serialisable.
    location : RemoteLocation
        The store's prefix (``…/{capture}/{node}.zarr``).
    provenance : dict
        Engine attrs added to the root attrs (with ``lfgraph:complete``).
    guard : lfgraph.store.lease.Lease, optional
        The node's lease: checked before every object written, and the complete marker is put
        only over this writer's own ``writing`` marker (``If-Match``).

    Raises
    ------
    lfgraph.store.ownership.NotOwned
        Objects lfgraph did not write are under the prefix: nothing is written.
    lfgraph.store.lease.LeaseLost
        Another writer took the node over meanwhile: this write is not marked complete.
    """
    from lfgraph.store.stores import prepare_for_zarr  # the same encoding as on disk

    guard = guard or _Unguarded()
    fs = connect(location, check=False)
    existing = list_objects(fs, location)
    if existing and read_remote_marker(fs, location) is None:
        raise NotOwned(location.url, f"objects under this prefix were not written by lfgraph (no {MARKER}); {HINT}")
    guard.check()
    token = _write_marker(fs, location, "writing")
    if existing:
        fs.rm([_key(location, rel) for rel in existing])
    ds, encoding = prepare_for_zarr(ds)
    ds.attrs.update({**provenance, ATTR_COMPLETE: True})
    ds.to_zarr(_guarded_store(location, guard), mode="a", encoding=encoding, consolidated=True, zarr_format=3)
    manifest = remote_manifest(fs, location)
    _commit_marker(fs, location, token, guard, format=STORE_FORMAT, write_id=uuid.uuid4().hex,
                   written_at=time.time(), files=manifest)


def remote_manifest(fs, location: RemoteLocation) -> dict[str, list]:
    """``{key: [size, crc32c of metadata or None]}`` of every object under the prefix."""
    objects = list_objects(fs, location)
    meta = [rel for rel in objects if rel.rsplit("/", 1)[-1] == "zarr.json"]
    data = fs.cat([_key(location, rel) for rel in meta]) if meta else {}
    sums = {rel: crc32c(data[k]) for rel in meta for k in data if k.endswith(_key(location, rel))}
    return {rel: [size, sums.get(rel)] for rel, size in sorted(objects.items())}


def check_remote_store(location: RemoteLocation, *, chunks: bool = False, fs=None) -> dict[str, Any]:
    """Check that ``location`` holds a complete store exactly as lfgraph wrote it; return its marker.

    Raises
    ------
    lfgraph.store.integrity.CorruptStore
        No complete marker, a manifest that does not match the objects, changed metadata, a
        missing checksum codec or (``chunks``) a chunk whose checksum does not match.
    lfgraph.store.integrity.UnsafeStore
        A codec or data type outside the allow-list.
    """
    fs = fs or connect(location, check=False)
    marker = read_remote_marker(fs, location)
    url = location.url
    if marker is None or marker.get("kind") != "store":
        raise CorruptStore(url, f"no lfgraph store marker ({MARKER}): not a complete lfgraph store")
    if marker.get("state") != "complete" or marker.get("format") != STORE_FORMAT:
        raise CorruptStore(url, "the write of this store was never completed (or another store format)")
    manifest = marker.get("files")
    objects = list_objects(fs, location)
    if not isinstance(manifest, dict) or set(manifest) != set(objects):
        extra = sorted(set(objects) - set(manifest or {})) + sorted(set(manifest or {}) - set(objects))
        raise CorruptStore(url, f"the objects do not match the manifest (first difference: {extra[:1]})")
    for rel, (size, _) in manifest.items():
        if objects[rel] != size:
            raise CorruptStore(url, f"{rel}: size {objects[rel]} bytes, the manifest says {size}")
    meta = {rel: entry[1] for rel, entry in manifest.items() if entry[1] is not None}
    blobs = fs.cat([_key(location, rel) for rel in meta]) if meta else {}
    for rel, expected in meta.items():
        blob = next(v for k, v in blobs.items() if k.endswith(_key(location, rel)))
        if crc32c(blob) != expected:
            raise CorruptStore(url, f"{rel}: metadata changed since lfgraph wrote it (checksum mismatch)")
        doc = json.loads(blob)
        if rel != "zarr.json" and doc.get("node_type") == "array":
            _check_array(url, rel[: -len("/zarr.json")], doc)
            codecs = doc.get("codecs") or []
            if not codecs or codecs[-1].get("name") != CHECKSUM_CODEC:
                raise CorruptStore(url, f"array {rel[:-10]!r} has no {CHECKSUM_CODEC} checksum codec")
    if chunks:
        _verify_remote_chunks(fs, location, [rel for rel in manifest if rel not in meta])
    return marker


def _verify_remote_chunks(fs, location: RemoteLocation, keys: list[str], *, batch: int = 64) -> None:
    """Recompute the trailing CRC-32C of every chunk object (fetched ``batch`` at a time)."""
    for start in range(0, len(keys), batch):
        part = keys[start:start + batch]
        blobs = fs.cat([_key(location, rel) for rel in part])
        for rel in part:
            data = next(v for k, v in blobs.items() if k.endswith(_key(location, rel)))
            if len(data) < 4 or int.from_bytes(data[-4:], "little") != crc32c(memoryview(data)[:-4]):
                raise CorruptStore(location.url, f"chunk {rel}: checksum mismatch; the chunk is corrupt")


def complete_store(location: RemoteLocation, fingerprint: str | None = None, *, chunks: bool = False,
                   fs=None) -> tuple[dict[str, Any], dict[str, Any]] | None:
    """``(marker, root attrs)`` when lfgraph wrote this store completely, unchanged since, with
    this fingerprint (every chunk's checksum verified with ``chunks``); else ``None``."""
    fs = fs or connect(location, check=False)
    try:
        marker = check_remote_store(location, chunks=chunks, fs=fs)
        attrs = json.loads(fs.cat_file(_key(location, "zarr.json"))).get("attributes")
    except (StoreError, FileNotFoundError, ValueError):
        return None
    if not isinstance(attrs, dict) or not attrs.get(ATTR_COMPLETE):
        return None
    if fingerprint is not None and attrs.get(ATTR_FINGERPRINT) != fingerprint:
        return None
    return marker, attrs


def is_remote_complete(location: RemoteLocation, fingerprint: str | None = None, *, chunks: bool = False) -> bool:
    """True when lfgraph wrote this store completely, unchanged since, with this fingerprint."""
    return complete_store(location, fingerprint, chunks=chunks) is not None


def open_remote_store(location: RemoteLocation, *, verify: bool = False) -> xr.Dataset:
    """Open a complete store on object storage lazily (``xarray.open_zarr``), checked first."""
    check_remote_store(location, chunks=verify)
    return xr.open_zarr(zarr_store(location, read_only=True), chunks=None, zarr_format=3, consolidated=True)


def open_any_store(path, *, verify: bool = False) -> xr.Dataset:
    """:func:`open_remote_store` for a location on object storage, else
    :func:`lfgraph.store.stores.open_store` (a local folder)."""
    if isinstance(path, RemoteLocation):
        return open_remote_store(path, verify=verify)
    from lfgraph.store.stores import open_store

    return open_store(path, verify=verify)
