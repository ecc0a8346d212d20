"""Zarr stores: ``{workdir}/{capture}/{node}.zarr``, written atomically, checksummed, owned.

A store is first written under a temporary name (its ownership marker first, then data, the
provenance attrs with ``lfgraph:complete``, consolidated metadata, and last the marker's
manifest of every file) and only then renamed into place, so a failed or interrupted stage
never leaves a store that looks complete and never destroys the previous complete one. The
previous store is moved aside for the rename and put back if the rename fails. Every array is
written with :data:`CODECS`, which ends in a ``crc32c`` checksum of each chunk; a store is
reused or read only after :func:`lfgraph.store.integrity.check_store` found it intact (see
:mod:`lfgraph.store.integrity`), and nothing lfgraph did not write is ever replaced (see
:mod:`lfgraph.store.ownership`).

The temporaries, their renaming into place and the tidying after a dead writer are
:mod:`lfgraph.store.replace`'s.
"""

from __future__ import annotations

import contextlib
import json
import time
import uuid
import warnings
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import xarray as xr
import zarr
from zarr.codecs import BloscCodec, Crc32cCodec

from lfgraph.core.locks import writing
from lfgraph.store.chunkread import fast_variables
from lfgraph.store.integrity import MARKER, STORE_FORMAT, CorruptStore, StoreError, check_store, read_marker, store_manifest
from lfgraph.store.ownership import check_replaceable, write_marker
from lfgraph.store.replace import recover_stale, remove, replace_path, sibling
from lfgraph.model import ATTR_COMPLETE, ATTR_FINGERPRINT, ATTR_STORE_BYTES

#: Dims chunked to one element per chunk: a chunk is one view, one α slice, one ROI.
UNIT_CHUNK_DIMS = ("u", "v", "alpha", "roi")

warnings.filterwarnings("ignore", message=".*Consolidated metadata.*", category=UserWarning)
warnings.filterwarnings("ignore", message=f"Object at {MARKER} is not recognized")


@contextlib.contextmanager
def _quiet() -> Iterator[None]:
    """zarr warns that the ownership marker is no part of the hierarchy (true, and meant)."""
    with warnings.catch_warnings():
        warnings.filterwarnings("ignore", message=f".*{MARKER}.*")
        warnings.filterwarnings("ignore", message=".*Consolidated metadata.*")
        yield

#: Blosc LZ4 with byte shuffle, level 5, on every chunk: measured against zstd levels, Blosc zstd
#: and bitshuffle on a full-size light field (benchmarks/bench_store.py, README "Stores"): as
#: small as zstd-3 or smaller (the shuffle groups the float32 exponent bytes) at a fraction of
#: its write and read time; Blosc runs on all cores.
BLOSC = {"cname": "lz4", "clevel": 5, "shuffle": "shuffle"}


#: Floating-point arrays of at least this many bytes (light fields, images, focal stacks, weights)
#: are stored without compression unless a sample compresses well; see :func:`codec_encoding`.
RAW_FLOAT_BYTES = 1 << 20
#: ... stored with Blosc when Blosc LZ4 + shuffle shrinks the sample to at most this fraction.
COMPRESS_WHEN = 0.5


def codec_encoding(var: xr.Variable | xr.DataArray | None = None) -> dict[str, Any]:
    """The codec pipeline of an array lfgraph writes (tune compression here).

    Returns xarray/zarr v3 encoding keys. The last compressor must stay ``crc32c``: it appends
    each chunk's checksum that :func:`lfgraph.store.integrity.check_store` verifies. A large
    floating-point array (``var`` of a float dtype, at least :data:`RAW_FLOAT_BYTES`) gets
    ``bytes → crc32c`` alone — written and read by lfgraph's threaded chunk writer and reader —
    unless Blosc LZ4 + shuffle shrinks a sample of it (8 pieces of 512 KiB spread over the
    array) to at most :data:`COMPRESS_WHEN`: a decoded light field's noise fills the mantissas
    (it shrinks to ≈ 0.77, and compressing it made writing 5× and reading 1.4× slower,
    ``benchmarks/bench_store.py``), a weight map of mostly ones shrinks to almost nothing. Every
    other array (raw sensor counts, masks, small tables) gets Blosc LZ4 + shuffle.
    """
    if var is not None and var.dtype.kind in "fc" and var.dtype.itemsize * var.size >= RAW_FLOAT_BYTES \
            and _compressed_fraction(np.asarray(var.values)) > COMPRESS_WHEN:
        return {"compressors": (Crc32cCodec(),)}
    return {"compressors": (BloscCodec(**BLOSC), Crc32cCodec())}


def _compressed_fraction(values: np.ndarray, *, pieces: int = 8, piece_bytes: int = 1 << 19) -> float:
    """Compressed / raw size of ``pieces`` evenly spread pieces of ``values`` under :data:`BLOSC`."""
    from numcodecs import blosc

    flat = (values if values.flags.c_contiguous else np.ascontiguousarray(values)).reshape(-1)
    size = max(1, min(piece_bytes // values.itemsize, flat.size // pieces or flat.size))
    starts = np.linspace(0, flat.size - size, pieces).astype(int)
    shuffle = {"noshuffle": blosc.NOSHUFFLE, "shuffle": blosc.SHUFFLE, "bitshuffle": blosc.BITSHUFFLE}[BLOSC["shuffle"]]
    raw = packed = 0
    for start in starts:
        piece = flat[start:start + size]
        packed += len(blosc.compress(piece, BLOSC["cname"].encode(), BLOSC["clevel"], shuffle))
        raw += piece.nbytes
    return packed / raw


def chunk_plan(var: xr.DataArray) -> tuple[int, ...]:
    """Zarr chunk shape for a variable: 1 along view / α / ROI dims, whole along the others."""
    return tuple(1 if dim in UNIT_CHUNK_DIMS else max(int(n), 1) for dim, n in var.sizes.items())


def read_attrs(path: Path) -> dict[str, Any] | None:
    """The root attrs of a zarr v3 store, read as JSON, or ``None`` when there are none to read."""
    try:
        root = json.loads((Path(path) / "zarr.json").read_text())
    except (OSError, ValueError):
        return None
    attrs = root.get("attributes") if isinstance(root, dict) else None
    return dict(attrs) if isinstance(attrs, dict) else None


def is_complete(path: Path, fingerprint: str | None = None) -> bool:
    """True when lfgraph wrote this store, completely, unchanged since (chunks not re-read), and
    (if given) with this fingerprint."""
    try:
        check_store(path)
    except StoreError:
        return False
    attrs = read_attrs(path)
    if not attrs or not attrs.get(ATTR_COMPLETE):
        return False
    return fingerprint is None or attrs.get(ATTR_FINGERPRINT) == fingerprint


def written_at(path: Path) -> float:
    """When the store at ``path`` was completed (``time.time()``; 0 if unknown)."""
    marker = read_marker(path) or {}
    value = marker.get("written_at")
    return float(value) if isinstance(value, (int, float)) else 0.0


def open_store(path: Path, *, verify: bool = False, chunks: Any = None) -> xr.Dataset:
    """Open a complete lfgraph store lazily (``xarray.open_zarr``), checked first.

    Parameters
    ----------
    verify : bool, keyword-only
        Also recompute every chunk's checksum before opening.
    chunks : keyword-only
        Passed to ``xarray.open_zarr`` (default ``None``: numpy-backed lazy arrays, no Dask;
        ``"auto"`` fails on stores with string coordinates, which Dask cannot size).

    Raises
    ------
    lfgraph.store.integrity.StoreError
        Not a complete lfgraph store, corrupt (naming the chunk) or unsafe to decode.
    """
    check_store(path, chunks=verify)
    attrs = read_attrs(path) or {}
    if not attrs.get(ATTR_COMPLETE):
        raise CorruptStore(path, "not marked complete")
    with _quiet():
        return xr.open_zarr(str(path), chunks=chunks, zarr_format=3, consolidated=True)


def open_input(path: Path) -> xr.Dataset:
    """Open an upstream store for a stage: checked (marker, manifest, metadata allow-list),
    numpy-backed, its size in the attrs.

    Every chunk the stage reads is read once and verified once: arrays of lfgraph's own codec
    pipeline through :class:`lfgraph.store.chunkread.VerifiedChunks` (CRC-32C checked, then
    Blosc-decoded into the output; a mismatch raises :class:`CorruptStore` naming store and
    chunk), any other by zarr's ``crc32c`` codec as it decodes (:func:`locate_corruption` turns
    that codec's error into one naming store and chunk).
    """
    ds = open_store(path, chunks=None)
    # the manifest's sizes and metadata checksums were just checked against the files: no
    # second walk of the store for its arrays' metadata or its size
    manifest = (read_marker(path) or {}).get("files") or {}
    arrays = {rel[: -len("/zarr.json")]: json.loads((Path(path) / rel).read_text())
              for rel in manifest if rel.endswith("/zarr.json")}
    ds = fast_variables(ds, Path(path), {name: meta for name, meta in arrays.items()
                                         if isinstance(meta, dict) and meta.get("node_type") == "array"})
    ds.attrs[ATTR_STORE_BYTES] = sum(entry[0] for entry in manifest.values()) + (Path(path) / MARKER).stat().st_size
    return ds


#: What zarr's crc32c codec says when a chunk's checksum does not match (zarr 3.x).
CODEC_CHECKSUM_ERROR = "Stored and computed checksum do not match"


def locate_corruption(exc: BaseException, stores) -> CorruptStore | None:
    """If ``exc`` is the checksum codec's error, the :class:`CorruptStore` naming which of
    ``stores`` holds the bad chunk (each is re-verified); else ``None``."""
    if not isinstance(exc, ValueError) or CODEC_CHECKSUM_ERROR not in str(exc):
        return None
    for path in stores:
        try:
            check_store(path, chunks=True)
        except CorruptStore as found:
            return found
        except StoreError:
            continue
    return None


def store_bytes(path: Path) -> int:
    """Bytes on disk of a store (all its files)."""
    return sum(f.stat().st_size for f in Path(path).rglob("*") if f.is_file())


def write_store(ds: xr.Dataset, path: Path, *, provenance: dict[str, Any]) -> None:
    """Write ``ds`` to ``path`` atomically, checksummed, and mark it complete (under the node's lock).

    Parameters
    ----------
    ds : xarray.Dataset
        In-memory dataset; attrs must be JSON-serialisable.
    path : pathlib.Path
        Final store path.
    provenance : dict
        Engine attrs (stage, version, params, fingerprint, inputs …) added to the root attrs.

    Raises
    ------
    lfgraph.store.ownership.NotOwned
        Something lfgraph did not write is at ``path``: nothing is written.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with writing(path):
        recover_stale(path)
        check_replaceable(path, "store")
        tmp = sibling(path, "tmp")
        try:
            tmp.mkdir()
            write_marker(tmp, "store", state="writing")
            ds, encoding = prepare_for_zarr(ds)
            ds, raw = _raw_placeholders(ds, encoding)
            with _quiet():
                ds.to_zarr(str(tmp), mode="a", encoding=encoding, consolidated=False, compute=not raw,
                           zarr_format=3)  # without compute, the placeholders' data is not written
                _write_raw(tmp, raw)
                group = zarr.open_group(str(tmp), mode="r+")
                group.attrs.update({**provenance, ATTR_COMPLETE: True})
                zarr.consolidate_metadata(str(tmp))
            write_marker(tmp, "store", format=STORE_FORMAT, write_id=uuid.uuid4().hex,
                         written_at=time.time(), files=store_manifest(tmp))
            check_replaceable(path, "store")
            replace_path(tmp, path)
        except BaseException:
            remove(tmp)
            raise


def prepare_for_zarr(ds: xr.Dataset) -> tuple[xr.Dataset, dict[str, dict]]:
    """A copy of ``ds`` ready for ``to_zarr`` and its encoding (codecs, chunks): the same on disk
    and on object storage (:mod:`lfgraph.store.remote`). Input engine attrs are dropped."""
    ds = ds.copy()
    _check_json_attrs(ds)
    for name in list(ds.data_vars) + list(ds.coords):
        ds[name].encoding = {}
        if ds[name].dtype.kind == "U":  # variable-length strings have a Zarr v3 spec
            ds[name] = ds[name].astype(object)
    encoding = {name: codec_encoding(ds[name].variable) for name in ds.variables}
    for name in ds.data_vars:
        if ds[name].ndim:
            encoding[name]["chunks"] = chunk_plan(ds[name])
    # engine attrs of the inputs never leak into an output: provenance is written afresh
    ds.attrs = {k: v for k, v in ds.attrs.items() if not k.startswith("lfgraph:")}
    return ds, encoding


def _raw_placeholders(ds: xr.Dataset, encoding: dict) -> tuple[xr.Dataset, dict[str, np.ndarray]]:
    """Swap every uncompressed (``bytes → crc32c``) data variable for a dask placeholder, so
    ``to_zarr(compute=False)`` writes its metadata only; returns the values to write."""
    raw = {}
    for name in list(ds.data_vars):
        var = ds[name].variable
        if not var.ndim or len(encoding[name]["compressors"]) != 1 or var.dtype.kind not in "fc":
            continue
        import dask.array as da

        values = np.asarray(var.values)
        raw[name] = values
        # a dask placeholder with no data (dask.array.from_array would copy the values)
        placeholder = da.empty(values.shape, dtype=values.dtype, chunks=encoding[name]["chunks"])
        ds[name] = xr.Variable(var.dims, placeholder, var.attrs)
    return ds, raw


def _write_raw(store: Path, raw: dict[str, np.ndarray]) -> None:
    """The chunks of the uncompressed arrays (:mod:`lfgraph.store.chunkwrite`); one whose metadata is
    not that layout after all is written by zarr."""
    from lfgraph.store.chunkwrite import raw_layout, write_raw_chunks

    for name, values in raw.items():
        if raw_layout(json.loads((store / name / "zarr.json").read_text())):
            write_raw_chunks(store, name, values)
        else:
            zarr.open_array(str(store / name), mode="r+", zarr_format=3)[...] = values


def _check_json_attrs(ds: xr.Dataset) -> None:
    for owner, attrs in [("dataset", ds.attrs)] + [(n, ds[n].attrs) for n in ds.variables]:
        try:
            json.dumps(attrs, default=_reject)
        except TypeError as exc:
            raise TypeError(f"attrs of {owner} are not JSON-serialisable: {exc}") from None


def _reject(obj: Any) -> Any:
    if isinstance(obj, np.generic):
        return obj.item()
    raise TypeError(f"{type(obj).__name__} value {obj!r}")
