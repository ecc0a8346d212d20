"""Benchmark: memory that does not grow with the batch, and compiling the graph of 1000 captures.

    python benchmarks/bench_batch_memory.py [--sizes 4 16] [--compile 1000] [--views 7] [--size 160 240]
                                            [--only memory|compile]

For each scheduler — ``processes`` (dask's local process pool, 2 workers) and a dask.distributed
``LocalCluster`` with 2 worker processes — the same pipeline (synthetic-scene → focal-stack,
alpha-search → biqa) runs on 4 and then on 16 synthetic captures, each configuration in a fresh
subprocess. Printed: the peak RSS (Linux ``VmHWM``, the kernel's high-water mark) of the client
process and of each worker process, and the 16-capture / 4-capture ratio of the client's and of
the largest worker's peak (the issue's bound: ≤ 1.2). Then a catalog of 1000 captures is
compiled and its Dask graph built, in a fresh subprocess: wall time and peak RSS are printed
(bounds: ≤ 10 s, ≤ 1 GB).

Worker peaks: LocalCluster workers report their own ``VmHWM`` at the end (``client.run``);
the process pool's workers are polled every 20 ms through ``/proc/<pid>/status`` (``VmHWM`` only
grows, so the last reading before a worker exits is its peak, less any growth in its final 20 ms).
The machine is shared: figures measured under load by other jobs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import threading
import time
import warnings
from pathlib import Path


def vmhwm_mib(pid: int | str = "self") -> float:
    """Peak resident set (``VmHWM``) of a process in MiB, or NaN when it is gone."""
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmHWM:"):
                return int(line.split()[1]) / 1024.0
    except OSError:
        pass
    return float("nan")


def write_project(folder: Path, n: int, *, views: int, size: tuple[int, int]) -> Path:
    """A catalog of ``n`` synthetic scenes and the pipeline over them; returns the pipeline."""
    lines = ["sources:"]
    for i in range(n):
        lines += [f"  scene-{i:04d}:", "    driver: synthetic-scene",
                  f"    args: {{seed: {i}, views: {views}, size: [{size[0]}, {size[1]}]}}"]
    (folder / "catalog.yaml").write_text("\n".join(lines) + "\n")
    pipeline = folder / "pipeline.yaml"
    pipeline.write_text(
        "catalog: catalog.yaml\nworkdir: work\nstages:\n"
        "  stack:\n    plugin: focal-stack\n    inputs: {lf: source}\n"
        "    params: {alpha: {start: -2, stop: 2, step: 0.21}}\n"
        "  search:\n    plugin: alpha-search\n    inputs: {lf: source}\n"
        "    params: {alpha: {start: -2, stop: 2, step: 0.21}}\n"
        "  biqa:\n    plugin: biqa\n    inputs: {images: search}\n")
    return pipeline


def _registry():
    from lfgraph.plugins.loading import load_plugins

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return load_plugins().registry


class _ChildPeaks:
    """Poll the VmHWM of this process's descendants (the process pool's workers)."""

    def __init__(self, every: float = 0.02):
        import psutil

        self.me, self.every, self.peaks = psutil.Process(), every, {}
        self.stop = threading.Event()
        self.thread = threading.Thread(target=self._poll, daemon=True)
        self.thread.start()

    def _poll(self):
        while not self.stop.is_set():
            for child in self.me.children(recursive=True):
                value = vmhwm_mib(child.pid)
                if value == value:  # not NaN
                    self.peaks[child.pid] = max(self.peaks.get(child.pid, 0.0), value)
            time.sleep(self.every)

    def close(self) -> dict:
        self.stop.set()
        self.thread.join()
        return self.peaks


def child_run(scheduler: str, n: int, views: int, size: tuple[int, int]) -> dict:
    """Run the pipeline on ``n`` captures; return peaks (MiB) of client and workers."""
    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.run.execute import run_plan
    from lfgraph.run.outcomes import COMPUTED

    with tempfile.TemporaryDirectory() as tmp:
        pipeline = write_project(Path(tmp), n, views=views, size=size)
        plan = compile_pipeline(pipeline, _registry())
        if scheduler == "processes":
            poll = _ChildPeaks()
            results = run_plan(plan, scheduler="processes", workers=2, progress=False)
            workers = sorted(poll.close().values(), reverse=True)
        else:
            from distributed import Client, LocalCluster

            with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                              dashboard_address=None) as cluster, Client(cluster) as client:
                results = run_plan(plan, scheduler=cluster.scheduler_address, progress=False)
                workers = sorted(client.run(vmhwm_mib).values(), reverse=True)
        bad = [r for r in results if r.status != COMPUTED]
        if bad:
            raise SystemExit(f"{len(bad)} nodes not computed: {bad[0]}")
        return {"client": vmhwm_mib(), "workers": workers, "nodes": len(results)}


def child_compile(n: int) -> dict:
    """Compile the pipeline over ``n`` captures and build its graph; wall time and peak RSS."""
    from lfgraph.plan.compile import compile_pipeline
    from lfgraph.run.graph import build_graph

    registry = _registry()
    with tempfile.TemporaryDirectory() as tmp:
        pipeline = write_project(Path(tmp), n, views=13, size=(160, 240))
        before = vmhwm_mib()
        start = time.perf_counter()
        plan = compile_pipeline(pipeline, registry)
        graph = build_graph(plan)
        seconds = time.perf_counter() - start
        return {"seconds": seconds, "peak_mib": vmhwm_mib(), "before_mib": before, "tasks": len(graph)}


def _spawn(*args: str) -> dict:
    out = subprocess.run([sys.executable, __file__, "--child", *args], capture_output=True, text=True,
                         check=False)
    if out.returncode:
        raise SystemExit(f"child {' '.join(args)} failed:\n{out.stderr[-3000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    p.add_argument("--sizes", type=int, nargs=2, default=(4, 16))
    p.add_argument("--compile", type=int, default=1000)
    p.add_argument("--views", type=int, default=7)
    p.add_argument("--size", type=int, nargs=2, default=(160, 240))
    p.add_argument("--only", choices=("memory", "compile"), default=None, help="run one part")
    p.add_argument("--child", nargs="+", help=argparse.SUPPRESS)
    args = p.parse_args(argv)
    if args.child:
        kind, *rest = args.child
        result = child_compile(int(rest[0])) if kind == "compile" else child_run(
            kind, int(rest[0]), int(rest[1]), (int(rest[2]), int(rest[3])))
        print(json.dumps(result))
        return 0

    small, large = args.sizes
    print(f"pipeline: synthetic-scene ({args.views}×{args.views} views, {args.size[0]}×{args.size[1]} px) "
          "→ focal-stack, alpha-search → biqa; peak RSS (VmHWM) in MiB; machine shared (under load)")
    ok = True
    for scheduler in ("processes", "distributed") if args.only != "compile" else ():
        runs = {n: _spawn(scheduler, str(n), str(args.views), *map(str, args.size)) for n in (small, large)}
        for n, r in runs.items():
            workers = ", ".join(f"{w:.0f}" for w in r["workers"]) or "-"  # pool: incl. its tiny helper
            print(f"  {scheduler:11s} {n:3d} captures ({r['nodes']} nodes): client {r['client']:.0f}, "
                  f"workers [{workers}]")
        client_ratio = runs[large]["client"] / runs[small]["client"]
        worker_ratio = max(runs[large]["workers"]) / max(runs[small]["workers"])
        ok &= client_ratio <= 1.2 and worker_ratio <= 1.2
        print(f"  {scheduler:11s} {large}/{small} captures peak ratio: client {client_ratio:.3f}, "
              f"largest worker {worker_ratio:.3f} (bound 1.2)")
    if args.only == "memory":
        print("all bounds met" if ok else "SOME BOUND NOT MET")
        return 0 if ok else 1
    c = _spawn("compile", str(args.compile))
    ok &= c["seconds"] <= 10 and c["peak_mib"] <= 1024
    print(f"compile {args.compile} captures → {c['tasks']} tasks: {c['seconds']:.2f} s, peak RSS "
          f"{c['peak_mib']:.0f} MiB ({c['before_mib']:.0f} MiB before compiling; bounds 10 s, 1024 MiB)")
    print("all bounds met" if ok else "SOME BOUND NOT MET")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
