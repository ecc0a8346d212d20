"""Writing the chunks of large uncompressed arrays straight from numpy: each chunk file is the
chunk's bytes and their CRC-32C, as zarr's ``bytes → crc32c`` pipeline writes it.

zarr's own write path (an asyncio event loop, a task per chunk, buffer copies between codecs,
google-crc32c) costs ≈ 8× ``numpy.save`` of the same bytes on a light field. For the layout
:func:`lfgraph.store.stores.codec_encoding` gives large float arrays, :func:`write_raw_chunks` writes
the chunk files itself, in a thread pool (file writes and the hardware CRC-32C release the GIL),
after xarray wrote the arrays' metadata — so the metadata is exactly xarray's and zarr's, and
any zarr reader reads the store. The array's metadata as written is checked first: anything but
little-endian ``bytes → crc32c`` on a regular grid with ``/``-separated keys is left to zarr.
"""

from __future__ import annotations

import itertools
import json
import math
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import crc32c
import numpy as np

# RAW: the codec pipeline this writer writes (and lfgraph.store.chunkread reads straight into the output)
from lfgraph.store.chunkread import IO_THREADS, RAW, codec_names, fill_value, regular_little_endian


def raw_layout(meta: dict) -> bool:
    """Whether zarr v3 array metadata is the layout this module writes."""
    return codec_names(meta) == RAW and regular_little_endian(meta)


def write_raw_chunks(store: Path, name: str, values: np.ndarray, *, threads: int | None = None) -> None:
    """Write every chunk of array ``name`` of ``store`` (its metadata already written) from ``values``.

    Parameters
    ----------
    store : pathlib.Path
        The store folder being written.
    name : str
        The array (its folder holds ``zarr.json``).
    values : numpy.ndarray
        The whole array, of the metadata's shape and data type.
    threads : int, keyword-only, optional
        Writer threads (default one per core).

    Raises
    ------
    ValueError
        The metadata is not :func:`raw_layout`, or ``values`` does not fit it.
    """
    folder = Path(store) / name
    meta = json.loads((folder / "zarr.json").read_text())
    if not raw_layout(meta):
        raise ValueError(f"array {name!r}: not the bytes → crc32c layout")
    shape = tuple(int(n) for n in meta["shape"])
    chunks = tuple(int(n) for n in meta["chunk_grid"]["configuration"]["chunk_shape"])
    dtype = np.dtype(str(meta["data_type"])).newbyteorder("<")
    if values.shape != shape or np.dtype(values.dtype).newbyteorder("<") != dtype:
        raise ValueError(f"array {name!r}: values {values.shape} {values.dtype} do not fit {shape} {dtype}")
    grid = [range(math.ceil(n / c)) for n, c in zip(shape, chunks)]
    fill = meta.get("fill_value")

    def one(index: tuple[int, ...]) -> None:
        block = values[tuple(slice(i * c, (i + 1) * c) for i, c in zip(index, chunks))]
        if block.shape != chunks:  # an edge chunk: zarr stores it whole, padded with the fill value
            full = np.full(chunks, fill_value(fill, dtype), dtype=dtype)
            full[tuple(slice(0, n) for n in block.shape)] = block
            block = full
        data = memoryview(np.ascontiguousarray(block, dtype=dtype).reshape(-1).view(np.uint8))
        path = folder.joinpath("c", *map(str, index))
        path.parent.mkdir(parents=True, exist_ok=True)
        with open(path, "wb", buffering=0) as f:
            written = 0
            while written < len(data):
                written += f.write(data[written:])
            f.write(crc32c.crc32c(data).to_bytes(4, "little"))

    indices = list(itertools.product(*grid))
    workers = threads or IO_THREADS
    if workers < 2 or len(indices) < 2:
        for index in indices:
            one(index)
        return
    with ThreadPoolExecutor(workers, thread_name_prefix="lfgraph-chunkwrite") as pool:
        for future in [pool.submit(one, index) for index in indices]:
            future.result()
