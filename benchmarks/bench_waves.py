"""Benchmark: a batch of many cheap captures in waves on 2 local workers.

    python benchmarks/bench_waves.py [--captures 100000] [--workers 2] [--max-in-flight N] [--skip-small]

A plugin installed for the benchmark (a temporary site folder on ``PYTHONPATH``): a reader whose
light field is 2×2 views of 3×4 pixels, and a stage whose ``(roi,)`` figure is its mean — two
tiny stores per capture. For the batch sizes ``N/4`` and ``N`` (interleaved baseline: the same
run at a quarter of the size, so a ratio near 1 means "does not grow with the batch"), each in
a fresh subprocess:

* ``lfgraph validate`` wall time (bound at 100,000 captures: ≤ 60 s);
* ``lfgraph run --workers W`` (a LocalCluster, waves of ``--max-in-flight``, default twice the
  worker threads): the client's peak RSS (Linux ``VmHWM`` of the ``lfgraph`` process, polled
  every 0.1 s: it only grows; bound ≤ 1.5 GB), the time from start to the first result
  (``results.csv`` appearing with a capture's row; bound ≤ 30 s) and the scheduler overhead per
  task: ``(W × run wall − Σ node seconds) / tasks`` from ``--json`` — everything a task costs
  beyond its stage's own time (dask, graph building, result fetching, results.csv streaming,
  the cluster's start; bound ≤ 5 ms).

The machine is shared: note ``uptime`` beside the figures.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

from bench_batch_memory import vmhwm_mib  # Linux VmHWM of a process, MiB

PLUGIN = '''
import numpy as np
import xarray as xr

from lfgraph import Params, Reader, Stage, hookimpl
from lfgraph.model import make_light_field


class TinyParams(Params):
    seed: int = 0


class Tiny(Reader):
    id = "bench-tiny"
    version = "1"
    description = "a constant 2x2-view light field of 3x4 pixels"
    Params = TinyParams

    def run(self, inputs, params, ctx):
        return make_light_field(np.full((2, 2, 3, 4, 1), float(params.seed), dtype=np.float32))


class Mean(Stage):
    id = "bench-mean"
    version = "1"
    description = "the light field's mean as a (roi,) figure"
    inputs = ("lf",)

    def run(self, inputs, params, ctx):
        mean = float(inputs["lf"]["lf"].mean())
        return xr.Dataset({"mean": ("roi", np.array([mean]))}, coords={"roi": ["all"]})


@hookimpl
def lfgraph_register_readers(register):
    register(Tiny)


@hookimpl
def lfgraph_register_stages(register):
    register(Mean)
'''


def write_project(folder: Path, n: int) -> Path:
    """The plugin (as an installed distribution), a catalog of ``n`` captures and the pipeline."""
    site = folder / "site"
    info = site / "benchwaves-0.1.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: benchwaves\nVersion: 0.1\n")
    (info / "entry_points.txt").write_text("[lfgraph]\nbenchwaves = benchwaves\n")
    (site / "benchwaves.py").write_text(PLUGIN)
    with open(folder / "catalog.yaml", "w") as f:
        f.write("captures:\n")
        for i in range(n):
            f.write(f"  c{i:06d}: {{driver: bench-tiny, args: {{seed: {i}}}}}\n")
    pipeline = folder / "pipeline.yaml"
    pipeline.write_text("catalog: catalog.yaml\nworkdir: work\nstages:\n"
                        "  mean: {plugin: bench-mean, inputs: {lf: source}}\n")
    return pipeline


def measure(n: int, workers: int, max_in_flight: int | None) -> dict:
    """Validate, then run, a fresh project of ``n`` captures; the figures of both."""
    with tempfile.TemporaryDirectory(prefix="bench-waves-") as tmp:
        folder = Path(tmp)
        pipeline = write_project(folder, n)
        env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(folder / "site"), *sys.path])}
        lfgraph = [sys.executable, "-m", "lfgraph"]
        t0 = time.perf_counter()
        subprocess.run([*lfgraph, "validate", str(pipeline)], check=True, env=env, cwd=folder,
                       stdout=subprocess.DEVNULL)
        validate = time.perf_counter() - t0
        extra = ["--max-in-flight", str(max_in_flight)] if max_in_flight else []
        out = folder / "run.json"
        t0 = time.perf_counter()
        with open(out, "w") as stdout:
            proc = subprocess.Popen([*lfgraph, "run", str(pipeline), "--workers", str(workers), "--no-progress",
                                     "--json", *extra], env=env, cwd=folder, stdout=stdout,
                                    stderr=subprocess.DEVNULL)
        first, peak, csv = None, 0.0, folder / "work" / "results.csv"
        while proc.poll() is None:
            reading = vmhwm_mib(proc.pid)
            peak = peak if reading != reading else max(peak, reading)  # NaN: the process just exited
            if first is None and csv.is_file() and csv.stat().st_size > 0 and len(csv.read_text().splitlines()) > 1:
                first = time.perf_counter() - t0
            time.sleep(0.1)
        total = time.perf_counter() - t0
        if proc.returncode != 0:
            raise SystemExit(f"lfgraph run of {n} captures exited {proc.returncode}")
        summary = json.loads(out.read_text())
        node_seconds = sum(node["seconds"] for cap in summary["captures"].values() for node in cap["nodes"].values())
        tasks = sum(len(cap["nodes"]) for cap in summary["captures"].values())
        wall = summary["wall_seconds"]
        computed = summary["counts"]["computed"]
        if computed != tasks:
            raise SystemExit(f"{computed} of {tasks} nodes computed: not a fresh run")
    return {"captures": n, "tasks": tasks, "validate_s": validate, "first_result_s": first, "client_peak_mib": peak,
            "run_wall_s": wall, "process_s": total, "overhead_ms_per_task": 1000 * (workers * wall - node_seconds) / tasks}


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--captures", type=int, default=100_000)
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--max-in-flight", type=int, default=None)
    parser.add_argument("--skip-small", action="store_true", help="no N/4 baseline")
    args = parser.parse_args(argv)
    print(f"uptime: {os.getloadavg()}", flush=True)
    sizes = ([max(1, args.captures // 4)] if not args.skip_small else []) + [args.captures]
    rows = []
    for n in sizes:
        row = measure(n, args.workers, args.max_in_flight)
        rows.append(row)
        print(json.dumps({k: round(v, 3) if isinstance(v, float) else v for k, v in row.items()}), flush=True)
    big = rows[-1]
    print(f"{big['captures']} captures on {args.workers} workers: client peak {big['client_peak_mib']:.0f} MiB "
          f"(bound 1536), first result {big['first_result_s']:.1f} s (bound 30), validate {big['validate_s']:.1f} s "
          f"(bound 60), overhead {big['overhead_ms_per_task']:.2f} ms/task (bound 5)")
    if len(rows) == 2:
        small = rows[0]
        print(f"ratios N/(N/4): client peak {big['client_peak_mib'] / small['client_peak_mib']:.2f}, "
              f"first result {big['first_result_s'] / small['first_result_s']:.2f}, "
              f"validate {big['validate_s'] / small['validate_s']:.2f}, "
              f"overhead per task {big['overhead_ms_per_task'] / small['overhead_ms_per_task']:.2f}")
    print(f"uptime: {os.getloadavg()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
