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
  Blosc-decoded into the output (``lfgraph.store.chunkread``).

The rows are interleaved (each round times every row once, in turn), so a change of the
machine's load hits all of them alike. Prints each median, its ratio to ``numpy.load`` and the
median of the per-round ratios, with the process CPU time per call. The speed issue's target is
the last row's ratio ≤ 2.
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr


def _interleaved(rows: dict, runs: int) -> tuple[dict, dict]:
    """Per row, the wall and process-CPU seconds of each round (every row once per round)."""
    wall = {name: [] for name in rows}
    cpu = {name: [] for name in rows}
    for _ in range(runs):
        for name, fn in rows.items():
            start, c0 = time.perf_counter(), time.process_time()
            fn()
            wall[name].append(time.perf_counter() - start)
            cpu[name].append(time.process_time() - c0)
    return wall, cpu


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--runs", type=int, default=7)
    parser.add_argument("--shape", type=int, nargs=5, default=[13, 13, 217, 313, 3])
    args = parser.parse_args()

    from lfgraph.store.integrity import check_store
    from lfgraph.model import make_light_field
    from lfgraph.store.stores import open_input, write_store

    rng = np.random.default_rng(0)
    data = rng.random(tuple(args.shape), dtype=np.float32)
    with tempfile.TemporaryDirectory(prefix="bench-verify-") as tmp:
        store = Path(tmp) / "cap" / "lf.zarr"
        write_store(make_light_field(data), store, provenance={})
        from lfgraph.store.stores import chunk_plan, codec_encoding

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
        wall, cpu = _interleaved(rows, args.runs)
    import os

    base_name = "numpy.load (baseline)"
    base = statistics.median(wall[base_name])
    print(f"light field {tuple(args.shape)} float32, {data.nbytes / 1e6:.0f} MB; medians of {args.runs} "
          f"interleaved rounds; load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs")
    for name in rows:
        seconds = statistics.median(wall[name])
        per_round = statistics.median(w / b for w, b in zip(wall[name], wall[base_name]))
        print(f"  {name:32s} {seconds * 1000:8.1f} ms   {seconds / base:5.2f}× numpy.load "
              f"(per round {per_round:4.2f}×)   CPU {statistics.median(cpu[name]) * 1000:6.1f} ms")


if __name__ == "__main__":
    main()
