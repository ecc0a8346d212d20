"""Benchmark: what verifying a store costs, against numpy.load of the same bytes.

    python benchmarks/bench_store_verify.py [--runs 5] [--shape 13 13 217 313 3]

Writes one light field (float32, default 13×13×217×313×3 ≈ 138 MB, random so zstd cannot
shrink it) as an lfgraph store (``write_store``: ``codec_encoding()``, ending in crc32c, one
chunk per view), with the same codecs minus the checksum, and as a ``.npy`` file, then times (medians over the runs, files warm in the page cache):

* ``numpy.load`` of the ``.npy`` (the baseline);
* ``check_store(chunks=True)``: manifest + every chunk's CRC-32C in one pass (what a reuse
  decision and ``lfgraph inspect --verify`` cost);
* ``open_zarr`` + ``.values`` of the copy without the checksum codec (what a read costs
  without checksums);
* ``open_input`` + ``.values``: what a stage pays for an input — the store checked
  (marker, manifest, metadata), then every chunk read once, its CRC-32C checked and
  Blosc-decoded into the output (``lfgraph.chunkread``).

Prints each median and its ratio to ``numpy.load``. The speed issue's target is the last
ratio ≤ 2.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr


def _median(fn, runs: int) -> float:
    times = []
    for _ in range(runs):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return statistics.median(times)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=5)
    parser.add_argument("--shape", type=int, nargs=5, default=[13, 13, 217, 313, 3])
    args = parser.parse_args()

    from lfgraph.integrity import check_store
    from lfgraph.model import make_light_field
    from lfgraph.store import open_input, write_store

    rng = np.random.default_rng(0)
    data = rng.random(tuple(args.shape), dtype=np.float32)
    with tempfile.TemporaryDirectory(prefix="bench-verify-") as tmp:
        store = Path(tmp) / "cap" / "lf.zarr"
        write_store(make_light_field(data), store, provenance={})
        from lfgraph.store import chunk_plan, codec_encoding

        plain = Path(tmp) / "plain.zarr"  # lfgraph's codecs without the final crc32c
        ds = make_light_field(data)
        encoding = codec_encoding()
        encoding["compressors"] = tuple(encoding["compressors"])[:-1]
        ds.to_zarr(plain, encoding={"lf": {**encoding, "chunks": chunk_plan(ds["lf"])}}, zarr_format=3,
                   consolidated=True)
        npy = Path(tmp) / "lf.npy"
        np.save(npy, data)
        rows = {
            "numpy.load (baseline)": lambda: np.load(npy),
            "check_store(chunks=True)": lambda: check_store(store, chunks=True),
            "open_zarr .values, no checksum": lambda: xr.open_zarr(plain, chunks=None)["lf"].values,
            "open_input .values, verified": lambda: open_input(store)["lf"].values,
        }
        for fn in rows.values():  # warm the page cache and imports
            fn()
        medians = {name: _median(fn, args.runs) for name, fn in rows.items()}
    base = medians["numpy.load (baseline)"]
    print(f"light field {tuple(args.shape)} float32, {data.nbytes / 1e6:.0f} MB; medians of {args.runs} runs")
    for name, seconds in medians.items():
        print(f"  {name:32s} {seconds * 1000:8.1f} ms   {seconds / base:5.2f}× numpy.load")


if __name__ == "__main__":
    main()
