"""Benchmark: a full-size decoded light field written and read on S3 (loopback) vs the local disk.

    python benchmarks/bench_s3_store.py             # 13×13×434×625×3 float32 (551 MB, the decoded
                                                    # light field after select-views), 3 rounds
    python benchmarks/bench_s3_store.py --views 5   # a quick look (81 MB)

The S3 server is moto's standalone server (``moto[server]``) on 127.0.0.1 and a free port, the
server the tests use; the client is s3fs through zarr's ``FsspecStore``
(:func:`lfgraph.store.remote.write_remote_store` / ``open_remote_store(...).values``, every chunk
checksum verified by the codec on read). The baseline, measured in the same run and interleaved
(local, S3, local, S3 …): :func:`lfgraph.store.stores.write_store` /
``open_input(...).values`` on a temporary folder of the local disk. Prints median seconds and
the S3 / local ratio for write and read, and the machine load (``os.getloadavg``).

moto keeps objects in the server process's memory and is a Python (Werkzeug) server: this
measures lfgraph's object-store path against a slow, single-process S3, not a real endpoint.
"""

from __future__ import annotations

import argparse
import os
import shutil
import socket
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np


def light_field(n_views: int) -> np.ndarray:
    """A noisy, full-size float32 light field (noise-free data compress unrealistically well)."""
    rng = np.random.default_rng(0)
    lf = np.empty((n_views, n_views, 434, 625, 3), np.float32)
    for view in lf.reshape(-1, 434, 625, 3):
        view[...] = rng.random((434, 625, 3), dtype=np.float32)
    return lf


def start_s3() -> tuple[object, str]:
    """moto's S3 server on loopback, the AWS_* environment pointing at it, and a bucket."""
    import boto3
    from moto.server import ThreadedMotoServer

    with socket.socket() as sock:
        sock.bind(("127.0.0.1", 0))
        port = sock.getsockname()[1]
    server = ThreadedMotoServer(ip_address="127.0.0.1", port=port, verbose=False)
    server.start()
    os.environ.update(AWS_ENDPOINT_URL=f"http://127.0.0.1:{port}", AWS_ACCESS_KEY_ID="bench",
                      AWS_SECRET_ACCESS_KEY="bench", AWS_DEFAULT_REGION="us-east-1")
    boto3.client("s3").create_bucket(Bucket="bench")
    return server, "bench"


def timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--views", type=int, default=13)
    ap.add_argument("--rounds", type=int, default=3)
    args = ap.parse_args()

    from lfgraph.model import make_light_field
    from lfgraph.store.objectfs import RemoteLocation, connect
    from lfgraph.store.remote import open_remote_store, write_remote_store
    from lfgraph.store.stores import open_input, write_store

    ds = make_light_field(light_field(args.views))
    print(f"light field {tuple(ds['lf'].shape)} float32, {ds['lf'].nbytes / 1e6:.0f} MB; "
          f"load {os.getloadavg()[0]:.1f} at start")
    server, bucket = start_s3()
    times: dict[str, list[float]] = {k: [] for k in ("local write", "local read", "s3 write", "s3 read")}
    prov = {"lfgraph:fingerprint": "bench"}
    try:
        for r in range(args.rounds):
            tmp = Path(tempfile.mkdtemp(prefix="bench-s3-local-"))
            try:
                times["local write"].append(timed(lambda: write_store(ds, tmp / "lf.zarr", provenance=prov)))
                times["local read"].append(timed(lambda: open_input(tmp / "lf.zarr")["lf"].values))
            finally:
                shutil.rmtree(tmp, ignore_errors=True)
            loc = RemoteLocation(f"s3://{bucket}/round{r}/lf.zarr")
            times["s3 write"].append(timed(lambda: write_remote_store(ds, loc, provenance=prov)))
            times["s3 read"].append(timed(lambda: open_remote_store(loc)["lf"].values))
            got = open_remote_store(loc)["lf"].values
            assert np.array_equal(got, ds["lf"].values), "S3 round trip differs"
            del got
            connect(loc).rm(loc.path, recursive=True)  # moto holds objects in memory
            print(f"round {r + 1}: " + ", ".join(f"{k} {v[-1]:.2f} s" for k, v in times.items()), flush=True)
    finally:
        server.stop()
    med = {k: statistics.median(v) for k, v in times.items()}
    print(f"\nmedians of {args.rounds} interleaved rounds (load {os.getloadavg()[0]:.1f} at end):")
    print("| step | local disk (s) | S3 on loopback, moto (s) | S3 / local |")
    print("|---|---|---|---|")
    for step in ("write", "read"):
        loc_s, s3_s = med[f"local {step}"], med[f"s3 {step}"]
        print(f"| {step} | {loc_s:.2f} | {s3_s:.2f} | {s3_s / loc_s:.1f}× |")


if __name__ == "__main__":
    main()
