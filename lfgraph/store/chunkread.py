"""Reading a stage's input chunks in one verified pass: each chunk file read once, its CRC-32C
checked, Blosc-decoded straight into the output array.

zarr's own read path (asyncio event loop, a thread per chunk, buffer copies between codecs)
costs several times ``numpy.load`` of the same bytes (``benchmarks/bench_store_verify.py``).
For the one pipeline lfgraph writes (:func:`lfgraph.store.stores.codec_encoding`: little-endian
``bytes`` → ``blosc`` → ``crc32c``, regular chunk grid, ``/``-separated chunk keys),
:func:`fast_variables` swaps each lazily opened array's backend for :class:`VerifiedChunks`,
which stays lazy (a stage reading one view reads one chunk) and verifies each chunk it reads
exactly once, raising :class:`lfgraph.store.integrity.CorruptStore` naming store, array and chunk.
Any other layout keeps zarr's path (its ``crc32c`` codec verifies as it decodes).

The chunks of one read are read, checked and decoded by a small thread pool (one thread per
core: file reads, the hardware CRC-32C of the ``crc32c`` package and Blosc decoding all release
the GIL), each thread into a compressed-bytes buffer of its own that is reused from chunk to
chunk (no fresh allocation — and page faults — per chunk), each whole chunk decoded straight into
its place in the output.
"""

from __future__ import annotations

import itertools
import math
import os
import threading
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any

import crc32c
import numpy as np
import xarray as xr
from numcodecs import blosc
from xarray.backends import BackendArray
from xarray.core import indexing

from lfgraph.core.profiling import timed
from lfgraph.store.integrity import CorruptStore

#: encoding keys whose CF decoding this reader does not reproduce (their variables keep zarr's path).
_CF_KEYS = ("scale_factor", "add_offset", "units", "calendar", "missing_value")


class VerifiedChunks(BackendArray):
    """A lazily indexed zarr v3 array of lfgraph's codec pipeline, read chunk by chunk, each
    chunk's trailing CRC-32C checked before it is Blosc-decoded."""

    def __init__(self, store: Path, name: str, meta: dict, *, dtype: np.dtype):
        self.store, self.name = Path(store), name
        #: ``bytes → crc32c`` without compression: a chunk file is the chunk's bytes, then the CRC
        self.raw = codec_names(meta) == RAW
        self.shape = tuple(int(n) for n in meta["shape"])
        self.dtype = np.dtype(dtype)
        self.chunk_shape = tuple(int(n) for n in meta["chunk_grid"]["configuration"]["chunk_shape"])
        self.fill_value = fill_value(meta.get("fill_value"), self.dtype)

    def __getitem__(self, key: indexing.ExplicitIndexer) -> np.ndarray:
        return indexing.explicit_indexing_adapter(key, self.shape, indexing.IndexingSupport.BASIC,
                                                  self._read)

    def _read(self, key: tuple) -> np.ndarray:
        with timed("read"):  # the node's read time (lfgraph.core.profiling)
            return self._read_untimed(key)

    def _read_untimed(self, key: tuple) -> np.ndarray:
        ranges, squeeze = [], []
        for axis, (k, n) in enumerate(zip(key, self.shape)):
            if isinstance(k, (int, np.integer)):
                k = slice(int(k), int(k) + 1)
                squeeze.append(axis)
            start, stop, step = k.indices(n)
            ranges.append((start, max(stop, start), step))
        out = np.empty(tuple(len(range(*r)) for r in ranges), dtype=self.dtype)
        if out.size:
            self._fill(out, ranges)
        return out.reshape(tuple(s for a, s in enumerate(out.shape) if a not in squeeze))

    def _fill(self, out: np.ndarray, ranges: list[tuple[int, int, int]]) -> None:
        per_axis = []
        for (start, stop, step), c in zip(ranges, self.chunk_shape):
            last = start + (len(range(start, stop, step)) - 1) * step
            per_axis.append(range(start // c, last // c + 1))
        jobs = []
        for index in itertools.product(*per_axis):
            src, dst = [], []
            for (start, stop, step), c, i in zip(ranges, self.chunk_shape, index):
                lo, hi = i * c, (i + 1) * c  # this chunk's span along the axis
                first = start if start >= lo else start + math.ceil((lo - start) / step) * step
                end = min(stop, hi)
                if first >= end:
                    break
                src.append(slice(first - lo, end - lo, step))
                dst.append(slice((first - start) // step, (first - start) // step + len(range(first, end, step))))
            else:
                jobs.append((index, tuple(src), tuple(dst)))
        if len(jobs) < 2 or IO_THREADS < 2:
            for job in jobs:
                self._chunk_into(out, *job)
            return
        # every job writes its own part of `out`; the first error (a corrupt chunk) is raised
        for future in [_pool().submit(self._chunk_into, out, *job) for job in jobs]:
            future.result()

    def _chunk_into(self, out: np.ndarray, index: tuple[int, ...], src: tuple, dst: tuple) -> None:
        key = "/".join(["c", *map(str, index)])
        dst = (*dst, Ellipsis)  # out[...] of a 0-d array is a view (out[()] a copy the chunk would be lost in)
        whole = all(s == slice(0, c, 1) for s, c in zip(src, self.chunk_shape))
        if self.raw and whole and out[dst].flags.c_contiguous:
            self._raw_into(out[dst], key)
            return
        view = _read_chunk(self.store / self.name / key)
        if view is None:  # never written (all fill value); the manifest vouches for it
            out[dst] = self.fill_value
            return
        if len(view) < 4 or crc32c.crc32c(view[:-4]) != int.from_bytes(view[-4:], "little"):
            raise CorruptStore(self.store, f"array {self.name!r} chunk {key}: checksum mismatch; "
                                           "the chunk is corrupt")
        if self.raw:
            if len(view) != 4 + math.prod(self.chunk_shape) * self.dtype.itemsize:
                raise CorruptStore(self.store, f"array {self.name!r} chunk {key}: {len(view)} bytes, not "
                                               "one chunk and its checksum")
            out[dst] = np.frombuffer(view[:-4], dtype=self.dtype).reshape(self.chunk_shape)[src]
            return
        target = out[dst]
        if whole and target.flags.c_contiguous:
            blosc.decompress(view[:-4], target)  # straight into the output, no copy
            return
        chunk = np.empty(self.chunk_shape, dtype=self.dtype)
        blosc.decompress(view[:-4], chunk)
        out[dst] = chunk[src]

    def _raw_into(self, target: np.ndarray, key: str) -> None:
        """An uncompressed chunk read straight into its place in the output (one copy, from the
        page cache), then its checksum computed there and compared with the file's last 4 bytes."""
        path = self.store / self.name / key
        dest = memoryview(target.reshape(-1).view(np.uint8))
        try:
            f = open(path, "rb", buffering=0)
        except FileNotFoundError:  # never written (all fill value); the manifest vouches for it
            target[...] = self.fill_value
            return
        with f:
            size = os.fstat(f.fileno()).st_size
            if size != len(dest) + 4:
                raise CorruptStore(self.store, f"array {self.name!r} chunk {key}: {size} bytes, not one "
                                               "chunk and its checksum")
            got = 0
            while got < len(dest):
                n = f.readinto(dest[got:])
                if not n:
                    break
                got += n
            stored = f.read(4)
        if got != len(dest) or len(stored) != 4 or crc32c.crc32c(dest) != int.from_bytes(stored, "little"):
            raise CorruptStore(self.store, f"array {self.name!r} chunk {key}: checksum mismatch; "
                                           "the chunk is corrupt")


#: Threads reading (and :mod:`lfgraph.store.chunkwrite` writing) one array's chunks (one per core, at most 8).
IO_THREADS = max(1, min(8, os.cpu_count() or 1))
#: A thread keeps its buffer for the next chunk up to this size (bigger chunks get their own).
_KEEP_BUFFER = 64 << 20
_local = threading.local()
_pool_lock = threading.Lock()
_executor: ThreadPoolExecutor | None = None
_executor_pid = 0


def _pool() -> ThreadPoolExecutor:
    """The reader threads (made on first use, anew in a forked child)."""
    global _executor, _executor_pid
    with _pool_lock:
        if _executor is None or _executor_pid != os.getpid():
            _executor = ThreadPoolExecutor(IO_THREADS, thread_name_prefix="lfgraph-chunkread")
            _executor_pid = os.getpid()
        return _executor


def _read_chunk(path: Path) -> memoryview | None:
    """The bytes of one chunk file in this thread's reused buffer (``None``: no such file)."""
    try:
        with open(path, "rb", buffering=0) as f:
            size = os.fstat(f.fileno()).st_size
            buf = getattr(_local, "buf", None)
            if buf is None or len(buf) < size:
                buf = bytearray(size)
                if size <= _KEEP_BUFFER:
                    _local.buf = buf
            view = memoryview(buf)[:size]
            got = 0
            while got < size:  # a regular file reads whole; loop in case it is short
                n = f.readinto(view[got:])
                if not n:
                    break
                got += n
            return view[:got]
    except FileNotFoundError:
        return None


def fast_variables(ds: xr.Dataset, store: Path, arrays: dict[str, dict]) -> xr.Dataset:
    """``ds`` (opened lazily from ``store``) with every non-index variable whose array uses
    lfgraph's own pipeline read through :class:`VerifiedChunks`; ``arrays`` is the checked
    metadata (:func:`lfgraph.store.integrity.check_metadata`)."""
    swaps = {}
    for name, var in ds.variables.items():
        meta = arrays.get(str(name))
        if name in ds.indexes or meta is None or not _plain_pipeline(meta, var):
            continue
        data = indexing.LazilyIndexedArray(VerifiedChunks(store, str(name), meta, dtype=var.dtype))
        swaps[name] = xr.Variable(var.dims, data, var.attrs, var.encoding)
    return ds.assign(swaps) if swaps else ds


#: The two codec pipelines lfgraph writes (:func:`lfgraph.store.stores.codec_encoding`).
BLOSC_CRC = ["bytes", "blosc", "crc32c"]
RAW = ["bytes", "crc32c"]


def codec_names(meta: dict) -> list:
    """The names of a zarr v3 array's codecs, in order."""
    return [c.get("name") if isinstance(c, dict) else c for c in meta.get("codecs") or []]


def regular_little_endian(meta: dict) -> bool:
    """Whether zarr v3 array metadata stores little-endian bytes on a regular chunk grid with
    ``/``-separated default chunk keys (the layout this module and :mod:`lfgraph.store.chunkwrite` handle)."""
    codecs = [c if isinstance(c, dict) else {"name": c} for c in meta.get("codecs") or []]
    endian = (codecs[0].get("configuration") or {}).get("endian", "little") if codecs else None
    grid = meta.get("chunk_grid") or {}
    keys = meta.get("chunk_key_encoding") or {}
    return (endian == "little" and grid.get("name") == "regular" and keys.get("name") == "default"
            and (keys.get("configuration") or {}).get("separator", "/") == "/")


def _plain_pipeline(meta: dict, var: xr.Variable) -> bool:
    if codec_names(meta) not in (BLOSC_CRC, RAW) or not regular_little_endian(meta):
        return False
    try:
        raw = np.dtype(str(meta.get("data_type")))
    except TypeError:
        return False
    if var.dtype.kind not in "biufc" or raw != var.dtype or any(k in var.encoding or k in var.attrs for k in _CF_KEYS):
        return False
    fill = var.encoding.get("_FillValue")
    return fill is None or (var.dtype.kind in "fc" and bool(np.isnan(fill)))


def fill_value(value: Any, dtype: np.dtype) -> Any:
    """An array's fill value from its zarr v3 metadata (``"NaN"``, ``"Infinity"``, … as numbers; 0 when unset)."""
    if isinstance(value, str):
        return {"NaN": np.nan, "Infinity": np.inf, "-Infinity": -np.inf}.get(value, 0)
    return 0 if value is None else value
