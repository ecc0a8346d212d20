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

Temporaries are hidden siblings named ``.{name}.{kind}~{host}~{pid}~{token}``. Every writer
holds the node's write lock (:mod:`lfgraph.core.locks`), so whoever holds it knows the node's
temporaries are a dead writer's: :func:`recover_stale` removes them (only those carrying
lfgraph's marker) and puts back a previous store or side-file folder that was moved aside. A
node's side-file folder is rewritten under :func:`replacing_folder`: a failing stage leaves the
previous side files as they were, and a writer that was killed leaves a ``pending`` mark that
makes the node recompute instead of being reused.
"""

from __future__ import annotations

import contextlib
import glob
import json
import os
import shutil
import socket
import time
import uuid
import warnings
from pathlib import Path
from typing import Any, Iterator

import numpy as np
import xarray as xr
import zarr
from zarr.codecs import BloscCodec, Crc32cCodec

from lfgraph.store.integrity import (CHECKSUM_CODEC, MARKER, STORE_FORMAT, CorruptStore, StoreError, UnsafeStore,
                               check_metadata, check_store, read_marker, store_manifest)
from lfgraph.store.chunkread import fast_variables
from lfgraph.core.locks import try_writing, writing
from lfgraph.store.ownership import check_replaceable, finish_files_folder, write_marker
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
        tmp = _sibling(path, "tmp")
        try:
            tmp.mkdir()
            write_marker(tmp, "store", state="writing")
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
            _remove(tmp)
            raise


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


def replace_path(new: Path, path: Path) -> None:
    """Rename ``new`` onto ``path``; whatever was at ``path`` is removed only once that worked."""
    old = None
    if os.path.lexists(path):
        old = _sibling(path, "old")
        path.rename(old)
    try:
        new.rename(path)
    except BaseException:
        if old is not None:
            old.rename(path)  # the previous complete store goes back in place
        raise
    if old is not None:
        _remove(old)


@contextlib.contextmanager
def replacing_folder(path: Path) -> Iterator[Path]:
    """Let the block write a fresh ``path`` (a node's side files) without losing the old one.

    Under the node's lock, the existing folder (which must be lfgraph's, see
    :func:`lfgraph.store.ownership.check_replaceable`) is moved aside and a fresh one, marked
    ``writing``, is made. If the block raises, what it wrote is removed and the old folder is
    put back; if it succeeds, the files it wrote are listed in the marker (an empty folder is
    removed) and the old folder is removed. While the block runs a ``pending`` mark lies beside
    the folder: a writer that is killed leaves it, and :func:`artifacts_pending` then tells the
    engine not to reuse the node.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    with writing(path):
        recover_stale(path)
        check_replaceable(path, "files")
        for mark in _pending_marks(path):  # a killed writer's mark: this run recomputes the node
            _remove(mark)
        mark = _sibling(path, "pending")
        mark.write_text(json.dumps({"written_by": "lfgraph", "kind": "pending"}))
        old = None
        try:
            if os.path.lexists(path):
                old = _sibling(path, "old")
                path.rename(old)
            path.mkdir()
            write_marker(path, "files", state="writing")
            yield path
            finish_files_folder(path)
        except BaseException:
            _remove(path)
            if old is not None:
                old.rename(path)
            _remove(mark)
            raise
        if old is not None:
            _remove(old)
        _remove(mark)


def artifacts_pending(path: Path) -> bool:
    """True when a writer of the artifact folder ``path`` was interrupted (its mark is left)."""
    return bool(_pending_marks(path))


def recover_stale(path: Path) -> None:
    """Tidy what dead writers left beside ``path``, if no live writer holds its lock.

    Their temporaries (only those lfgraph provably wrote: a folder with lfgraph's marker, an
    empty folder) are removed; a previous store or folder they had moved aside is put back
    when ``path`` is missing (the writer died between the two renames), else removed.
    ``pending`` marks are left to :func:`replacing_folder`. Anything else named like a
    temporary is left alone.
    """
    path = Path(path)
    if not _siblings(path):
        return
    with try_writing(path) as held:
        if not held:  # a live writer of this node: its temporaries are in use
            return
        for entry, kind, _host, _pid in _siblings(path):
            if kind == "pending" or not _lfgraph_temporary(entry):
                continue
            if kind == "old" and not os.path.lexists(path):
                with contextlib.suppress(OSError):
                    entry.rename(path)
                    continue
            _remove(entry)


def _lfgraph_temporary(entry: Path) -> bool:
    """True for a temporary lfgraph provably wrote: a folder with its marker, or an empty folder."""
    if entry.is_symlink() or not entry.is_dir():
        return False
    if read_marker(entry) is not None:
        return True
    return not any(entry.iterdir())


_HOST = socket.gethostname().replace("~", "_") or "localhost"
_KINDS = ("tmp", "old", "pending")


def _sibling(path: Path, kind: str) -> Path:
    return path.with_name(f".{path.name}.{kind}~{_HOST}~{os.getpid()}~{uuid.uuid4().hex[:8]}")


def _siblings(path: Path) -> list[tuple[Path, str, str, int]]:
    out = []
    for entry in Path(path.parent).glob(f".{glob.escape(path.name)}.*~*~*~*"):
        parts = entry.name[len(path.name) + 2:].split("~")
        if len(parts) == 4 and parts[0] in _KINDS and parts[2].isdigit():
            out.append((entry, parts[0], parts[1], int(parts[2])))
    return out


def _pending_marks(path: Path) -> list[Path]:
    """Pending marks lfgraph wrote beside ``path`` (a file holding its JSON)."""
    marks = []
    for entry, kind, _, _ in _siblings(path):
        if kind != "pending" or entry.is_symlink() or not entry.is_file():
            continue
        try:
            doc = json.loads(entry.read_text())
        except (OSError, ValueError):
            continue
        if isinstance(doc, dict) and doc.get("written_by") == "lfgraph":
            marks.append(entry)
    return marks


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path, ignore_errors=True)
    else:
        with contextlib.suppress(OSError):
            path.unlink()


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
