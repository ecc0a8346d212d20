"""Benchmark: the whole full-size capture (``bench_capture.py``'s pipeline) on an S3 workdir vs a local one.

    python benchmarks/bench_capture_s3.py             # 2 interleaved rounds (local, S3, local, S3)
    python benchmarks/bench_capture_s3.py --runs 1

The pipeline is ``bench_capture.py``'s (``source (synthetic-lytro, 7728×5368) → lenslet-decode →
vignetting-correction → distortion-correction → alpha-search → biqa``) with every node stored
(object storage takes no ``persist: false`` yet, so the local baseline stores every node too). The
source of each workdir is rendered once first (not timed, like a capture already in the bucket);
every timed run recomputes the five other nodes in a fresh ``lfgraph run`` subprocess
(synchronous scheduler), the grid database warm in both (the local one in the workdir, the S3
run's in the machine's local cache folder).

The S3 server is moto's standalone server (``ThreadedMotoServer``) on 127.0.0.1 and a free port,
**inside this benchmark's process**: this process does nothing else while a run goes on, so its
CPU time during an S3 run is the server's share (printed). moto is a single-process Python
server keeping every object in memory; a real endpoint has other figures. Prints the median wall
seconds of each, the S3 / local ratio (goal ≤ 1.5×), the server's CPU seconds and the load.
"""

from __future__ import annotations

import argparse
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_capture import NODES, catalog_text, pipeline_text  # noqa: E402
from bench_s3_store import start_s3  # noqa: E402


def lfgraph_run(pipeline: Path, workdir: str) -> float:
    """One ``lfgraph run`` (synchronous scheduler) in a subprocess; its wall seconds."""
    t = time.perf_counter()
    subprocess.run([sys.executable, "-m", "lfgraph", "run", str(pipeline), "--workdir", workdir, "--no-progress",
                    "--scheduler", "synchronous"], check=True, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t


def clear_local(work: Path) -> None:
    for node in NODES:
        for p in (work / "capture-0").glob(f"{node}.*"):
            shutil.rmtree(p) if p.is_dir() else p.unlink()


def clear_s3(url: str) -> None:
    import s3fs

    fs = s3fs.S3FileSystem(skip_instance_cache=True)
    for node in NODES:
        for suffix in (".zarr", ".files"):
            path = f"{url.split('://', 1)[1]}/capture-0/{node}{suffix}"
            if fs.exists(path):
                fs.rm(path, recursive=True)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=2)
    args = ap.parse_args()
    server, bucket = start_s3()
    root = Path(tempfile.mkdtemp(prefix="bench-capture-s3-"))
    try:
        cat = root / "catalog.yaml"
        cat.write_text(catalog_text(1))
        pipe = root / "pipeline.yaml"
        pipe.write_text(pipeline_text(cat, root / "work", ["capture-0"], ""))
        local, remote = str(root / "work"), f"s3://{bucket}/capture"
        print(f"load average {os.getloadavg()[0]:.1f} on {os.cpu_count()} CPUs before (figures under load are noisy)")
        for where in (local, remote):  # sources rendered, numba caches and grid databases warm
            print(f"first run {where}: {lfgraph_run(pipe, where):.1f} s", flush=True)
        walls = {"local": [], "s3": []}
        server_cpu = []
        for _ in range(args.runs):  # interleaved
            clear_local(root / "work")
            walls["local"].append(lfgraph_run(pipe, local))
            clear_s3(remote)
            cpu = time.process_time()
            walls["s3"].append(lfgraph_run(pipe, remote))
            server_cpu.append(time.process_time() - cpu)
            print(f"round: local {walls['local'][-1]:.1f} s, S3 {walls['s3'][-1]:.1f} s "
                  f"(server CPU {server_cpu[-1]:.1f} s), load {os.getloadavg()[0]:.1f}", flush=True)
        lo, s3 = statistics.median(walls["local"]), statistics.median(walls["s3"])
        cpu = statistics.median(server_cpu)
        print(f"median wall: local {lo:.1f} s, S3 {s3:.1f} s; S3 / local {s3 / lo:.2f}x (goal <= 1.5x)")
        print(f"moto server CPU during an S3 run: {cpu:.1f} s ({100 * cpu / s3:.0f} % of its wall); "
              f"S3 / local without it (if the server cost nothing): {(s3 - cpu) / lo:.2f}x")
        print(f"load average {os.getloadavg()[0]:.1f} after")
    finally:
        server.stop()
        shutil.rmtree(root, ignore_errors=True)


if __name__ == "__main__":
    main()
