"""Benchmark: the cost of storing a full-size light field, by codec, level and chunk shape.

    python benchmarks/bench_store.py            # 13×13×434×625×3 float32 (551 MB), 3 runs each
    python benchmarks/bench_store.py --quick    # 5×5 views

The light field is the synthetic Illum camera's ideal light field with sensor-like noise
(σ = 0.004, a decoded capture's grain; noise-free data compress unrealistically well), as the
vignetting node writes it. For each codec it writes a zarr v3 store through xarray as lfgraph
does (one chunk per view unless stated, crc32c appended to every chunk, the checksum the store
verifies on read) and reads it back into numpy (``xarray.open_zarr(..., chunks=None).values``,
what a stage does; the checksum is verified by the codec on every chunk). Baseline, measured in
the same run: ``numpy.save`` / ``numpy.load`` of the same bytes. Prints median write / read
seconds, MB on disk and the read time / ``numpy.load`` ratio. zarr's chunk-level concurrency is
its default (``async.concurrency``); Blosc runs on all cores.

``--lfgraph`` times instead what a stage pays: ``lfgraph.store.stores.write_store`` and
``open_input(...).values`` (manifest, checksums, the one-pass reader) for the two layouts
lfgraph can write a light field in — Blosc LZ4 + shuffle, and uncompressed (``bytes → crc32c``,
what ``codec_encoding`` gives large float arrays) — interleaved with ``numpy.save`` /
``numpy.load`` of the same bytes, with process CPU seconds.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
import xarray as xr
import zarr
from zarr.codecs import BloscCodec, Crc32cCodec, ZstdCodec


def light_field(n_views: int) -> np.ndarray:
    from lfgraph_plugins.synthetic_camera.ideal import ideal_light_field
    from lfgraph_plugins.synthetic_camera.params import CameraParams, DecodeGrid, SceneParams

    cam = CameraParams(decode=DecodeGrid(n_views=15))
    lf = ideal_light_field(cam, SceneParams())
    c = (15 - n_views) // 2
    lf = np.ascontiguousarray(lf[c:c + n_views, c:c + n_views, :434, :625])
    rng = np.random.default_rng(0)
    for view in lf.reshape(-1, *lf.shape[2:]):
        view += rng.normal(0, 0.004, view.shape).astype(np.float32)
    return lf


CODECS = {
    "none + crc32c": (Crc32cCodec(),),
    "zstd 0 (=3) + crc32c (today)": (ZstdCodec(level=0), Crc32cCodec()),
    "zstd 1 + crc32c": (ZstdCodec(level=1), Crc32cCodec()),
    "zstd -1 (fast) + crc32c": (ZstdCodec(level=-1), Crc32cCodec()),
    "blosc lz4 5 shuffle + crc32c": (BloscCodec(cname="lz4", clevel=5, shuffle="shuffle", typesize=4), Crc32cCodec()),
    "blosc zstd 1 shuffle + crc32c": (BloscCodec(cname="zstd", clevel=1, shuffle="shuffle", typesize=4), Crc32cCodec()),
    "blosc lz4 5 bitshuffle + crc32c": (BloscCodec(cname="lz4", clevel=5, shuffle="bitshuffle", typesize=4),
                                        Crc32cCodec()),
}


def timed(fn, runs):
    out = []
    for _ in range(runs):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return statistics.median(out)


def size_mb(path: Path) -> float:
    return sum(f.stat().st_size for f in path.rglob("*") if f.is_file()) / 1e6


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--runs", type=int, default=3)
    ap.add_argument("--lfgraph", action="store_true", help="lfgraph's write_store / open_input, both layouts")
    args = ap.parse_args()
    if args.lfgraph:
        lfgraph_layouts(5 if args.quick else 13, args.runs)
        return
    n = 5 if args.quick else 13
    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (figures under load are noisy)")
    lf = light_field(n)
    ds = xr.Dataset({"lf": (("u", "v", "y", "x", "channel"), lf)})
    root = Path(tempfile.mkdtemp(prefix="bench-store-"))
    try:
        npy = root / "lf.npy"
        w_np = timed(lambda: np.save(npy, lf), args.runs)
        r_np = timed(lambda: np.load(npy), args.runs)
        print(f"light field {lf.shape} float32, {lf.nbytes / 1e6:.0f} MB")
        print(f"numpy.save {w_np:.2f} s, numpy.load {r_np:.2f} s (baseline)")
        print(f"{'codec':<36}{'chunk':>10}{'write s':>9}{'read s':>8}{'MB':>7}{'read/np.load':>14}")
        cases = [(name, codecs, (1, 1) + lf.shape[2:]) for name, codecs in CODECS.items()]
        cases.append(("blosc lz4 5 shuffle + crc32c", CODECS["blosc lz4 5 shuffle + crc32c"], (1, n) + lf.shape[2:]))
        for name, codecs, chunks in cases:
            path = root / "s.zarr"

            def write():
                shutil.rmtree(path, ignore_errors=True)
                ds.to_zarr(path, mode="w", encoding={"lf": {"chunks": chunks, "compressors": codecs}},
                           consolidated=False, zarr_format=3)

            def read():
                xr.open_zarr(path, chunks=None, consolidated=False)["lf"].values

            w = timed(write, args.runs)
            r = timed(read, args.runs)
            assert np.array_equal(xr.open_zarr(path, chunks=None, consolidated=False)["lf"].values, lf)
            label = "view" if chunks[1] == 1 else "view row"
            print(f"{name:<36}{label:>10}{w:9.2f}{r:8.2f}{size_mb(path):7.0f}{r / r_np:14.2f}")
    finally:
        shutil.rmtree(root, ignore_errors=True)
    print(f"zarr {zarr.__version__}; async.concurrency {zarr.config.get('async.concurrency')}")


def lfgraph_layouts(n: int, runs: int) -> None:
    import lfgraph.store.stores as store
    from lfgraph.model import make_light_field
    from lfgraph.store.stores import open_input, write_store

    print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs (figures under load are noisy)")
    lf = light_field(n)
    ds = make_light_field(lf)
    root = Path(tempfile.mkdtemp(prefix="bench-store-"))
    layouts = {"Blosc LZ4 5 shuffle": 1 << 62, "uncompressed (bytes → crc32c)": 0}  # RAW_FLOAT_BYTES
    saved = store.RAW_FLOAT_BYTES
    try:
        npy = root / "lf.npy"
        rows = {"numpy.save / load": (lambda: np.save(npy, lf), lambda: np.load(npy))}
        for name, threshold in layouts.items():
            path = root / name.split()[0] / "lf.zarr"

            def write(path=path, threshold=threshold):
                store.RAW_FLOAT_BYTES = threshold
                write_store(ds, path, provenance={})

            rows[name] = (write, lambda path=path: open_input(path)["lf"].values)
        times = {name: {"write": [], "read": [], "write_cpu": [], "read_cpu": []} for name in rows}
        for what in ("write", "read"):  # all writes, then (dirty pages flushed) all reads
            if what == "read":
                os.sync()
                for _, read in rows.values():  # every file read once: all in the page cache alike
                    read()
            for _ in range(runs):  # interleaved: every layout once per round
                for name, fns in rows.items():
                    t, c = time.perf_counter(), time.process_time()
                    fns[0 if what == "write" else 1]()
                    times[name][what].append(time.perf_counter() - t)
                    times[name][what + "_cpu"].append(time.process_time() - c)
        for name, threshold in layouts.items():
            assert np.array_equal(open_input(root / name.split()[0] / "lf.zarr")["lf"].values, lf)
        med = {name: {k: statistics.median(v) for k, v in t.items()} for name, t in times.items()}
        base = med["numpy.save / load"]
        print(f"light field {lf.shape} float32, {lf.nbytes / 1e6:.0f} MB; medians of {runs} interleaved rounds")
        print(f"{'layout':<32}{'write s':>9}{'CPU':>7}{'read s':>8}{'CPU':>7}{'MB':>7}{'read/np.load':>14}{'CPU ratio':>11}")
        for name, m in med.items():
            path = npy if name.startswith("numpy") else root / name.split()[0] / "lf.zarr"
            mb = npy.stat().st_size / 1e6 if name.startswith("numpy") else size_mb(path)
            print(f"{name:<32}{m['write']:9.2f}{m['write_cpu']:7.2f}{m['read']:8.2f}{m['read_cpu']:7.2f}{mb:7.0f}"
                  f"{m['read'] / base['read']:14.2f}{m['read_cpu'] / base['read_cpu']:11.2f}")
    finally:
        store.RAW_FLOAT_BYTES = saved
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
